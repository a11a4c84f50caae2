//! The arm, the gripper and the belt as their controllers drive them: the paths the servos
//! follow, the gripper's command, the belt's speed, and what the encoders read back.

use super::World;
use crate::rig::FingerDrive;
use nalgebra::Isometry3;
use twinpick_robot::motion::JointTrajectory;

/// What the arm's servos follow.
#[derive(Debug, Clone)]
pub enum ArmPath {
    Joint(Box<JointTrajectory>),
    /// `(t, q)` waypoints from the path's start, interpolated linearly.
    Samples(Vec<(f64, [f64; 6])>),
}

impl ArmPath {
    pub fn duration_s(&self) -> f64 {
        match self {
            ArmPath::Joint(t) => t.duration_secs,
            ArmPath::Samples(s) => s.last().map_or(0.0, |(t, _)| *t),
        }
    }

    /// Position and velocity at `t` seconds from the start (held at the ends).
    pub fn at(&self, t: f64) -> ([f64; 6], [f64; 6]) {
        match self {
            ArmPath::Joint(traj) => {
                let t = t.clamp(0.0, traj.duration_secs);
                (traj.position(t), traj.velocity(t))
            }
            ArmPath::Samples(s) => {
                let Some(first) = s.first() else {
                    return ([0.0; 6], [0.0; 6]);
                };
                let k = s.partition_point(|(ts, _)| *ts <= t);
                if k == 0 {
                    return (first.1, [0.0; 6]);
                }
                if k >= s.len() {
                    return (s[s.len() - 1].1, [0.0; 6]);
                }
                let ((t0, q0), (t1, q1)) = (s[k - 1], s[k]);
                let dt = (t1 - t0).max(1e-12);
                let a = (t - t0) / dt;
                let mut q = [0.0; 6];
                let mut qd = [0.0; 6];
                for j in 0..6 {
                    q[j] = q0[j] + (q1[j] - q0[j]) * a;
                    qd[j] = (q1[j] - q0[j]) / dt;
                }
                (q, qd)
            }
        }
    }

    pub fn end(&self) -> [f64; 6] {
        self.at(self.duration_s()).0
    }
}

/// How long a change of the speed fraction takes from 0 to 1, s.
const SPEED_FRACTION_RAMP_S: f64 = 0.25;

/// The fraction of planned speed the arm follows its paths at, and where it is heading.
#[derive(Debug, Clone, Copy)]
pub(super) struct SpeedFraction {
    pub now: f64,
    pub target: f64,
}

impl SpeedFraction {
    pub const FULL: SpeedFraction = SpeedFraction {
        now: 1.0,
        target: 1.0,
    };

    /// One step of `dt_s` toward the target.
    pub fn ramp(&mut self, dt_s: f64) {
        let most = dt_s / SPEED_FRACTION_RAMP_S;
        self.now += (self.target - self.now).clamp(-most, most);
    }
}

#[derive(Debug, Clone)]
pub(super) enum ArmCommand {
    Hold([f64; 6]),
    /// `elapsed_steps`: how far along the path the arm is, in steps of path time; it grows by
    /// the speed fraction each step (exactly one a step at full speed).
    Follow {
        path: ArmPath,
        elapsed_steps: f64,
    },
}

/// The gripper's command, as its controller holds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripperCommand {
    Open,
    /// Close with at most this torque per finger, N m.
    Close {
        torque_nm: f64,
    },
}

impl World {
    /// The belt's surface speed now, m/s.
    pub fn belt_speed(&self) -> f64 {
        self.fixtures.speed_mps
    }

    /// Runs the belt at `speed_mps` from the next step (0 stops it), as the cell's conveyor
    /// drive would; whatever lies on it is woken to ride along.
    pub fn set_belt_speed(&mut self, speed_mps: f64) {
        self.fixtures.set_speed(speed_mps);
        if speed_mps != 0.0 {
            let threshold = (0.2 * speed_mps.abs()) as f32;
            for obj in &self.objects {
                if let Some(b) = self.physics.bodies.get_mut(obj.body) {
                    let activation = b.activation_mut();
                    activation.normalized_linear_threshold =
                        activation.normalized_linear_threshold.min(threshold);
                    b.wake_up(true);
                }
            }
        }
    }

    // --- The arm and the gripper, as the backends drive them ---

