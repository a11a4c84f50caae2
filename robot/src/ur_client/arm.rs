//! `Arm` over a UR controller: each move planned and checked here first, against the same
//! safety envelope the twin's plans meet, then sent as a one-move URScript program, and
//! followed on the RTDE stream until the arm is at its target and still, or the controller
//! says why not.

use super::link::{LinkError, PLAYING, RobotState, UrLink};
use crate::arm::{Arm, ArmError, MoveSpeed, PathMove, PathTarget, SafetyLatch, SafetyReading};
use crate::cartesian::LinearMove;
use crate::dashboard::{Command as DashboardCommand, RobotMode, SafetyMode};
use crate::motion::{movej_arguments, plan_movej};
use crate::path::plan_path;
use crate::planner::MotionModel;
use crate::ur::forward;
use crate::urscript::{Instruction, Program, Target};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::sync::Arc;

/// A pose as URScript writes it: position and rotation vector.
pub fn pose_vector(pose: &Isometry3<f64>) -> [f64; 6] {
    let t = pose.translation.vector;
    let r = pose.rotation.scaled_axis();
    [t.x, t.y, t.z, r.x, r.y, r.z]
}

pub fn pose_of(p: &[f64; 6]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(p[3], p[4], p[5])),
    )
}

fn lost(e: LinkError) -> ArmError {
    ArmError::ConnectionLost(e.0)
}

/// A state's modes, refused unless the arm may move.
fn ready(state: &RobotState) -> Result<(), ArmError> {
    match SafetyMode::from_code(state.safety_mode) {
        Some(SafetyMode::Normal | SafetyMode::Reduced) => {}
        Some(SafetyMode::ProtectiveStop) => {
            return Err(ArmError::ProtectiveStop(
                "the controller is in a protective stop".into(),
            ));
        }
        Some(m @ (SafetyMode::RobotEmergencyStop | SafetyMode::SystemEmergencyStop)) => {
            return Err(ArmError::EmergencyStop(format!(
                "safety mode {}: release the emergency stop, then power on",
                m.name()
            )));
        }
        other => {
            return Err(ArmError::NotReady(format!(
                "safety mode {}: expected NORMAL",
                other.map_or_else(|| state.safety_mode.to_string(), |m| m.name().to_string())
            )));
        }
    }
    if RobotMode::from_code(state.robot_mode) != Some(RobotMode::Running) {
        return Err(ArmError::NotReady(format!(
            "robot mode {}: expected RUNNING (power on and release the brakes first)",
            RobotMode::from_code(state.robot_mode)
                .map_or_else(|| state.robot_mode.to_string(), |m| m.name().to_string())
        )));
    }
    Ok(())
}

/// When a move counts as done.
enum Goal {
    Joints([f64; 6]),
    Tcp(Isometry3<f64>),
}

#[derive(Debug, Clone)]
pub struct UrArm {
    link: Arc<UrLink>,
    pub model: MotionModel,
    /// The safety modes the controller passed through during moves, for the next reading.
    safety_seen: SafetyLatch,
}

impl UrArm {
    pub fn new(link: Arc<UrLink>) -> Self {
        UrArm {
            link,
            model: MotionModel::UR10,
            safety_seen: SafetyLatch::default(),
        }
    }

    /// The TCP offset the controller is set up with, from what it reports.
    fn tool0_from_tcp(&self, state: &RobotState) -> Isometry3<f64> {
        forward(&self.model.params, &state.q).inverse() * pose_of(&state.tcp)
    }

    fn check_envelope(&self, state: &RobotState, path: &[(f64, [f64; 6])]) -> Result<(), ArmError> {
        self.link
            .config
            .envelope
            .check(&self.model.params, &self.tool0_from_tcp(state), path)
            .map_err(|e| ArmError::LimitViolation(e.to_string()))
    }

    fn arrived(&self, goal: &Goal, state: &RobotState) -> bool {
        let c = &self.link.config;
        let still = state.qd.iter().all(|v| v.abs() < c.still_rad_per_s);
        let there = match goal {
            Goal::Joints(q) => q
                .iter()
                .zip(&state.q)
                .all(|(a, b)| (a - b).abs() < c.joint_tolerance_rad),
            Goal::Tcp(pose) => {
                let at = pose_of(&state.tcp);
                (at.translation.vector - pose.translation.vector).norm() < c.position_tolerance_m
                    && at.rotation.angle_to(&pose.rotation) < c.rotation_tolerance_rad
            }
        };
        still && there
    }

