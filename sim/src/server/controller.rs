//! The twin's UR controller: runs the programs clients send (one at a time, a new one
//! replacing the running one, as on a real controller) over the simulated arm and gripper,
//! keeps the robot and safety modes, and steps the world in step with the wall clock (times a
//! speed factor). What it shows the interfaces is a [`Snapshot`] taken after every step.

use super::registers::Registers;
use super::script_host::{ScriptHost, Wait};
use crate::world::{ArmPath, GripperCommand, SharedWorld, World, lock};
use nalgebra::Isometry3;
use std::collections::{HashSet, VecDeque};
use std::f64::consts::FRAC_PI_2;
use std::sync::mpsc::Sender;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use twinpick_robot::blend::{blend_joint, blend_linear};
use twinpick_robot::cartesian::LinearMove;
use twinpick_robot::controller_model::ControllerModel;
use twinpick_robot::dashboard::{ProgramState, Refusal, RobotMode, SafetyMode, ServerState};
use twinpick_robot::motion::plan_movej;
use twinpick_robot::planner::MotionModel;
use twinpick_robot::robot_state::RobotState;
use twinpick_robot::rtde::Value;
use twinpick_robot::script::ast::ProgramKind;
use twinpick_robot::script::{Ended, Machine};
use twinpick_robot::secondary::Message;
use twinpick_robot::ur::{forward, inverse_nearest};
use twinpick_robot::ur_client::GripperIo;
use twinpick_robot::ur_client::arm::{pose_of, pose_vector};
use twinpick_robot::urscript::{Instruction, Target};

/// RTDE's `runtime_state` values.
pub const STOPPED: u32 = 1;
pub const PLAYING: u32 = 2;
pub const PAUSED: u32 = 4;

/// The client a program played from the dashboard is logged as: no connection.
const DASHBOARD_CLIENT: u64 = u64::MAX;
/// The largest program file `load` reads.
const MAX_PROGRAM_BYTES: u64 = 1 << 20;

// When a move has arrived and when the fingers have stopped: as the in-process arm and
// gripper have it.
use crate::backend::{
    HOLDING_MARGIN_RAD, STALL_RAD_PER_S, STALL_S, finger_length_m, tool0_from_tcp,
};
/// Where the configurable and the tool outputs start in `actual_digital_output_bits`.
const CONFIGURABLE_OUTPUT_BIT: u32 = 8;
pub(super) const TOOL_OUTPUT_BIT: u32 = 16;
/// The primary and secondary interfaces' state packages: every 100 ms of the controller's
/// time.
const STATE_PERIOD_S: f64 = 0.1;
/// `movej`'s and `movel`'s speeds and accelerations when a program gives none (the script
/// manual's defaults): rad/s, rad/s², m/s, m/s².
pub(super) const MOVEJ_DEFAULT_V: f64 = 1.05;
pub(super) const MOVEJ_DEFAULT_A: f64 = 1.4;
pub(super) const MOVEL_DEFAULT_V: f64 = 0.25;
pub(super) const MOVEL_DEFAULT_A: f64 = 1.2;
/// How many steps of joint positions `get_actual_joint_positions_history` reaches back: two
/// seconds of an e-Series' 2 ms periods.
const JOINT_HISTORY_STEPS: usize = 1000;
/// `(t, q)` waypoints of a move, from its start.
type JointSamples = Vec<(f64, [f64; 6])>;

/// The slowest a line is scaled to before it is refused, and how finely the scaling is found.
const MIN_SPEED_SCALING: f64 = 0.02;
const SCALING_SEARCH_STEPS: usize = 12;
/// How far outside its radius a move may be when the next one comes and still blend: the
/// part of a control period the tool travels while the program reaches the next move.
const BLEND_SLACK_M: f64 = 0.002;
/// How long powering on and releasing the brakes take, sim seconds.
const POWER_STEP_S: f64 = 0.3;

/// What the interfaces read: the controller as of its last step.
/// Why the twin's controller will not make a move its program asks for; the words are the
/// runtime exception's text.
#[derive(Debug, thiserror::Error)]
pub(super) enum MoveRefused {
    #[error("no joint solution for {pose:?}: {source}")]
    NoSolution {
        pose: [f64; 6],
        source: Box<twinpick_robot::Error>,
    },
    #[error("joint {joint} target {value:.4} rad outside its limits [{lo:.4}, {hi:.4}]")]
    OutsideLimits {
        joint: usize,
        value: f64,
        lo: f64,
        hi: f64,
    },
    #[error(transparent)]
    Planning(#[from] twinpick_robot::Error),
    /// An instruction given to the planner that is not a motion (a bug in the caller).
    #[error("{0} is not a move")]
    NotAMove(String),
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot {
    pub time_s: f64,
    pub q: [f64; 6],
    pub qd: [f64; 6],
    pub target_q: [f64; 6],
    pub tcp: [f64; 6],
    pub robot_mode: RobotMode,
    pub safety_mode: SafetyMode,
    pub runtime_state: u32,
    pub digital_inputs: u64,
    pub digital_outputs: u64,
    pub analog_outputs: [f64; 2],
    /// The speed slider: the fraction of their planned speed moves run at.
    pub speed_slider: f64,
    /// The fraction of its asked speed the current move runs at, below 1 where a joint could
    /// not keep up with it (RTDE's `speed_scaling`).
    pub speed_scaling: f64,
    pub registers: Registers,
}

/// A move given a blend radius: the next move blends out of it while the tool is within the
/// radius of its target and on its way there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Corner {
    /// `tool0` at the move's target.
    pub tool0: Isometry3<f64>,
    pub joints: [f64; 6],
    pub radius_m: f64,
}

/// What an RTDE watchdog does when its input goes without an update for longer than its
/// period (`rtde_set_watchdog`'s `action`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum WatchdogAction {
    Ignore,
    Pause,
    /// A protective stop, as a controller stops the arm for it.
    Stop,
}

