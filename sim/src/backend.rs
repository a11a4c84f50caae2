//! The robot crate's `Arm` and `Gripper` over the simulated world. A call steps the physics
//! until the motion ends, fails or runs out of (simulated) time, as the controller's `movej`,
//! `movel` and a gripper's close do; the cell cannot tell it from the real robot.

use crate::world::{ArmPath, GripperCommand, SharedWorld, World, lock};
use nalgebra::Isometry3;
use twinpick_robot::cartesian::LinearMove;
use twinpick_robot::path::plan_path;
use twinpick_robot::planner::MotionModel;
use twinpick_robot::ur::forward;
use twinpick_robot::{
    Arm, ArmError, Gripper, GripperError, GripperState, MoveSpeed, PathMove, PathTarget,
    SafetyLatch, SafetyMode, SafetyReading,
};

/// A move has arrived when every joint is this close to its goal and this slow.
pub(crate) const ARRIVED_RAD: f64 = 1e-3;
pub(crate) const ARRIVED_RAD_PER_S: f64 = 0.02;

#[derive(Debug, Clone)]
pub struct SimArm {
    world: SharedWorld,
    pub model: MotionModel,
    /// From the URDF: where the TCP link is relative to `tool0`.
    pub tool0_from_tcp: Isometry3<f64>,
    /// The safety modes the world passed through during moves, for the next reading.
    safety_seen: SafetyLatch,
}

/// The safety mode a controller of the world reports: a protective stop over the scanner's.
fn safety_mode(world: &World) -> SafetyMode {
    if world.protective_stop().is_some() {
        SafetyMode::ProtectiveStop
    } else {
        world.scanner_mode()
    }
}

impl SimArm {
    pub fn new(world: SharedWorld) -> Self {
        let tool0_from_tcp = tool0_from_tcp(&lock(&world));
        SimArm {
            world,
            model: MotionModel::UR10,
            tool0_from_tcp,
            safety_seen: SafetyLatch::default(),
        }
    }

    fn within_limits(&self, goal: &[f64; 6]) -> Result<(), ArmError> {
        for (j, &q) in goal.iter().enumerate() {
            let (lo, hi) = (self.model.limits.lower[j], self.model.limits.upper[j]);
            if !(lo..=hi).contains(&q) {
                return Err(ArmError::LimitViolation(format!(
                    "joint {} goal {q:.4} rad outside [{lo:.4}, {hi:.4}]",
                    j + 1
                )));
            }
        }
        Ok(())
    }

    fn run(&self, world: &mut World, path: ArmPath, timeout_secs: f64) -> Result<(), ArmError> {
        let goal = path.end();
        let mut deadline = world.time_s() + timeout_secs;
        world.follow(path);
        loop {
            if let Some(stop) = world.protective_stop() {
                return Err(ArmError::ProtectiveStop(stop.to_string()));
            }
            if world.path_remaining_s() <= 0.0 {
                let q = world.joint_positions();
                let qd = world.joint_velocities();
                let near = q
                    .iter()
                    .zip(&goal)
                    .all(|(a, b)| (a - b).abs() < ARRIVED_RAD);
                let still = qd.iter().all(|v| v.abs() < ARRIVED_RAD_PER_S);
                if near && still {
                    return Ok(());
                }
            }
            if world.time_s() >= deadline {
                world.hold();
                return Err(ArmError::Timeout { timeout_secs });
            }
            let slowed = world.slowed_s();
            world.step();
            // Time the safety scanner held the arm back is not the move's: a controller's
            // program paused by a safeguard stop does not time out.
            deadline += world.slowed_s() - slowed;
            self.safety_seen.note(safety_mode(world));
        }
    }
}