    /// Brakes, as well as the link still allows.
    fn brake(&self) {
        let program = Program {
            name: Some("twinpick_stop".into()),
            body: vec![(
                2,
                Instruction::StopJ {
                    a: self.link.config.stop_deceleration_rad_s2,
                },
            )],
        };
        let _ = self.link.send_script(&program.to_script());
    }

    /// Sends `instructions` as a program of their own and follows it to `goal`.
    fn execute(
        &self,
        instructions: Vec<Instruction>,
        goal: Goal,
        sent: &RobotState,
        timeout_secs: f64,
    ) -> Result<(), ArmError> {
        let program = Program {
            name: Some("twinpick_move".into()),
            body: instructions
                .into_iter()
                .enumerate()
                .map(|(k, i)| (k + 2, i))
                .collect(),
        };
        let exceptions = self.link.exceptions_seen();
        self.link.send_script(&program.to_script()).map_err(lost)?;
        let mut deadline = sent.timestamp_s + timeout_secs;
        let mut last_s = sent.timestamp_s;
        // A state that shows the program running: until then an "arrived" arm may still be
        // standing where it was before the program reached the controller.
        let mut started = false;
        loop {
            let state = match self.link.next_state() {
                Ok(s) => s,
                Err(e) => {
                    self.brake();
                    return Err(lost(e));
                }
            };
            if let Some(e) = self.link.exception_since(exceptions) {
                return Err(ArmError::Rejected(format!(
                    "the controller stopped the program: {e}"
                )));
            }
            if SafetyMode::from_code(state.safety_mode) == Some(SafetyMode::SafeguardStop) {
                // A safeguard stop pauses the program, which goes on by itself when the
                // protective field clears (automatic reset): the time it holds the arm is not
                // the move's.
                deadline += state.timestamp_s - last_s;
            } else {
                ready(&state)?;
            }
            last_s = state.timestamp_s;
            if let Some(mode) = SafetyMode::from_code(state.safety_mode) {
                self.safety_seen.note(mode);
            }
            started |= state.runtime_state == PLAYING;
            let settled = started || state.timestamp_s >= sent.timestamp_s + 0.05;
            if settled && state.runtime_state != PLAYING && self.arrived(&goal, &state) {
                return Ok(());
            }
            if state.timestamp_s > deadline {
                self.brake();
                return Err(ArmError::Timeout { timeout_secs });
            }
        }
    }

    /// The state to plan from: connected, in normal mode.
    fn ready_state(&self) -> Result<RobotState, ArmError> {
        let state = self.link.state().map_err(lost)?;
        ready(&state)?;
        Ok(state)
    }

    /// Powers the arm on and releases its brakes through the dashboard, waiting for each
    /// mode as a controller reaches it; a no-op on an arm already running.
    pub fn bring_up(&self, timeout_secs: f64) -> Result<(), ArmError> {
        let steps = [
            (
                DashboardCommand::PowerOn,
                [RobotMode::Idle, RobotMode::Running],
            ),
            (
                DashboardCommand::BrakeRelease,
                [RobotMode::Running, RobotMode::Running],
            ),
        ];
        for (command, wanted) in steps {
            let state = self.link.state().map_err(lost)?;
            let mode = RobotMode::from_code(state.robot_mode);
            if mode == Some(RobotMode::Running) {
                return Ok(());
            }
            if mode.is_some_and(|m| wanted.contains(&m)) {
                continue;
            }
            self.link.dashboard(command).map_err(lost)?;
            let deadline = state.timestamp_s + timeout_secs;
            loop {
                let s = self.link.next_state().map_err(lost)?;
                if RobotMode::from_code(s.robot_mode).is_some_and(|m| wanted.contains(&m)) {
                    break;
                }
                if s.timestamp_s > deadline {
                    return Err(ArmError::Timeout { timeout_secs });
                }
            }
        }
        Ok(())
    }
}

