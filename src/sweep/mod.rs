//! Sweeps: every scenario × seed, run as separate processes in parallel, each trial's failure
//! kept to its own run and a crash reported as one; the results summed per scenario with Wilson
//! intervals. A sweep can be cut into deterministic slices (`--shard i/n`) that machines of a
//! batch engine run apart and `merge` joins again into the same table.
//!
//! - `mod.rs`: jobs, slices, results and their summary;
//! - `exec.rs`: the jobs run as `twinpick run` processes;
//! - `table.rs`: the summary as Markdown, and the files a sweep writes and reads back;
//! - `plots.rs`: its rates and wall time as pictures.

mod exec;
pub mod plots;
mod table;

pub use exec::run_jobs;
pub use table::{markdown, read_sweep, write_sweep};

use crate::run::RunReport;
use crate::run::stats::Rate;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("--shard: expected I/N with 0 <= I < N (or auto), got {0:?}")]
    Shard(String),
    #[error(
        "--shard auto: no slice index in the environment (JOB_COMPLETION_INDEX for a Kubernetes Indexed Job, SLURM_ARRAY_TASK_ID for a Slurm job array)"
    )]
    NoIndex,
    #[error(
        "--shard auto: no slice count in the environment (SLURM_ARRAY_TASK_COUNT, or TWINPICK_SHARDS beside JOB_COMPLETION_INDEX)"
    )]
    NoCount,
    #[error("{name}: expected a whole number, got {value:?}")]
    Env { name: &'static str, value: String },
    #[error("merge: {0}")]
    Merge(String),
}

/// One run of the sweep: a scenario with one seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    /// Its place in the whole sweep, which decides its slice.
    pub index: usize,
    pub scenario: PathBuf,
    pub name: String,
    pub seed: u64,
}

/// Every scenario with `seeds` seeds from its own on, scenario by scenario.
pub fn plan_jobs(scenarios: &[(PathBuf, String, u64)], seeds: u64) -> Vec<Job> {
    scenarios
        .iter()
        .flat_map(|(path, name, first)| {
            (0..seeds).map(move |k| (path.clone(), name.clone(), first + k))
        })
        .enumerate()
        .map(|(index, (scenario, name, seed))| Job {
            index,
            scenario,
            name,
            seed,
        })
        .collect()
}

