//! A sweep's plots: every scenario's rates with their 95 % intervals, and where its runs' wall
//! time went.

use super::{JobStatus, SweepReport};
use crate::report::chart::{Canvas, PlotError, legend, titled};
use crate::run::stats::Rate;
use image::RgbImage;
use plotters::prelude::*;

const MEASURES: [(&str, RGBColor); 3] = [
    ("positioning", RGBColor(40, 60, 190)),
    ("grasp (in bin)", RGBColor(60, 150, 80)),
    ("classification", RGBColor(200, 110, 40)),
];

/// The scenario of category `x` (0, 1, ...), for the axis' labels.
fn name_at(names: &[String], x: f64) -> String {
    let k = x.round();
    if (x - k).abs() > 0.01 || k < 0.0 {
        return String::new();
    }
    names.get(k as usize).cloned().unwrap_or_default()
}

/// Positioning, grasp and classification of each scenario, as points with their intervals.
pub fn rates(report: &SweepReport) -> Result<RgbImage, PlotError> {
    let names: Vec<String> = report
        .scenarios
        .iter()
        .map(|s| s.scenario.clone())
        .collect();
    let n = names.len().max(1);
    let width = (220 + 110 * n as u32).clamp(600, 1400);
    Canvas::new((width, 460)).draw(|area| {
        let mut chart = titled(area, "Rates per scenario, with 95 % Wilson intervals")
            .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0f64..105.0)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n + 1)
            .x_label_formatter(&|x| name_at(&names, *x))
            .y_desc("%")
            .draw()?;
        for (m, (label, colour)) in MEASURES.iter().enumerate() {
            let dx = (m as f64 - 1.0) * 0.18;
            let of = |k: usize| -> &Rate {
                let s = &report.scenarios[k];
                match m {
                    0 => &s.positioning,
                    1 => &s.grasp,
                    _ => &s.classification,
                }
            };
            let measured: Vec<(f64, &Rate)> = (0..report.scenarios.len())
                .filter(|&k| of(k).trials > 0)
                .map(|k| (k as f64 + dx, of(k)))
                .collect();
            chart.draw_series(measured.iter().map(|&(x, r)| {
                PathElement::new(
                    [(x, 100.0 * r.low), (x, 100.0 * r.high)],
                    colour.stroke_width(2),
                )
            }))?;
            chart
                .draw_series(
                    measured
                        .iter()
                        .map(|&(x, r)| Circle::new((x, 100.0 * r.rate), 5, colour.filled())),
                )?
                .label(*label)
                .legend(move |(x, y)| Circle::new((x + 6, y), 5, colour.filled()));
        }
        legend(&mut chart)
    })
}

const SPLIT: [(&str, RGBColor); 5] = [
    ("physics", RGBColor(86, 130, 200)),
    ("rendering", RGBColor(120, 180, 90)),
    ("perception", RGBColor(230, 160, 50)),
    ("planning", RGBColor(170, 110, 190)),
    ("the rest", RGBColor(170, 170, 170)),
];

/// Each scenario's wall seconds in its trials, summed over its runs: physics, rendering,
/// perception, planning and the rest.
pub fn wall_split(report: &SweepReport) -> Vec<(String, [f64; 5])> {
    report
        .scenarios
        .iter()
        .map(|s| {
            let mut split = [0.0; 5];
            for job in report.jobs.iter().filter(|j| j.scenario == s.scenario) {
                if matches!(job.status, JobStatus::Crashed { .. }) {
                    continue;
                }
                let Some(w) = job.totals.as_ref().map(|t| t.wall) else {
                    continue;
                };
                let parts = [w.physics_s, w.rendering_s, w.perception_s, w.planning_s];
                for (k, v) in parts.iter().enumerate() {
                    split[k] += v;
                }
                split[4] += (w.trials_s - parts.iter().sum::<f64>()).max(0.0);
            }
            (s.scenario.clone(), split)
        })
        .collect()
}

/// [`wall_split`] as stacked bars.
pub fn wall(report: &SweepReport) -> Result<RgbImage, PlotError> {
    let split = wall_split(report);
    let names: Vec<String> = split.iter().map(|(n, _)| n.clone()).collect();
    let n = names.len().max(1);
    let top = split
        .iter()
        .map(|(_, s)| s.iter().sum::<f64>())
        .fold(1e-3, f64::max)
        * 1.3;
    let width = (220 + 110 * n as u32).clamp(600, 1400);
    Canvas::new((width, 460)).draw(|area| {
        let mut chart = titled(area, "Where each scenario's wall time went")
            .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0f64..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n + 1)
            .x_label_formatter(&|x| name_at(&names, *x))
            .y_desc("seconds, summed over the scenario's runs")
            .draw()?;
        for (part, (label, colour)) in SPLIT.iter().enumerate() {
            chart
                .draw_series(split.iter().enumerate().map(|(k, (_, s))| {
                    let below: f64 = s[..part].iter().sum();
                    let x = k as f64;
                    Rectangle::new(
                        [(x - 0.3, below), (x + 0.3, below + s[part])],
                        colour.filled(),
                    )
                }))?
                .label(*label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled())
                });
        }
        legend(&mut chart)
    })
}
