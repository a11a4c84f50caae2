//! `twinpick twin --ros2`: the served twin as a ROS 2 node beside its UR ports. It publishes
//! the clock, the joints, the transforms and the ground truth at the controller's rate of
//! sim time, renders and publishes camera frames at the camera's, and takes joint
//! trajectories and gripper commands, each run through the controller (so a program and a
//! trajectory never drive the arm at once).

use super::goal::{RunningGoal, Verdict};
use super::{BridgeError, Broadcaster, camera_frames, trajectory_path};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;
use twinpick_frame::Camera;
use twinpick_robot::controller_model::ControllerModel;
use twinpick_robot::safety::SafetyEnvelope;
use twinpick_ros2::GoalId;
use twinpick_ros2::action::{ActionRequest, GoalEnd, TrajectoryActionServer};
use twinpick_ros2::camera::DepthEncoding;
use twinpick_ros2::msg::Time;
use twinpick_ros2::msg::{FollowJointTrajectoryGoal, FollowJointTrajectoryResult as Code};
use twinpick_ros2::{Participant, ParticipantConfig, Topics, TopicsConfig};
use twinpick_sim::camera::XtionSim;
use twinpick_sim::server::TwinServer;
use twinpick_sim::world::{ArmPath, lock};

#[derive(Debug, Clone, PartialEq)]
pub struct Ros2Options {
    pub participant: ParticipantConfig,
    pub topics: TopicsConfig,
    pub depth: DepthEncoding,
    /// Joint states, `/tf`, `/clock` and the ground truth, per second of sim time; `None`:
    /// the controller's rate (125 Hz on a CB3, 500 Hz on an e-Series).
    pub state_hz: Option<f64>,
    /// Camera frames per second of sim time.
    pub camera_hz: f64,
    /// What every trajectory is held to before it runs.
    pub envelope: SafetyEnvelope,
}

impl Default for Ros2Options {
    fn default() -> Self {
        Ros2Options {
            participant: ParticipantConfig::default(),
            topics: TopicsConfig::default(),
            depth: DepthEncoding::default(),
            state_hz: None,
            camera_hz: 5.0,
            envelope: SafetyEnvelope::default(),
        }
    }
}

/// The node, running until dropped.
#[derive(Debug)]
pub struct Ros2Server {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    log: Log,
}

type Log = Arc<Mutex<Vec<String>>>;

fn note(log: &Log, line: String) {
    log.lock()
        .unwrap_or_else(PoisonError::into_inner)
        .push(line);
}

fn participant(p: &Mutex<Participant>) -> std::sync::MutexGuard<'_, Participant> {
    p.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The joints, transforms and clock, and the commands: a thread of their own, so that a
/// frame being rendered never holds them back.
struct StateLoop {
    twin: Arc<TwinServer>,
    participant: Arc<Mutex<Participant>>,
    broadcaster: Broadcaster,
    options: Ros2Options,
    controller: ControllerModel,
    log: Log,
    action: TrajectoryActionServer,
    /// The action's goal the arm is running, and when it last had feedback.
    running: Option<(GoalId, RunningGoal, f64)>,
}

/// Feedback on a running goal this often, sim seconds.
const FEEDBACK_PERIOD_S: f64 = 0.05;

/// The camera: renders a frame when one is due and publishes it.
struct CameraLoop {
    twin: Arc<TwinServer>,
    participant: Arc<Mutex<Participant>>,
    broadcaster: Broadcaster,
    camera: XtionSim,
    period_s: f64,
    log: Log,
}

impl Ros2Server {
    /// Joins the domain and starts publishing `twin`'s world.
    pub fn start(
        twin: Arc<TwinServer>,
        controller: ControllerModel,
        options: Ros2Options,
    ) -> Result<Ros2Server, BridgeError> {
        let world = twin.world();
        let topics = Topics::new(&options.topics);
        let broadcaster = {
            let w = lock(&world);
            Broadcaster::new(
                &w,
                topics.clone(),
                camera_frames(&options.topics.camera),
                options.depth,
            )?
        };
        let mut node = Participant::new(&options.participant, topics.clone())?;
        let action = TrajectoryActionServer::new(&mut node, &topics.follow_joint_trajectory)?;
        {
            let w = lock(&world);
            broadcaster.statics(&mut node, &w, Time::default())?;
        }
        let camera = XtionSim::new(world)?;
        let participant = Arc::new(Mutex::new(node));
        let log = Log::default();
        let stop = Arc::new(AtomicBool::new(false));
        let mut camera_loop = CameraLoop {
            twin: twin.clone(),
            participant: participant.clone(),
            broadcaster: broadcaster.clone(),
            camera,
            period_s: 1.0 / options.camera_hz,
            log: log.clone(),
        };
        let mut state_loop = StateLoop {
            twin,
            participant,
            broadcaster,
            options,
            controller,
            log: log.clone(),
            action,
            running: None,
        };
        let threads = vec![
            {
                let stop = stop.clone();
                std::thread::spawn(move || state_loop.run(&stop))
            },
            {
                let stop = stop.clone();
                std::thread::spawn(move || camera_loop.run(&stop))
            },
        ];
        Ok(Ros2Server { stop, threads, log })
    }

