//! `twinpick dataset synth OUT/`: a classifier training set rendered in the twin, in the
//! Washington RGB-D layout (the generator is `twinpick::synth`).

use super::progress;
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use twinpick::segmentation_score::write_clutter_set;
use twinpick::synth::{SynthConfig, generate};
use twinpick_sim::clutter::ClutterConfig;

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Render a training set in the twin, cropped by the perception pipeline.
    Synth(SynthArgs),
    /// Render labelled clutter (objects touching, leaning, lying across each other) for
    /// scoring segmentation with `twinpick score-segmentation`.
    Clutter(ClutterArgs),
}

#[derive(Debug, Args)]
pub struct ClutterArgs {
    /// Output folder: `frame_NNNN/{rgb,depth,ids}.png`, `intrinsics.toml`, `labels.json`, and
    /// `manifest.json`.
    pub out: PathBuf,
    #[arg(long, default_value_t = 40)]
    pub frames: usize,
    /// Frame k is drawn from seed + k.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The share of frames (the last ones) held out of all tuning.
    #[arg(long, default_value_t = 0.5)]
    pub held_out: f64,
}

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Output folder (Washington layout: `<family>/<family>_<n>/..._crop.png`, `manifest.json`).
    pub out: PathBuf,
    /// Randomisation settings, TOML (fields of `SynthConfig`; absent fields keep defaults).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Overrides the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Overrides the config's crops per instance.
    #[arg(long)]
    pub crops_per_instance: Option<usize>,
}

pub fn run(command: &DatasetCommand) -> Result<()> {
    let args = match command {
        DatasetCommand::Synth(args) => args,
        DatasetCommand::Clutter(args) => return clutter(args),
    };
    let mut config = match &args.config {
        Some(path) => SynthConfig::from_file(path)?,
        None => SynthConfig::default(),
    };
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(n) = args.crops_per_instance {
        config.crops_per_instance = n;
    }
    config.validate(args.config.as_deref().unwrap_or(Path::new("<flags>")))?;
    let bar = progress::bar(0, "crops");
    let manifest = generate(&config, &args.out, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    println!(
        "{}: {} crops of {} instances in {} classes from {} frames ({} clusters skipped) in {:.0} s",
        args.out.display(),
        manifest.crops,
        manifest.crops_per_instance.len(),
        manifest.crops_per_class.len(),
        manifest.run.frames_rendered,
        manifest.run.clusters_skipped,
        manifest.run.seconds
    );
    Ok(())
}

fn clutter(args: &ClutterArgs) -> Result<()> {
    anyhow::ensure!(args.frames >= 1, "--frames: expected at least 1");
    anyhow::ensure!(
        (0.0..1.0).contains(&args.held_out),
        "--held-out: expected a share in [0, 1), got {}",
        args.held_out
    );
    let config = ClutterConfig {
        seed: args.seed,
        ..ClutterConfig::default()
    };
    let bar = progress::bar(args.frames as u64, "frames");
    let manifest = write_clutter_set(&args.out, &config, args.frames, args.held_out, &mut |k| {
        bar.set_position(k as u64)
    })?;
    bar.finish_and_clear();
    println!(
        "{}: {} labelled frames, {} held out (frames {} on)",
        args.out.display(),
        manifest.frames,
        manifest.frames - manifest.held_out_from,
        manifest.held_out_from
    );
    Ok(())
}