/// A watchdog a program set on one RTDE input: it holds for the program's life.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Watchdog {
    pub variable: String,
    /// The longest the input may go without an update, controller seconds.
    pub period_s: f64,
    pub action: WatchdogAction,
    pub last_update_s: f64,
}

/// A program the controller runs, and the connection that sent it (for the log).
struct Running {
    machine: Machine<Wait>,
    client: u64,
}

/// The controller's own state, behind the server's one lock.
pub struct Controller {
    world: SharedWorld,
    pub(super) model: MotionModel,
    /// The controller the twin stands for: its control period, its versions.
    pub(super) controller_model: ControllerModel,
    pub(super) tool0_from_tcp: Isometry3<f64>,
    finger_length_m: f64,
    io: GripperIo,
    robot_mode: RobotMode,
    /// A mode reached later: powering on, releasing the brakes.
    pending_mode: Option<(RobotMode, f64)>,
    safety_mode: SafetyMode,
    program: Option<Running>,
    /// The main program is paused: its threads wait and the arm holds on its path.
    paused: bool,
    /// The program the dashboard loaded, with the path it was given.
    loaded: Option<(String, twinpick_robot::script::Program)>,
    /// Where `load` finds programs; none: it finds none.
    pub(super) programs_dir: Option<std::path::PathBuf>,
    /// The last move, when it was given a blend radius.
    pub(super) corner: Option<Corner>,
    /// The running program's RTDE watchdogs.
    pub(super) watchdogs: Vec<Watchdog>,
    /// The payload programs set: mass (kg), centre of gravity (m), inertia (kg m²: xx, yy,
    /// zz, xy, xz, yz).
    pub(super) payload: (f64, [f64; 3], [f64; 6]),
    /// The joints at each of the last steps, newest last, for
    /// `get_actual_joint_positions_history`.
    pub(super) joint_history: VecDeque<[f64; 6]>,
    /// `sec` programs, running beside the main one.
    secondary_programs: Vec<Running>,
    pub(super) digital_outputs: u64,
    pub(super) analog_outputs: [f64; 2],
    speed_slider: f64,
    /// The current move's speed scaling.
    pub(super) speed_scaling: f64,
    pub(super) registers: Registers,
    gripper_slow_steps: usize,
    snapshot: Snapshot,
    /// The secondary clients' outboxes, by connection.
    secondary: Vec<(u64, Sender<Vec<u8>>)>,
    /// Every `textmsg` and runtime error, for the server's log.
    pub log: Vec<String>,
    /// The last scripts clients sent, oldest first, with what became of each.
    pub received: VecDeque<ReceivedScript>,
    /// Connections a network fault cut and whose threads have not yet ended: a program their
    /// threads still read was sent after the cut and never reaches the controller.
    cut: HashSet<u64>,
}

/// How many received scripts the controller remembers.
pub const RECEIVED_KEPT: usize = 32;

/// A script a client sent, as the controller took it.
#[derive(Debug, Clone, PartialEq)]
pub struct ReceivedScript {
    pub client: u64,
    /// Its first line (`def name():`, or the bare statement).
    pub first_line: String,
    pub text: String,
    pub verdict: Verdict,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Read, checked and started.
    Running,
    /// Not URScript, or calling what is not defined: refused as a controller refuses it.
    Invalid { line: usize, reason: String },
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("robot_mode", &self.robot_mode)
            .field("safety_mode", &self.safety_mode)
            .field("snapshot", &self.snapshot)
            .finish_non_exhaustive()
    }
}

impl Controller {
    pub fn new(
        world: SharedWorld,
        io: GripperIo,
        powered_on: bool,
        controller_model: ControllerModel,
    ) -> Controller {
        let (tool0_from_tcp, finger_length_m) = {
            let w = lock(&world);
            (tool0_from_tcp(&w), finger_length_m(&w))
        };
        let robot_mode = if powered_on {
            RobotMode::Running
        } else {
            RobotMode::PowerOff
        };
        let mut c = Controller {
            world,
            model: controller_model.motion_model(),
            controller_model,
            tool0_from_tcp,
            finger_length_m,
            io,
            robot_mode,
            pending_mode: None,
            safety_mode: SafetyMode::Normal,
            program: None,
            paused: false,
            loaded: None,
            programs_dir: None,
            corner: None,
            watchdogs: Vec::new(),
            payload: (0.0, [0.0; 3], [0.0; 6]),
            joint_history: VecDeque::with_capacity(JOINT_HISTORY_STEPS),
            secondary_programs: Vec::new(),
            digital_outputs: 0,
            analog_outputs: [0.0; 2],
            speed_slider: 1.0,
            speed_scaling: 1.0,
            registers: Registers::default(),
            gripper_slow_steps: 0,
            snapshot: Snapshot {
                time_s: 0.0,
                q: [0.0; 6],
                qd: [0.0; 6],
                target_q: [0.0; 6],
                tcp: [0.0; 6],
                robot_mode,
                safety_mode: SafetyMode::Normal,
                runtime_state: STOPPED,
                digital_inputs: 0,
                digital_outputs: 0,
                analog_outputs: [0.0; 2],
                speed_slider: 1.0,
                speed_scaling: 1.0,
                registers: Registers::default(),
            },
            secondary: Vec::new(),
            log: Vec::new(),
            received: VecDeque::new(),
            cut: HashSet::new(),
        };
        let world = c.world.clone();
        c.snapshot = c.take_snapshot(&lock(&world));
        c
    }

