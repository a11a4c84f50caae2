//! A scenario run in the twin: the cell, given only the twin's camera, arm, gripper and
//! clock, works through every trial; the scorer compares what it did with ground truth; the
//! result is one [`RunReport`], the same for the same file and seed (timings aside).

pub mod score;
pub mod stats;
pub mod watch;

use crate::cell::Clock;
use crate::cell::calibrate::{MarkerCalibration, MarkerGuard, calibrate_with_marker};
use crate::cell::sight::Perceiver;
use crate::cell::{Cell, Cycle};
use crate::error::Result;
use crate::hardware::{NetworkParts, connect_to_twin};
use crate::scenario::{CalibrationMethodName, Scenario};
use crate::twin::TwinParts;
use nalgebra::Isometry3;
use score::{Attempt, FrameTiming, ObjectOutcome, Scorer, Skip};
use serde::{Deserialize, Serialize};
use stats::Rate;
use twinpick_perception::Camera;
use twinpick_perception::classifier::Classifier;
use twinpick_perception::{RgbImage, RgbdFrame};
use twinpick_robot::Calibration;
use twinpick_robot::{Arm, Gripper};
use twinpick_sim::World;
use twinpick_sim::XtionSim;
use twinpick_sim::server::{ServerConfig, TwinServer};
use twinpick_sim::world::SharedWorld;
use twinpick_sim::world::{lock, share};
use watch::Both;
pub use watch::RunWatcher;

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

/// Per trial, after every call, so a progress bar can move.
pub trait Progress {
    fn trial_done(&mut self, trial: usize, of: usize);
}

