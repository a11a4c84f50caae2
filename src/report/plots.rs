//! A run's plots, drawn with plotters into an RGB buffer and written as PNG by the `image`
//! crate: the positioning error of each attempt against the tolerance, the same errors as
//! points on the belt's x-y plane (which way the cell misses), every cycle's phases on a
//! timeline, and the frame-to-decision times as a histogram.

use super::chart::{Canvas, PlotError, RED, TOLERANCE, WITHIN, grey, legend, titled};
use crate::cell::CellEvent;
use crate::run::RunReport;
use image::RgbImage;
use plotters::prelude::*;

const SIZE: (u32, u32) = (720, 420);

/// Positioning error of each attempt, in order, against the tolerance.
pub fn positioning(report: &RunReport) -> Result<RgbImage, PlotError> {
    let tolerance_mm = report.tolerance_m * 1e3;
    let errors: Vec<(usize, Option<f64>)> = report
        .attempts
        .iter()
        .enumerate()
        .map(|(i, a)| (i + 1, a.position_error_m.map(|e| e * 1e3)))
        .collect();
    let top = errors
        .iter()
        .filter_map(|(_, e)| *e)
        .fold(tolerance_mm, f64::max)
        * 1.6;
    let n = errors.len().max(1);
    Canvas::new(SIZE).draw(|area| {
        let mut chart = titled(area, "Positioning error per attempt")
            .build_cartesian_2d(0.5f64..n as f64 + 0.5, 0f64..top)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.min(20))
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_desc("attempt")
            .y_desc("error at the grasp (mm)")
            .draw()?;
        let bar = |(i, e): (usize, f64), colour: RGBColor| {
            let x = i as f64;
            Rectangle::new([(x - 0.3, 0.0), (x + 0.3, e)], colour.filled())
        };
        chart
            .draw_series(
                errors
                    .iter()
                    .filter_map(|&(i, e)| e.filter(|&e| e <= tolerance_mm).map(|e| (i, e)))
                    .map(|p| bar(p, WITHIN)),
            )?
            .label("within the tolerance")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], WITHIN.filled()));
        chart
            .draw_series(
                errors
                    .iter()
                    .filter_map(|&(i, e)| e.filter(|&e| e > tolerance_mm).map(|e| (i, e)))
                    .map(|p| bar(p, RED)),
            )?
            .label("beyond it")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], RED.filled()));
        chart
            .draw_series(
                errors
                    .iter()
                    .filter(|(_, e)| e.is_none())
                    .map(|&(i, _)| Cross::new((i as f64, top * 0.02), 5, grey().stroke_width(2))),
            )?
            .label("not measured (no object there)")
            .legend(|(x, y)| Cross::new((x + 6, y), 5, grey().stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                [(0.5, tolerance_mm), (n as f64 + 0.5, tolerance_mm)],
                TOLERANCE.stroke_width(2),
            ))?
            .label(format!("tolerance, {tolerance_mm:.0} mm"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 12, y)], TOLERANCE.stroke_width(2)));
        legend(&mut chart)
    })
}

