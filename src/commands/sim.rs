//! `twinpick sim`: the twin's world on its own, before camera and cell: run a scene and report
//! where everything ended up, or pick every object from ground truth and score the physics.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use twinpick::scene_run::{SceneRun, run_scene};
use twinpick_sim::scripted::ScriptedPickConfig;

#[derive(Debug, Args)]
pub struct SimArgs {
    /// Scene file (format: assets/scenes/README.md).
    pub scene: PathBuf,
    /// Sim time to run, seconds (with --scripted-picks: time given to the scene before the
    /// picks start, so that scheduled objects appear).
    #[arg(long, default_value_t = 5.0)]
    pub seconds: f64,
    /// Pick every object, one after the other, from its ground-truth pose, and report each.
    #[arg(long)]
    pub scripted_picks: bool,
    /// Settings of the scripted picks (TOML; missing keys keep their defaults).
    #[arg(long, requires = "scripted_picks")]
    pub pick_config: Option<PathBuf>,
    /// Run the scene this many times, adding 0, 1, ... to every random placement's seed, and
    /// score all the picks together.
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// Print one JSON document instead of the tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &SimArgs) -> Result<()> {
    let picks = match (args.scripted_picks, &args.pick_config) {
        (false, _) => None,
        (true, None) => Some(ScriptedPickConfig::default()),
        (true, Some(path)) => Some(ScriptedPickConfig::from_file(path)?),
    };
    let run = SceneRun {
        seconds: args.seconds,
        seeds: args.seeds,
        picks,
    };
    let report = run_scene(&args.scene, &run)?;
    if args.json {
        super::emit(&(serde_json::to_string_pretty(&report)? + "\n"))
    } else {
        super::emit(&report.to_text())
    }
}