    pub fn snapshot(&self) -> Snapshot {
        self.snapshot
    }

    pub fn world(&self) -> &SharedWorld {
        &self.world
    }

    /// Runs `program` from the start: a `def` program or bare statements replace whatever
    /// was running, a `sec` program runs beside it.
    pub fn submit(&mut self, program: twinpick_robot::script::Program, client: u64) {
        let world = self.world.clone();
        let mut w = lock(&world);
        if program.kind == ProgramKind::Sec {
            self.secondary_programs.push(Running {
                machine: Machine::start(program),
                client,
            });
            return;
        }
        self.end_program(&mut w);
        self.program = Some(Running {
            machine: Machine::start(program),
            client,
        });
        self.snapshot = self.take_snapshot(&w);
    }

    /// Stops the main program's threads and holds the arm where it is.
    fn end_program(&mut self, w: &mut World) {
        self.corner = None;
        // A controller removes every watchdog when a program stops.
        self.watchdogs.clear();
        if self.paused {
            self.set_paused(w, false);
        }
        if let Some(mut running) = self.program.take() {
            let mut host = ScriptHost {
                controller: self,
                world: w,
                secondary: false,
            };
            running.machine.stop_all(&mut host);
            w.hold();
        }
    }

    /// Stops the running program and holds the arm (the dashboard's `stop`, a client gone).
    pub fn stop_program(&mut self) {
        let world = self.world.clone();
        let mut w = lock(&world);
        self.end_program(&mut w);
    }

    /// A connection closed. A program it sent runs on, as on a controller, which runs what it
    /// was given whoever is still connected (a client that must stop the arm when it goes sets
    /// an RTDE watchdog, or stops the program first).
    pub fn client_gone(&mut self, client: u64) {
        self.secondary.retain(|(id, _)| *id != client);
        if self.program.as_ref().is_some_and(|p| p.client == client) {
            self.log.push(format!(
                "connection {client} closed; the program it sent runs on"
            ));
        }
    }

    /// A network fault cuts `client`'s connection at this instant: whatever its thread reads
    /// from now on was sent too late to arrive.
    pub fn cut(&mut self, client: u64) {
        self.cut.insert(client);
        self.client_gone(client);
    }

    /// Whether `client`'s connection was cut (until its thread has ended).
    pub fn was_cut(&self, client: u64) -> bool {
        self.cut.contains(&client)
    }

    /// The thread serving `client` has ended.
    pub fn connection_ended(&mut self, client: u64) {
        self.cut.remove(&client);
    }

    /// Remembers a script a client sent and what became of it, and logs a refusal.
    pub fn received(&mut self, script: ReceivedScript) {
        match &script.verdict {
            Verdict::Running => {}
            Verdict::Invalid { line, reason } => {
                self.log.push(format!(
                    "script refused ({}), line {line}: {reason}",
                    script.first_line
                ));
            }
        }
        if self.received.len() == RECEIVED_KEPT {
            self.received.pop_front();
        }
        self.received.push_back(script);
    }

    pub fn add_secondary_client(&mut self, client: u64, outbox: Sender<Vec<u8>>) {
        self.secondary.push((client, outbox));
    }

    /// Sends `message` to every secondary client.
    pub fn broadcast(&mut self, message: &Message) {
        let bytes = message.encode((self.snapshot.time_s * 1e6) as u64);
        self.secondary
            .retain(|(_, tx)| tx.send(bytes.clone()).is_ok());
    }

    pub fn robot_mode(&self) -> RobotMode {
        self.robot_mode
    }

    pub fn safety_mode(&self) -> SafetyMode {
        self.safety_mode
    }

    pub fn power_on(&mut self) {
        if self.robot_mode == RobotMode::PowerOff {
            self.robot_mode = RobotMode::PowerOn;
            self.pending_mode = Some((RobotMode::Idle, self.snapshot.time_s + POWER_STEP_S));
        }
    }

    pub fn power_off(&mut self) {
        self.stop_program();
        self.robot_mode = RobotMode::PowerOff;
        self.pending_mode = None;
    }

    pub fn release_brakes(&mut self) {
        if self.robot_mode == RobotMode::Idle {
            self.pending_mode = Some((RobotMode::Running, self.snapshot.time_s + POWER_STEP_S));
        }
    }

    /// `unlock protective stop`: true when there was one to unlock.
    pub fn unlock_protective_stop(&mut self) -> bool {
        if self.safety_mode != SafetyMode::ProtectiveStop {
            return false;
        }
        lock(&self.world).unlock_protective_stop();
        self.safety_mode = SafetyMode::Normal;
        self.broadcast(&Message::SafetyMode {
            code: 0,
            argument: 0,
            mode: SafetyMode::Normal.code() as u8,
        });
        true
    }