/// Each attempt's error as a point on the belt's plane (base frame x and y, the TCP less where
/// it meant to be), inside or outside the tolerance's circle: a bias shows as a cloud off the
/// centre.
pub fn misses_on_belt(report: &RunReport) -> Result<RgbImage, PlotError> {
    let tolerance_mm = report.tolerance_m * 1e3;
    let points: Vec<(f64, f64, f64)> = report
        .attempts
        .iter()
        .filter_map(|a| {
            let (tcp, object) = (a.tcp_xy_m?, a.object_xy_m?);
            let meant = a.planned_offset_m.unwrap_or([0.0, 0.0]);
            let dx = (tcp[0] - object[0] - meant[0]) * 1e3;
            let dy = (tcp[1] - object[1] - meant[1]) * 1e3;
            Some((dx, dy, a.position_error_m? * 1e3))
        })
        .collect();
    let reach = points
        .iter()
        .map(|p| p.0.abs().max(p.1.abs()))
        .fold(tolerance_mm, f64::max)
        * 1.2;
    Canvas::new((560, 560)).draw(|area| {
        let mut chart = titled(area, "Where the grasps landed")
            .build_cartesian_2d(-reach..reach, -reach..reach)?;
        chart
            .configure_mesh()
            .x_desc("x error, base frame (mm)")
            .y_desc("y error, base frame (mm)")
            .draw()?;
        let circle: Vec<(f64, f64)> = (0..=96)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 96.0;
                (tolerance_mm * a.cos(), tolerance_mm * a.sin())
            })
            .collect();
        chart
            .draw_series(LineSeries::new(circle, TOLERANCE.stroke_width(2)))?
            .label(format!("tolerance, {tolerance_mm:.0} mm"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 12, y)], TOLERANCE.stroke_width(2)));
        for (within, colour, label) in [(true, WITHIN, "within"), (false, RED, "beyond")] {
            chart
                .draw_series(
                    points
                        .iter()
                        .filter(|p| (p.2 <= tolerance_mm) == within)
                        .map(|p| Circle::new((p.0, p.1), 5, colour.filled())),
                )?
                .label(format!("attempt, {label} the tolerance"))
                .legend(move |(x, y)| Circle::new((x + 6, y), 5, colour.filled()));
        }
        legend(&mut chart)
    })
}

/// One cycle's phases, from the capture to home again, in sim seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct CyclePhases {
    pub trial: usize,
    pub start_s: f64,
    /// Each phase's name and its end, sim seconds from `start_s`.
    pub phases: Vec<(&'static str, f64)>,
}

/// The phases of every cycle that went home, from the events: the approach to the pre-grasp
/// pose, the descent, the grasp and lift, the carry to the bin and release, and the way home.
pub fn cycles(report: &RunReport) -> Vec<CyclePhases> {
    let mut out = Vec::new();
    for (trial, events) in report.events.iter().enumerate() {
        let mut marks: Vec<(&'static str, f64)> = Vec::new();
        for e in events {
            let phase = match e {
                CellEvent::AtPreGrasp { .. } => "to pre-grasp",
                CellEvent::AtGrasp { .. } => "descend",
                CellEvent::Lifted { .. } => "close and lift",
                CellEvent::Released { .. } => "carry and release",
                CellEvent::Failed { .. } | CellEvent::Refused { .. } => {
                    marks.clear();
                    continue;
                }
                CellEvent::Home { time_s, cycle_s } | CellEvent::InBin { time_s, cycle_s } => {
                    let start = time_s - cycle_s;
                    let mut phases: Vec<(&'static str, f64)> =
                        marks.iter().map(|&(p, t)| (p, t - start)).collect();
                    if matches!(e, CellEvent::Home { .. }) {
                        phases.push(("home", *cycle_s));
                    }
                    out.push(CyclePhases {
                        trial,
                        start_s: start,
                        phases,
                    });
                    marks.clear();
                    continue;
                }
                _ => continue,
            };
            marks.push((phase, e.time_s()));
        }
    }
    out
}

const PHASES: [(&str, RGBColor); 5] = [
    ("to pre-grasp", RGBColor(86, 130, 200)),
    ("descend", RGBColor(120, 180, 90)),
    ("close and lift", RGBColor(230, 160, 50)),
    ("carry and release", RGBColor(170, 110, 190)),
    ("home", RGBColor(150, 150, 150)),
];

/// Every cycle as a row of its phases.
pub fn cycle_timeline(report: &RunReport) -> Result<RgbImage, PlotError> {
    let rows = cycles(report);
    let longest = rows
        .iter()
        .filter_map(|c| c.phases.last().map(|p| p.1))
        .fold(1.0, f64::max);
    let n = rows.len().max(1);
    Canvas::new((720, (140 + 34 * n as u32).min(900))).draw(|area| {
        let mut chart = titled(area, "Each cycle's phases (sim time)")
            // Room on the right for the legend.
            .build_cartesian_2d(0f64..longest * 1.45, 0.5f64..n as f64 + 0.5)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(n.min(30))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .x_desc("seconds from the capture")
            .y_desc("cycle")
            .draw()?;
        for (name, colour) in PHASES {
            let bars = rows.iter().enumerate().flat_map(|(k, row)| {
                let y = (k + 1) as f64;
                let mut from = 0.0;
                let mut spans = Vec::new();
                for &(phase, to) in &row.phases {
                    if phase == name {
                        spans.push(Rectangle::new(
                            [(from, y - 0.32), (to, y + 0.32)],
                            colour.filled(),
                        ));
                    }
                    from = to;
                }
                spans
            });
            chart.draw_series(bars)?.label(name).legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 12, y + 5)], colour.filled())
            });
        }
        legend(&mut chart)
    })
}