    /// What the node did that a user should see (trajectories run or refused, errors).
    pub fn log(&self) -> Vec<String> {
        self.log
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }
}

impl Drop for Ros2Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

/// Notes the first of a run of failures, and nothing until one succeeds again.
#[derive(Default)]
struct Failing(bool);

impl Failing {
    fn after(&mut self, log: &Log, what: &str, result: Result<(), BridgeError>) {
        match result {
            Err(e) if !self.0 => {
                self.0 = true;
                note(log, format!("cannot publish {what}: {e}"));
            }
            Ok(()) => self.0 = false,
            Err(_) => {}
        }
    }
}

impl CameraLoop {
    fn run(&mut self, stop: &AtomicBool) {
        let mut next_frame = 0.0;
        let mut failing = Failing::default();
        while !stop.load(Ordering::Relaxed) {
            let now = self.twin.controller_time_s();
            if now < next_frame {
                std::thread::sleep(Duration::from_millis(2));
                continue;
            }
            next_frame = (next_frame + self.period_s).max(now);
            let started = std::time::Instant::now();
            match self.camera.capture() {
                Ok(frame) => {
                    let stamp = Time::from_secs(frame.timestamp_secs);
                    let messages = self.broadcaster.frame_messages(&frame);
                    let result = self.broadcaster.publish_frame(
                        &mut *participant(&self.participant),
                        messages,
                        stamp,
                    );
                    failing.after(&self.log, "a camera frame", result);
                }
                Err(e) => note(&self.log, format!("camera: no frame: {e}")),
            }
            // Asked for more frames than the machine renders, the camera would take every
            // core and starve DDS's own threads (discovery included) and the state: behind,
            // it waits as long as the frame took, half the time at most.
            if self.twin.controller_time_s() >= next_frame {
                std::thread::sleep(started.elapsed());
            }
        }
    }
}

