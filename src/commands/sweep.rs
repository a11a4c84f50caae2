//! `twinpick sweep SCENARIO...`: every scenario × seed as its own `twinpick run` process, in
//! parallel, summed per scenario; `--shard` runs one slice of it, `sweep merge` joins slices.

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::time::Instant;
use twinpick::scenario::Scenario;
use twinpick::sweep::{Shard, SweepReport, markdown, plan_jobs, read_sweep, run_jobs, write_sweep};

#[derive(Debug, Args)]
#[command(
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true,
    after_help = "Examples:\n  twinpick sweep scenarios/trials_50.toml scenarios/moving_belt.toml --seeds 20\n  twinpick sweep scenarios/*.toml --seeds 100 --shard 3/16 --out results/shard-3\n  twinpick sweep scenarios/trials_50.toml --seeds 100 --shard auto --out /results/$JOB_COMPLETION_INDEX\n  twinpick sweep merge results/shard-* --out results/all"
)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// Scenario files (format: scenarios/README.md).
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Seeds per scenario, from the scenario's own seed up.
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Runs at a time (default: the machine's cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Folder for sweep.json, sweep.md and each run's report under runs/.
    #[arg(long, default_value = "sweep")]
    pub out: PathBuf,
    /// Run only slice I of N (0 <= I < N; job k is in slice k mod N), or `auto`: I from
    /// JOB_COMPLETION_INDEX (Kubernetes) or SLURM_ARRAY_TASK_ID (Slurm), N from
    /// SLURM_ARRAY_TASK_COUNT or TWINPICK_SHARDS.
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// Print the runs this sweep (or slice) would make, and make none.
    #[arg(long)]
    pub list: bool,
}

#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Join the slices' folders into one sweep: the same table as the unsliced sweep.
    Merge {
        /// Each slice's --out folder.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Folder for the merged sweep.json and sweep.md.
        #[arg(long, default_value = "sweep")]
        out: PathBuf,
    },
}

pub fn run(args: &SweepArgs) -> Result<()> {
    if let Some(SweepCommand::Merge { dirs, out }) = &args.command {
        let slices = dirs
            .iter()
            .map(|d| read_sweep(d))
            .collect::<Result<Vec<_>, _>>()?;
        let merged = SweepReport::merge(slices)?;
        write_sweep(out, &merged)?;
        super::emit(&markdown(&merged))?;
        return Ok(());
    }
    anyhow::ensure!(args.seeds >= 1, "--seeds: expected at least 1");
    let mut scenarios = Vec::new();
    for path in &args.scenarios {
        let s = Scenario::from_file(path)?;
        scenarios.push((path.clone(), s.name, s.seed));
    }
    let all = plan_jobs(&scenarios, args.seeds);
    let shard = args
        .shard
        .as_deref()
        .map(|text| Shard::parse(text, &|name| std::env::var(name).ok()))
        .transpose()?;
    let jobs: Vec<_> = all
        .iter()
        .filter(|j| shard.is_none_or(|s| s.takes(j)))
        .cloned()
        .collect();
    if args.list {
        let lines: String = jobs
            .iter()
            .map(|j| format!("{} {} --seed {}\n", j.index, j.scenario.display(), j.seed))
            .collect();
        return super::emit(&lines);
    }
    let workers = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    anyhow::ensure!(workers >= 1, "--jobs: expected at least 1");
    let exe = std::env::current_exe().context("cannot find the twinpick binary to run")?;
    let bar = super::progress::bar(jobs.len() as u64, "runs");
    let start = Instant::now();
    let results = run_jobs(&exe, &jobs, workers, &args.out, &|r| {
        bar.inc(1);
        bar.set_message(format!("{} seed {}", r.scenario, r.seed));
    });
    bar.finish_and_clear();
    let report = SweepReport::new(
        shard,
        args.seeds,
        all.len(),
        results,
        workers,
        start.elapsed().as_secs_f64(),
    );
    write_sweep(&args.out, &report)?;
    super::emit(&markdown(&report))?;
    super::emit(&format!(
        "  sweep: {}\n",
        args.out.join("sweep.md").display()
    ))?;
    Ok(())
}
