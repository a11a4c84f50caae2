//! The pick primitives of the cell, top-down: pre-grasp above the object, descend, (grasp),
//! lift, transfer over the bin, (release), retreat, home. Planned as joint moves between the
//! waypoints above and straight lines for the vertical parts, all checked against the safety
//! envelope before anything moves.

use crate::cartesian::{LinearMove, plan_linear_move};
use crate::error::Result;
use crate::motion::{DynamicLimits, plan_joint_move};
use crate::safety::SafetyEnvelope;
use crate::ur::{JointLimits, UrParameters, forward, inverse_on_branch};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PickConfig {
    /// Joint angles of the home pose, radians (default: upper arm up, forearm out towards -y
    /// beside the belt, tool down, out of the camera's view of the belt).
    pub home_joints: [f64; 6],
    /// Pre-grasp and lift: this high above the grasp point, metres (default: `0.15`).
    pub approach_height_m: f64,
    /// The grasp point sits this far below the object's top, metres (default: `0.03`).
    pub grasp_depth_m: f64,
    /// Where the TCP releases objects, base frame, metres (default: beside the belt).
    pub place_m: [f64; 3],
    /// TCP offset from `tool0` along its z axis, metres (default: `0.16`, the gripper's length).
    pub tcp_offset_m: f64,
    /// Tool yaw about the vertical for grasping, radians (default: `0`).
    pub yaw_rad: f64,
    /// Fraction of nominal joint speed (default: `0.3`, as in the paper's cell).
    pub speed_scale: f64,
    /// Speed of the straight vertical moves, m/s (default: `0.1`).
    pub linear_speed_mps: f64,
}

impl Default for PickConfig {
    fn default() -> Self {
        PickConfig {
            home_joints: [PI / 2.0, -PI / 2.0, PI / 2.0, -PI / 2.0, -PI / 2.0, 0.0],
            approach_height_m: 0.15,
            grasp_depth_m: 0.03,
            place_m: [-0.4, 0.6, 0.35],
            tcp_offset_m: 0.16,
            yaw_rad: 0.0,
            speed_scale: 0.3,
            linear_speed_mps: 0.1,
        }
    }
}

/// What the cell does at each step: a move with its sampled joint path, or a gripper action.
#[derive(Debug, Clone, PartialEq)]
pub enum PickStep {
    Move {
        label: &'static str,
        /// `(t, q)` from the step's start.
        path: Vec<(f64, [f64; 6])>,
    },
    OpenGripper,
    CloseGripper,
}

/// Plans a whole pick of an object whose top centre is `object_top_m` (base frame).
#[derive(Debug, Clone)]
pub struct PickPlanner {
    pub params: UrParameters,
    pub limits: JointLimits,
    pub dynamics: DynamicLimits,
    pub envelope: SafetyEnvelope,
    pub config: PickConfig,
}

impl PickPlanner {
    pub fn ur10(config: PickConfig) -> Self {
        PickPlanner {
            params: UrParameters::UR10,
            limits: JointLimits::UR10,
            dynamics: DynamicLimits::UR10,
            envelope: SafetyEnvelope::default(),
            config,
        }
    }

    fn tool0_from_tcp(&self) -> Isometry3<f64> {
        Isometry3::translation(0.0, 0.0, self.config.tcp_offset_m)
    }

