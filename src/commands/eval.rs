//! `twinpick eval DATA/ --model DIR`: the leave-one-instance-out protocol
//! (`twinpick_perception::classifier::eval`) with the model's recipe, its report written and
//! summed up.

use super::progress::Bars;
use super::train::{DataArgs, load_data};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use twinpick_perception::classifier::device;
use twinpick_perception::classifier::eval::{EvalJob, leave_one_instance_out};
use twinpick_perception::classifier::store::Recipe;
use twinpick_perception::dataset::washington;

#[derive(Debug, Args)]
pub struct EvalArgs {
    #[command(flatten)]
    pub source: DataArgs,
    /// Model folder whose train.json gives the training recipe.
    #[arg(long)]
    pub model: PathBuf,
    /// Output folder (default: MODEL/eval): eval.json, confusion_*.csv, confusion_fused.png,
    /// recall.csv, and each trial's checkpoints, metrics and confusion matrices.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// How many trials, from the first (default: all the file lists).
    #[arg(long)]
    pub trials: Option<usize>,
    /// Overrides the recipe's epochs per stage.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Continue trials interrupted earlier from their checkpoints.
    #[arg(long)]
    pub resume: bool,
}

pub fn run(args: &EvalArgs) -> Result<()> {
    let mut recipe = Recipe::read(&args.model)?;
    if let Some(e) = args.epochs {
        recipe.config.epochs = e;
        recipe.config.drop_epoch = recipe.config.drop_epoch.min(e);
    }
    let out = args.out.clone().unwrap_or_else(|| args.model.join("eval"));
    twinpick_files::create_dir(&out, "create evaluation folder")?;
    let src = &args.source;
    let data = load_data(&src.data, washington::every_for(&src.data, src.every)?)?;
    let device = device::by_name(&src.device)?;
    let job = EvalJob {
        data: &data,
        data_path: &src.data,
        config: &recipe.config,
        trials: args.trials.unwrap_or(usize::MAX),
        out: &out,
        resume: args.resume,
        device: &device,
    };
    let report = leave_one_instance_out(&job, &mut Bars::default())?;
    report.write(&out)?;
    let pct = |s: twinpick_perception::classifier::eval::Spread| {
        format!("{:.1} ± {:.1} %", s.mean * 100.0, s.std * 100.0)
    };
    println!(
        "{} trials, held-out accuracy (mean ± std): rgb {}, depth {}, fused {}",
        report.trials.len(),
        pct(report.rgb),
        pct(report.depth),
        pct(report.fused)
    );
    println!("per-class recall (fused):");
    for (name, recall) in report.classes.iter().zip(&report.recall_fused) {
        let shown = recall.map_or("-".into(), |r| format!("{:.1} %", r * 100.0));
        println!("  {name:<14} {shown}");
    }
    if report.by_video.len() > 1 || report.by_video.iter().any(|v| v.name.is_some()) {
        println!("by video (the twin's sets: by the pose the objects rest in):");
        for v in &report.by_video {
            let holds = v
                .name
                .clone()
                .unwrap_or_else(|| format!("video {}", v.video));
            println!(
                "  {holds:<18} {:>5} crops  rgb {:.1} %, depth {:.1} %, fused {:.1} %",
                v.samples,
                v.rgb * 100.0,
                v.depth * 100.0,
                v.fused * 100.0
            );
        }
    }
    println!(
        "wrote eval.json, confusion_{{rgb,depth,fused}}.csv, confusion_fused.png, recall.csv, by_video.csv to {}",
        out.display()
    );
    Ok(())
}