impl Progress for () {
    fn trial_done(&mut self, _: usize, _: usize) {}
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

/// The scenario's marker routine in a world with the belt clear, as on the real cell; with
/// the camera's true pose to compare against. `perceiver` is posed at the cell's drawn camera
/// mount: what the routine looks with before it moves.
pub fn calibrate_with_marker_in_twin(
    scenario: &Scenario,
    seed: u64,
    backend: Backend,
    perceiver: &Perceiver,
) -> Result<(MarkerCalibration, Isometry3<f64>)> {
    let world = share(World::new(scenario.clear_belt_scene(seed))?);
    let fit = calibrate_with_marker_in(&world, scenario, backend, perceiver)?;
    let truth = lock(&world).scene().camera.base_from_camera();
    Ok((fit, truth))
}

/// The scenario's marker routine in `world` as it is, objects and all.
pub fn calibrate_with_marker_in(
    world: &SharedWorld,
    scenario: &Scenario,
    backend: Backend,
    perceiver: &Perceiver,
) -> Result<MarkerCalibration> {
    let guard = MarkerGuard::for_cell(perceiver, &scenario.cell)?;
    let routine = |camera: &mut dyn Camera, arm: &mut dyn Arm, clock: &mut dyn Clock| {
        let (marker, timeout) = (
            &scenario.calibration.marker,
            scenario.cell.motion.move_timeout_s,
        );
        calibrate_with_marker(camera, arm, clock, marker, &guard, timeout)
    };
    Ok(match backend {
        Backend::InProcess => {
            let mut p = TwinParts::new(world)?;
            routine(&mut p.camera, &mut p.arm, &mut p.clock)?
        }
        Backend::Served { speed, .. } => {
            let server = TwinServer::start(world.clone(), &served(speed))
                .map_err(|e| crate::Error::Served(e.to_string()))?;
            let mut p = connect_to_twin(&server, &scenario.cell)?;
            routine(&mut p.camera, &mut p.arm, &mut p.clock)?
        }
    })
}

/// The calibration the cell will use, as the scenario says to get it, its report, and the
/// camera's true pose.
fn calibrate(
    scenario: &Scenario,
    seed: u64,
    backend: Backend,
    perceiver: &Perceiver,
) -> Result<(Calibration, CalibrationReport, Isometry3<f64>)> {
    match scenario.calibration.method {
        CalibrationMethodName::File => {
            let truth = scenario.clear_belt_scene(seed).camera.base_from_camera();
            let path = scenario.calibration.file.clone().unwrap_or_default();
            let calibration = Calibration::load(&path)?;
            let report = CalibrationReport::new("file", &calibration, Vec::new(), &truth);
            Ok((calibration, report, truth))
        }
        CalibrationMethodName::Marker => {
            let (fit, truth) = calibrate_with_marker_in_twin(scenario, seed, backend, perceiver)?;
            let report = CalibrationReport::of_marker(&fit, &truth);
            Ok((fit.calibration, report, truth))
        }
    }
}

/// Runs every trial of `scenario` with `seed` (its own unless overridden) and scores it.
pub fn run_scenario(
    scenario: &Scenario,
    seed: Option<u64>,
    classifier: Classifier,
    progress: &mut dyn Progress,
    watcher: &mut dyn RunWatcher,
) -> Result<RunOutput> {
    run_scenario_on(
        Backend::InProcess,
        scenario,
        seed,
        classifier,
        progress,
        watcher,
    )
}

/// As [`run_scenario`], with the cell's parts on `backend`.
pub fn run_scenario_on(
    backend: Backend,
    scenario: &Scenario,
    seed: Option<u64>,
    classifier: Classifier,
    progress: &mut dyn Progress,
    watcher: &mut dyn RunWatcher,
) -> Result<RunOutput> {
    let seed = seed.unwrap_or(scenario.seed);
    // Before the calibration, the camera is where the cell's drawing puts it.
    let mut perceiver = Perceiver::new(
        &scenario.cell,
        classifier,
        scenario.cell.camera_mount.base_from_camera(),
    )?;
    let mut calibrated = false;
    let mut calibration_report = None;
    let mut objects = Vec::new();
    let mut attempts = Vec::new();
    let mut skips = Vec::new();
    let mut events = Vec::new();
    let mut frames = Vec::new();
    let mut trial_errors = Vec::new();
    let mut trial_sim_s = Vec::new();
    let mut first_frame = None;
    let mut wall = WallSplit::default();
    let at_close = scenario.cell.tracking.enabled;
    for trial in 0..scenario.trials {
        if !calibrated {
            let (calibration, report, truth) = calibrate(scenario, seed, backend, &perceiver)?;
            watcher.calibrated(&calibration.base_from_camera, &truth, &report);
            calibration_report = Some(report);
            perceiver.repose(&scenario.cell, calibration.base_from_camera)?;
            calibrated = true;
        }
        let world = share(World::new(scenario.trial_scene(seed, trial))?);
        watcher.trial_started(trial, &world);
        let perceiver = &perceiver;
        let mut scorer = Scorer::new(world.clone(), trial, &scenario.cell.wanted, at_close);
        let mut hearing = Both {
            first: &mut scorer,
            second: &mut *watcher,
        };
        let base_from_camera = *perceiver.base_from_camera();
        let trial_started = std::time::Instant::now();
        let outcome = match backend {
            Backend::InProcess => {
                let TwinParts {
                    camera,
                    arm,
                    gripper,
                    clock,
                } = TwinParts::new(&world)?;
                run_trial(
                    (camera, arm, gripper, clock),
                    &world,
                    perceiver,
                    scenario,
                    &mut hearing,
                    &mut wall,
                    XtionSim::render_wall_s,
                )
            }
            Backend::Served { speed, faults } => {
                let server = TwinServer::start(world.clone(), &served(speed))
                    .map_err(|e| crate::Error::Served(e.to_string()))?;
                let NetworkParts {
                    camera,
                    arm,
                    gripper,
                    clock,
                    ..
                } = connect_to_twin(&server, &scenario.cell)?;
                let done = std::sync::atomic::AtomicBool::new(false);
                let outcome = std::thread::scope(|scope| {
                    faults.inject(scope, &server, &done);
                    let outcome = run_trial(
                        (camera, arm, gripper, clock),
                        &world,
                        perceiver,
                        scenario,
                        &mut hearing,
                        &mut wall,
                        |_| 0.0,
                    );
                    done.store(true, std::sync::atomic::Ordering::Relaxed);
                    outcome
                });
                // The world steps on its own while served: stop it before it is scored.
                drop(server);
                outcome
            }
        };
        wall.trials_s += trial_started.elapsed().as_secs_f64();
        wall.physics_s += lock(&world).physics_wall_s();
        wall.perception_s += scorer
            .frames
            .iter()
            .map(|f| (f.segmentation_ms + f.classification_ms) * 1e-3)
            .sum::<f64>();
        let trial_error = outcome
            .as_ref()
            .err()
            .map(|e| format!("trial {trial}: {e}"));
        match outcome {
            Ok(decision) => {
                if first_frame.is_none()
                    && let Some((frame, sight, grasp)) = decision
                    && let Some(rgb) = frame.rgb.clone()
                {
                    first_frame = Some(FirstFrame {
                        rgb,
                        frame,
                        perception: sight.perception,
                        sightings: sight.sightings,
                        grasp,
                        base_from_camera,
                    });
                }
            }
            Err(_) => trial_errors.extend(trial_error.clone()),
        }
        // Give the last release time to land before the bin is counted.
        lock(&world).run_for(0.5);
        trial_sim_s.push(lock(&world).time_s());
        let outcomes = scorer.outcomes(scenario.tolerances.position_m);
        watcher.trial_ended(trial, &outcomes, &scorer.attempts, trial_error.as_deref());
        objects.extend(outcomes);
        attempts.extend(scorer.attempts);
        skips.extend(scorer.skips);
        events.push(scorer.events);
        frames.extend(scorer.frames);
        progress.trial_done(trial + 1, scenario.trials);
    }
    let report = summarise(
        scenario,
        seed,
        calibration_report,
        objects,
        attempts,
        skips,
        events,
        frames,
        trial_errors,
        trial_sim_s,
    );
    Ok(RunOutput {
        report: RunReport { wall, ..report },
        first_frame,
    })
}

/// Which side of the network the cell's parts are on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Backend {
    /// The twin's parts in this process, the world stepped by the calls on them.
    #[default]
    InProcess,
    /// The twin served as a UR controller on loopback, the cell on the UR client over TCP:
    /// hardware mode against the twin. `speed` is sim seconds per wall second (`None`: as
    /// fast as the world steps). `faults` are the network's and the safety system's, injected
    /// by the harness while the cell works.
    Served { speed: Option<f64>, faults: Faults },
}