impl Arm for SimArm {
    fn move_joints(
        &mut self,
        goal: [f64; 6],
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError> {
        speed.check()?;
        self.within_limits(&goal)?;
        let world = self.world.clone();
        let mut w = lock(&world);
        if let Some(stop) = w.protective_stop() {
            return Err(ArmError::ProtectiveStop(stop.to_string()));
        }
        let start = w.joint_positions();
        let traj = self
            .model
            .joint_move(start, goal, speed.scale)
            .map_err(ArmError::from_planning)?;
        self.run(&mut w, ArmPath::Joint(Box::new(traj)), timeout_secs)
    }

    fn move_linear(
        &mut self,
        base_from_tcp: Isometry3<f64>,
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError> {
        speed.check()?;
        let world = self.world.clone();
        let mut w = lock(&world);
        if let Some(stop) = w.protective_stop() {
            return Err(ArmError::ProtectiveStop(stop.to_string()));
        }
        let start = w.joint_positions();
        let goal = base_from_tcp * self.tool0_from_tcp.inverse();
        let motion = LinearMove::at(speed.max_tool_speed_mps, speed.tool_acceleration_mps2);
        let path = self
            .model
            .straight_line(start, &goal, &motion)
            .map_err(ArmError::from_planning)?;
        self.run(&mut w, ArmPath::Samples(path), timeout_secs)
    }

    fn move_path(
        &mut self,
        moves: &[PathMove],
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError> {
        speed.check()?;
        for m in moves {
            if let PathTarget::Joints(goal) = m.target {
                self.within_limits(&goal)?;
            }
        }
        let world = self.world.clone();
        let mut w = lock(&world);
        if let Some(stop) = w.protective_stop() {
            return Err(ArmError::ProtectiveStop(stop.to_string()));
        }
        let path = plan_path(
            &self.model,
            &self.tool0_from_tcp,
            w.joint_positions(),
            &speed.cap_lines(moves),
            speed.scale,
            speed.tool_acceleration_mps2,
        )
        .map_err(ArmError::from_planning)?;
        self.run(&mut w, ArmPath::Samples(path.samples), timeout_secs)
    }

    fn stop(&mut self) -> Result<(), ArmError> {
        lock(&self.world).hold();
        Ok(())
    }

    fn unlock_protective_stop(&mut self) -> Result<(), ArmError> {
        lock(&self.world).unlock_protective_stop();
        Ok(())
    }

    fn joint_positions(&self) -> Result<[f64; 6], ArmError> {
        Ok(lock(&self.world).joint_positions())
    }

    fn digital_input(&mut self, index: u8) -> Result<bool, ArmError> {
        if index > 17 {
            return Err(ArmError::LimitViolation(format!(
                "digital input {index}: a UR has inputs 0 to 17"
            )));
        }
        Ok(lock(&self.world).digital_inputs() >> index & 1 == 1)
    }

    fn safety(&mut self) -> Result<SafetyReading, ArmError> {
        let now = safety_mode(&lock(&self.world));
        Ok(self.safety_seen.take(now))
    }

    fn tcp_pose(&self) -> Result<Isometry3<f64>, ArmError> {
        let q = lock(&self.world).joint_positions();
        // The controller reports the TCP from its encoders through its own kinematics.
        Ok(forward(&self.model.params, &q) * self.tool0_from_tcp)
    }
}

/// From the URDF: where the TCP link is relative to `tool0`, as a controller's TCP setting
/// holds it.
pub fn tool0_from_tcp(w: &World) -> Isometry3<f64> {
    let model = &w.rig().model;
    let (tcp_body, body_from_tcp) = w.rig().tcp;
    match model.link("tool0") {
        Some((body, body_from_tool0)) if body == tcp_body => {
            body_from_tool0.inverse() * body_from_tcp
        }
        _ => Isometry3::translation(0.0, 0.0, 0.16),
    }
}

fn check_force(force_n: f64) -> Result<(), GripperError> {
    if force_n.is_finite() && force_n > 0.0 {
        Ok(())
    } else {
        Err(GripperError::Fault(format!(
            "grip force {force_n} N: expected > 0"
        )))
    }
}

/// Hinge to fingertip, metres: turns a fingertip force into a finger's joint torque.
pub fn finger_length_m(w: &World) -> f64 {
    w.rig()
        .model
        .link("finger_0_tip")
        .map_or(0.1, |(_, body_from_tip)| {
            body_from_tip.translation.vector.norm()
        })
}

/// Fingers slower than this for `STALL_S` have stopped: on an object that may still creep as
/// the contacts settle, or at their limit.
pub(crate) const STALL_RAD_PER_S: f64 = 0.15;
pub(crate) const STALL_S: f64 = 0.1;
/// A finger this far short of fully closed is on an object.
pub(crate) const HOLDING_MARGIN_RAD: f64 = 0.03;

#[derive(Debug, Clone)]
pub struct SimGripper {
    world: SharedWorld,
    /// Hinge to fingertip, metres: turns a fingertip force into a joint torque.
    pub finger_length_m: f64,
}

impl SimGripper {
    pub fn new(world: SharedWorld) -> Self {
        let finger_length_m = finger_length_m(&lock(&world));
        SimGripper {
            world,
            finger_length_m,
        }
    }

    fn state_of(world: &World) -> GripperState {
        match world.gripper_command() {
            GripperCommand::Open => GripperState::Open,
            GripperCommand::Close { .. } => {
                let limits = world.finger_limits();
                let q = world.finger_positions();
                if q.iter()
                    .zip(&limits)
                    .any(|(q, (_, closed))| closed - q > HOLDING_MARGIN_RAD)
                {
                    GripperState::Holding
                } else {
                    GripperState::Closed
                }
            }
        }
    }

    /// Steps until the fingers stop moving, or the deadline.
    fn settle(
        world: &mut World,
        timeout_secs: f64,
        done: impl Fn(&World) -> bool,
    ) -> Result<(), GripperError> {
        let deadline = world.time_s() + timeout_secs;
        let window = (STALL_S / world.dt()).ceil() as usize;
        let mut slow_steps = 0;
        loop {
            world.step();
            let slow = world
                .finger_velocities()
                .iter()
                .all(|v| v.abs() < STALL_RAD_PER_S);
            slow_steps = if slow { slow_steps + 1 } else { 0 };
            if slow_steps >= window || done(world) {
                return Ok(());
            }
            if world.time_s() >= deadline {
                return Err(GripperError::Timeout { timeout_secs });
            }
        }
    }
}

impl Gripper for SimGripper {
    fn open(&mut self, timeout_secs: f64) -> Result<GripperState, GripperError> {
        let mut w = lock(&self.world);
        w.command_gripper(GripperCommand::Open);
        Self::settle(&mut w, timeout_secs, |w| {
            w.finger_positions()
                .iter()
                .zip(w.finger_limits())
                .all(|(q, (open, _))| (q - open).abs() < 0.01)
        })?;
        Ok(GripperState::Open)
    }

    fn start_open(&mut self) -> Result<(), GripperError> {
        lock(&self.world).command_gripper(GripperCommand::Open);
        Ok(())
    }

    fn start_close(&mut self, force_n: f64) -> Result<(), GripperError> {
        check_force(force_n)?;
        lock(&self.world).command_gripper(GripperCommand::Close {
            torque_nm: force_n * self.finger_length_m,
        });
        Ok(())
    }

    fn close(&mut self, force_n: f64, timeout_secs: f64) -> Result<GripperState, GripperError> {
        check_force(force_n)?;
        let mut w = lock(&self.world);
        w.command_gripper(GripperCommand::Close {
            torque_nm: force_n * self.finger_length_m,
        });
        Self::settle(&mut w, timeout_secs, |_| false)?;
        Ok(Self::state_of(&w))
    }

    fn state(&self) -> Result<GripperState, GripperError> {
        Ok(Self::state_of(&lock(&self.world)))
    }
}
