//! The jobs run as `twinpick run … --json` processes, `workers` at a time: a run that fails its
//! thresholds still gives its report; one that crashes (a panic, a signal, no report) is
//! reported as crashed, with the end of what it wrote to stderr; neither stops the rest.

use super::{Job, JobResult, JobStatus, JobTotals};
use crate::run::RunReport;
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// `twinpick run`'s exit status below its thresholds.
const BELOW_THRESHOLDS: i32 = 1;

/// The last few lines of what a crashed run wrote, enough to say why.
fn tail(text: &str) -> String {
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(3)..].join(" | ")
}

fn run_one(exe: &Path, job: &Job, out: &Path) -> JobResult {
    let report = format!("runs/{}/seed-{}", job.name, job.seed);
    let start = Instant::now();
    let output = Command::new(exe)
        .arg("run")
        .arg(&job.scenario)
        .args(["--seed", &job.seed.to_string(), "--json", "--report"])
        .arg(out.join(&report))
        .output();
    let wall_s = start.elapsed().as_secs_f64();
    let (status, totals) = match output {
        Err(e) => (
            JobStatus::Crashed {
                reason: format!("cannot start {}: {e}", exe.display()),
            },
            None,
        ),
        Ok(o) => {
            let parsed = serde_json::from_slice::<RunReport>(&o.stdout);
            match (o.status.code(), parsed) {
                (Some(0), Ok(r)) => (JobStatus::Passed, Some(JobTotals::of(&r))),
                (Some(BELOW_THRESHOLDS), Ok(r)) => {
                    (JobStatus::BelowThresholds, Some(JobTotals::of(&r)))
                }
                (code, _) => (
                    JobStatus::Crashed {
                        reason: format!(
                            "{}: {}",
                            code.map_or("killed by a signal".to_string(), |c| format!(
                                "exit status {c}"
                            )),
                            tail(&String::from_utf8_lossy(&o.stderr))
                        ),
                    },
                    None,
                ),
            }
        }
    };
    JobResult {
        scenario: job.name.clone(),
        source: job.scenario.display().to_string(),
        seed: job.seed,
        index: job.index,
        status,
        totals,
        report,
        wall_s,
    }
}

/// Runs `jobs` with the `twinpick` binary at `exe`, reports under `out/runs/`; `done` hears
/// each result as it comes.
pub fn run_jobs(
    exe: &Path,
    jobs: &[Job],
    workers: usize,
    out: &Path,
    done: &(dyn Fn(&JobResult) + Sync),
) -> Vec<JobResult> {
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::with_capacity(jobs.len()));
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(k) else { break };
                    let result = run_one(exe, job, out);
                    done(&result);
                    results
                        .lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner)
                        .push(result);
                }
            });
        }
    });
    let mut results = results
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    results.sort_by_key(|r| r.index);
    results
}