/// The frame-to-decision times (segmentation and classification, wall clock) as a histogram.
pub fn frame_times(report: &RunReport) -> Result<RgbImage, PlotError> {
    let times: Vec<f64> = report.frames.iter().map(|f| f.total_ms()).collect();
    let top = times.iter().copied().fold(1.0, f64::max);
    let width = nice_bin(top / 12.0);
    let bins = (top / width).floor() as usize + 1;
    let mut counts = vec![0usize; bins];
    for t in &times {
        counts[((t / width).floor() as usize).min(bins - 1)] += 1;
    }
    let most = counts.iter().copied().max().unwrap_or(0).max(1) as u32;
    Canvas::new(SIZE).draw(|area| {
        let mut chart = titled(
            area,
            format!(
                "Frame to decision, {} frames ({} build)",
                times.len(),
                report.build
            ),
        )
        .build_cartesian_2d(0f64..width * bins as f64, 0u32..most + most.div_ceil(4))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("segmentation + classification (ms, wall clock)")
            .y_desc("frames")
            .draw()?;
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                let x = k as f64 * width;
                Rectangle::new([(x, 0), (x + width * 0.92, c as u32)], WITHIN.filled())
            }))?
            .label(format!("bins of {width} ms"))
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], WITHIN.filled()));
        legend(&mut chart)
    })
}