/// Slice `index` of `count`: job k belongs to slice k mod `count`, so that every slice gets
/// some of every scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// `I/N`, or `auto`: the index from a Kubernetes Indexed Job (`JOB_COMPLETION_INDEX`) or a
    /// Slurm job array (`SLURM_ARRAY_TASK_ID`, less `SLURM_ARRAY_TASK_MIN`), the count from
    /// `SLURM_ARRAY_TASK_COUNT` or `TWINPICK_SHARDS`.
    pub fn parse(text: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard, SweepError> {
        let number = |name: &'static str| -> Result<Option<usize>, SweepError> {
            env(name)
                .map(|value| {
                    value.trim().parse::<usize>().map_err(|_| SweepError::Env {
                        name,
                        value: value.clone(),
                    })
                })
                .transpose()
        };
        let shard = if text == "auto" {
            let index = match number("JOB_COMPLETION_INDEX")? {
                Some(i) => i,
                None => {
                    let id = number("SLURM_ARRAY_TASK_ID")?.ok_or(SweepError::NoIndex)?;
                    let min = number("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
                    id.checked_sub(min)
                        .ok_or_else(|| SweepError::Shard(format!("task {id} below {min}")))?
                }
            };
            let count = match number("SLURM_ARRAY_TASK_COUNT")? {
                Some(n) => n,
                None => number("TWINPICK_SHARDS")?.ok_or(SweepError::NoCount)?,
            };
            Shard { index, count }
        } else {
            let (i, n) = text
                .split_once('/')
                .ok_or_else(|| SweepError::Shard(text.into()))?;
            let parse = |s: &str| {
                s.trim()
                    .parse::<usize>()
                    .map_err(|_| SweepError::Shard(text.into()))
            };
            Shard {
                index: parse(i)?,
                count: parse(n)?,
            }
        };
        if shard.count == 0 || shard.index >= shard.count {
            return Err(SweepError::Shard(format!(
                "{}/{}",
                shard.index, shard.count
            )));
        }
        Ok(shard)
    }

    pub fn takes(&self, job: &Job) -> bool {
        job.index % self.count == self.index
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum JobStatus {
    Passed,
    /// It ran to the end and scored below a threshold of its scenario.
    BelowThresholds,
    /// It gave no report: the process failed or died.
    Crashed {
        reason: String,
    },
}

/// What a sweep keeps of one run's report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobTotals {
    pub trials: usize,
    pub positioning: [usize; 2],
    pub grasp: [usize; 2],
    pub classification: [usize; 2],
    pub wrong_picks: usize,
    /// Sim seconds of every cycle that released an object.
    pub cycles_s: Vec<f64>,
    /// Frame to decision, wall milliseconds (a timing).
    pub mean_frame_ms: Option<f64>,
    /// Where the run's wall time went (a timing).
    #[serde(default)]
    pub wall: crate::run::WallSplit,
}

impl JobTotals {
    pub fn of(report: &RunReport) -> JobTotals {
        let t = &report.totals;
        JobTotals {
            trials: report.trials,
            positioning: [t.positioning.successes, t.positioning.trials],
            grasp: [t.grasp.successes, t.grasp.trials],
            classification: [t.classification.successes, t.classification.trials],
            wrong_picks: t.wrong_picks,
            cycles_s: report
                .attempts
                .iter()
                .filter(|a| a.released)
                .filter_map(|a| a.cycle_s)
                .collect(),
            mean_frame_ms: t.mean_frame_ms,
            wall: report.wall,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobResult {
    pub scenario: String,
    pub source: String,
    pub seed: u64,
    /// Its place in the whole sweep.
    pub index: usize,
    #[serde(flatten)]
    pub status: JobStatus,
    pub totals: Option<JobTotals>,
    /// The run's report folder, from the sweep's.
    pub report: String,
    /// Wall seconds the run took (a timing).
    pub wall_s: f64,
}

/// One scenario over every seed that ran.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioSummary {
    pub scenario: String,
    pub runs: usize,
    pub below_thresholds: usize,
    pub crashed: usize,
    pub trials: usize,
    pub positioning: Rate,
    pub grasp: Rate,
    pub classification: Rate,
    pub wrong_picks: usize,
    pub mean_cycle_s: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// The slice this is, when it is one; none for a whole or merged sweep.
    pub shard: Option<Shard>,
    /// Seeds per scenario.
    pub seeds: u64,
    /// Every job of the whole sweep, slice or not (for merge to see what is missing).
    pub planned_jobs: usize,
    pub jobs: Vec<JobResult>,
    pub scenarios: Vec<ScenarioSummary>,
    /// Parallel runs, and wall seconds from the first start to the last end (timings).
    pub workers: usize,
    pub wall_s: f64,
}

/// Sums each scenario's runs, in the order the scenarios first appear.
pub fn summarise(jobs: &[JobResult]) -> Vec<ScenarioSummary> {
    let mut names: Vec<&str> = Vec::new();
    for j in jobs {
        if !names.contains(&j.scenario.as_str()) {
            names.push(&j.scenario);
        }
    }
    names
        .into_iter()
        .map(|name| {
            let mine: Vec<&JobResult> = jobs.iter().filter(|j| j.scenario == name).collect();
            let totals: Vec<&JobTotals> = mine.iter().filter_map(|j| j.totals.as_ref()).collect();
            let sum = |f: &dyn Fn(&JobTotals) -> [usize; 2]| {
                let [s, n] = totals.iter().fold([0, 0], |[s, n], t| {
                    let [a, b] = f(t);
                    [s + a, n + b]
                });
                Rate::new(s, n)
            };
            let cycles: Vec<f64> = totals.iter().flat_map(|t| t.cycles_s.clone()).collect();
            ScenarioSummary {
                scenario: name.to_string(),
                runs: mine.len(),
                below_thresholds: mine
                    .iter()
                    .filter(|j| j.status == JobStatus::BelowThresholds)
                    .count(),
                crashed: mine
                    .iter()
                    .filter(|j| matches!(j.status, JobStatus::Crashed { .. }))
                    .count(),
                trials: totals.iter().map(|t| t.trials).sum(),
                positioning: sum(&|t| t.positioning),
                grasp: sum(&|t| t.grasp),
                classification: sum(&|t| t.classification),
                wrong_picks: totals.iter().map(|t| t.wrong_picks).sum(),
                mean_cycle_s: (!cycles.is_empty())
                    .then(|| cycles.iter().sum::<f64>() / cycles.len() as f64),
            }
        })
        .collect()
}

impl SweepReport {
    pub fn new(
        shard: Option<Shard>,
        seeds: u64,
        planned_jobs: usize,
        mut jobs: Vec<JobResult>,
        workers: usize,
        wall_s: f64,
    ) -> SweepReport {
        jobs.sort_by_key(|j| j.index);
        SweepReport {
            shard,
            seeds,
            planned_jobs,
            scenarios: summarise(&jobs),
            jobs,
            workers,
            wall_s,
        }
    }

    /// Without what changes from one sitting to the next: wall times.
    pub fn without_timings(&self) -> SweepReport {
        let mut r = self.clone();
        r.wall_s = 0.0;
        r.workers = 0;
        for j in &mut r.jobs {
            j.wall_s = 0.0;
            if let Some(t) = &mut j.totals {
                t.mean_frame_ms = None;
                t.wall = crate::run::WallSplit::default();
            }
        }
        r
    }

    /// Joins slices of one sweep: each once, none missing.
    pub fn merge(slices: Vec<SweepReport>) -> Result<SweepReport, SweepError> {
        let first = slices
            .first()
            .ok_or_else(|| SweepError::Merge("no sweep folders given".into()))?;
        let (seeds, planned) = (first.seeds, first.planned_jobs);
        let mut jobs: Vec<JobResult> = Vec::new();
        let mut wall_s: f64 = 0.0;
        let mut workers = 0;
        for s in &slices {
            if s.seeds != seeds || s.planned_jobs != planned {
                return Err(SweepError::Merge(format!(
                    "slices of different sweeps: {} seeds and {} jobs against {seeds} and {planned}",
                    s.seeds, s.planned_jobs
                )));
            }
            for j in &s.jobs {
                if jobs.iter().any(|k| k.index == j.index) {
                    return Err(SweepError::Merge(format!(
                        "{} seed {} (job {}) is in two of the folders",
                        j.scenario, j.seed, j.index
                    )));
                }
                jobs.push(j.clone());
            }
            wall_s = wall_s.max(s.wall_s);
            workers += s.workers;
        }
        let missing: Vec<String> = (0..planned)
            .filter(|i| !jobs.iter().any(|j| j.index == *i))
            .map(|i| i.to_string())
            .collect();
        if !missing.is_empty() {
            return Err(SweepError::Merge(format!(
                "jobs {} of {planned} are in none of the folders (a slice missing?)",
                missing.join(", ")
            )));
        }
        Ok(SweepReport::new(
            None, seeds, planned, jobs, workers, wall_s,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let pairs: Vec<(String, String)> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |name| {
            pairs
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.clone())
        }
    }

    #[test]
    fn slices_come_from_the_text_or_the_batch_engine() {
        let none = env(&[]);
        assert_eq!(
            Shard::parse("1/4", &none).unwrap(),
            Shard { index: 1, count: 4 }
        );
        assert!(Shard::parse("4/4", &none).is_err());
        assert!(Shard::parse("1-4", &none).is_err());
        assert!(matches!(
            Shard::parse("auto", &none),
            Err(SweepError::NoIndex)
        ));
        let k8s = env(&[("JOB_COMPLETION_INDEX", "2"), ("TWINPICK_SHARDS", "3")]);
        assert_eq!(
            Shard::parse("auto", &k8s).unwrap(),
            Shard { index: 2, count: 3 }
        );
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
        ]);
        assert_eq!(
            Shard::parse("auto", &slurm).unwrap(),
            Shard { index: 4, count: 8 }
        );
        let bad = env(&[("JOB_COMPLETION_INDEX", "x")]);
        assert!(matches!(
            Shard::parse("auto", &bad),
            Err(SweepError::Env { .. })
        ));
    }

    #[test]
    fn every_job_falls_in_exactly_one_slice() {
        let jobs = plan_jobs(
            &[
                (PathBuf::from("a.toml"), "a".into(), 1),
                (PathBuf::from("b.toml"), "b".into(), 7),
            ],
            5,
        );
        assert_eq!(jobs.len(), 10);
        assert_eq!(jobs[5].seed, 7);
        for job in &jobs {
            let owners = (0..3)
                .filter(|&i| Shard { index: i, count: 3 }.takes(job))
                .count();
            assert_eq!(owners, 1);
        }
    }

    fn result(index: usize, scenario: &str, positioned: usize) -> JobResult {
        JobResult {
            scenario: scenario.into(),
            source: format!("{scenario}.toml"),
            seed: index as u64,
            index,
            status: JobStatus::Passed,
            totals: Some(JobTotals {
                trials: 2,
                positioning: [positioned, 2],
                grasp: [2, 2],
                classification: [10, 10],
                wrong_picks: 0,
                cycles_s: vec![18.0, 20.0],
                mean_frame_ms: Some(12.0),
                wall: crate::run::WallSplit {
                    trials_s: 2.0,
                    ..Default::default()
                },
            }),
            report: format!("runs/{scenario}/seed-{index}"),
            wall_s: 3.0,
        }
    }

    #[test]
    fn merged_slices_sum_as_the_whole_and_a_missing_one_is_named() {
        let all: Vec<JobResult> = (0..4).map(|i| result(i, "a", i % 3)).collect();
        let whole = SweepReport::new(None, 4, 4, all.clone(), 2, 10.0);
        let slices: Vec<SweepReport> = (0..2)
            .map(|s| {
                let mine = all.iter().filter(|j| j.index % 2 == s).cloned().collect();
                SweepReport::new(Some(Shard { index: s, count: 2 }), 4, 4, mine, 1, 6.0)
            })
            .collect();
        let merged = SweepReport::merge(slices.clone()).unwrap();
        assert_eq!(merged.without_timings(), whole.without_timings());
        // Positioned 0, 1, 2 and 0 of 2 in the four runs.
        assert_eq!(merged.scenarios[0].positioning.successes, 3);
        let err = SweepReport::merge(vec![slices[0].clone()]).unwrap_err();
        assert!(err.to_string().contains("jobs 1, 3 of 4"), "{err}");
        let twice = SweepReport::merge(vec![slices[0].clone(), slices[0].clone()]).unwrap_err();
        assert!(twice.to_string().contains("two of the folders"), "{twice}");
    }
}