    /// The dashboard's `load`: a URScript file from the programs folder, read and checked
    /// as a program sent over the network is. The controller's own folder prefix
    /// (`/programs/`) is taken off, and a `.urp` name finds the `.script` of the same name.
    pub fn load(&mut self, path: &str) -> Result<(), Refusal> {
        let dir = self.programs_dir.clone().ok_or(Refusal::NotFound)?;
        let relative = path
            .strip_prefix("/programs/")
            .unwrap_or(path)
            .trim_start_matches('/');
        let relative = std::path::Path::new(relative);
        // Nothing outside the folder: the twin serves whoever can reach it.
        if relative
            .components()
            .any(|c| !matches!(c, std::path::Component::Normal(_)))
        {
            return Err(Refusal::NotFound);
        }
        let mut candidates = vec![dir.join(relative)];
        if relative.extension().is_some_and(|e| e == "urp") {
            candidates.push(dir.join(relative.with_extension("script")));
        }
        let file = candidates
            .iter()
            .find(|f| f.is_file())
            .ok_or(Refusal::NotFound)?;
        let too_big = std::fs::metadata(file).map_or(true, |m| m.len() > MAX_PROGRAM_BYTES);
        let text = if too_big {
            None
        } else {
            std::fs::read_to_string(file).ok()
        };
        let Some(text) = text else {
            self.log.push(format!(
                "load {path}: {} is not a text file of at most {MAX_PROGRAM_BYTES} bytes",
                file.display()
            ));
            return Err(Refusal::Unreadable);
        };
        match twinpick_robot::script::read_for(&text, self.controller_model) {
            Ok(program) => {
                self.loaded = Some((path.to_string(), program));
                Ok(())
            }
            Err(e) => {
                self.log.push(format!(
                    "load {path}: {}, line {}: {}",
                    file.display(),
                    e.line,
                    e.reason
                ));
                Err(Refusal::Unreadable)
            }
        }
    }

    /// The dashboard's `play`: resumes a paused program, or runs the loaded one.
    pub fn play(&mut self) -> Result<(), Refusal> {
        if self.robot_mode != RobotMode::Running
            || !matches!(self.safety_mode, SafetyMode::Normal | SafetyMode::Reduced)
        {
            return Err(Refusal::CannotExecute);
        }
        if self.paused {
            let world = self.world.clone();
            self.set_paused(&mut lock(&world), false);
            return Ok(());
        }
        if self.program.is_some() {
            return Ok(());
        }
        let (_, program) = self.loaded.clone().ok_or(Refusal::CannotExecute)?;
        self.submit(program, DASHBOARD_CLIENT);
        Ok(())
    }

    /// The dashboard's `pause`: the main program's threads wait where they are and the arm
    /// slows to a stop on its path (ramped, as the speed slider at 0), to go on along it when
    /// played again.
    pub fn pause(&mut self) -> Result<(), Refusal> {
        if self.program.is_none() || self.paused {
            return Err(Refusal::CannotExecute);
        }
        let world = self.world.clone();
        self.set_paused(&mut lock(&world), true);
        Ok(())
    }

    /// Pauses or resumes the main program: paused, the arm ramps to a stop on its path; played
    /// again, it goes on at the speed slider's fraction.
    fn set_paused(&mut self, w: &mut World, paused: bool) {
        self.paused = paused;
        w.set_speed_fraction(self.path_speed_fraction());
    }

    /// The fraction of their planned speed moves run at: the slider's, or none while paused.
    fn path_speed_fraction(&self) -> f64 {
        if self.paused { 0.0 } else { self.speed_slider }
    }

    /// What the dashboard says of the controller.
    pub fn dashboard_state(&self, serial_number: &str) -> ServerState {
        ServerState {
            robot: self.robot_mode,
            safety: self.safety_mode,
            program: match (&self.program, self.paused) {
                (None, _) => ProgramState::Stopped,
                (Some(_), false) => ProgramState::Playing,
                (Some(_), true) => ProgramState::Paused,
            },
            loaded: self.loaded.as_ref().map(|(path, _)| path.clone()),
            serial_number: serial_number.to_string(),
            robot_model: self.controller_model.robot_model().into(),
            polyscope_version: self.controller_model.polyscope_version().into(),
            safety_status: self
                .controller_model
                .is_e_series()
                .then(|| self.safety_mode.name().to_string()),
        }
    }

    /// Ends the running program with an error every secondary client is told of; `w` is the
    /// world, already locked by the caller.
    fn runtime_error(&mut self, w: &mut World, name: &str, line: usize, text: String) {
        self.end_program(w);
        self.report_runtime_error(name, line, text);
    }

    /// Logs a program's runtime error and tells every secondary client of it.
    fn report_runtime_error(&mut self, name: &str, line: usize, text: String) {
        self.log
            .push(format!("runtime error in {name}, line {line}: {text}"));
        self.broadcast(&Message::RuntimeException {
            line: line as i32,
            column: 0,
            text,
        });
    }

    /// Where the TCP is with `tool0` at `tool0`.
    pub(super) fn tcp_of(&self, tool0: &Isometry3<f64>) -> nalgebra::Vector3<f64> {
        (tool0 * self.tool0_from_tcp).translation.vector
    }

    /// The corner a move starting now blends out of: the last move's, if it had a radius and
    /// the arm is still on its way within it.
    pub(super) fn blend_corner(&mut self, w: &World) -> Option<Corner> {
        let corner = self.corner.take()?;
        let here = forward(&self.model.params, &w.joint_positions());
        let distance = (self.tcp_of(&here) - self.tcp_of(&corner.tool0)).norm();
        (w.path_remaining_s() > 0.0 && distance <= corner.radius_m + BLEND_SLACK_M)
            .then_some(corner)
    }

