//! A sweep's summary as Markdown, and its files: `sweep.json` (everything) and `sweep.md`.

use super::{JobStatus, SweepReport, plots};
use crate::error::Result;
use crate::report::Plot;
use image::RgbImage;
use std::fmt::Write;
use std::path::Path;
use twinpick_files::{create_dir, read_text, write};

fn rate(r: &crate::run::stats::Rate) -> String {
    if r.trials == 0 {
        return "—".into();
    }
    format!(
        "{}/{} ({:.1} %, {:.1}–{:.1})",
        r.successes,
        r.trials,
        100.0 * r.rate,
        100.0 * r.low,
        100.0 * r.high
    )
}

pub fn markdown(report: &SweepReport) -> String {
    let mut md = String::new();
    let what = match report.shard {
        Some(s) => format!("slice {} of {}", s.index, s.count),
        None => "whole".into(),
    };
    let _ = writeln!(
        md,
        "# Sweep ({what}): {} runs of {} planned, {} seeds per scenario\n",
        report.jobs.len(),
        report.planned_jobs,
        report.seeds
    );
    let _ = writeln!(
        md,
        "| scenario | runs (below thresholds, crashed) | trials | positioning | grasp (in bin) | classification | wrong picks | cycle, mean (sim) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for s in &report.scenarios {
        let _ = writeln!(
            md,
            "| {} | {} ({}, {}) | {} | {} | {} | {} | {} | {} |",
            s.scenario,
            s.runs,
            s.below_thresholds,
            s.crashed,
            s.trials,
            rate(&s.positioning),
            rate(&s.grasp),
            rate(&s.classification),
            s.wrong_picks,
            s.mean_cycle_s.map_or("—".into(), |c| format!("{c:.1} s"))
        );
    }
    let _ = writeln!(
        md,
        "\nRates are over wanted objects (classification over sightings), with 95 % Wilson intervals.\n{} parallel runs, {:.0} s wall.",
        report.workers, report.wall_s
    );
    let runs: Vec<&super::JobTotals> = report
        .jobs
        .iter()
        .filter_map(|j| j.totals.as_ref())
        .collect();
    let trials: usize = runs.iter().map(|t| t.trials).sum();
    if trials > 0 {
        let per_trial = |f: &dyn Fn(&crate::run::WallSplit) -> f64| {
            runs.iter().map(|t| f(&t.wall)).sum::<f64>() / trials as f64
        };
        let _ = writeln!(
            md,
            "One trial, wall: {:.2} s, of which physics {:.2} s, rendering {:.2} s, perception {:.3} s, planning {:.3} s.{}",
            per_trial(&|w| w.trials_s),
            per_trial(&|w| w.physics_s),
            per_trial(&|w| w.rendering_s),
            per_trial(&|w| w.perception_s),
            per_trial(&|w| w.planning_s),
            if report.wall_s > 0.0 {
                format!(
                    " Throughput: {:.0} trials per hour.",
                    trials as f64 * 3600.0 / report.wall_s
                )
            } else {
                String::new()
            }
        );
    }
    let crashed: Vec<String> = report
        .jobs
        .iter()
        .filter_map(|j| match &j.status {
            JobStatus::Crashed { reason } => {
                Some(format!("- {} seed {}: {reason}", j.scenario, j.seed))
            }
            _ => None,
        })
        .collect();
    if !crashed.is_empty() {
        let _ = writeln!(md, "\n## Crashed\n\n{}", crashed.join("\n"));
    }
    if !report.scenarios.is_empty() {
        let _ = writeln!(
            md,
            "\n## Pictures\n\n![rates](rates.png)\n\nEach scenario's rates, the points, with their 95 % intervals, the bars.\n\n![wall](wall.png)\n\nWhere each scenario's wall time went, summed over its runs' trials."
        );
    }
    md
}

pub fn write_sweep(dir: &Path, report: &SweepReport) -> Result<()> {
    create_dir(dir, "create the sweep's folder")?;
    let json = serde_json::to_string_pretty(report).map_err(|e| crate::Error::Setting {
        what: "sweep.json",
        expected: "a sweep serde_json can write",
        got: e.to_string(),
    })?;
    write(&dir.join("sweep.json"), "write the sweep", json + "\n")?;
    if !report.scenarios.is_empty() {
        let pictures: [(&str, Plot<SweepReport>); 2] =
            [("rates.png", plots::rates), ("wall.png", plots::wall)];
        for (name, plot) in pictures {
            let path = dir.join(name);
            let picture: RgbImage = plot(report).map_err(|source| crate::Error::Plot {
                path: path.clone(),
                source,
            })?;
            picture.save(&path).map_err(|e| {
                twinpick_files::IoError::new(
                    "write the sweep's picture",
                    &path,
                    std::io::Error::other(e.to_string()),
                )
            })?;
        }
    }
    write(&dir.join("sweep.md"), "write the sweep", markdown(report))?;
    Ok(())
}

pub fn read_sweep(dir: &Path) -> Result<SweepReport> {
    let path = dir.join("sweep.json");
    let text = read_text(&path, "read a sweep")?;
    serde_json::from_str(&text).map_err(|e| {
        twinpick_files::FormatError::new(
            &path,
            twinpick_files::Location::Line(e.line()),
            format!("not a sweep.json: {e}"),
        )
        .into()
    })
}