/// Faults a served trial meets: at the first arm motion after each time (sim seconds into
/// the trial), the connections are cut, or the safety input trips a protective stop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    pub cut_connections_at_s: Option<f64>,
    pub protective_stop_at_s: Option<f64>,
}

impl Faults {
    /// Injects the faults into `server` from a thread of their own, until `done` is set.
    fn inject<'s>(
        self,
        scope: &'s std::thread::Scope<'s, '_>,
        server: &'s TwinServer,
        done: &'s std::sync::atomic::AtomicBool,
    ) {
        let start = lock(&server.world()).time_s();
        scope.spawn(move || {
            let mut due: Vec<(f64, bool)> = [
                self.cut_connections_at_s.map(|t| (t, true)),
                self.protective_stop_at_s.map(|t| (t, false)),
            ]
            .into_iter()
            .flatten()
            .collect();
            due.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (at, cut) in due {
                if !server.wait_for_motion_after(start + at, done) {
                    return;
                }
                if cut {
                    server.disconnect_all();
                } else {
                    server.trip_protective_stop("the harness's fault");
                }
            }
        });
    }
}

fn served(speed: Option<f64>) -> ServerConfig {
    ServerConfig {
        port_offset: None,
        speed,
        ..ServerConfig::default()
    }
}

/// The cell's decision on its first frame, when it made one.
type FirstDecision = Option<(
    RgbdFrame,
    crate::cell::sight::Sight,
    Option<crate::cell::grasp::Grasp>,
)>;

/// One trial's cycles on whatever parts the backend gives, until nothing more will come or
/// the scenario's time runs out.
fn run_trial<C: Camera, A: Arm, G: Gripper, K: Clock>(
    (camera, arm, gripper, clock): (C, A, G, K),
    world: &SharedWorld,
    perceiver: &Perceiver,
    scenario: &Scenario,
    hearing: &mut dyn crate::cell::Observer,
    wall: &mut WallSplit,
    render_wall_s: fn(&C) -> f64,
) -> std::result::Result<FirstDecision, crate::cell::CellError> {
    let mut cell = Cell::new(
        camera,
        arm,
        gripper,
        clock,
        perceiver,
        scenario.cell.clone(),
    )?;
    let ran = (|| -> std::result::Result<(), crate::cell::CellError> {
        cell.go_home(hearing)?;
        let mut idle_in_a_row = 0;
        let end = lock(world).time_s() + scenario.time_limit_s;
        while lock(world).time_s() < end {
            let cycle = cell.cycle(hearing)?;
            idle_in_a_row = if cycle == Cycle::Idle {
                idle_in_a_row + 1
            } else {
                0
            };
            // The harness, not the cell, knows when nothing more will come: nothing
            // left to appear and, on a running belt, nothing still riding it.
            if idle_in_a_row >= 2 && nothing_more_coming(&lock(world)) {
                break;
            }
        }
        Ok(())
    })();
    wall.rendering_s += render_wall_s(&cell.camera);
    wall.planning_s += cell.planning_s;
    ran.map(|()| cell.first_decision.take())
}

fn nothing_more_coming(w: &World) -> bool {
    use twinpick_sim::ObjectState;
    w.pending() == 0
        && (w.belt_speed() == 0.0
            || (0..w.object_count()).all(|i| {
                !matches!(
                    w.object_state(i),
                    Some(ObjectState::OnBelt | ObjectState::Moving)
                )
            }))
}

#[allow(clippy::too_many_arguments)]
fn summarise(
    scenario: &Scenario,
    seed: u64,
    calibration: Option<CalibrationReport>,
    objects: Vec<ObjectOutcome>,
    attempts: Vec<Attempt>,
    skips: Vec<Skip>,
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
        detection: Rate::new(count(&|o| o.detected), wanted.len()),
        attempts: attempts.len(),
        wrong_picks: objects.iter().filter(|o| o.wrongly_moved).count(),
        mean_cycle_s: mean(&cycles),
        max_cycle_s: cycles.iter().copied().reduce(f64::max),
        mean_frame_ms: mean(&frame_ms),
        p95_frame_ms: p95(&frame_ms),
        mean_segmentation_ms: mean(&seg),
        mean_classification_ms: mean(&cls),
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
        events,
        trial_errors,
        frames,
        trial_sim_s,
        wall: WallSplit::default(),
    }
}