    /// Plans one move from where the arm is, blending out of `corner` when given, and the
    /// fraction of its asked speed it runs at.
    pub(super) fn plan(
        &self,
        w: &World,
        instruction: &Instruction,
        corner: Option<&Corner>,
    ) -> Result<(ArmPath, f64), MoveRefused> {
        let start = w.joint_positions();
        let start_velocity = w.joint_velocities();
        let goal_joints = |target: &Target| -> Result<[f64; 6], MoveRefused> {
            match target {
                Target::Joints(q) => Ok(*q),
                Target::Pose(p) => {
                    let tool0 = pose_of(p) * self.tool0_from_tcp.inverse();
                    inverse_nearest(&self.model.params, &self.model.limits, &tool0, &start).map_err(
                        |source| MoveRefused::NoSolution {
                            pose: *p,
                            source: Box::new(source),
                        },
                    )
                }
            }
        };
        let within_limits = |q: &[f64; 6]| -> Result<(), MoveRefused> {
            for (j, &value) in q.iter().enumerate() {
                let (lo, hi) = (self.model.limits.lower[j], self.model.limits.upper[j]);
                if !(lo..=hi).contains(&value) {
                    return Err(MoveRefused::OutsideLimits {
                        joint: j + 1,
                        value,
                        lo,
                        hi,
                    });
                }
            }
            Ok(())
        };
        match instruction {
            Instruction::MoveJ {
                target, a, v, t, ..
            } => {
                let goal = goal_joints(target)?;
                within_limits(&goal)?;
                if let Some(corner) = corner {
                    return Ok((
                        ArmPath::Samples(blend_joint(
                            &self.model.dynamics,
                            start,
                            start_velocity,
                            corner.joints,
                            goal,
                            *a,
                            *v,
                        )?),
                        1.0,
                    ));
                }
                let mut plan = plan_movej(start, goal, *a, *v)?;
                if *t > 0.0 && plan.duration_secs > 0.0 {
                    // A time given overrides a and v: the same profile, stretched to it.
                    let s = plan.duration_secs / t;
                    plan = plan_movej(start, goal, a * s * s, v * s)?;
                }
                Ok((ArmPath::Joint(Box::new(plan)), 1.0))
            }
            Instruction::MoveL { target, a, v, .. } => {
                let goal = match target {
                    Target::Pose(p) => pose_of(p) * self.tool0_from_tcp.inverse(),
                    Target::Joints(q) => forward(&self.model.params, q),
                };
                let motion = LinearMove::at(*v, *a);
                let m = &self.model;
                match corner {
                    Some(corner) => Ok((
                        ArmPath::Samples(blend_linear(
                            &m.params,
                            &m.limits,
                            &m.dynamics,
                            start,
                            start_velocity,
                            &corner.tool0,
                            &goal,
                            &motion,
                        )?),
                        1.0,
                    )),
                    None => {
                        let (samples, scaling) = self.scaled_line(start, &goal, *v, *a)?;
                        Ok((ArmPath::Samples(samples), scaling))
                    }
                }
            }
            other => Err(MoveRefused::NotAMove(format!("{other:?}"))),
        }
    }

    /// A straight line at `v` and `a`, or, where a joint could not keep up with it, the same
    /// line slowed in time as a whole (speed by the scaling, acceleration by its square) to
    /// the fastest a joint can follow, as a controller's speed scaling slows a move; with the
    /// scaling. A line no slowing saves (a singularity on the way) is refused as it is.
    fn scaled_line(
        &self,
        start: [f64; 6],
        goal: &Isometry3<f64>,
        v: f64,
        a: f64,
    ) -> Result<(JointSamples, f64), MoveRefused> {
        let line = |scaling: f64| {
            self.model.straight_line(
                start,
                goal,
                &LinearMove::at(v * scaling, a * scaling * scaling),
            )
        };
        let refused = match line(1.0) {
            Ok(samples) => return Ok((samples, 1.0)),
            Err(e @ twinpick_robot::Error::LimitViolation(_)) => e,
            Err(e) => return Err(e.into()),
        };
        let (mut slow, mut fast) = (MIN_SPEED_SCALING, 1.0);
        let Ok(mut best) = line(slow) else {
            return Err(refused.into());
        };
        for _ in 0..SCALING_SEARCH_STEPS {
            let mid = 0.5 * (slow + fast);
            match line(mid) {
                Ok(samples) => {
                    slow = mid;
                    best = samples;
                }
                Err(_) => fast = mid,
            }
        }
        Ok((best, slow))
    }

    /// Whether a main program runs now.
    pub fn program_running(&self) -> bool {
        self.program.is_some()
    }

    /// The gripper's close output set or cleared.
    pub fn set_gripper_output(&mut self, w: &mut World, closed: bool) {
        let bit = TOOL_OUTPUT_BIT + u32::from(self.io.close_tool_output);
        self.set_output_bit(w, bit, closed);
    }

    /// Sets or clears one of `actual_digital_output_bits` (standard 0-7, configurable 8-15,
    /// tool 16-17); the gripper's close output drives the gripper.
    pub(super) fn set_output_bit(&mut self, w: &mut World, bit: u32, on: bool) {
        if on {
            self.digital_outputs |= 1 << bit;
        } else {
            self.digital_outputs &= !(1 << bit);
        }
        if bit == TOOL_OUTPUT_BIT + u32::from(self.io.close_tool_output) {
            let force_n =
                self.analog_outputs[usize::from(self.io.force_analog_output)] * self.io.max_force_n;
            w.command_gripper(if on {
                GripperCommand::Close {
                    torque_nm: force_n.max(1.0) * self.finger_length_m,
                }
            } else {
                GripperCommand::Open
            });
            self.gripper_slow_steps = 0;
        }
    }

