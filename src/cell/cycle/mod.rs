//! The pick cycle, written once for the twin and the real cell: home with the gripper open →
//! capture → perceive and classify → choose the nearest wanted object → plan its grasp and
//! the whole pick (checked before anything moves) → pre-grasp → descend → close → lift →
//! check the grip → bin → release → home. A failed step is reported with its reason, the arm
//! goes home by a safe path (up first), a protective stop is unlocked, and the cycle goes on.
//!
//! The cell's state and the cycle that joins its parts live here; the way home, the choice of
//! target (still belt and running belt) and the pick's motions each have a file of their own.

mod choose;
#[cfg(test)]
mod fakes;
mod follow;
mod home;
mod pick;

use super::arm_body::ArmBody;
use super::clock::Clock;
use super::config::CellConfig;
use super::events::{CellEvent, Observer, PickStage, SeenObject};
use super::grasp::Grasp;
use super::plan::{PickPlan, Planner, Step, tool_down, tool_yaw};
use super::sight::{Perceiver, Sight, Sighting};
use super::track::{BeltVelocity, TimedPositions, Tracker};
use super::workspace::{Obstacle, Workspace};
use nalgebra::Point3;
use twinpick_perception::{Camera, CameraError};
use twinpick_robot::ur::{UrParameters, forward};
use twinpick_robot::{Arm, ArmError, Gripper, GripperError, MoveSpeed, SafetyMode};

/// What stops the cell altogether: the camera or perception failing, or the arm unable to get
/// home.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CellError {
    #[error("camera: {0}")]
    Camera(#[from] CameraError),
    /// The camera gave no frame for longer than the cell waits for one.
    #[error("camera: no frame for {outage_s:.1} s; the last capture said: {last}")]
    CameraGone { outage_s: f64, last: CameraError },
    #[error("perception: {0}")]
    Perception(#[from] twinpick_perception::Error),
    #[error(
        "the bin's fill-level sensor (digital input {input}) still says full after {waited_s:.0} s: empty the bin"
    )]
    BinFull { input: u8, waited_s: f64 },
    #[error("arm: {0}")]
    Arm(#[from] ArmError),
    #[error("gripper: {0}")]
    Gripper(#[from] GripperError),
    /// The cell's own configuration cannot be used (its arm's description, say).
    #[error("cell setup: {0}")]
    Setup(String),
    /// A motion of the cell's own would pass through an object it sees, and no other way
    /// clears it: the arm stays where it is.
    #[error("refused to move {motion}: {reason}")]
    Refused { motion: String, reason: String },
}

/// How one cycle ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Cycle {
    /// Nothing wanted in view (or nothing that could be grasped); waited at home.
    Idle,
    /// Released over the bin.
    Picked,
    Failed {
        stage: PickStage,
        reason: String,
    },
}

/// A still object within this distance of a failed pick is the same object, metres.
const FAILED_HERE_M: f64 = 0.03;

/// The frame a decision was made on, and what perception found in it.
type Decided = (twinpick_perception::RgbdFrame, Sight);

/// A target: what the cell goes for, and when it will be at the grasp (a moving object).
struct Target {
    sighting: Sighting,
    grasp: Grasp,
    plan: PickPlan,
    intercept_s: Option<f64>,
    /// A moving object's velocity along the belt.
    velocity: Option<nalgebra::Vector3<f64>>,
    /// A moving object's track: its id and where it was seen while the arm watched.
    track: Option<(usize, TimedPositions)>,
}

