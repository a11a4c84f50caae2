//! `twinpick eval DATA/ --model DIR`: the leave-one-instance-out protocol. For each trial of
//! the data set's testinstance_ids.txt, train with the model's recipe (train.json) on every
//! other instance and score the colour stream, the depth stream and the fused network on the
//! held-out instances.

use crate::train::{Bars, DataArgs, every_for, load_data, read_recipe, split_for};
use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;
use twinpick_perception::classifier::device;
use twinpick_perception::classifier::eval::{Confusion, mean_std, predict};
use twinpick_perception::classifier::train::{self, RunDir};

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

#[derive(Debug, Serialize)]
struct TrialScore {
    trial: usize,
    held_out: Vec<String>,
    test_samples: usize,
    rgb: f64,
    depth: f64,
    fused: f64,
    seconds: f64,
}

#[derive(Debug, Serialize)]
struct Spread {
    mean: f64,
    std: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    data: PathBuf,
    classes: Vec<String>,
    epochs: usize,
    trials: Vec<TrialScore>,
    rgb: Spread,
    depth: Spread,
    fused: Spread,
    /// Over all trials' held-out samples, per class, in `classes` order.
    recall_rgb: Vec<Option<f64>>,
    recall_depth: Vec<Option<f64>>,
    recall_fused: Vec<Option<f64>>,
}

fn spread(values: &[f64]) -> Spread {
    let (mean, std) = mean_std(values);
    Spread { mean, std }
}

pub fn run(args: &EvalArgs) -> Result<()> {
    let mut recipe = read_recipe(&args.model)?;
    if let Some(e) = args.epochs {
        recipe.config.epochs = e;
        recipe.config.drop_epoch = recipe.config.drop_epoch.min(e);
    }
    let out = args.out.clone().unwrap_or_else(|| args.model.join("eval"));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let src = &args.source;
    let data = load_data(&src.data, every_for(&src.data, src.every)?)?;
    anyhow::ensure!(
        !data.trials.is_empty(),
        "{}: no testinstance_ids.txt, so no leave-one-instance-out trials",
        src.data.display()
    );
    let count = args
        .trials
        .unwrap_or(data.trials.len())
        .min(data.trials.len());
    let n = data.classes.len();
    let (mut all_rgb, mut all_depth, mut all_fused) =
        (Confusion::new(n), Confusion::new(n), Confusion::new(n));
    let mut scores = Vec::new();
    let device = device::by_name(&src.device)?;
    let write = |name: &str, text: String| -> Result<()> {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    for k in 1..=count {
        let started = Instant::now();
        let (train_idx, test_idx) = split_for(&data, Some(k))?;
        anyhow::ensure!(
            !test_idx.is_empty(),
            "trial {k}: its instances have no crops"
        );
        let run = RunDir::in_folder(&out.join(format!("trial_{k}")));
        let mut bars = Bars::with_prefix(format!("trial {k}/{count} "));
        let job = train::Job {
            data: &data,
            train: &train_idx,
            test: &test_idx,
            config: &recipe.config,
            run: &run,
            resume: args.resume,
            device: &device,
        };
        let trained = train::train(job, &mut bars)?;
        let p = predict(
            &trained,
            &data,
            &test_idx,
            recipe.config.batch_size,
            &device,
        );
        let c_rgb = Confusion::from_predictions(n, &p.truth, &p.rgb);
        let c_depth = Confusion::from_predictions(n, &p.truth, &p.depth);
        let c_fused = Confusion::from_predictions(n, &p.truth, &p.fused);
        for (name, c) in [("rgb", &c_rgb), ("depth", &c_depth), ("fused", &c_fused)] {
            write(
                &format!("trial_{k}/confusion_{name}.csv"),
                c.to_csv(&data.classes),
            )?;
        }
        let score = TrialScore {
            trial: k,
            held_out: data.trials[k - 1].clone(),
            test_samples: test_idx.len(),
            rgb: c_rgb.accuracy(),
            depth: c_depth.accuracy(),
            fused: c_fused.accuracy(),
            seconds: started.elapsed().as_secs_f64(),
        };
        eprintln!(
            "trial {k}: rgb {:.1} %, depth {:.1} %, fused {:.1} % on {} held-out crops ({:.0} s)",
            score.rgb * 100.0,
            score.depth * 100.0,
            score.fused * 100.0,
            score.test_samples,
            score.seconds
        );
        all_rgb.add(&c_rgb);
        all_depth.add(&c_depth);
        all_fused.add(&c_fused);
        scores.push(score);
    }
    let pick = |f: fn(&TrialScore) -> f64| scores.iter().map(f).collect::<Vec<_>>();
    let recall = |c: &Confusion| (0..n).map(|i| c.recall(i)).collect::<Vec<_>>();
    let report = Report {
        data: src.data.clone(),
        classes: data.classes.clone(),
        epochs: recipe.config.epochs,
        rgb: spread(&pick(|s| s.rgb)),
        depth: spread(&pick(|s| s.depth)),
        fused: spread(&pick(|s| s.fused)),
        recall_rgb: recall(&all_rgb),
        recall_depth: recall(&all_depth),
        recall_fused: recall(&all_fused),
        trials: scores,
    };
    write("eval.json", serde_json::to_string_pretty(&report)?)?;
    write("confusion_rgb.csv", all_rgb.to_csv(&data.classes))?;
    write("confusion_depth.csv", all_depth.to_csv(&data.classes))?;
    write("confusion_fused.csv", all_fused.to_csv(&data.classes))?;
    all_fused.write_heat_map(&out.join("confusion_fused.png"))?;
    let mut recall_csv = String::from("class,rgb,depth,fused\n");
    let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    for (i, name) in data.classes.iter().enumerate() {
        recall_csv += &format!(
            "{name},{},{},{}\n",
            cell(report.recall_rgb[i]),
            cell(report.recall_depth[i]),
            cell(report.recall_fused[i])
        );
    }
    write("recall.csv", recall_csv)?;
    println!(
        "{} trials, held-out accuracy (mean ± std): rgb {:.1} ± {:.1} %, depth {:.1} ± {:.1} %, fused {:.1} ± {:.1} %",
        count,
        report.rgb.mean * 100.0,
        report.rgb.std * 100.0,
        report.depth.mean * 100.0,
        report.depth.std * 100.0,
        report.fused.mean * 100.0,
        report.fused.std * 100.0
    );
    println!("per-class recall (fused):");
    for (i, name) in data.classes.iter().enumerate() {
        println!(
            "  {name:<14} {}",
            report.recall_fused[i].map_or("-".into(), |r| format!("{:.1} %", r * 100.0))
        );
    }
    println!(
        "wrote eval.json, confusion_{{rgb,depth,fused}}.csv, confusion_fused.png, recall.csv to {}",
        out.display()
    );
    Ok(())
}