    /// The inputs of one RTDE data package, by field name, as a controller applies them: the
    /// outputs each mask selects, the speed slider when its mask says so, the input registers.
    pub fn apply_rtde_inputs(&mut self, fields: &[(String, Value)]) {
        let get = |name: &str| fields.iter().find(|(n, _)| n == name).map(|(_, v)| v);
        let byte = |name: &str| match get(name) {
            Some(Value::Uint8(b)) => Some(*b),
            _ => None,
        };
        let world = self.world.clone();
        let mut w = lock(&world);
        for (prefix, first_bit) in [
            ("standard", 0),
            ("configurable", CONFIGURABLE_OUTPUT_BIT),
            ("tool", TOOL_OUTPUT_BIT),
        ] {
            let (Some(mask), Some(levels)) = (
                byte(&format!("{prefix}_digital_output_mask")),
                byte(&format!("{prefix}_digital_output")),
            ) else {
                continue;
            };
            let pins = if prefix == "tool" { 2 } else { 8 };
            for pin in (0..pins).filter(|p| mask >> p & 1 == 1) {
                self.set_output_bit(&mut w, first_bit + pin, levels >> pin & 1 == 1);
            }
        }
        if let Some(mask) = byte("standard_analog_output_mask") {
            for pin in 0..2 {
                if mask >> pin & 1 == 1
                    && let Some(Value::Double(f)) = get(&format!("standard_analog_output_{pin}"))
                    && f.is_finite()
                {
                    self.analog_outputs[pin] = f.clamp(0.0, 1.0);
                }
            }
        }
        if let (Some(Value::Uint32(mask)), Some(Value::Double(fraction))) =
            (get("speed_slider_mask"), get("speed_slider_fraction"))
            && mask & 1 == 1
            && fraction.is_finite()
        {
            self.speed_slider = fraction.clamp(0.0, 1.0);
            w.set_speed_fraction(self.path_speed_fraction());
        }
        let now = self.snapshot.time_s;
        for (name, value) in fields {
            self.registers.write_input(name, value);
            for dog in self.watchdogs.iter_mut().filter(|d| &d.variable == name) {
                dog.last_update_s = now;
            }
        }
        self.snapshot = self.take_snapshot(&w);
    }

    /// One physics step with the program advanced before it.
    pub fn tick(&mut self) {
        let world = self.world.clone();
        let mut w = lock(&world);
        if let Some((mode, at)) = self.pending_mode
            && w.time_s() >= at
        {
            self.robot_mode = mode;
            self.pending_mode = None;
        }
        self.check_watchdogs(&mut w);
        if let Some(stop) = w.protective_stop() {
            if self.safety_mode != SafetyMode::ProtectiveStop {
                let stop = stop.to_string();
                self.safety_mode = SafetyMode::ProtectiveStop;
                self.log.push(format!("protective stop: {stop}"));
                // The watchdog's own code on a controller (C207A0); none for the others.
                let code = if stop.contains("RTDE watchdog") {
                    207
                } else {
                    0
                };
                self.broadcast(&Message::SafetyMode {
                    code,
                    argument: 0,
                    mode: SafetyMode::ProtectiveStop.code() as u8,
                });
                if self.program.is_some() {
                    self.end_program(&mut w);
                    self.broadcast(&Message::Text(format!("protective stop: {stop}")));
                }
            }
        } else if self.safety_mode == SafetyMode::ProtectiveStop {
            self.safety_mode = SafetyMode::Normal;
            self.broadcast(&Message::SafetyMode {
                code: 0,
                argument: 0,
                mode: SafetyMode::Normal.code() as u8,
            });
        }
        // The scanner's fields, wired to the safety inputs: reduced mode and safeguard stop,
        // both reset by themselves when the person leaves, under a protective stop's priority.
        let scanner = w.scanner_mode();
        if self.safety_mode != SafetyMode::ProtectiveStop && self.safety_mode != scanner {
            self.safety_mode = scanner;
            self.log.push(format!("safety mode {}", scanner.name()));
            self.broadcast(&Message::SafetyMode {
                code: 0,
                argument: 0,
                mode: scanner.code() as u8,
            });
        }
        let may_run = self.robot_mode == RobotMode::Running
            && matches!(
                self.safety_mode,
                SafetyMode::Normal | SafetyMode::Reduced | SafetyMode::SafeguardStop
            );
        if !may_run && let Some(name) = self.program.as_ref().map(|p| p.machine.name().to_string())
        {
            let text = format!(
                "robot mode {}: the program cannot run",
                self.robot_mode.name()
            );
            self.runtime_error(&mut w, &name, 0, text);
        }
        // The programs' threads run up to what takes time, before the step; a safeguard stop
        // holds them where they are, as it holds the arm on its path.
        if !self.paused
            && self.safety_mode != SafetyMode::SafeguardStop
            && let Some(mut running) = self.program.take()
        {
            {
                let mut host = ScriptHost {
                    controller: self,
                    world: &mut w,
                    secondary: false,
                };
                running.machine.cycle(&mut host);
            }
            match running.machine.ended().cloned() {
                None => self.program = Some(running),
                Some(Ended::Finished) => {
                    self.corner = None;
                    self.watchdogs.clear();
                }
                Some(Ended::Error {
                    thread,
                    line,
                    reason,
                }) => {
                    self.program = Some(running);
                    self.runtime_error(&mut w, &thread, line, reason);
                }
            }
        }
        let mut secondary = std::mem::take(&mut self.secondary_programs);
        for running in &mut secondary {
            let mut host = ScriptHost {
                controller: self,
                world: &mut w,
                secondary: true,
            };
            running.machine.cycle(&mut host);
        }
        for running in secondary {
            match running.machine.ended().cloned() {
                None => self.secondary_programs.push(running),
                Some(Ended::Finished) => {}
                Some(Ended::Error {
                    thread,
                    line,
                    reason,
                }) => {
                    self.report_runtime_error(&thread, line, reason);
                }
            }
        }
        w.step();
        if w.path_remaining_s() <= 0.0 {
            self.speed_scaling = 1.0;
        }
        if self.joint_history.len() == JOINT_HISTORY_STEPS {
            self.joint_history.pop_front();
        }
        self.joint_history.push_back(w.joint_positions());
        let slow = w
            .finger_velocities()
            .iter()
            .all(|v| v.abs() < STALL_RAD_PER_S);
        self.gripper_slow_steps = if slow { self.gripper_slow_steps + 1 } else { 0 };
        let before = self.snapshot.time_s;
        self.snapshot = self.take_snapshot(&w);
        let period = |t: f64| (t / STATE_PERIOD_S).floor();
        if period(self.snapshot.time_s) > period(before) && !self.secondary.is_empty() {
            let package = self.robot_state().encode();
            self.secondary
                .retain(|(_, tx)| tx.send(package.clone()).is_ok());
        }
    }