/// The cell over a camera, an arm, a gripper and a clock; it knows no more of them than
/// their traits.
pub struct Cell<'p, C, A, G, K> {
    pub camera: C,
    pub arm: A,
    pub gripper: G,
    pub clock: K,
    perceiver: &'p Perceiver,
    config: CellConfig,
    planner: Planner,
    tracker: Tracker,
    /// The belt's velocity as every track so far has shown it: the sum of each track's
    /// velocity weighted by its time span squared, and the sum of those weights. All objects on
    /// a belt move with it, so seconds of tracks beat the half second one object gives.
    belt_velocity: BeltVelocity,
    /// Wall seconds spent planning grasps and moves, for the run's time split.
    pub planning_s: f64,
    /// Where picks failed (support centres, base frame), to stop retrying the same object.
    failed_at: Vec<Point3<f64>>,
    /// Where the arm waits between picks: home, or watching a running belt from over it.
    rest_joints: [f64; 6],
    /// The first frame the cell decided on, and the grasp it chose there.
    pub first_decision: Option<(twinpick_perception::RgbdFrame, Sight, Option<Grasp>)>,
    /// The arm, the open gripper and the margin its own motions are checked with.
    workspace: Workspace,
    /// The objects of the latest frame of a still belt, less the one being picked: what the
    /// way home is checked against. `None` before the first frame.
    seen: Option<Vec<Obstacle>>,
    /// Where the TCP went down to the current pick (base x, y): the straight way up from
    /// there retraces a descent the grasp's own check cleared with the fingers' real shapes.
    descent_xy: Option<nalgebra::Point2<f64>>,
    /// Since when the frames decided on from home have had objects with holes in their depth,
    /// and how long the cell has waited in that spell for whole ones.
    holed_since: Option<(f64, f64)>,
    /// Since when the cell has seen the controller slowed or held by its safety scanner, how
    /// long it has waited since for a safeguard stop to clear, and the most restrictive mode
    /// it has told of.
    safeguarded_since: Option<(f64, f64, SafetyMode)>,
}

