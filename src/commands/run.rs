//! `twinpick run SCENARIO.toml`: the cell in the twin, scored against ground truth, with its
//! report written and a non-zero exit when the scenario's thresholds fail.

use super::classify::load_classifier;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use twinpick::report::{table, write_report};
use twinpick::run::{Progress, run_scenario};
use twinpick::scenario::Scenario;

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  twinpick run scenarios/mixed_static.toml\n  twinpick run scenarios/trials_50.toml --seed 3 --report out/trials\n  twinpick run scenarios/moving_belt.toml --json > report.json"
)]
pub struct RunArgs {
    /// Scenario file (format: scenarios/README.md).
    pub scenario: PathBuf,
    /// Folder for report.json, report.md and the pictures (default: reports/NAME).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Seed instead of the scenario's own.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run this many trials instead of the scenario's number.
    #[arg(long)]
    pub trials: Option<usize>,
    /// Print report.json to stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Classifier model folder (default: the shipped one).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

struct Bar(indicatif::ProgressBar);

impl Progress for Bar {
    fn trial_done(&mut self, trial: usize, _of: usize) {
        self.0.set_position(trial as u64);
    }
}

/// Exit status of a scenario below its thresholds (2 is every other error's).
pub const BELOW_THRESHOLDS: i32 = 1;

pub fn run(args: &RunArgs) -> Result<()> {
    let mut scenario = Scenario::from_file(&args.scenario)?;
    if let Some(n) = args.trials {
        anyhow::ensure!(n >= 1, "--trials: expected at least 1");
        scenario.trials = n;
    }
    let classifier = load_classifier(args.model.as_deref())?;
    let bar = super::progress::bar(scenario.trials as u64, "trials");
    bar.set_message(scenario.name.clone());
    let mut progress = Bar(bar);
    let output = run_scenario(&scenario, args.seed, classifier, &mut progress)?;
    progress.0.finish_and_clear();
    let dir = args
        .report
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports").join(&scenario.name));
    let written = write_report(&dir, &output)?;
    if args.json {
        super::emit(&(serde_json::to_string_pretty(&output.report)? + "\n"))?;
    } else {
        super::emit(&table(&output.report))?;
        super::emit(&format!("  report: {}\n", written.markdown.display()))?;
    }
    if !output.report.passed {
        std::process::exit(BELOW_THRESHOLDS);
    }
    Ok(())
}