impl Arm for UrArm {
    fn move_joints(
        &mut self,
        goal: [f64; 6],
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError> {
        speed.check()?;
        let state = self.ready_state()?;
        let scale = speed.scale * self.link.config.speed_scale;
        let (a, v) = movej_arguments(state.q, goal, &self.model.dynamics, scale);
        let plan =
            plan_movej(state.q, goal, a, v).map_err(|e| ArmError::LimitViolation(e.to_string()))?;
        self.check_envelope(&state, &plan.samples(0.01))?;
        let instruction = Instruction::MoveJ {
            target: Target::Joints(goal),
            a,
            v,
            t: 0.0,
            r: 0.0,
        };
        self.execute(vec![instruction], Goal::Joints(goal), &state, timeout_secs)
    }

    fn move_linear(
        &mut self,
        base_from_tcp: Isometry3<f64>,
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError> {
        speed.check()?;
        let state = self.ready_state()?;
        let goal_tool0 = base_from_tcp * self.tool0_from_tcp(&state).inverse();
        let motion = LinearMove::at(speed.max_tool_speed_mps, speed.tool_acceleration_mps2);
        let path = self
            .model
            .straight_line(state.q, &goal_tool0, &motion)
            .map_err(ArmError::from_planning)?;
        self.check_envelope(&state, &path)?;
        let instruction = Instruction::MoveL {
            target: Target::Pose(pose_vector(&base_from_tcp)),
            a: speed.tool_acceleration_mps2,
            v: speed.max_tool_speed_mps,
            t: 0.0,
            r: 0.0,
        };
        self.execute(
            vec![instruction],
            Goal::Tcp(base_from_tcp),
            &state,
            timeout_secs,
        )
    }

    fn move_path(
        &mut self,
        moves: &[PathMove],
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError> {
        speed.check()?;
        let Some(last) = moves.last() else {
            return Ok(());
        };
        let state = self.ready_state()?;
        let scale = speed.scale * self.link.config.speed_scale;
        let path = plan_path(
            &self.model,
            &self.tool0_from_tcp(&state),
            state.q,
            &speed.cap_lines(moves),
            scale,
            speed.tool_acceleration_mps2,
        )
        .map_err(ArmError::from_planning)?;
        self.check_envelope(&state, &path.samples)?;
        let instructions = path
            .moves
            .iter()
            .map(|m| {
                if m.linear {
                    Instruction::MoveL {
                        target: Target::Pose(pose_vector(&m.tcp)),
                        a: m.a,
                        v: m.v,
                        t: 0.0,
                        r: m.blend_m,
                    }
                } else {
                    Instruction::MoveJ {
                        target: Target::Joints(m.joints),
                        a: m.a,
                        v: m.v,
                        t: 0.0,
                        r: m.blend_m,
                    }
                }
            })
            .collect();
        let goal = match last.target {
            PathTarget::Joints(q) => Goal::Joints(q),
            PathTarget::Line { tcp, .. } => Goal::Tcp(tcp),
        };
        self.execute(instructions, goal, &state, timeout_secs)
    }

    fn stop(&mut self) -> Result<(), ArmError> {
        self.link.ensure_connected().map_err(lost)?;
        self.brake();
        Ok(())
    }

    fn safety(&mut self) -> Result<SafetyReading, ArmError> {
        let state = self.link.state().map_err(lost)?;
        let now = SafetyMode::from_code(state.safety_mode).ok_or_else(|| {
            ArmError::NotReady(format!(
                "the controller reports safety mode {}, which RTDE does not define",
                state.safety_mode
            ))
        })?;
        Ok(self.safety_seen.take(now))
    }

    fn digital_input(&mut self, index: u8) -> Result<bool, ArmError> {
        if index > 17 {
            return Err(ArmError::LimitViolation(format!(
                "digital input {index}: a UR has inputs 0 to 17"
            )));
        }
        let state = self.link.state().map_err(lost)?;
        Ok(state.digital_inputs >> index & 1 == 1)
    }

    fn unlock_protective_stop(&mut self) -> Result<(), ArmError> {
        let state = self.link.state().map_err(lost)?;
        if SafetyMode::from_code(state.safety_mode) != Some(SafetyMode::ProtectiveStop) {
            return Ok(());
        }
        let reply = self
            .link
            .dashboard(DashboardCommand::UnlockProtectiveStop)
            .map_err(lost)?;
        if !reply.starts_with("Protective stop releasing") {
            return Err(ArmError::ProtectiveStop(format!(
                "the dashboard would not unlock it: {reply}"
            )));
        }
        let timeout_secs = self.link.config.unlock_timeout_s;
        let deadline = state.timestamp_s + timeout_secs;
        loop {
            let s = self.link.next_state().map_err(lost)?;
            if SafetyMode::from_code(s.safety_mode) != Some(SafetyMode::ProtectiveStop) {
                return Ok(());
            }
            if s.timestamp_s > deadline {
                return Err(ArmError::Timeout { timeout_secs });
            }
        }
    }

    fn joint_positions(&self) -> Result<[f64; 6], ArmError> {
        Ok(self.link.state().map_err(lost)?.q)
    }

    fn tcp_pose(&self) -> Result<Isometry3<f64>, ArmError> {
        Ok(pose_of(&self.link.state().map_err(lost)?.tcp))
    }
}