impl<C, A, G, K> std::fmt::Debug for Cell<'_, C, A, G, K> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cell")
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl<'p, C: Camera, A: Arm, G: Gripper, K: Clock> Cell<'p, C, A, G, K> {
    /// A cell over these parts; the TCP's offset from the flange comes from what the arm
    /// reports.
    pub fn new(
        camera: C,
        arm: A,
        gripper: G,
        clock: K,
        perceiver: &'p Perceiver,
        config: CellConfig,
    ) -> Result<Self, CellError> {
        let q = arm.joint_positions()?;
        let tcp = arm.tcp_pose()?;
        let tool0_from_tcp = forward(&UrParameters::UR10, &q).inverse() * tcp;
        let body = std::sync::Arc::new(ArmBody::for_cell(&config)?);
        let planner = Planner::for_cell(&config, tool0_from_tcp, body.clone());
        let workspace = Workspace::new(body, config.gripper, tool0_from_tcp, config.workspace);
        let rest_joints = match (config.tracking.enabled, config.tracking.watch_m) {
            (true, Some(p)) => {
                let home = config.home_joints;
                let yaw = tool_yaw(&planner.tcp_of(&home));
                match planner.joints_to_tcp(home, &tool_down(Point3::from(p), yaw), 1.0) {
                    Ok(Step::Joints { goal, .. }) => goal,
                    Ok(_) => home,
                    Err(e) => {
                        return Err(CellError::Arm(ArmError::Unreachable(format!(
                            "tracking.watch_m {p:?}: {e}"
                        ))));
                    }
                }
            }
            _ => config.home_joints,
        };
        Ok(Cell {
            camera,
            arm,
            gripper,
            clock,
            perceiver,
            planner,
            rest_joints,
            failed_at: Vec::new(),
            config,
            tracker: Tracker::default(),
            belt_velocity: BeltVelocity::default(),
            planning_s: 0.0,
            first_decision: None,
            workspace,
            seen: None,
            descent_xy: None,
            holed_since: None,
            safeguarded_since: None,
        })
    }

    /// Whether the arm is where it waits between picks.
    fn at_rest(&self) -> Result<bool, CellError> {
        let q = self.arm.joint_positions()?;
        Ok(q.iter()
            .zip(&self.rest_joints)
            .all(|(a, b)| (a - b).abs() < 1e-3))
    }

    pub fn config(&self) -> &CellConfig {
        &self.config
    }

    fn speed(&self, linear_mps: f64) -> MoveSpeed {
        MoveSpeed {
            scale: self.config.motion.speed_scale,
            max_tool_speed_mps: linear_mps,
            tool_acceleration_mps2: self.config.motion.linear_acceleration_mps2,
        }
    }

    /// A frame to decide on: one whose objects' depth is whole, asked for again every
    /// `camera_retry_s` for up to `max_holed_wait_s` while holes cover objects (then the last
    /// one, whose holed objects the cell leaves alone). Only these frames, taken from home,
    /// begin and end a spell of holes: a frame on the way to an object may have the arm in it.
    fn capture(&mut self, observer: &mut dyn Observer) -> Result<Decided, CellError> {
        let mut decided = self.capture_frame(observer)?;
        let holed = self.holed(&decided.1);
        if holed.is_empty() {
            self.depth_whole_again(observer);
            return Ok(decided);
        }
        let now = self.clock.now_s();
        if self.holed_since.is_none() {
            observer.event(&CellEvent::DepthHoles {
                time_s: now,
                objects: holed.len(),
                worst_missing: holed.iter().copied().fold(0.0, f64::max),
            });
            self.holed_since = Some((now, 0.0));
        }
        let c = &self.config;
        let tries = (c.max_holed_wait_s / c.camera_retry_s).ceil() as usize;
        for _ in 0..tries {
            let Some((since, waited_s)) = self.holed_since else {
                break;
            };
            if self.clock.now_s() - since >= self.config.max_holed_wait_s {
                break;
            }
            let before = self.clock.now_s();
            self.clock.wait(self.config.camera_retry_s);
            decided = self.capture_frame(observer)?;
            self.holed_since = Some((since, waited_s + self.clock.now_s() - before));
            if self.holed(&decided.1).is_empty() {
                self.depth_whole_again(observer);
            }
        }
        Ok(decided)
    }

    /// Reads what the controller's safety system did since the last reading, tells where a
    /// spell of it begins and ends, and waits, asking every `camera_retry_s` for up to
    /// `max_safeguard_wait_s`, while a safeguard stop holds the arm: a UR refuses a program
    /// sent then, and the twin would only hold it at its start.
    fn heed_safety(&mut self, observer: &mut dyn Observer) -> Result<(), CellError> {
        let scanner = |m: SafetyMode| matches!(m, SafetyMode::Reduced | SafetyMode::SafeguardStop);
        let c = &self.config;
        let tries = (c.max_safeguard_wait_s / c.camera_retry_s).ceil() as usize;
        for _ in 0..=tries {
            let reading = self.arm.safety()?;
            let now = self.clock.now_s();
            let told = self.safeguarded_since.map(|(.., told)| told.restriction());
            if let Some(mode) = [reading.worst, reading.now]
                .into_iter()
                .filter(|m| scanner(*m))
                .max_by_key(|m| m.restriction())
                && told.is_none_or(|t| mode.restriction() > t)
            {
                observer.event(&CellEvent::Safeguarded {
                    time_s: now,
                    mode: mode.name().to_string(),
                });
                let (since, waited_s) = self
                    .safeguarded_since
                    .map_or((now, 0.0), |(since, waited, _)| (since, waited));
                self.safeguarded_since = Some((since, waited_s, mode));
            }
            if let Some((since, waited_s, _)) = self.safeguarded_since
                && !scanner(reading.now)
            {
                observer.event(&CellEvent::SafetyClear {
                    time_s: now,
                    after_s: now - since,
                    waited_s,
                });
                self.safeguarded_since = None;
            }
            if reading.now != SafetyMode::SafeguardStop {
                break;
            }
            self.clock.wait(self.config.camera_retry_s);
            if let Some((_, waited_s, _)) = self.safeguarded_since.as_mut() {
                *waited_s += self.config.camera_retry_s;
            }
        }
        Ok(())
    }

    /// Waits while the bin's fill-level sensor says full, asking every `camera_retry_s` for up
    /// to `max_bin_wait_s`: nothing goes into a full bin, and a pick with nowhere to go is not
    /// begun. A cell given no sensor (`bin.full_input`) does not look.
    fn wait_for_bin(&mut self, observer: &mut dyn Observer) -> Result<(), CellError> {
        let Some(input) = self.config.bin.full_input else {
            return Ok(());
        };
        if !self.arm.digital_input(input)? {
            return Ok(());
        }
        let since = self.clock.now_s();
        observer.event(&CellEvent::BinFull {
            time_s: since,
            input,
        });
        let c = &self.config;
        let tries = (c.max_bin_wait_s / c.camera_retry_s).ceil() as usize;
        for _ in 0..tries {
            self.clock.wait(self.config.camera_retry_s);
            if !self.arm.digital_input(input)? {
                let now = self.clock.now_s();
                observer.event(&CellEvent::BinEmptied {
                    time_s: now,
                    waited_s: now - since,
                });
                return Ok(());
            }
        }
        Err(CellError::BinFull {
            input,
            waited_s: self.clock.now_s() - since,
        })
    }

    /// How much depth each object with holes over it lacks.
    fn holed(&self, sight: &Sight) -> Vec<f64> {
        sight
            .sightings
            .iter()
            .map(|s| s.depth_missing)
            .filter(|m| *m > self.config.max_depth_missing)
            .collect()
    }

    /// Ends a spell of holes, if one was on, telling how long the cell waited in it.
    fn depth_whole_again(&mut self, observer: &mut dyn Observer) {
        if let Some((_, waited_s)) = self.holed_since.take() {
            observer.event(&CellEvent::DepthWhole {
                time_s: self.clock.now_s(),
                waited_s,
            });
        }
    }

    /// Whether the cell may act on what it saw of this object: all of it in view, with its
    /// depth whole.
    fn whole(&self, s: &Sighting) -> bool {
        !s.at_image_edge && s.depth_missing <= self.config.max_depth_missing
    }

    /// A frame and what perception found in it, waiting out a camera that gives none (a lost
    /// stream, a stalled read): asked again every `camera_retry_s`, for up to
    /// `max_camera_outage_s`.
    fn capture_frame(&mut self, observer: &mut dyn Observer) -> Result<Decided, CellError> {
        let c = &self.config;
        // Bounded by count as well as by time, so a clock that stood still could not hang it.
        let tries = (c.max_camera_outage_s / c.camera_retry_s).ceil() as usize + 1;
        let mut lost_at: Option<f64> = None;
        for _ in 0..tries {
            let result = self.camera.capture();
            let now = self.clock.now_s();
            match result {
                Ok(frame) => {
                    if let Some(since) = lost_at {
                        observer.event(&CellEvent::CameraBack {
                            time_s: now,
                            outage_s: now - since,
                        });
                    }
                    return self.perceive(frame, observer);
                }
                Err(e) => {
                    let since = *lost_at.get_or_insert_with(|| {
                        observer.event(&CellEvent::CameraLost {
                            time_s: now,
                            reason: e.to_string(),
                        });
                        now
                    });
                    if now - since >= self.config.max_camera_outage_s {
                        return Err(CellError::CameraGone {
                            outage_s: now - since,
                            last: e,
                        });
                    }
                    self.clock.wait(self.config.camera_retry_s);
                }
            }
        }
        let now = self.clock.now_s();
        Err(CellError::CameraGone {
            outage_s: lost_at.map_or(0.0, |since| now - since),
            last: CameraError::Timeout {
                timeout_secs: self.config.max_camera_outage_s,
            },
        })
    }

    /// One try: a frame now, or the camera's error (a last look cannot wait).
    fn capture_once(&mut self, observer: &mut dyn Observer) -> Result<Decided, CellError> {
        let frame = self.camera.capture()?;
        self.perceive(frame, observer)
    }

    fn perceive(
        &mut self,
        frame: twinpick_perception::RgbdFrame,
        observer: &mut dyn Observer,
    ) -> Result<Decided, CellError> {
        let sight = self.perceiver.look(&frame, observer.wants_detail())?;
        // On a running belt what a frame saw has moved on before the arm could meet it.
        if !self.config.tracking.enabled {
            self.seen = Some(Obstacle::all(&sight.sightings));
        }
        observer.frame(&frame, &sight, self.perceiver.base_from_camera());
        observer.event(&CellEvent::Perceived {
            time_s: sight.time_s,
            objects: sight
                .sightings
                .iter()
                .map(|s| SeenObject {
                    class: s.class.clone(),
                    confidence: s.confidence,
                    position_m: s.centre_m.coords.into(),
                    at_image_edge: s.at_image_edge,
                    depth_missing: s.depth_missing,
                })
                .collect(),
            segmentation_ms: sight.segmentation_ms,
            classification_ms: sight.classification_ms,
        });
        Ok((frame, sight))
    }

    /// The lines of the tracks a frame holds join the belt's velocity; where they show the
    /// belt changed speed, the cell says so.
    fn learn_belt(&mut self, fits: &[(usize, super::track::LineFit)], observer: &mut dyn Observer) {
        let tolerance = self.config.tracking.belt_change_mps;
        if let Some(change) = self.belt_velocity.add_frame(fits, tolerance) {
            observer.event(&CellEvent::BeltChanged {
                time_s: self.clock.now_s(),
                from_mps: change.from.norm(),
                to_mps: change.to.norm(),
            });
        }
    }

    fn wanted(&self, s: &Sighting) -> bool {
        let c = &self.config;
        s.depth_missing <= c.max_depth_missing
            && s.confidence >= c.min_confidence
            && s.class
                .as_ref()
                .is_some_and(|class| c.wanted.is_empty() || c.wanted.contains(class))
    }

    /// Where the TCP lets go over the bin: the held object's underside just above the rim.
    fn release_z(&self, grasp: &Grasp, s: &Sighting) -> f64 {
        let below_tcp = grasp.tcp_m.z - s.centre_m.z;
        self.config.bin.rim_z_m + self.config.bin.release_above_rim_m + below_tcp.max(0.0)
    }

    /// One cycle from home: capture, decide, pick (or wait).
    pub fn cycle(&mut self, observer: &mut dyn Observer) -> Result<Cycle, CellError> {
        self.heed_safety(observer)?;
        self.wait_for_bin(observer)?;
        let started = self.clock.now_s();
        let q = self.arm.joint_positions()?;
        let (target, decided_on) = if self.config.tracking.enabled {
            self.choose_moving(q, observer)?
        } else {
            let (frame, sight) = self.capture(observer)?;
            let target = self.choose_still(&sight, q, observer);
            (target, Some((frame, sight)))
        };
        if let Some((frame, sight)) = decided_on
            && self.first_decision.is_none()
            && !sight.sightings.is_empty()
        {
            self.first_decision = Some((frame, sight, target.as_ref().map(|t| t.grasp)));
        }
        let Some(target) = target else {
            observer.event(&CellEvent::Idle {
                time_s: self.clock.now_s(),
            });
            // Nothing to pick from the bin: the arm waits at home, as ever.
            if self.config.motion.next_from_bin && !self.at_rest()? {
                self.go_home(observer)?;
            }
            // Watching a running belt, the next look comes as soon as the next frame.
            let wait = if self.config.tracking.enabled {
                self.config.tracking.frame_interval_s
            } else {
                self.config.idle_wait_s
            };
            self.clock.wait(wait);
            return Ok(Cycle::Idle);
        };
        if observer.wants_detail() {
            observer.planned(&self.planner.tcp_path(q, target.plan.steps()));
        }
        observer.event(&CellEvent::Chosen {
            time_s: self.clock.now_s(),
            class: target.sighting.class_name(),
            confidence: target.sighting.confidence,
            object_m: target.sighting.centre_m.coords.into(),
            grasp_m: target.grasp.tcp_m.coords.into(),
            yaw_rad: target.grasp.yaw_rad,
            intercept_s: target.intercept_s,
        });
        for (path, reason) in &target.plan.unblended {
            observer.event(&CellEvent::Unblended {
                time_s: self.clock.now_s(),
                path: (*path).to_string(),
                reason: reason.clone(),
            });
        }
        // The target goes into the gripper, or is where the pick failed: the way home is
        // checked against the others.
        if let Some(seen) = self.seen.as_mut() {
            seen.retain(|o| (o.centre_m - target.sighting.centre_m).xy().norm() > FAILED_HERE_M);
        }
        self.descent_xy = Some(nalgebra::Point2::new(
            target.grasp.tcp_m.x,
            target.grasp.tcp_m.y,
        ));
        let outcome = match self.pick(&target, observer) {
            Ok(()) => Cycle::Picked,
            Err(failure) => {
                if target.intercept_s.is_none() {
                    self.failed_at.push(target.sighting.centre_m);
                }
                observer.event(&CellEvent::Failed {
                    time_s: self.clock.now_s(),
                    stage: failure.stage,
                    reason: failure.reason.clone(),
                });
                if failure.protective_stop {
                    self.arm.unlock_protective_stop()?;
                    observer.event(&CellEvent::Unlocked {
                        time_s: self.clock.now_s(),
                        reason: failure.reason.clone(),
                    });
                }
                Cycle::Failed {
                    stage: failure.stage,
                    reason: failure.reason,
                }
            }
        };
        if outcome == Cycle::Picked && self.config.motion.next_from_bin {
            self.descent_xy = None;
            observer.event(&CellEvent::InBin {
                time_s: self.clock.now_s(),
                cycle_s: self.clock.now_s() - started,
            });
            return Ok(outcome);
        }
        self.go_home(observer)?;
        observer.event(&CellEvent::Home {
            time_s: self.clock.now_s(),
            cycle_s: self.clock.now_s() - started,
        });
        Ok(outcome)
    }

    /// Cycles until the clock passes `end_s`, or `max_picks` picks, or `max_idle` idle cycles in
    /// a row (the belt is empty); returns every cycle's outcome.
    pub fn run(
        &mut self,
        end_s: f64,
        max_picks: Option<usize>,
        max_idle: Option<usize>,
        observer: &mut dyn Observer,
    ) -> Result<Vec<Cycle>, CellError> {
        self.go_home(observer)?;
        let mut cycles = Vec::new();
        let mut idle_in_a_row = 0;
        while self.clock.now_s() < end_s {
            let cycle = self.cycle(observer)?;
            idle_in_a_row = if cycle == Cycle::Idle {
                idle_in_a_row + 1
            } else {
                0
            };
            cycles.push(cycle);
            let picks = cycles.iter().filter(|c| **c == Cycle::Picked).count();
            if max_picks.is_some_and(|n| picks >= n) || max_idle.is_some_and(|n| idle_in_a_row >= n)
            {
                break;
            }
        }
        Ok(cycles)
    }
}

#[cfg(test)]
mod tests {
    use super::fakes::{cell_over_the_belt, perceiver};
    use super::*;
    use crate::cell::events::EventLog;

    #[test]
    fn a_camera_that_never_comes_back_stops_the_cell_after_the_longest_wait() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let mut log = EventLog::default();
        let err = cell.capture(&mut log).expect_err("no frames");
        let waited = cell.clock.now_s();
        let longest = cell.config.max_camera_outage_s;
        assert!(matches!(err, CellError::CameraGone { .. }), "{err}");
        assert!(
            (longest..longest + cell.config.camera_retry_s).contains(&waited),
            "gave up after {waited} s"
        );
        assert!(err.to_string().contains("no frame in this test"), "{err}");
        let lost: Vec<_> = log
            .0
            .iter()
            .filter(|e| matches!(e, CellEvent::CameraLost { .. }))
            .collect();
        assert_eq!(lost.len(), 1, "one loss told, however many tries: {lost:?}");
    }
}