impl StateLoop {
    fn run(&mut self, stop: &AtomicBool) {
        let period = 1.0
            / self
                .options
                .state_hz
                .unwrap_or(1.0 / self.controller.control_period_s());
        let mut next_state = 0.0;
        let (mut failing, mut action_failing) = (Failing::default(), Failing::default());
        while !stop.load(Ordering::Relaxed) {
            let now = self.twin.controller_time_s();
            if now >= next_state {
                let world = self.twin.world();
                let w = lock(&world);
                let result = self.broadcaster.state(
                    &mut *participant(&self.participant),
                    &w,
                    Time::from_secs(w.time_s()),
                );
                drop(w);
                failing.after(&self.log, "the state", result);
                // Behind (a slow machine, a fast twin): the latest state, not a backlog.
                next_state = (next_state + period).max(now);
            }
            self.take_commands();
            let served = self.serve_action(now).map_err(BridgeError::from);
            action_failing.after(&self.log, "the trajectory action", served);
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// The arm's joints and the path planning's inputs, now.
    fn arm_now(&self) -> ([f64; 6], [f64; 6], nalgebra::Isometry3<f64>, f64) {
        let world = self.twin.world();
        let w = lock(&world);
        (
            w.joint_positions(),
            w.joint_velocities(),
            twinpick_sim::backend::tool0_from_tcp(&w),
            w.dt(),
        )
    }

    fn serve_action(&mut self, now: f64) -> Result<(), twinpick_ros2::Ros2Error> {
        let stamp = Time::from_secs(now);
        for request in self.action.poll(stamp)? {
            match request {
                ActionRequest::Goal { id, goal } => self.start_goal(id, &goal, now)?,
                ActionRequest::Cancel { ids } => {
                    if let Some((running, ..)) = &self.running
                        && ids.contains(running)
                    {
                        self.twin.hold_arm();
                        self.running = None;
                    }
                    for id in ids {
                        note(
                            &self.log,
                            format!("trajectory goal {id:?}: canceled, the arm stopped"),
                        );
                        self.action.finish(
                            id,
                            GoalEnd::Canceled,
                            Code {
                                error_code: Code::SUCCESSFUL,
                                error_string: "canceled".into(),
                            },
                        )?;
                    }
                }
            }
        }
        let Some((id, goal, last_feedback)) = self.running.take() else {
            return Ok(());
        };
        let (q, qd, ..) = self.arm_now();
        let stopped = lock(&self.twin.world())
            .protective_stop()
            .map(str::to_string);
        let verdict = match stopped {
            Some(cause) => Verdict::Abort(Code {
                error_code: Code::PATH_TOLERANCE_VIOLATED,
                error_string: format!("protective stop: {cause}"),
            }),
            None => goal.watch(q, now),
        };
        match verdict {
            Verdict::Running => {
                let mut last = last_feedback;
                if now - last_feedback >= FEEDBACK_PERIOD_S {
                    self.action.feedback(id, goal.feedback(q, qd, now))?;
                    last = now;
                }
                self.running = Some((id, goal, last));
            }
            Verdict::Done(result) => {
                note(&self.log, format!("trajectory goal {id:?}: succeeded"));
                self.action.finish(id, GoalEnd::Succeeded, result)?;
            }
            Verdict::Abort(result) => {
                self.twin.hold_arm();
                note(
                    &self.log,
                    format!(
                        "trajectory goal {id:?}: aborted (error code {}): {}",
                        result.error_code, result.error_string
                    ),
                );
                self.action.finish(id, GoalEnd::Aborted, result)?;
            }
        }
        Ok(())
    }

    /// A new goal preempts the one running, as the trajectory controller's do; one that
    /// cannot run is accepted and aborted at once, so that its result carries the code and
    /// the reason.
    fn start_goal(
        &mut self,
        id: GoalId,
        goal: &FollowJointTrajectoryGoal,
        now: f64,
    ) -> Result<(), twinpick_ros2::Ros2Error> {
        let stamp = Time::from_secs(now);
        self.preempt("preempted by a newer goal")?;
        let (q, _, tool0_from_tcp, period) = self.arm_now();
        let planned = RunningGoal::plan(
            goal,
            q,
            &self.controller.motion_model(),
            &self.options.envelope,
            &tool0_from_tcp,
            period,
            now,
        )
        .and_then(|running| {
            self.twin
                .follow_path(ArmPath::Samples(running.samples.clone()))
                .map(|()| running)
                .map_err(|why| Code {
                    error_code: Code::INVALID_GOAL,
                    error_string: why,
                })
        });
        self.action.accept(id, stamp)?;
        match planned {
            Ok(running) => {
                note(
                    &self.log,
                    format!(
                        "trajectory goal {id:?}: {} points, {:.2} s: running",
                        goal.trajectory.points.len(),
                        running.duration_s()
                    ),
                );
                self.running = Some((id, running, now));
            }
            Err(result) => {
                note(
                    &self.log,
                    format!(
                        "trajectory goal {id:?}: refused (error code {}): {}",
                        result.error_code, result.error_string
                    ),
                );
                self.action.finish(id, GoalEnd::Aborted, result)?;
            }
        }
        Ok(())
    }

    fn take_commands(&mut self) {
        let (trajectories, gripper) = {
            let p = participant(&self.participant);
            (p.take_trajectories(), p.take_gripper_commands())
        };
        for message in trajectories {
            let line = match message {
                Err(e) => format!("trajectory refused: {e}"),
                Ok(trajectory) => self.run_trajectory(&trajectory),
            };
            note(&self.log, line);
        }
        for command in gripper {
            match command {
                Ok(close) => {
                    self.twin.set_gripper_closed(close);
                    note(
                        &self.log,
                        format!("gripper: {}", if close { "close" } else { "open" }),
                    );
                }
                Err(e) => note(&self.log, format!("gripper command refused: {e}")),
            }
        }
    }

    /// Ends the running goal, if one runs, because something else now drives the arm.
    fn preempt(&mut self, why: &str) -> Result<(), twinpick_ros2::Ros2Error> {
        match self.running.take() {
            Some((old, ..)) => self.action.finish(
                old,
                GoalEnd::Aborted,
                Code {
                    error_code: Code::INVALID_GOAL,
                    error_string: why.into(),
                },
            ),
            None => Ok(()),
        }
    }

    /// A trajectory from the topic: it replaces whatever the arm follows, a goal of the
    /// action's included, which then ends preempted.
    fn run_trajectory(&mut self, trajectory: &twinpick_ros2::msg::JointTrajectory) -> String {
        let (q_now, _, tool0_from_tcp, period) = self.arm_now();
        let samples = match trajectory_path(
            trajectory,
            q_now,
            &self.controller.motion_model(),
            &self.options.envelope,
            &tool0_from_tcp,
            period,
        ) {
            Err(e) => return format!("trajectory refused (error code {}): {e}", e.code()),
            Ok(samples) => samples,
        };
        let duration = samples.last().map_or(0.0, |s| s.0);
        if let Err(why) = self.twin.follow_path(ArmPath::Samples(samples)) {
            return format!("trajectory refused: {why}");
        }
        let running = format!(
            "trajectory of {} points, {duration:.2} s: running",
            trajectory.points.len()
        );
        match self.preempt("preempted by a trajectory on the topic") {
            Ok(()) => running,
            Err(e) => format!("{running}; the goal it preempted was not told: {e}"),
        }
    }
}
