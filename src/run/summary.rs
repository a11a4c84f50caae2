//! The run's report: how the calibration compares with the truth, the totals over every
//! trial, and the scenario's thresholds checked against them.

use super::faults::{FaultOutcome, FaultTotals};
use super::feed::{FeedTotals, TimeSplit};
use super::score::{Attempt, FrameTiming, ObjectOutcome, Skip};
use super::stats::Rate;
use crate::cell::calibrate::MarkerCalibration;
use crate::scenario::Scenario;
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
use twinpick_perception::{RgbImage, RgbdFrame};
use twinpick_robot::Calibration;

/// How the calibration the cell used compares with the camera's true pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    pub method: String,
    pub points: usize,
    pub missed: Vec<String>,
    /// Points the marker routine moved aside or raised, clear of what stood on the belt.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub moved: Vec<String>,
    pub translation_error_mm: f64,
    pub rotation_error_deg: f64,
    pub residuals_mm: Vec<f64>,
    pub rms_mm: f64,
}

impl CalibrationReport {
    /// A marker calibration's report, the points it could not use listed with the reason.
    pub fn of_marker(fit: &MarkerCalibration, truth: &Isometry3<f64>) -> Self {
        let missed = fit
            .missed
            .iter()
            .map(|(p, why)| format!("{p:?}: {why}"))
            .collect();
        CalibrationReport {
            moved: fit
                .moved
                .iter()
                .map(|(asked, to)| format!("{asked:?} to {:.2?}", to))
                .collect(),
            ..CalibrationReport::new("marker", &fit.calibration, missed, truth)
        }
    }

    pub fn new(
        method: &str,
        calibration: &Calibration,
        missed: Vec<String>,
        truth: &Isometry3<f64>,
    ) -> Self {
        let error = truth.inverse() * calibration.base_from_camera;
        CalibrationReport {
            method: method.to_string(),
            points: calibration.residuals_m.len(),
            missed,
            moved: Vec::new(),
            translation_error_mm: (calibration.base_from_camera.translation.vector
                - truth.translation.vector)
                .norm()
                * 1e3,
            rotation_error_deg: error.rotation.angle().to_degrees(),
            residuals_mm: calibration.residuals_m.iter().map(|r| r * 1e3).collect(),
            rms_mm: calibration.rms_m() * 1e3,
        }
    }
}

/// Totals over every trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    /// Wanted objects over which the TCP was positioned within tolerance (first attempt).
    pub positioning: Rate,
    /// Wanted objects that ended in the bin.
    pub grasp: Rate,
    /// Object sightings classified as their true family, over every frame.
    pub classification: Rate,
    /// Picks decided on the class of their object's true family: on a running belt, the
    /// class its track's frames add up to.
    #[serde(default)]
    pub decisions: Rate,
    /// Picks whose approach knocked a standing object over.
    #[serde(default)]
    pub knocked_over: usize,
    /// Wanted objects seen at all.
    pub detection: Rate,
    pub attempts: usize,
    pub wrong_picks: usize,
    /// Mean and longest sim time of the cycles that released an object, seconds.
    pub mean_cycle_s: Option<f64>,
    pub max_cycle_s: Option<f64>,
    /// Frame to decision (segmentation and classification), wall milliseconds.
    pub mean_frame_ms: Option<f64>,
    pub p95_frame_ms: Option<f64>,
    pub mean_segmentation_ms: Option<f64>,
    pub mean_classification_ms: Option<f64>,
    /// What a fed belt brought and what became of it; for scenes with a feeder.
    #[serde(default)]
    pub feed: Option<FeedTotals>,
    /// Where the cell's sim time went.
    #[serde(default)]
    pub time_split: TimeSplit,
    /// The injected faults, counted; for scenes with faults.
    #[serde(default)]
    pub faults: Option<FaultTotals>,
}

/// Where a run's wall time went, seconds over every trial (calibration left out): the world
/// stepping, the synthetic camera rendering, segmentation and classification, and planning.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WallSplit {
    pub trials_s: f64,
    pub physics_s: f64,
    pub rendering_s: f64,
    pub perception_s: f64,
    pub planning_s: f64,
}

