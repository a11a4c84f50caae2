//! One planner for every arm's moves: the UR10's kinematics, joint limits and dynamic limits
//! kept together, so that the cell's plans, the twin's `SimArm`, the twin's controller and the
//! UR client plan a joint move or a straight TCP line the same way.

use crate::cartesian::{LinearMove, plan_linear_move};
use crate::error::Result;
use crate::motion::{DynamicLimits, JointTrajectory, plan_joint_move};
use crate::ur::{JointLimits, UrParameters};
use nalgebra::Isometry3;

/// What a move is planned with: the arm's DH model, its joint limits, its speeds and
/// accelerations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionModel {
    pub params: UrParameters,
    pub limits: JointLimits,
    pub dynamics: DynamicLimits,
}

impl MotionModel {
    pub const UR10: MotionModel = MotionModel {
        params: UrParameters::UR10,
        limits: JointLimits::UR10,
        dynamics: DynamicLimits::UR10,
    };

    /// The UR10e: its own kinematics; the UR10's joint ranges and speeds (its manual gives the
    /// same, ROS-I's `ur10e/joint_limits.yaml`).
    pub const UR10E: MotionModel = MotionModel {
        params: UrParameters::UR10E,
        limits: JointLimits::UR10,
        dynamics: DynamicLimits::UR10,
    };

    /// Joint waypoints `(t, q)` moving `tool0` from where joints `start` put it to `goal` in
    /// a straight line at `motion`'s speed and acceleration.
    pub fn straight_line(
        &self,
        start: [f64; 6],
        goal_tool0: &Isometry3<f64>,
        motion: &LinearMove,
    ) -> Result<Vec<(f64, [f64; 6])>> {
        plan_linear_move(
            &self.params,
            &self.limits,
            &self.dynamics,
            start,
            goal_tool0,
            motion,
        )
    }

    /// A synchronised joint move from `start` to `goal` at `scale` of every joint's limits.
    pub fn joint_move(
        &self,
        start: [f64; 6],
        goal: [f64; 6],
        scale: f64,
    ) -> Result<JointTrajectory> {
        plan_joint_move(start, goal, &self.dynamics, scale)
    }
}

impl Default for MotionModel {
    fn default() -> Self {
        MotionModel::UR10
    }
}