    /// Acts on every watchdog whose input has gone quiet for longer than its period.
    fn check_watchdogs(&mut self, w: &mut World) {
        let now = w.time_s();
        let tripped: Vec<Watchdog> = self
            .watchdogs
            .iter()
            .filter(|d| now - d.last_update_s > d.period_s)
            .cloned()
            .collect();
        for dog in tripped {
            let cause = format!(
                "RTDE watchdog: no update of {} for {:.3} s (at least every {:.3} s)",
                dog.variable,
                now - dog.last_update_s,
                dog.period_s
            );
            match dog.action {
                WatchdogAction::Ignore => {}
                WatchdogAction::Pause => {
                    if self.program.is_some() && !self.paused {
                        self.log.push(format!("{cause}: program paused"));
                        self.set_paused(w, true);
                    }
                }
                WatchdogAction::Stop => w.trip_protective_stop(&cause),
            }
            for d in self
                .watchdogs
                .iter_mut()
                .filter(|d| d.variable == dog.variable)
            {
                d.last_update_s = now;
            }
        }
    }

    /// The primary and secondary interfaces' state package, from the last snapshot.
    fn robot_state(&self) -> RobotState {
        let s = &self.snapshot;
        let p = &self.model.params;
        let running = s.robot_mode.code() >= 5;
        RobotState {
            timestamp_us: (s.time_s * 1e6) as u64,
            power_on: running,
            emergency_stopped: false,
            protective_stopped: s.safety_mode == SafetyMode::ProtectiveStop,
            program_running: s.runtime_state == PLAYING,
            program_paused: s.runtime_state == PAUSED,
            robot_mode: s.robot_mode.code() as i8,
            target_speed_fraction: s.speed_slider,
            speed_scaling: s.speed_scaling,
            q_actual: s.q,
            q_target: s.target_q,
            qd_actual: s.qd,
            joint_mode: if running { 253 } else { 239 },
            tcp_pose: s.tcp,
            tcp_offset: pose_vector(&self.tool0_from_tcp),
            digital_inputs: s.digital_inputs as u32,
            digital_outputs: s.digital_outputs as u32,
            analog_outputs: s.analog_outputs,
            safety_mode: s.safety_mode.code() as u8,
            dh: [
                [0.0; 6],
                [0.0, p.a2, p.a3, 0.0, 0.0, 0.0],
                [p.d1, 0.0, 0.0, p.d4, p.d5, p.d6],
                [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0],
            ],
            joint_limits: std::array::from_fn(|j| {
                [self.model.limits.lower[j], self.model.limits.upper[j]]
            }),
            joint_motion_limits: std::array::from_fn(|j| {
                [
                    self.model.dynamics.max_velocity[j],
                    self.model.dynamics.max_acceleration[j],
                ]
            }),
            defaults: [
                MOVEJ_DEFAULT_V,
                MOVEJ_DEFAULT_A,
                MOVEL_DEFAULT_V,
                MOVEL_DEFAULT_A,
                LinearMove::default().rotation_radius_m,
            ],
        }
    }