    /// `tool0` pose putting the TCP at `p`, tool pointing down.
    fn tool0_at(&self, p: [f64; 3]) -> Isometry3<f64> {
        let down = UnitQuaternion::from_euler_angles(PI, 0.0, 0.0)
            * UnitQuaternion::from_euler_angles(0.0, 0.0, self.config.yaw_rad);
        Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), down)
            * self.tool0_from_tcp().inverse()
    }

    fn joint_move(
        &self,
        label: &'static str,
        from: [f64; 6],
        to: [f64; 6],
    ) -> Result<(PickStep, [f64; 6])> {
        let traj = plan_joint_move(from, to, &self.dynamics, self.config.speed_scale)?;
        let path = traj.samples(0.01);
        self.envelope
            .check(&self.params, &self.tool0_from_tcp(), &path)?;
        Ok((PickStep::Move { label, path }, to))
    }

    fn line(
        &self,
        label: &'static str,
        from: [f64; 6],
        to_tcp: [f64; 3],
    ) -> Result<(PickStep, [f64; 6])> {
        let motion = LinearMove {
            max_speed_mps: self.config.linear_speed_mps,
            ..LinearMove::default()
        };
        let path = plan_linear_move(
            &self.params,
            &self.limits,
            &self.dynamics,
            from,
            &self.tool0_at(to_tcp),
            &motion,
        )?;
        self.envelope
            .check(&self.params, &self.tool0_from_tcp(), &path)?;
        let end = path.last().map_or(from, |(_, q)| *q);
        Ok((PickStep::Move { label, path }, end))
    }

    pub fn plan(&self, start: [f64; 6], object_top_m: [f64; 3]) -> Result<Vec<PickStep>> {
        let c = &self.config;
        let [x, y, z] = object_top_m;
        let grasp = [x, y, z - c.grasp_depth_m];
        let above = [x, y, z + c.approach_height_m];
        let over_bin = c.place_m;
        let q_above = inverse_on_branch(&self.params, &self.limits, &self.tool0_at(above), &start)?;
        let mut steps = vec![PickStep::OpenGripper];
        let (s, q) = self.joint_move("pre-grasp", start, q_above)?;
        steps.push(s);
        let (s, q) = self.line("descend", q, grasp)?;
        steps.push(s);
        steps.push(PickStep::CloseGripper);
        let (s, q) = self.line("lift", q, above)?;
        steps.push(s);
        let q_bin = inverse_on_branch(&self.params, &self.limits, &self.tool0_at(over_bin), &q)?;
        let (s, q) = self.joint_move("transfer", q, q_bin)?;
        steps.push(s);
        steps.push(PickStep::OpenGripper);
        let retreat = [over_bin[0], over_bin[1], over_bin[2] + c.approach_height_m];
        let (s, q) = self.line("retreat", q, retreat)?;
        steps.push(s);
        let (s, _) = self.joint_move("home", q, c.home_joints)?;
        steps.push(s);
        Ok(steps)
    }

    /// Where the TCP is for joint angles `q`.
    pub fn tcp(&self, q: &[f64; 6]) -> Point3<f64> {
        (forward(&self.params, q) * self.tool0_from_tcp()) * Point3::origin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::Error;

    #[test]
    fn a_pick_visits_its_waypoints_top_down() {
        let planner = PickPlanner::ur10(PickConfig::default());
        let home = PickConfig::default().home_joints;
        let object = [0.6, -0.2, 0.08];
        let steps = planner.plan(home, object).expect("plans");
        let labels: Vec<&str> = steps
            .iter()
            .map(|s| match s {
                PickStep::Move { label, .. } => label,
                PickStep::OpenGripper => "open",
                PickStep::CloseGripper => "close",
            })
            .collect();
        assert_eq!(
            labels,
            [
                "open",
                "pre-grasp",
                "descend",
                "close",
                "lift",
                "transfer",
                "open",
                "retreat",
                "home"
            ]
        );
        let end_of = |label: &str| {
            steps
                .iter()
                .find_map(|s| match s {
                    PickStep::Move { label: l, path } if *l == label => {
                        path.last().map(|(_, q)| *q)
                    }
                    _ => None,
                })
                .expect("step exists")
        };
        let grasp = planner.tcp(&end_of("descend"));
        assert!(
            (grasp - Point3::new(0.6, -0.2, 0.05)).norm() < 1e-6,
            "{grasp}"
        );
        // Tool pointing down at the grasp.
        let z = forward(&planner.params, &end_of("descend")).rotation * nalgebra::Vector3::z();
        assert!((z.z + 1.0).abs() < 1e-9, "{z}");
        let bin = planner.tcp(&end_of("transfer"));
        assert!((bin - Point3::from(PickConfig::default().place_m)).norm() < 1e-6);
    }

    #[test]
    fn an_object_below_the_floor_or_out_of_reach_is_refused() {
        let planner = PickPlanner {
            envelope: SafetyEnvelope {
                min_tcp_height_m: 0.06,
                ..SafetyEnvelope::default()
            },
            ..PickPlanner::ur10(PickConfig::default())
        };
        let home = PickConfig::default().home_joints;
        let err = planner.plan(home, [0.6, -0.2, 0.08]).unwrap_err();
        assert!(
            matches!(err, Error::LimitViolation(ref m) if m.contains("below the minimum")),
            "{err}"
        );
        assert!(planner.plan(home, [2.5, 0.0, 0.1]).is_err());
    }
}
