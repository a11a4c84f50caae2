//! `twinpick twin --ros2`: the served twin as a ROS 2 node beside its UR ports. It publishes
//! the clock, the joints, the transforms and the ground truth at the controller's rate of
//! sim time, renders and publishes camera frames at the camera's, and takes joint
//! trajectories and gripper commands, each run through the controller (so a program and a
//! trajectory never drive the arm at once).

use super::{BridgeError, Broadcaster, camera_frames, trajectory_path};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;
use twinpick_frame::Camera;
use twinpick_robot::controller_model::ControllerModel;
use twinpick_robot::safety::SafetyEnvelope;
use twinpick_ros2::camera::DepthEncoding;
use twinpick_ros2::msg::Time;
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
}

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
        let mut node = Participant::new(&options.participant, topics)?;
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
        let mut failing = Failing::default();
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
            std::thread::sleep(Duration::from_millis(1));
        }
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

    fn run_trajectory(&self, trajectory: &twinpick_ros2::msg::JointTrajectory) -> String {
        let (q_now, tool0_from_tcp, period) = {
            let world = self.twin.world();
            let w = lock(&world);
            (
                w.joint_positions(),
                twinpick_sim::backend::tool0_from_tcp(&w),
                w.dt(),
            )
        };
        match trajectory_path(
            trajectory,
            q_now,
            &self.controller.motion_model(),
            &self.options.envelope,
            &tool0_from_tcp,
            period,
        ) {
            Err(e) => format!("trajectory refused (error code {}): {e}", e.code()),
            Ok(samples) => {
                let duration = samples.last().map_or(0.0, |s| s.0);
                match self.twin.follow_path(ArmPath::Samples(samples)) {
                    Ok(()) => format!(
                        "trajectory of {} points, {duration:.2} s: running",
                        trajectory.points.len()
                    ),
                    Err(why) => format!("trajectory refused: {why}"),
                }
            }
        }
    }
}