/// A bin width of 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_bin(raw: f64) -> f64 {
    let raw = raw.max(1e-3);
    let power = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|&w| w >= raw)
        .unwrap_or(10.0 * power)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::score::{Attempt, FrameTiming};
    use crate::scenario::Scenario;
    use std::path::Path;

    fn attempt(error_mm: Option<f64>, dx_mm: f64) -> Attempt {
        Attempt {
            trial: 0,
            object: error_mm.map(|_| 0),
            family: "water_bottle".into(),
            instance: String::new(),
            name: String::new(),
            class_seen: "water_bottle".into(),
            wanted: true,
            position_error_m: error_mm.map(|e| e / 1e3),
            planned_offset_m: Some([0.0, 0.0]),
            intercept_s: None,
            tcp_xy_m: error_mm.map(|_| [0.6 + dx_mm / 1e3, 0.0]),
            object_xy_m: error_mm.map(|_| [0.6, 0.0]),
            lifted: true,
            released: true,
            failure: None,
            cycle_s: Some(19.0),
            knocked_over: false,
        }
    }

    /// A report of three attempts (2 and 4 mm, then 25 mm, beyond the 10 mm tolerance, and one
    /// with no object), one whole cycle and one that failed, and three frames.
    fn report() -> crate::run::RunReport {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/static_two_bottles.toml");
        let scenario = Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        let events = vec![vec![
            CellEvent::AtPreGrasp { time_s: 6.0 },
            CellEvent::AtGrasp {
                time_s: 7.0,
                riding: false,
            },
            CellEvent::Lifted { time_s: 9.0 },
            CellEvent::Released { time_s: 15.0 },
            CellEvent::Home {
                time_s: 20.0,
                cycle_s: 19.0,
            },
            CellEvent::AtPreGrasp { time_s: 25.0 },
            CellEvent::Failed {
                time_s: 26.0,
                stage: crate::cell::PickStage::Close,
                reason: "empty grip".into(),
            },
        ]];
        let frames = [12.0, 14.0, 31.0].map(|ms| FrameTiming {
            segmentation_ms: ms / 2.0,
            classification_ms: ms / 2.0,
        });
        let mut r = crate::run::summarise(
            &scenario,
            1,
            None,
            Vec::new(),
            vec![
                attempt(Some(2.0), 2.0),
                attempt(Some(4.0), -4.0),
                attempt(Some(25.0), 25.0),
                attempt(None, 0.0),
            ],
            Vec::new(),
            Vec::new(),
            events,
            frames.to_vec(),
            Vec::new(),
            vec![30.0],
        );
        r.tolerance_m = 0.01;
        r
    }

    /// Pixels of exactly `colour`.
    fn count(img: &RgbImage, colour: RGBColor) -> usize {
        img.pixels()
            .filter(|p| p.0 == [colour.0, colour.1, colour.2])
            .count()
    }

    /// Pixels dark enough to be text or axes.
    fn ink(img: &RgbImage) -> usize {
        img.pixels()
            .filter(|p| p.0.iter().map(|&c| u32::from(c)).sum::<u32>() < 200)
            .count()
    }

    #[test]
    fn the_positioning_plot_colours_each_attempt_by_the_tolerance_and_has_its_words() {
        let img = positioning(&report()).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(img.dimensions(), SIZE);
        // Two bars within the tolerance, one beyond it, the tolerance's line.
        let (green, red) = (count(&img, WITHIN), count(&img, RED));
        assert!(green > 1000, "{green}");
        assert!(red > 1000, "{red}");
        assert!(count(&img, TOLERANCE) > 500);
        // The title, the axes' labels and ticks and the legend: text the font drew.
        assert!(ink(&img) > 2000, "{}", ink(&img));
    }

    #[test]
    fn misses_are_drawn_only_for_attempts_that_reached_an_object() {
        let img = misses_on_belt(&report()).unwrap_or_else(|e| panic!("{e}"));
        assert!(count(&img, WITHIN) > 0 && count(&img, RED) > 0);
    }

    #[test]
    fn a_cycle_is_its_phases_from_the_capture_and_a_failed_one_is_left_out() {
        let r = report();
        let c = cycles(&r);
        assert_eq!(c.len(), 1, "{c:?}");
        assert_eq!(c[0].start_s, 1.0);
        let names: Vec<&str> = c[0].phases.iter().map(|p| p.0).collect();
        assert_eq!(
            names,
            [
                "to pre-grasp",
                "descend",
                "close and lift",
                "carry and release",
                "home"
            ]
        );
        let ends: Vec<f64> = c[0].phases.iter().map(|p| p.1).collect();
        assert_eq!(ends, [5.0, 6.0, 8.0, 14.0, 19.0]);
        let img = cycle_timeline(&r).unwrap_or_else(|e| panic!("{e}"));
        assert!(ink(&img) > 1000);
    }

    #[test]
    fn frame_times_fall_in_their_bins() {
        let img = frame_times(&report()).unwrap_or_else(|e| panic!("{e}"));
        assert!(count(&img, WITHIN) > 0);
        assert_eq!(nice_bin(31.0 / 12.0), 5.0);
    }

    #[test]
    fn bins_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_bin(3.1), 5.0);
        assert_eq!(nice_bin(0.9), 1.0);
        assert_eq!(nice_bin(12.0), 20.0);
        assert_eq!(nice_bin(50.0), 50.0);
    }
}