/// One threshold and whether the run met it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub what: String,
    pub wanted: String,
    pub got: String,
    pub passed: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    pub scenario: String,
    pub description: String,
    pub source: String,
    pub seed: u64,
    pub trials: usize,
    /// Positioning tolerance, metres.
    pub tolerance_m: f64,
    /// How the binary was built (frame times mean something in release only).
    pub build: String,
    pub calibration: Option<CalibrationReport>,
    pub totals: Totals,
    pub checks: Vec<Check>,
    pub passed: bool,
    pub objects: Vec<ObjectOutcome>,
    pub attempts: Vec<Attempt>,
    /// Wanted objects the cell left alone, each time, with the reason.
    pub skips: Vec<Skip>,
    /// Each injected fault, and how the cell met it.
    #[serde(default)]
    pub faults: Vec<FaultOutcome>,
    /// Everything the cell reported, trial by trial.
    pub events: Vec<Vec<crate::cell::CellEvent>>,
    /// Trials that ended on an error of the cell (camera, perception, arm unable to go home).
    pub trial_errors: Vec<String>,
    pub frames: Vec<FrameTiming>,
    /// Sim time each trial ran, seconds.
    pub trial_sim_s: Vec<f64>,
    /// Where the wall time went (a timing).
    #[serde(default)]
    pub wall: WallSplit,
}

impl RunReport {
    /// The report without what changes from run to run on the same file and seed: wall times.
    pub fn without_timings(&self) -> RunReport {
        let mut r = self.clone();
        r.frames.clear();
        for trial in &mut r.events {
            for e in trial.iter_mut() {
                if let crate::cell::CellEvent::Perceived {
                    segmentation_ms,
                    classification_ms,
                    ..
                } = e
                {
                    *segmentation_ms = 0.0;
                    *classification_ms = 0.0;
                }
            }
        }
        r.wall = WallSplit::default();
        r.totals.mean_frame_ms = None;
        r.totals.p95_frame_ms = None;
        r.totals.mean_segmentation_ms = None;
        r.totals.mean_classification_ms = None;
        r.checks.retain(|c| !c.what.starts_with("frame"));
        r
    }
}

/// The first frame the cell decided on, for the report's picture.
#[derive(Debug, Clone)]
pub struct FirstFrame {
    pub rgb: RgbImage,
    pub frame: RgbdFrame,
    pub perception: twinpick_perception::Perception,
    pub sightings: Vec<crate::cell::sight::Sighting>,
    pub grasp: Option<crate::cell::grasp::Grasp>,
    pub base_from_camera: Isometry3<f64>,
}

