//! `twinpick dataset synth OUT/`: a classifier training set rendered in the twin, in the
//! Washington RGB-D layout (the generator is `twinpick_sim::synth`).

use super::progress;
use anyhow::Result;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use twinpick_sim::synth::{SynthConfig, generate};

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Render a training set in the twin, cropped by the perception pipeline.
    Synth(SynthArgs),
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
    let DatasetCommand::Synth(args) = command;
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