    fn take_snapshot(&self, w: &World) -> Snapshot {
        let q = w.joint_positions();
        let window = (STALL_S / w.dt()).ceil() as usize;
        let settled = self.gripper_slow_steps >= window;
        let holding = matches!(w.gripper_command(), GripperCommand::Close { .. })
            && w.finger_positions()
                .iter()
                .zip(w.finger_limits())
                .any(|(q, (_, closed))| closed - q > HOLDING_MARGIN_RAD);
        let mut inputs = w.digital_inputs();
        if settled {
            inputs |= 1 << self.io.settled_input_bit;
        }
        if holding {
            inputs |= 1 << self.io.holding_input_bit;
        }
        Snapshot {
            time_s: w.time_s(),
            q,
            qd: w.joint_velocities(),
            target_q: w.arm_goal(),
            // The controller reports the TCP from its encoders through its own kinematics.
            tcp: pose_vector(&(forward(&self.model.params, &q) * self.tool0_from_tcp)),
            robot_mode: self.robot_mode,
            safety_mode: self.safety_mode,
            runtime_state: match (&self.program, self.paused) {
                (None, _) => STOPPED,
                (Some(_), false) => PLAYING,
                (Some(_), true) => PAUSED,
            },
            digital_inputs: inputs,
            digital_outputs: self.digital_outputs,
            analog_outputs: self.analog_outputs,
            speed_slider: self.speed_slider,
            // The controller's own scaling, and the scanner's reduced mode or stop on top.
            speed_scaling: self.speed_scaling * w.scanner_speed(),
            registers: self.registers,
        }
    }
}

/// How long the stepping thread lets go of its locks between steps.
const HAND_ON: Duration = Duration::from_micros(20);

/// The controller behind the server's lock, with a signal for every new snapshot.
#[derive(Debug)]
pub struct Shared {
    pub controller: Mutex<Controller>,
    /// The latest snapshot, for the streams to read without the controller's lock.
    pub snapshot: Mutex<Snapshot>,
    pub stepped: Condvar,
    pub stopping: std::sync::atomic::AtomicBool,
    /// Whoever asked for every snapshot (a test comparing what a client read with what the
    /// controller sent at that time, a recorder, a stream that must miss no control period);
    /// a tap whose receiver is gone is dropped.
    pub taps: Mutex<Vec<Tap>>,
    /// RTDE's input fields a connection has set up, by name: one client owns each (a second
    /// is answered `IN_USE`) until its connection closes.
    pub rtde_inputs: Mutex<std::collections::HashMap<String, u64>>,
    /// What `get serial number` answers.
    pub serial_number: String,
    /// The controller the twin stands for.
    pub controller_model: ControllerModel,
}

/// Where every snapshot goes: all of them, or up to a backlog past which a reader that has
/// fallen behind misses what does not fit.
#[derive(Debug)]
pub enum Tap {
    Every(Sender<Snapshot>),
    Buffered(std::sync::mpsc::SyncSender<Snapshot>),
}

impl Shared {
    pub fn controller(&self) -> MutexGuard<'_, Controller> {
        self.controller
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    pub fn snapshot(&self) -> Snapshot {
        *self
            .snapshot
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The first snapshot at or after controller time `t_s`, waiting at most `timeout` of
    /// wall time for the world to get there.
    pub fn wait_for_time(&self, t_s: f64, timeout: Duration) -> Option<Snapshot> {
        let deadline = Instant::now() + timeout;
        let mut s = self
            .snapshot
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        loop {
            if s.time_s >= t_s {
                return Some(*s);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() || self.stopping() {
                return None;
            }
            s = self
                .stepped
                .wait_timeout(s, left)
                .map(|(g, _)| g)
                .unwrap_or_else(|p| p.into_inner().0);
        }
    }

    pub fn stopping(&self) -> bool {
        self.stopping.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// A receiver of every snapshot from now on.
    pub fn tap(&self) -> std::sync::mpsc::Receiver<Snapshot> {
        let (tx, rx) = std::sync::mpsc::channel();
        if let Ok(mut taps) = self.taps.lock() {
            taps.push(Tap::Every(tx));
        }
        rx
    }

    /// A receiver of every snapshot from now on while it keeps within `backlog` of them.
    pub fn tap_buffered(&self, backlog: usize) -> std::sync::mpsc::Receiver<Snapshot> {
        let (tx, rx) = std::sync::mpsc::sync_channel(backlog);
        if let Ok(mut taps) = self.taps.lock() {
            taps.push(Tap::Buffered(tx));
        }
        rx
    }

    fn publish(&self, snapshot: Snapshot) {
        if let Ok(mut s) = self.snapshot.lock() {
            *s = snapshot;
        }
        if let Ok(mut taps) = self.taps.lock()
            && !taps.is_empty()
        {
            taps.retain(|tap| match tap {
                Tap::Every(tx) => tx.send(snapshot).is_ok(),
                Tap::Buffered(tx) => !matches!(
                    tx.try_send(snapshot),
                    Err(std::sync::mpsc::TrySendError::Disconnected(_))
                ),
            });
        }
    }
}

/// Steps the controller until the server stops: `speed` sim seconds per wall second, or as
/// fast as the world steps when `None`.
pub fn run(shared: Arc<Shared>, speed: Option<f64>) {
    let dt = {
        let c = shared.controller();
        let w = lock(c.world());
        w.dt()
    };
    let started = Instant::now();
    let mut stepped = 0u64;
    while !shared.stopping() {
        if let Some(speed) = speed {
            let due = started.elapsed().as_secs_f64() * speed;
            let done = stepped as f64 * dt;
            if done > due {
                std::thread::sleep(Duration::from_secs_f64(((done - due) / speed).min(0.01)));
                continue;
            }
        }
        let snapshot = {
            let mut c = shared.controller();
            c.tick();
            c.snapshot()
        };
        shared.publish(snapshot);
        stepped += 1;
        shared.stepped.notify_all();
        // A lock released and taken straight back is never handed on: the interfaces and the
        // camera waiting on the controller or the world get their turn in this pause.
        std::thread::sleep(HAND_ON);
    }
}
