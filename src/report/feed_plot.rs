//! A fed belt over time: how many wanted objects had come, how many the cell had binned and
//! how many had ridden off the belt's end, as running counts against sim time (the trials one
//! after another). A cell that keeps up has its binned line follow the arrivals a cycle behind.

use super::chart::{Canvas, PlotError, RED, WITHIN, grey, legend, titled};
use crate::run::RunReport;
use image::RgbImage;
use plotters::prelude::*;

/// Running counts: (sim seconds from the run's first trial, count), one step per object.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FeedCurves {
    pub arrived: Vec<(f64, usize)>,
    pub binned: Vec<(f64, usize)>,
    pub missed: Vec<(f64, usize)>,
    pub end_s: f64,
}

/// The wanted objects' running counts of `report`.
pub fn curves(report: &RunReport) -> FeedCurves {
    // Trial k starts when the trials before it ended.
    let starts: Vec<f64> = report
        .trial_sim_s
        .iter()
        .scan(0.0, |at, t| {
            let start = *at;
            *at += t;
            Some(start)
        })
        .collect();
    let on_run_clock = |trial: usize, t: f64| starts.get(trial).copied().unwrap_or(0.0) + t;
    let running = |mut times: Vec<f64>| -> Vec<(f64, usize)> {
        times.sort_by(f64::total_cmp);
        times.into_iter().zip(1..).collect()
    };
    let wanted = || report.objects.iter().filter(|o| o.wanted);
    let times = |keep: &dyn Fn(&crate::run::score::ObjectOutcome) -> bool,
                 when: &dyn Fn(&crate::run::score::ObjectOutcome) -> Option<f64>| {
        wanted()
            .filter(|o| keep(o))
            .filter_map(|o| when(o).map(|t| on_run_clock(o.trial, t)))
            .collect::<Vec<f64>>()
    };
    FeedCurves {
        arrived: running(times(&|_| true, &|o| o.arrived_s)),
        binned: running(times(&|o| o.in_bin, &|o| o.settled_s)),
        missed: running(times(&|o| o.rejected, &|o| o.settled_s)),
        end_s: report.trial_sim_s.iter().sum(),
    }
}

/// The plot of [`curves`].
pub fn feed(report: &RunReport) -> Result<RgbImage, PlotError> {
    let c = curves(report);
    let top = c.arrived.last().map_or(1, |p| p.1).max(1) as f64;
    let end = c.end_s.max(1.0);
    // A running count drawn as steps, held to the run's end.
    let steps = |points: &[(f64, usize)]| -> Vec<(f64, f64)> {
        let mut line = vec![(0.0, 0.0)];
        for &(t, n) in points {
            line.push((t, (n - 1) as f64));
            line.push((t, n as f64));
        }
        line.push((end, points.last().map_or(0.0, |p| p.1 as f64)));
        line
    };
    Canvas::new((720, 420)).draw(|area| {
        let mut chart = titled(area, "Wanted objects fed, binned and missed")
            .build_cartesian_2d(0f64..end * 1.3, 0f64..top * 1.1)?;
        chart
            .configure_mesh()
            .x_desc("sim seconds")
            .y_desc("wanted objects so far")
            .y_label_formatter(&|y| format!("{y:.0}"))
            .x_label_formatter(&|x| format!("{x:.0}"))
            .draw()?;
        for (name, points, colour) in [
            ("arrived on the belt", &c.arrived, grey()),
            ("in the bin", &c.binned, WITHIN),
            ("off the belt's end", &c.missed, RED),
        ] {
            chart
                .draw_series(LineSeries::new(steps(points), colour.stroke_width(3)))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 12, y)], colour.stroke_width(3))
                });
        }
        legend(&mut chart)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::score::ObjectOutcome;

    fn outcome(trial: usize, arrived_s: f64, end: Option<(bool, f64)>) -> ObjectOutcome {
        ObjectOutcome {
            trial,
            object: 0,
            family: "soda_can".into(),
            instance: "soda_can_1".into(),
            name: "soda_can_1".into(),
            wanted: true,
            detected: true,
            frames_seen: 1,
            frames_right: 1,
            attempts: 1,
            positioned: true,
            position_error_m: None,
            in_bin: end.is_some_and(|(binned, _)| binned),
            wrongly_moved: false,
            rejected: end.is_some_and(|(binned, _)| !binned),
            arrived_s: Some(arrived_s),
            settled_s: end.map(|(_, t)| t),
            ended: None,
            ended_xyz_m: None,
        }
    }

    fn report() -> RunReport {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/feeder.toml");
        let scenario =
            crate::scenario::Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        crate::run::summarise(
            &scenario,
            1,
            None,
            vec![
                outcome(0, 5.0, Some((true, 30.0))),
                outcome(0, 20.0, Some((false, 45.0))),
                outcome(1, 2.0, Some((true, 20.0))),
                outcome(1, 8.0, None),
            ],
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            vec![60.0, 50.0],
        )
    }

    #[test]
    fn each_count_steps_when_an_object_arrives_or_settles_on_the_run_s_clock() {
        let c = curves(&report());
        assert_eq!(c.arrived, [(5.0, 1), (20.0, 2), (62.0, 3), (68.0, 4)]);
        assert_eq!(c.binned, [(30.0, 1), (80.0, 2)]);
        assert_eq!(c.missed, [(45.0, 1)]);
        assert_eq!(c.end_s, 110.0);
        let img = feed(&report()).unwrap_or_else(|e| panic!("{e}"));
        let has = |colour: RGBColor| img.pixels().any(|p| p.0 == [colour.0, colour.1, colour.2]);
        assert!(has(WITHIN) && has(RED));
    }
}