/// What a run gives besides its report.
#[derive(Debug)]
pub struct RunOutput {
    pub report: RunReport,
    pub first_frame: Option<FirstFrame>,
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn p95(v: &[f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    Some(s[((s.len() - 1) as f64 * 0.95).round() as usize])
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn summarise(
    scenario: &Scenario,
    seed: u64,
    calibration: Option<CalibrationReport>,
    objects: Vec<ObjectOutcome>,
    attempts: Vec<Attempt>,
    skips: Vec<Skip>,
    faults: Vec<FaultOutcome>,
    events: Vec<Vec<crate::cell::CellEvent>>,
    frames: Vec<FrameTiming>,
    trial_errors: Vec<String>,
    trial_sim_s: Vec<f64>,
) -> RunReport {
    let wanted: Vec<&ObjectOutcome> = objects.iter().filter(|o| o.wanted).collect();
    let count = |f: &dyn Fn(&ObjectOutcome) -> bool| wanted.iter().filter(|o| f(o)).count();
    let seen: usize = objects.iter().map(|o| o.frames_seen).sum();
    let right: usize = objects.iter().map(|o| o.frames_right).sum();
    let cycles: Vec<f64> = attempts
        .iter()
        .filter(|a| a.released)
        .filter_map(|a| a.cycle_s)
        .collect();
    let frame_ms: Vec<f64> = frames.iter().map(FrameTiming::total_ms).collect();
    let seg: Vec<f64> = frames.iter().map(|f| f.segmentation_ms).collect();
    let cls: Vec<f64> = frames.iter().map(|f| f.classification_ms).collect();
    let totals = Totals {
        positioning: Rate::new(count(&|o| o.positioned), wanted.len()),
        grasp: Rate::new(count(&|o| o.in_bin), wanted.len()),
        classification: Rate::new(right, seen),
        decisions: Rate::new(
            attempts
                .iter()
                .filter(|a| a.object.is_some() && a.class_seen == a.family)
                .count(),
            attempts.iter().filter(|a| a.object.is_some()).count(),
        ),
        knocked_over: attempts.iter().filter(|a| a.knocked_over).count(),
        detection: Rate::new(count(&|o| o.detected), wanted.len()),
        attempts: attempts.len(),
        wrong_picks: objects.iter().filter(|o| o.wrongly_moved).count(),
        mean_cycle_s: mean(&cycles),
        max_cycle_s: cycles.iter().copied().reduce(f64::max),
        mean_frame_ms: mean(&frame_ms),
        p95_frame_ms: p95(&frame_ms),
        mean_segmentation_ms: mean(&seg),
        mean_classification_ms: mean(&cls),
        feed: scenario
            .scene
            .feeder
            .is_some()
            .then(|| FeedTotals::of(&objects, trial_sim_s.iter().sum())),
        time_split: TimeSplit::of(&events),
        faults: (!scenario.scene.faults.is_empty()).then(|| FaultTotals::of(&faults)),
    };
    let pass = &scenario.pass;
    let at_least = |what: &str, rate: &Rate, wanted: f64| Check {
        what: what.into(),
        wanted: format!(">= {:.1} %", 100.0 * wanted),
        got: format!("{:.1} %", 100.0 * rate.rate),
        passed: rate.rate >= wanted,
    };
    let mut checks = vec![
        at_least("positioning", &totals.positioning, pass.positioning),
        at_least("grasp", &totals.grasp, pass.grasp),
        at_least(
            "classification",
            &totals.classification,
            pass.classification,
        ),
        Check {
            what: "wrong picks".into(),
            wanted: format!("<= {}", pass.max_wrong_picks),
            got: totals.wrong_picks.to_string(),
            passed: totals.wrong_picks <= pass.max_wrong_picks,
        },
        Check {
            what: "mean cycle".into(),
            wanted: format!("<= {:.1} s", pass.max_cycle_s),
            got: totals
                .mean_cycle_s
                .map_or("no cycles".into(), |c| format!("{c:.1} s")),
            passed: totals.mean_cycle_s.is_none_or(|c| c <= pass.max_cycle_s),
        },
    ];
    if let Some(feed) = &totals.feed {
        if let Some(least) = pass.min_picks_per_min {
            checks.push(Check {
                what: "picks a minute".into(),
                wanted: format!(">= {least:.1}"),
                got: format!("{:.2}", feed.picks_per_min),
                passed: feed.picks_per_min >= least,
            });
        }
        if let Some(most) = pass.max_missed {
            checks.push(Check {
                what: "wanted objects missed (off the belt's end)".into(),
                wanted: format!("<= {most}"),
                got: feed.missed.to_string(),
                passed: feed.missed <= most,
            });
        }
    }
    if let Some(f) = &totals.faults {
        checks.push(Check {
            what: "faults recovered from (of those met)".into(),
            wanted: format!(">= {:.0} %", 100.0 * pass.min_fault_recovery),
            got: format!("{} of {}", f.recovered, f.met),
            passed: f.recovered_share() >= pass.min_fault_recovery,
        });
    }
    if let Some(max) = pass.max_attempts {
        checks.push(Check {
            what: "attempts".into(),
            wanted: format!("<= {max}"),
            got: totals.attempts.to_string(),
            passed: totals.attempts <= max,
        });
    }
    if !trial_errors.is_empty() {
        checks.push(Check {
            what: "trials without a cell error".into(),
            wanted: "all".into(),
            got: format!("{} failed", trial_errors.len()),
            passed: false,
        });
    }
    let release = !cfg!(debug_assertions);
    if let (Some(max), Some(got)) = (pass.max_frame_ms, totals.mean_frame_ms) {
        checks.push(Check {
            what: "frame to decision".into(),
            wanted: format!("<= {max:.0} ms (release builds)"),
            got: format!("{got:.1} ms"),
            passed: !release || got <= max,
        });
    }
    let passed = checks.iter().all(|c| c.passed);
    RunReport {
        scenario: scenario.name.clone(),
        description: scenario.description.clone(),
        source: scenario.source.display().to_string(),
        seed,
        trials: scenario.trials,
        tolerance_m: scenario.tolerances.position_m,
        build: if release { "release" } else { "dev" }.into(),
        calibration,
        totals,
        checks,
        passed,
        objects,
        attempts,
        skips,
        faults,
        events,
        trial_errors,
        frames,
        trial_sim_s,
        wall: WallSplit::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario() -> Scenario {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/static_two_bottles.toml");
        Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
    }

    fn object(object: usize, wanted: bool) -> ObjectOutcome {
        ObjectOutcome {
            trial: 0,
            object,
            family: if wanted { "water_bottle" } else { "apple" }.into(),
            instance: String::new(),
            name: String::new(),
            wanted,
            detected: true,
            frames_seen: 4,
            frames_right: 4,
            attempts: 0,
            positioned: false,
            position_error_m: None,
            in_bin: false,
            wrongly_moved: false,
            rejected: false,
            arrived_s: None,
            settled_s: None,
            ended: None,
            ended_xyz_m: None,
        }
    }

    fn picked(object: usize) -> ObjectOutcome {
        ObjectOutcome {
            attempts: 1,
            positioned: true,
            position_error_m: Some(0.004),
            in_bin: true,
            ..self::object(object, true)
        }
    }

    fn attempt(object: usize, released: bool, cycle_s: f64) -> Attempt {
        Attempt {
            trial: 0,
            object: Some(object),
            family: "water_bottle".into(),
            instance: String::new(),
            name: String::new(),
            class_seen: "water_bottle".into(),
            wanted: true,
            position_error_m: Some(0.004),
            planned_offset_m: None,
            intercept_s: None,
            tcp_xy_m: None,
            object_xy_m: None,
            lifted: released,
            released,
            failure: (!released).then(|| "close: empty grip".into()),
            cycle_s: Some(cycle_s),
            knocked_over: false,
        }
    }

    fn summary(
        objects: Vec<ObjectOutcome>,
        attempts: Vec<Attempt>,
        errors: Vec<String>,
    ) -> RunReport {
        summarise(
            &scenario(),
            1,
            None,
            objects,
            attempts,
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            errors,
            vec![60.0],
        )
    }

    fn check<'r>(report: &'r RunReport, what: &str) -> &'r Check {
        report
            .checks
            .iter()
            .find(|c| c.what == what)
            .unwrap_or_else(|| panic!("no {what} check in {:?}", report.checks))
    }

    #[test]
    fn rates_count_the_wanted_objects_only() {
        let objects = vec![picked(0), object(1, true), object(2, false)];
        let report = summary(objects, vec![attempt(0, true, 12.0)], Vec::new());
        assert_eq!(report.totals.positioning.successes, 1);
        assert_eq!(report.totals.positioning.trials, 2);
        assert_eq!(report.totals.grasp.rate, 0.5);
        assert_eq!(report.totals.detection.rate, 1.0);
        assert_eq!(report.totals.classification.successes, 12);
        assert!(!check(&report, "grasp").passed);
        assert!(!report.passed);
    }

    #[test]
    fn every_wanted_object_binned_and_nothing_else_moved_passes() {
        let report = summary(
            vec![picked(0), picked(1), object(2, false)],
            vec![attempt(0, true, 12.0), attempt(1, true, 14.0)],
            Vec::new(),
        );
        assert!(report.passed, "{:?}", report.checks);
        assert_eq!(report.totals.mean_cycle_s, Some(13.0));
        assert_eq!(report.totals.max_cycle_s, Some(14.0));
    }

    #[test]
    fn decisions_count_the_picks_on_an_object_named_as_its_family() {
        let misnamed = Attempt {
            class_seen: "soda_can".into(),
            ..attempt(1, true, 12.0)
        };
        let at_nothing = Attempt {
            object: None,
            family: String::new(),
            ..attempt(2, false, 12.0)
        };
        let knocked = Attempt {
            knocked_over: true,
            ..attempt(0, false, 12.0)
        };
        let report = summary(
            vec![picked(0), picked(1)],
            vec![knocked, attempt(0, true, 12.0), misnamed, at_nothing],
            Vec::new(),
        );
        let d = report.totals.decisions;
        assert_eq!((d.successes, d.trials), (2, 3), "{d:?}");
        assert_eq!(report.totals.knocked_over, 1);
    }

    #[test]
    fn an_unwanted_object_moved_is_a_wrong_pick() {
        let moved = ObjectOutcome {
            wrongly_moved: true,
            ..object(2, false)
        };
        let report = summary(
            vec![picked(0), picked(1), moved],
            vec![attempt(0, true, 12.0), attempt(1, true, 14.0)],
            Vec::new(),
        );
        assert_eq!(report.totals.wrong_picks, 1);
        let wrong = check(&report, "wrong picks");
        assert!(!wrong.passed && wrong.got == "1", "{wrong:?}");
        assert!(!report.passed);
    }

    #[test]
    fn the_cycle_time_is_the_mean_of_the_releases_only() {
        let report = summary(
            vec![picked(0), picked(1)],
            vec![
                attempt(0, false, 50.0),
                attempt(0, true, 10.0),
                attempt(1, true, 16.0),
            ],
            Vec::new(),
        );
        assert_eq!(report.totals.mean_cycle_s, Some(13.0));
        assert_eq!(report.totals.attempts, 3);
    }

    #[test]
    fn a_trial_that_ended_on_a_cell_error_fails_the_run() {
        let report = summary(
            vec![picked(0), picked(1)],
            vec![attempt(0, true, 12.0), attempt(1, true, 14.0)],
            vec!["trial 0: arm: timeout".into()],
        );
        let errors = check(&report, "trials without a cell error");
        assert!(!errors.passed && errors.got == "1 failed", "{errors:?}");
        assert!(!report.passed);
    }

    #[test]
    fn a_fed_belt_is_held_to_its_picks_a_minute_and_its_misses() {
        let mut fed = scenario();
        fed.scene.feeder = Some(twinpick_sim::scene::feeder::FeederConfig::default());
        fed.pass.min_picks_per_min = Some(2.0);
        fed.pass.max_missed = Some(0);
        let missed = ObjectOutcome {
            rejected: true,
            ..object(2, true)
        };
        let objects = vec![picked(0), picked(1), missed];
        let attempts = vec![attempt(0, true, 12.0), attempt(1, true, 14.0)];
        let report = summarise(
            &fed,
            1,
            None,
            objects.clone(),
            attempts.clone(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            vec![60.0],
        );
        let feed = report.totals.feed.expect("a fed belt's totals");
        assert_eq!((feed.wanted_binned, feed.missed), (2, 1));
        assert!(check(&report, "picks a minute").passed);
        let misses = check(&report, "wanted objects missed (off the belt's end)");
        assert!(!misses.passed && misses.got == "1", "{misses:?}");
        // A belt without a feeder is not held to a feed's checks.
        let still = summary(objects, attempts, Vec::new());
        assert!(still.totals.feed.is_none());
        assert!(!still.checks.iter().any(|c| c.what == "picks a minute"));
    }

    #[test]
    fn the_95th_percentile_is_the_value_at_that_rank() {
        let v: Vec<f64> = (1..=20).rev().map(f64::from).collect();
        assert_eq!(p95(&v), Some(19.0));
        assert_eq!(p95(&[]), None);
        assert_eq!(mean(&[1.0, 2.0, 6.0]), Some(3.0));
    }
}