    /// Starts following `path` from now; its start must be where the arm is.
    pub fn follow(&mut self, path: ArmPath) {
        self.arm = ArmCommand::Follow {
            path,
            elapsed_steps: 0.0,
        };
    }

    /// Runs paths at `fraction` of their planned speed from now on, as a controller's speed
    /// slider does: the arm stays on the path, its speed ramping to the new fraction (a
    /// quarter of a second from 0 to 1) instead of jumping to it.
    pub fn set_speed_fraction(&mut self, fraction: f64) {
        self.speed_fraction.target = if fraction.is_finite() {
            fraction.clamp(0.0, 1.0)
        } else {
            1.0
        };
    }

    /// The fraction of their planned speed paths run at now.
    pub fn speed_fraction(&self) -> f64 {
        self.speed_fraction.now
    }

    /// Holds the arm where it is now.
    pub fn hold(&mut self) {
        let q = self.joint_positions();
        self.arm = ArmCommand::Hold(q);
    }

    /// Seconds left of the current path (0 when holding).
    pub fn path_remaining_s(&self) -> f64 {
        match &self.arm {
            ArmCommand::Hold(_) => 0.0,
            ArmCommand::Follow {
                path,
                elapsed_steps,
            } => (path.duration_s() - elapsed_steps * self.dt()).max(0.0),
        }
    }

    /// Where the servos are heading: the path's end, or the held pose.
    pub fn arm_goal(&self) -> [f64; 6] {
        match &self.arm {
            ArmCommand::Hold(q) => *q,
            ArmCommand::Follow { path, .. } => path.end(),
        }
    }

    pub fn joint_positions(&self) -> [f64; 6] {
        self.rig.arm_positions(&self.physics.multibody_joints)
    }

    pub fn joint_velocities(&self) -> [f64; 6] {
        self.arm_velocity
    }

    pub fn tcp_pose(&self) -> Isometry3<f64> {
        self.rig.tcp_pose(&self.physics.bodies)
    }

    pub fn protective_stop(&self) -> Option<&str> {
        self.stop.as_deref()
    }

    /// Stops the arm as a safety input wired to the controller does (a light curtain, a
    /// door): held where it is, until unlocked.
    pub fn trip_protective_stop(&mut self, cause: &str) {
        if self.stop.is_some() {
            return;
        }
        self.stop = Some(format!("safety input: {cause}"));
        self.hold();
        self.event(
            None,
            crate::truth::EventKind::ProtectiveStop {
                link: "safety input".into(),
                other: cause.into(),
                force_n: 0.0,
            },
        );
    }

    /// Clears a protective stop, as the pendant's or dashboard's "unlock" does.
    pub fn unlock_protective_stop(&mut self) {
        self.stop = None;
        self.hold();
    }

    pub fn command_gripper(&mut self, command: GripperCommand) {
        if self.loses(command) {
            return;
        }
        self.gripper = command;
        self.drive_fingers(command);
    }

    /// Sets the fingers' servos as `command` asks.
    pub(super) fn drive_fingers(&mut self, command: GripperCommand) {
        for &f in &self.rig.fingers.clone() {
            let dof = &self.rig.dofs[f];
            let drive = match command {
                // At the servo's speed, not by a position step: snapping open flings a light
                // object instead of letting it drop.
                GripperCommand::Open => FingerDrive::Velocity {
                    rad_per_s: -dof.joint.max_velocity.min(1.5),
                    max_torque: dof.joint.max_effort,
                },
                GripperCommand::Close { torque_nm } => FingerDrive::Velocity {
                    rad_per_s: dof.joint.max_velocity.min(1.5),
                    max_torque: torque_nm,
                },
            };
            self.rig
                .drive_finger(&mut self.physics.multibody_joints, f, drive);
        }
    }

    pub fn gripper_command(&self) -> GripperCommand {
        self.gripper
    }

    pub fn finger_positions(&self) -> Vec<f64> {
        self.rig
            .fingers
            .iter()
            .map(|&f| self.rig.position(&self.physics.multibody_joints, f))
            .collect()
    }

    pub fn finger_velocities(&self) -> Vec<f64> {
        self.finger_velocity.clone()
    }

    /// The fingers' limits `(open, closed)`, radians.
    pub fn finger_limits(&self) -> Vec<(f64, f64)> {
        self.rig
            .fingers
            .iter()
            .map(|&f| (self.rig.dofs[f].joint.lower, self.rig.dofs[f].joint.upper))
            .collect()
    }
}
