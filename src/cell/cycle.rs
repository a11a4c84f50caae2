//! The pick cycle, written once for the twin and the real cell: home with the gripper open →
//! capture → perceive and classify → choose the nearest wanted object → plan its grasp and
//! the whole pick (checked before anything moves) → pre-grasp → descend → close → lift →
//! check the grip → bin → release → home. A failed step is reported with its reason, the arm
//! goes home by a safe path (up first), a protective stop is unlocked, and the cycle goes on.

use super::arm_body::{ArmBody, fixture_shape};
use super::clock::Clock;
use super::config::CellConfig;
use super::events::{CellEvent, Observer, PickStage, SeenObject};
use super::grasp::{Grasp, plan_grasp_among};
use super::intercept::{self, Belt, Meeting};
use super::plan::{PickPlan, Planner, Step, tool_down, tool_yaw};
use super::sight::{Perceiver, Sight, Sighting};
use super::track::{BeltVelocity, LineFit, TimedPositions, Tracker};
use super::workspace::{Obstacle, Workspace};
use nalgebra::{Isometry3, Point3, Translation3};
use std::time::Instant;
use twinpick_perception::{Camera, CameraError};
use twinpick_robot::ur::{UrParameters, forward};
use twinpick_robot::{Arm, ArmError, Gripper, GripperError, GripperState, MoveSpeed};

