//! A scenario's trials: each one a fresh world from the scenario's scene, the cell on the
//! twin's parts (in this process, or served as a UR controller with faults injected), scored
//! against ground truth as it works.

use super::calibration::calibrate;
use super::faults::FaultOutcome;
use super::score::Scorer;
use super::summary::{FirstFrame, RunOutput, RunReport, WallSplit, summarise};
use super::watch::{Both, RunWatcher};
use crate::cell::Clock;
use crate::cell::sight::Perceiver;
use crate::cell::{Cell, Cycle};
use crate::error::Result;
use crate::hardware::{NetworkParts, connect_to_twin};
use crate::scenario::Scenario;
use crate::twin::TwinParts;
use twinpick_perception::Camera;
use twinpick_perception::RgbdFrame;
use twinpick_perception::classifier::Classifier;
use twinpick_robot::{Arm, Gripper};
use twinpick_sim::World;
use twinpick_sim::XtionSim;
use twinpick_sim::server::{ServerConfig, TwinServer};
use twinpick_sim::world::{SharedWorld, lock, share};

/// Per trial, after every call, so a progress bar can move.
pub trait Progress {
    fn trial_done(&mut self, trial: usize, of: usize);
}

impl Progress for () {
    fn trial_done(&mut self, _: usize, _: usize) {}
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
    let mut faults = Vec::new();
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
        faults.extend(FaultOutcome::of_trial(
            trial,
            lock(&world).events(),
            &scorer.events,
        ));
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
        faults,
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

pub(super) fn served(speed: Option<f64>) -> ServerConfig {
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