/// What stops the cell altogether: the camera or perception failing, or the arm unable to get
/// home.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CellError {
    #[error("camera: {0}")]
    Camera(#[from] CameraError),
    #[error("perception: {0}")]
    Perception(#[from] twinpick_perception::Error),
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

/// A failed step: where, why, and whether the arm stopped itself.
struct StepFailure {
    stage: PickStage,
    reason: String,
    protective_stop: bool,
}

fn arm_failure(stage: PickStage) -> impl Fn(ArmError) -> StepFailure {
    move |e| StepFailure {
        stage,
        protective_stop: matches!(e, ArmError::ProtectiveStop(_)),
        reason: e.to_string(),
    }
}

fn gripper_failure(stage: PickStage) -> impl Fn(GripperError) -> StepFailure {
    move |e| StepFailure {
        stage,
        protective_stop: false,
        reason: e.to_string(),
    }
}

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
        let mut planner = Planner::ur10(tool0_from_tcp);
        planner.envelope = config.envelope;
        planner.linear_acceleration_mps2 = config.motion.linear_acceleration_mps2;
        let body = std::sync::Arc::new(ArmBody::for_cell(&config)?);
        let workspace = Workspace::new(
            body.clone(),
            config.gripper,
            tool0_from_tcp,
            config.workspace,
        );
        planner.body = Some(body);
        planner.fixtures = config.fixtures.iter().map(fixture_shape).collect();
        planner.link_clearance_m = config.link_clearance_m;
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
        })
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

    fn make(&mut self, step: &Step, stage: PickStage) -> Result<(), StepFailure> {
        let timeout = self.config.motion.move_timeout_s;
        let result = match *step {
            Step::Joints { goal, .. } => {
                let speed = self.speed(self.config.motion.linear_speed_mps);
                self.arm.move_joints(goal, speed, timeout)
            }
            Step::Line { tcp, speed_mps, .. } => {
                self.arm.move_linear(tcp, self.speed(speed_mps), timeout)
            }
        };
        result.map_err(arm_failure(stage))
    }

    /// Home with the gripper open, up to the clearance height first when below it; the way
    /// checked first against what the camera last saw on a still belt (a look first, when the
    /// cell has none yet and the arm is not home), raised when it would pass through an
    /// object, refused when no height clears it.
    pub fn go_home(&mut self, observer: &mut dyn Observer) -> Result<(), CellError> {
        let m = self.config.motion;
        if let Err(e) = self.gripper.open(m.gripper_timeout_s) {
            observer.event(&CellEvent::Failed {
                time_s: self.clock.now_s(),
                stage: PickStage::Release,
                reason: format!("open on the way home: {e}"),
            });
        }
        let via_z = self.clear_way_home(observer)?;
        // Up first, then home; a protective stop on the way (fingers caught on a rail) is
        // unlocked and the way tried again, twice, before the cell gives up.
        let mut last = None;
        for _ in 0..3 {
            match self.up_and_rest(via_z) {
                Ok(()) => {
                    self.descent_xy = None;
                    return Ok(());
                }
                Err(e) => {
                    self.unlock_if_stopped(&e, observer)?;
                    last = Some(e);
                }
            }
        }
        Err(CellError::Arm(last.unwrap_or(ArmError::Timeout {
            timeout_secs: m.move_timeout_s,
        })))
    }

    /// The way home from joints `q` over height `via_z`, as joint positions along it: the
    /// straight line up (unless it retraces the pick's descent) and the joint move to rest.
    fn way_home(&self, q: [f64; 6], via_z: f64) -> Vec<[f64; 6]> {
        let tcp = self.planner.tcp_of(&q);
        let mut path = vec![q];
        let mut top = q;
        if tcp.translation.z < via_z - 1e-3 {
            let up = Isometry3::from_parts(
                Translation3::new(tcp.translation.x, tcp.translation.y, via_z),
                tcp.rotation,
            );
            if let Ok(line) = self
                .planner
                .line_path(q, &up, self.config.motion.linear_speed_mps)
            {
                top = line.last().map_or(q, |(_, q)| *q);
                let retraces = self.descent_xy.is_some_and(|d| {
                    (nalgebra::Point2::new(tcp.translation.x, tcp.translation.y) - d).norm() < 0.01
                });
                if !retraces {
                    path.extend(line.into_iter().map(|(_, q)| q));
                }
            }
        }
        path.extend(self.workspace.joint_path(top, self.rest_joints));
        path
    }

    /// The height the way home goes over: the clearance height, or higher where that passes
    /// through an object seen; refused (an event, then [`CellError::Refused`]) when none
    /// clears.
    fn clear_way_home(&mut self, observer: &mut dyn Observer) -> Result<f64, CellError> {
        let clearance = self.config.motion.clearance_z_m;
        if self.config.tracking.enabled {
            // On a running belt what the last frame saw has moved on; the way home stays at
            // the clearance height, over everything the belt carries.
            return Ok(clearance);
        }
        let q = self.arm.joint_positions()?;
        let home = q
            .iter()
            .zip(&self.rest_joints)
            .all(|(a, b)| (a - b).abs() < 1e-3);
        if home {
            return Ok(clearance);
        }
        if self.seen.is_none() {
            self.capture(observer)?;
        }
        let seen = self.seen.as_deref().unwrap_or_default();
        let mut first = None;
        for via_z in [clearance, clearance + 0.15, clearance + 0.3] {
            match self.workspace.check_path(&self.way_home(q, via_z), seen) {
                Ok(()) => return Ok(via_z),
                Err(blocked) => {
                    first.get_or_insert(blocked);
                }
            }
        }
        let reason = first.map_or_else(String::new, |b| b.to_string());
        observer.event(&CellEvent::Refused {
            time_s: self.clock.now_s(),
            motion: "home".into(),
            reason: reason.clone(),
        });
        Err(CellError::Refused {
            motion: "home".into(),
            reason,
        })
    }

    fn up_and_rest(&mut self, via_z: f64) -> Result<(), ArmError> {
        let m = self.config.motion;
        let speed = self.speed(m.linear_speed_mps);
        let tcp = self.arm.tcp_pose()?;
        if tcp.translation.z < via_z - 1e-3 {
            let up = Isometry3::from_parts(
                Translation3::new(tcp.translation.x, tcp.translation.y, via_z),
                tcp.rotation,
            );
            match self.arm.move_linear(up, speed, m.move_timeout_s) {
                // Out of reach straight up (the far end of the belt): home by the joints.
                Err(ArmError::Unreachable(_) | ArmError::LimitViolation(_)) => {}
                other => other?,
            }
        }
        self.arm
            .move_joints(self.rest_joints, speed, m.move_timeout_s)
    }

    fn unlock_if_stopped(
        &mut self,
        e: &ArmError,
        observer: &mut dyn Observer,
    ) -> Result<(), CellError> {
        if let ArmError::ProtectiveStop(reason) = e {
            self.arm.unlock_protective_stop()?;
            observer.event(&CellEvent::Unlocked {
                time_s: self.clock.now_s(),
                reason: reason.clone(),
            });
        }
        Ok(())
    }

    fn capture(
        &mut self,
        observer: &mut dyn Observer,
    ) -> Result<(twinpick_perception::RgbdFrame, Sight), CellError> {
        let frame = self.camera.capture()?;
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
                })
                .collect(),
            segmentation_ms: sight.segmentation_ms,
            classification_ms: sight.classification_ms,
        });
        Ok((frame, sight))
    }

    fn wanted(&self, s: &Sighting) -> bool {
        let c = &self.config;
        s.confidence >= c.min_confidence
            && s.class
                .as_ref()
                .is_some_and(|class| c.wanted.is_empty() || c.wanted.contains(class))
    }

    /// Where the TCP lets go over the bin: the held object's underside just above the rim.
    fn release_z(&self, grasp: &Grasp, s: &Sighting) -> f64 {
        let below_tcp = grasp.tcp_m.z - s.centre_m.z;
        self.config.bin.rim_z_m + self.config.bin.release_above_rim_m + below_tcp.max(0.0)
    }

    /// The wanted objects of a still frame, nearest the robot first, each with the grasp and
    /// plan it would get; the first that has both is the target, the rest are reported.
    fn choose_still(
        &mut self,
        sight: &Sight,
        q: [f64; 6],
        observer: &mut dyn Observer,
    ) -> Option<Target> {
        let yaw_now = tool_yaw(&self.planner.tcp_of(&q));
        let mut order: Vec<usize> = (0..sight.sightings.len())
            .filter(|&i| self.wanted(&sight.sightings[i]))
            .collect();
        order.sort_by(|&a, &b| {
            let d = |i: usize| sight.sightings[i].centre_m.coords.xy().norm();
            d(a).total_cmp(&d(b))
        });
        for i in order {
            let target = &sight.sightings[i];
            let failures = self
                .failed_at
                .iter()
                .filter(|p| (*p - target.centre_m).xy().norm() < FAILED_HERE_M)
                .count();
            if failures >= self.config.max_failures_per_object {
                observer.event(&CellEvent::Skipped {
                    time_s: sight.time_s,
                    class: target.class.clone().unwrap_or_default(),
                    position_m: target.centre_m.coords.into(),
                    reason: format!("{failures} picks failed here already"),
                });
                continue;
            }
            let others: Vec<&Sighting> = sight
                .sightings
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, s)| s)
                .collect();
            let started = Instant::now();
            // The frame's hulls, built once when it was captured, less the target's own.
            let neighbours: Vec<Obstacle> = self
                .seen
                .iter()
                .flatten()
                .filter(|o| o.centre_m != target.centre_m)
                .cloned()
                .collect();
            let planned =
                plan_grasp_among(target, &others, &self.config, yaw_now, None).and_then(|grasp| {
                    let release = self.release_z(&grasp, target);
                    let plan = self.planner.pick(q, &grasp, release, &self.config)?;
                    self.transfer_clears(&plan, &neighbours)?;
                    Ok((grasp, plan))
                });
            self.planning_s += started.elapsed().as_secs_f64();
            match planned {
                Ok((grasp, plan)) => {
                    return Some(Target {
                        sighting: target.clone(),
                        grasp,
                        plan,
                        intercept_s: None,
                        velocity: None,
                        track: None,
                    });
                }
                Err(reason) => observer.event(&CellEvent::Skipped {
                    time_s: sight.time_s,
                    class: target.class.clone().unwrap_or_default(),
                    position_m: target.centre_m.coords.into(),
                    reason,
                }),
            }
        }
        None
    }

    /// The transfer to the bin and the way home from it, held to the objects that stay on a
    /// still belt: the pick's other moves are the grasp's, checked among its neighbours there.
    fn transfer_clears(&self, plan: &PickPlan, neighbours: &[Obstacle]) -> Result<(), String> {
        let moves = [
            ("transfer", plan.transfer_from, &plan.to_bin),
            ("home", plan.home_from, &plan.home),
        ];
        for (what, from, step) in moves {
            if let Step::Joints { goal, .. } = step {
                self.workspace
                    .check_joint_move(from, *goal, neighbours)
                    .map_err(|b| format!("{what}: {b}"))?;
            }
        }
        Ok(())
    }

    /// On a running belt: frames until the wanted objects have tracks long enough to trust
    /// their velocity, then the one the arm can meet soonest, planned at the intercept.
    fn choose_moving(
        &mut self,
        q: [f64; 6],
        observer: &mut dyn Observer,
    ) -> Result<(Option<Target>, Option<Decided>), CellError> {
        let t = self.config.tracking;
        // Tracks carry over from the last look while the arm watches (the camera stands still),
        // so that an object's velocity comes from every frame it was seen in; what was not seen
        // again, picked or gone downstream, drops out at the next frame.
        let mut last = None;
        for k in 0..t.min_frames {
            if k > 0 {
                self.clock.wait(t.frame_interval_s);
            }
            let (frame, sight) = self.capture(observer)?;
            // An object entering the view grows as it comes in: its centre would lag.
            let whole: Vec<Sighting> = sight
                .sightings
                .iter()
                .filter(|s| !s.at_image_edge)
                .cloned()
                .collect();
            self.tracker.update(sight.time_s, &whole, t.gate_m);
            last = Some((frame, sight));
        }
        let now = self.clock.now_s();
        let belt = Belt {
            along: nalgebra::Vector3::from(self.config.roi.x_axis()),
            still_below_mps: t.still_below_mps,
            region: &self.config.roi,
            margin_s: t.intercept_margin_s,
            fingers: self.config.gripper.fingers,
        };
        let mut candidates: Vec<_> = self
            .tracker
            .tracks
            .iter()
            .filter(|tr| tr.seen.len() >= t.min_frames && self.wanted(&tr.last))
            .cloned()
            .collect();
        intercept::leaving_first(&mut candidates, &belt, now);
        let yaw_now = tool_yaw(&self.planner.tcp_of(&q));
        for track in &candidates {
            if let Some(fit) = LineFit::of(&track.seen) {
                self.belt_velocity.add(track.id, &fit.along(&belt.along));
            }
        }
        for track in candidates {
            let v = intercept::meeting_velocity(&track, self.belt_velocity.mean(), &belt);
            let mut planning_s = 0.0;
            let met = intercept::meet(&track, v, now, &belt, |sighting, fixed_yaw| {
                let started = Instant::now();
                let planned = plan_grasp_among(sighting, &[], &self.config, yaw_now, fixed_yaw)
                    .and_then(|grasp| {
                        let release = self.release_z(&grasp, sighting);
                        self.planner
                            .pick(q, &grasp, release, &self.config)
                            .map(|plan| (grasp, plan))
                    });
                planning_s += started.elapsed().as_secs_f64();
                planned.map(|(grasp, plan)| {
                    let to_grasp_s = plan.time_to_grasp_s();
                    ((grasp, plan), to_grasp_s)
                })
            });
            self.planning_s += planning_s;
            match met {
                Ok(Meeting {
                    sighting,
                    planned: (grasp, plan),
                    at_s,
                    velocity,
                }) => {
                    return Ok((
                        Some(Target {
                            sighting,
                            grasp,
                            plan,
                            intercept_s: at_s,
                            velocity,
                            track: at_s.map(|_| (track.id, track.seen.clone())),
                        }),
                        last,
                    ));
                }
                Err(reason) => observer.event(&CellEvent::Skipped {
                    time_s: now,
                    class: track.last.class.clone().unwrap_or_default(),
                    position_m: track.last.centre_m.coords.into(),
                    reason,
                }),
            }
        }
        Ok((None, last))
    }

    /// One cycle from home: capture, decide, pick (or wait).
    pub fn cycle(&mut self, observer: &mut dyn Observer) -> Result<Cycle, CellError> {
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
            class: target.sighting.class.clone().unwrap_or_default(),
            confidence: target.sighting.confidence,
            object_m: target.sighting.centre_m.coords.into(),
            grasp_m: target.grasp.tcp_m.coords.into(),
            yaw_rad: target.grasp.yaw_rad,
            intercept_s: target.intercept_s,
        });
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
        self.go_home(observer)?;
        observer.event(&CellEvent::Home {
            time_s: self.clock.now_s(),
            cycle_s: self.clock.now_s() - started,
        });
        Ok(outcome)
    }

    fn pick(&mut self, target: &Target, observer: &mut dyn Observer) -> Result<(), StepFailure> {
        let m = self.config.motion;
        let plan = &target.plan;
        self.gripper
            .open(m.gripper_timeout_s)
            .map_err(gripper_failure(PickStage::PreGrasp))?;
        self.make(&plan.to_high, PickStage::PreGrasp)?;
        self.make(&plan.to_pre_grasp, PickStage::PreGrasp)?;
        observer.event(&CellEvent::AtPreGrasp {
            time_s: self.clock.now_s(),
        });
        match (target.intercept_s, target.velocity) {
            (Some(at), Some(v)) => self.descend_to_meet(target, at, v, observer)?,
            _ => self.make(&plan.descend, PickStage::Descend)?,
        }
        if let Some(at) = target.intercept_s {
            let meet = self.config.gripper.time_to_meet_s(
                target
                    .sighting
                    .half_across_m
                    .min(target.sighting.half_long_m),
            );
            let lead = meet + self.config.tracking.close_lead_s;
            let wait = at - lead - self.clock.now_s();
            if wait < -0.5 {
                return Err(StepFailure {
                    stage: PickStage::Descend,
                    reason: format!("arrived {:.2} s after the object passed", -wait),
                    protective_stop: false,
                });
            }
            self.clock.wait(wait.max(0.0));
        }
        observer.event(&CellEvent::AtGrasp {
            time_s: self.clock.now_s(),
        });
        let state = self
            .gripper
            .close(self.config.grasp.force_n, m.gripper_timeout_s)
            .map_err(gripper_failure(PickStage::Close))?;
        if state != GripperState::Holding {
            return Err(StepFailure {
                stage: PickStage::Close,
                reason: "empty grip: the fingers closed on nothing".into(),
                protective_stop: false,
            });
        }
        self.make(&plan.lift, PickStage::Lift)?;
        self.check_grip(PickStage::Lift)?;
        observer.event(&CellEvent::Lifted {
            time_s: self.clock.now_s(),
        });
        self.make(&plan.clear, PickStage::Transfer)?;
        self.make(&plan.to_bin, PickStage::Transfer)?;
        self.make(&plan.lower, PickStage::Transfer)?;
        self.check_grip(PickStage::Transfer)?;
        self.gripper
            .open(m.gripper_timeout_s)
            .map_err(gripper_failure(PickStage::Release))?;
        observer.event(&CellEvent::Released {
            time_s: self.clock.now_s(),
        });
        self.clock.wait(self.config.bin.settle_s);
        self.make(&plan.retreat, PickStage::Release)?;
        Ok(())
    }

    /// Over the intercept, a last look: the object, now near the image's middle and still
    /// upstream of the arm, is located again in a few frames, and the grasp moved by as much as
    /// its predicted place at the intercept moved; then down.
    fn descend_to_meet(
        &mut self,
        target: &Target,
        at: f64,
        v: nalgebra::Vector3<f64>,
        observer: &mut dyn Observer,
    ) -> Result<(), StepFailure> {
        let t = self.config.tracking;
        let m = self.config.motion;
        let failed = |reason: String| StepFailure {
            stage: PickStage::Descend,
            reason,
            protective_stop: false,
        };
        let planned = target.sighting.centre_m;
        let (track_id, mut seen) = target.track.clone().unwrap_or_default();
        let watched = seen.len();
        for k in 0..t.refine_frames {
            if k > 0 {
                self.clock.wait(t.refine_interval_s);
            }
            let (_, sight) = self
                .capture(observer)
                .map_err(|e| failed(format!("last look: {e}")))?;
            let expected = planned - v * (at - sight.time_s);
            let nearest = sight
                .sightings
                .iter()
                .filter(|s| !s.at_image_edge)
                .map(|s| (s.centre_m, (s.centre_m - expected).xy().norm()))
                .filter(|(_, d)| *d <= t.gate_m)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((centre, _)) = nearest {
                seen.push((sight.time_s, centre));
            }
        }
        // The watch and the last look together span seconds, where either alone spans a
        // fraction of one: the line through both carries a few millimetres of noise over the
        // last second, where the watch's velocity alone carries several percent.
        let along = v
            .try_normalize(1e-9)
            .unwrap_or_else(nalgebra::Vector3::zeros);
        let found = seen.len() - watched;
        let mut grasp = target.grasp;
        let mut moved = [0.0; 2];
        let fit = match found {
            0 => None,
            _ => LineFit::of(&seen).map(|f| f.along(&along)),
        };
        if let Some(fit) = fit {
            self.belt_velocity.add(track_id, &fit);
            let mut shift = fit.at(at) - planned;
            shift.z = 0.0;
            grasp.tcp_m += shift;
            moved = [shift.x, shift.y];
        }
        observer.event(&CellEvent::Refined {
            time_s: self.clock.now_s(),
            found,
            shift_m: moved,
        });
        let q = self
            .arm
            .joint_positions()
            .map_err(arm_failure(PickStage::Descend))?;
        let pre = grasp.tcp_m + nalgebra::Vector3::z() * m.approach_height_m;
        let started = Instant::now();
        let (over, q_over) = self
            .planner
            .line(q, &tool_down(pre, grasp.yaw_rad), m.fast_linear_speed_mps)
            .map_err(|e| failed(format!("correction: {e}")))?;
        let (down, _) = self
            .planner
            .line(
                q_over,
                &tool_down(grasp.tcp_m, grasp.yaw_rad),
                m.linear_speed_mps,
            )
            .map_err(|e| failed(format!("descend: {e}")))?;
        self.planning_s += started.elapsed().as_secs_f64();
        if observer.wants_detail() {
            observer.planned(&self.planner.tcp_path(q, [&over, &down]));
        }
        self.make(&over, PickStage::Descend)?;
        self.make(&down, PickStage::Descend)
    }

    fn check_grip(&mut self, stage: PickStage) -> Result<(), StepFailure> {
        match self.gripper.state().map_err(gripper_failure(stage))? {
            GripperState::Holding => Ok(()),
            other => Err(StepFailure {
                stage,
                reason: format!("slip: the gripper reports {other:?} instead of holding"),
                protective_stop: false,
            }),
        }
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
    use super::*;
    use crate::cell::events::EventLog;
    use crate::cell::sight::can_at;
    use twinpick_robot::ur::{JointLimits, inverse_on_branch};

    /// An arm that is where it was last sent, and tells which moves it was sent.
    struct Puppet {
        q: [f64; 6],
        tool0_from_tcp: Isometry3<f64>,
        sent: Vec<String>,
    }

    impl Arm for Puppet {
        fn move_joints(&mut self, goal: [f64; 6], _: MoveSpeed, _: f64) -> Result<(), ArmError> {
            self.sent.push(format!("joints {goal:.2?}"));
            self.q = goal;
            Ok(())
        }
        fn move_linear(
            &mut self,
            tcp: Isometry3<f64>,
            _: MoveSpeed,
            _: f64,
        ) -> Result<(), ArmError> {
            self.sent
                .push(format!("line to z {:.2}", tcp.translation.z));
            let tool0 = tcp * self.tool0_from_tcp.inverse();
            self.q = inverse_on_branch(&UrParameters::UR10, &JointLimits::UR10, &tool0, &self.q)
                .map_err(|e| ArmError::Unreachable(e.to_string()))?;
            Ok(())
        }
        fn stop(&mut self) -> Result<(), ArmError> {
            Ok(())
        }
        fn unlock_protective_stop(&mut self) -> Result<(), ArmError> {
            Ok(())
        }
        fn joint_positions(&self) -> Result<[f64; 6], ArmError> {
            Ok(self.q)
        }
        fn tcp_pose(&self) -> Result<Isometry3<f64>, ArmError> {
            Ok(forward(&UrParameters::UR10, &self.q) * self.tool0_from_tcp)
        }
    }

    struct Hand;

    impl Gripper for Hand {
        fn open(&mut self, _: f64) -> Result<GripperState, GripperError> {
            Ok(GripperState::Open)
        }
        fn close(&mut self, _: f64, _: f64) -> Result<GripperState, GripperError> {
            Ok(GripperState::Closed)
        }
        fn state(&self) -> Result<GripperState, GripperError> {
            Ok(GripperState::Open)
        }
    }

    /// A camera that must not be needed: the cell is handed what it saw.
    struct Blind;

    impl Camera for Blind {
        fn capture(&mut self) -> Result<twinpick_perception::RgbdFrame, CameraError> {
            Err(CameraError::Device("no frame in this test".into()))
        }
    }

    #[derive(Default)]
    struct Ticks(f64);

    impl Clock for Ticks {
        fn now_s(&self) -> f64 {
            self.0
        }
        fn wait(&mut self, seconds: f64) {
            self.0 += seconds;
        }
    }

    fn perceiver() -> Perceiver {
        let classifier = twinpick_perception::classifier::Classifier::load(
            &crate::assets::shipped_model_dir(),
            &Default::default(),
            &burn::tensor::Device::flex(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let config = CellConfig::default();
        Perceiver::new(&config, classifier, config.camera_mount.base_from_camera())
            .unwrap_or_else(|e| panic!("{e}"))
    }

    /// A can-wide column whose top is `top_m` high, at `xy`.
    fn column(xy: [f64; 2], top_m: f64) -> Obstacle {
        let mut s = can_at(xy[0], xy[1]);
        for p in &mut s.points_m {
            p.z = top_m;
        }
        s.height_m = top_m;
        Obstacle::of(&s).expect("a hull")
    }

    /// A cell whose arm stands tool down over the belt, 0.3 m up.
    fn cell_over_the_belt(perceiver: &Perceiver) -> Cell<'_, Blind, Puppet, Hand, Ticks> {
        let config = CellConfig::default();
        let tool0_from_tcp = Isometry3::translation(0.0, 0.0, 0.16);
        let over = tool_down(Point3::new(0.7, 0.1, 0.3), 0.0) * tool0_from_tcp.inverse();
        let q = inverse_on_branch(
            &UrParameters::UR10,
            &JointLimits::UR10,
            &over,
            &config.home_joints,
        )
        .expect("reachable");
        let arm = Puppet {
            q,
            tool0_from_tcp,
            sent: Vec::new(),
        };
        Cell::new(Blind, arm, Hand, Ticks::default(), perceiver, config).expect("a cell")
    }

    /// Where the TCP is halfway along the way home over `via_z`.
    fn halfway_home(cell: &Cell<'_, Blind, Puppet, Hand, Ticks>, via_z: f64) -> Point3<f64> {
        let path = cell.way_home(cell.arm.q, via_z);
        let mid = path[path.len() * 3 / 4];
        Point3::from(cell.planner.tcp_of(&mid).translation.vector)
    }

    #[test]
    fn the_way_home_goes_higher_over_what_stands_in_it() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let low = halfway_home(&cell, cell.config.motion.clearance_z_m);
        let blocker = column([low.x, low.y], low.z + 0.03);
        let higher = cell.config.motion.clearance_z_m + 0.15;
        assert!(
            cell.workspace
                .check_path(
                    &cell.way_home(cell.arm.q, higher),
                    std::slice::from_ref(&blocker)
                )
                .is_ok(),
            "the test's column should leave the higher way clear"
        );
        cell.seen = Some(vec![blocker]);
        let mut log = EventLog::default();
        cell.go_home(&mut log).expect("home by the higher way");
        assert_eq!(
            cell.arm.sent[0],
            format!("line to z {higher:.2}"),
            "{:?}",
            cell.arm.sent
        );
        assert!(
            cell.arm
                .q
                .iter()
                .zip(&cell.rest_joints)
                .all(|(a, b)| (a - b).abs() < 1e-9)
        );
        assert!(
            log.0
                .iter()
                .all(|e| !matches!(e, CellEvent::Refused { .. }))
        );
    }

    #[test]
    fn a_way_home_no_height_clears_is_refused_before_anything_moves() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        let low = halfway_home(&cell, cell.config.motion.clearance_z_m);
        cell.seen = Some(vec![column([low.x, low.y], 2.0)]);
        let mut log = EventLog::default();
        match cell.go_home(&mut log) {
            Err(CellError::Refused { motion, reason }) => {
                assert_eq!(motion, "home");
                assert!(reason.contains("soda_can"), "{reason}");
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
        assert!(cell.arm.sent.is_empty(), "moved: {:?}", cell.arm.sent);
        assert!(
            log.0.iter().any(|e| matches!(e, CellEvent::Refused { .. })),
            "{:?}",
            log.0
        );
    }

    #[test]
    fn with_nothing_seen_in_the_way_the_way_home_is_the_usual_one() {
        let p = perceiver();
        let mut cell = cell_over_the_belt(&p);
        cell.seen = Some(vec![column([0.7, -0.4], 0.2)]);
        let mut log = EventLog::default();
        cell.go_home(&mut log).expect("home");
        let clearance = cell.config.motion.clearance_z_m;
        assert_eq!(cell.arm.sent[0], format!("line to z {clearance:.2}"));
        assert_eq!(cell.arm.sent.len(), 2, "{:?}", cell.arm.sent);
    }
}
