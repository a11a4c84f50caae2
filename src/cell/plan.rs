//! A whole pick planned and checked before the arm moves: the tool poses of every step, each
//! joint move and straight line planned with the robot crate and held to the safety envelope.
//! The plan's durations are what a moving object's intercept is timed with.

use super::arm_body::{ArmBody, fixture_shape};
use super::blends::{BlendInput, Corners};
use super::config::CellConfig;
use super::grasp::Grasp;
use super::refusal::{MoveRefusal, PickRefusal, PlanStage};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use twinpick_robot::cartesian::LinearMove;
use twinpick_robot::path::BlendedPath;
use twinpick_robot::planner::MotionModel;
use twinpick_robot::safety::SafetyEnvelope;
use twinpick_robot::ur::{forward, inverse_on_branch};

/// The tool pose with the TCP at `p`, pointing down, finger 0 at `yaw`.
pub fn tool_down(p: Point3<f64>, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.coords),
        UnitQuaternion::from_euler_angles(PI, 0.0, 0.0)
            * UnitQuaternion::from_euler_angles(0.0, 0.0, -yaw),
    )
}

/// Yaw of the tool's finger-0 direction (its x axis) in the base frame.
pub fn tool_yaw(pose: &Isometry3<f64>) -> f64 {
    let x = pose.rotation * Vector3::x();
    x.y.atan2(x.x)
}

/// One move of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    Joints {
        goal: [f64; 6],
        duration_s: f64,
    },
    Line {
        tcp: Isometry3<f64>,
        speed_mps: f64,
        duration_s: f64,
    },
}

impl Step {
    pub fn duration_s(&self) -> f64 {
        match self {
            Step::Joints { duration_s, .. } | Step::Line { duration_s, .. } => *duration_s,
        }
    }
}

/// The pick's moves, in the order the cycle makes them.
#[derive(Debug, Clone, PartialEq)]
pub struct PickPlan {
    /// Straight up out of the bin to the clearance height, when the pick starts where the
    /// last one let go.
    pub rise: Option<Step>,
    /// Over the object at the clearance height.
    pub to_high: Step,
    /// Down to the pre-grasp pose, the approach height over the grasp.
    pub to_pre_grasp: Step,
    pub descend: Step,
    pub lift: Step,
    pub clear: Step,
    pub to_bin: Step,
    pub lower: Step,
    pub retreat: Step,
    pub home: Step,
    /// The joints the transfer to the bin starts from (over the object at the clearance
    /// height) and the way home starts from (over the bin).
    pub transfer_from: [f64; 6],
    pub home_from: [f64; 6],
    /// The joints at the top of the lift, where the carry starts.
    pub lifted_at: [f64; 6],
    /// Where the moves blend into each other, and the blended paths as planned and checked
    /// (none: unblended).
    pub corners: Corners,
    pub approach: Option<BlendedPath>,
    pub carry: Option<BlendedPath>,
    /// The paths asked to blend that run unblended instead, and why.
    pub unblended: Vec<(&'static str, String)>,
}

impl PickPlan {
    /// Every move, in order.
    pub fn steps(&self) -> [&Step; 9] {
        [
            &self.to_high,
            &self.to_pre_grasp,
            &self.descend,
            &self.lift,
            &self.clear,
            &self.to_bin,
            &self.lower,
            &self.retreat,
            &self.home,
        ]
    }

    /// From the start to the grasp pose, seconds.
    pub fn time_to_grasp_s(&self) -> f64 {
        self.rise.as_ref().map_or(0.0, Step::duration_s)
            + self.to_high.duration_s()
            + self.to_pre_grasp.duration_s()
            + self.descend.duration_s()
    }
}

#[derive(Debug, Clone)]
pub struct Planner {
    pub model: MotionModel,
    pub envelope: SafetyEnvelope,
    pub tool0_from_tcp: Isometry3<f64>,
    /// The straight moves' acceleration, m/s².
    pub linear_acceleration_mps2: f64,
    /// The arm's links, kept this far from the fixtures along every move (none: not checked).
    pub body: Option<std::sync::Arc<ArmBody>>,
    pub fixtures: Vec<(parry3d::math::Pose, parry3d::shape::Cuboid)>,
    pub link_clearance_m: f64,
}

impl Planner {
    pub fn ur10(tool0_from_tcp: Isometry3<f64>) -> Self {
        Planner {
            model: MotionModel::UR10,
            envelope: SafetyEnvelope::default(),
            tool0_from_tcp,
            linear_acceleration_mps2: LinearMove::default().max_acceleration_mps2,
            body: None,
            fixtures: Vec::new(),
            link_clearance_m: 0.01,
        }
    }

    /// The planner the cell plans its picks with: the UR10 with this TCP offset, held to the
    /// cell's envelope, the arm's links (`body`) kept clear of its fixtures.
    pub fn for_cell(
        config: &CellConfig,
        tool0_from_tcp: Isometry3<f64>,
        body: std::sync::Arc<ArmBody>,
    ) -> Self {
        Planner {
            envelope: config.envelope,
            linear_acceleration_mps2: config.motion.linear_acceleration_mps2,
            body: Some(body),
            fixtures: config.fixtures.iter().map(fixture_shape).collect(),
            link_clearance_m: config.link_clearance_m,
            ..Planner::ur10(tool0_from_tcp)
        }
    }

    pub fn tcp_of(&self, q: &[f64; 6]) -> Isometry3<f64> {
        forward(&self.model.params, q) * self.tool0_from_tcp
    }

    /// Where the TCP goes along `steps` from joints `from`, base frame: a joint move's path
    /// (the joints interpolated together, as the arm makes it) sampled, a straight move's ends.
    pub fn tcp_path<'s>(
        &self,
        from: [f64; 6],
        steps: impl IntoIterator<Item = &'s Step>,
    ) -> Vec<Point3<f64>> {
        const SAMPLES: usize = 16;
        let mut q = from;
        let mut path = vec![Point3::from(self.tcp_of(&q).translation.vector)];
        for step in steps {
            match *step {
                Step::Joints { goal, .. } => {
                    for k in 1..=SAMPLES {
                        let s = k as f64 / SAMPLES as f64;
                        let at: [f64; 6] = std::array::from_fn(|j| q[j] + (goal[j] - q[j]) * s);
                        path.push(Point3::from(self.tcp_of(&at).translation.vector));
                    }
                    q = goal;
                }
                Step::Line { tcp, .. } => {
                    path.push(Point3::from(tcp.translation.vector));
                    if let Ok(next) = inverse_on_branch(
                        &self.model.params,
                        &self.model.limits,
                        &(tcp * self.tool0_from_tcp.inverse()),
                        &q,
                    ) {
                        q = next;
                    }
                }
            }
        }
        path
    }

    pub(super) fn check(&self, path: &[(f64, [f64; 6])]) -> Result<(), MoveRefusal> {
        self.envelope
            .check(&self.model.params, &self.tool0_from_tcp, path)?;
        if let Some(body) = &self.body {
            // Every few centimetres of a move is close enough for links a few centimetres thick.
            let step = (path.len() / 40).max(1);
            for &(at_s, q) in path.iter().step_by(step).chain(path.last()) {
                if let Some(contact) = body.contact(&q, &self.fixtures, self.link_clearance_m) {
                    return Err(MoveRefusal::Contact { at_s, contact });
                }
            }
        }
        Ok(())
    }

    pub fn joints(&self, from: [f64; 6], goal: [f64; 6], scale: f64) -> Result<Step, MoveRefusal> {
        let traj = self.model.joint_move(from, goal, scale)?;
        self.check(&traj.samples(0.02))?;
        Ok(Step::Joints {
            goal,
            duration_s: traj.duration_secs,
        })
    }

    pub fn joints_to_tcp(
        &self,
        from: [f64; 6],
        tcp: &Isometry3<f64>,
        scale: f64,
    ) -> Result<Step, MoveRefusal> {
        let goal = inverse_on_branch(
            &self.model.params,
            &self.model.limits,
            &(tcp * self.tool0_from_tcp.inverse()),
            &from,
        )?;
        self.joints(from, goal, scale)
    }

    /// A straight move's joint positions over time, unchecked.
    pub fn line_path(
        &self,
        from: [f64; 6],
        tcp: &Isometry3<f64>,
        speed_mps: f64,
    ) -> Result<Vec<(f64, [f64; 6])>, MoveRefusal> {
        let motion = LinearMove::at(speed_mps, self.linear_acceleration_mps2);
        Ok(self
            .model
            .straight_line(from, &(tcp * self.tool0_from_tcp.inverse()), &motion)?)
    }

    pub fn line(
        &self,
        from: [f64; 6],
        tcp: &Isometry3<f64>,
        speed_mps: f64,
    ) -> Result<(Step, [f64; 6]), MoveRefusal> {
        let path = self.line_path(from, tcp, speed_mps)?;
        self.check(&path)?;
        let (duration_s, end) = path.last().copied().unwrap_or((0.0, from));
        Ok((
            Step::Line {
                tcp: *tcp,
                speed_mps,
                duration_s,
            },
            end,
        ))
    }

    /// Every move of a pick of `grasp` from joints `q0`, with `release_z` where the TCP lets go
    /// over the bin; blended as `blends` asks (none: every move stops on its target).
    pub fn pick(
        &self,
        q0: [f64; 6],
        grasp: &Grasp,
        release_z: f64,
        config: &CellConfig,
        blends: Option<&BlendInput>,
    ) -> Result<PickPlan, PickRefusal> {
        let m = &config.motion;
        let at = |p: Point3<f64>| tool_down(p, grasp.yaw_rad);
        let pre = grasp.tcp_m + Vector3::z() * m.approach_height_m;
        let at_stage = |stage| move |refusal| PickRefusal { stage, refusal };
        let start_joints = q0;
        // Where the last pick let go, in the bin: straight up out of it first.
        let start = self.tcp_of(&q0);
        let (rise, q0) = if m.next_from_bin && start.translation.z < m.clearance_z_m - 1e-3 {
            let mut top = start;
            top.translation.z = m.clearance_z_m;
            let (step, q_top) = self
                .line(q0, &top, m.fast_linear_speed_mps)
                .map_err(at_stage(PlanStage::Retreat))?;
            (Some(step), q_top)
        } else {
            (None, q0)
        };
        // Over the object at the clearance height, or as high as the arm reaches there: at the
        // far end of the belt the clearance height is out of reach, the pre-grasp is not.
        let mut high = Point3::new(pre.x, pre.y, pre.z.max(m.clearance_z_m));
        let mut to_high = self.joints_to_tcp(q0, &at(high), m.speed_scale);
        while to_high.is_err() && high.z > pre.z + 1e-6 {
            high.z = (high.z - 0.05).max(pre.z);
            to_high = self.joints_to_tcp(q0, &at(high), m.speed_scale);
        }
        let to_high = to_high.map_err(at_stage(PlanStage::PreGrasp))?;
        let Step::Joints { goal: q_high, .. } = to_high else {
            unreachable!("joints_to_tcp plans a joint move")
        };
        let (to_pre_grasp, q_pre) = self
            .line(q_high, &at(pre), m.fast_linear_speed_mps)
            .map_err(at_stage(PlanStage::Approach))?;
        let (descend, q_grasp) = self
            .line(q_pre, &at(grasp.tcp_m), m.linear_speed_mps)
            .map_err(at_stage(PlanStage::Descend))?;
        let (lift, q_lift) = self
            .line(q_grasp, &at(pre), m.linear_speed_mps)
            .map_err(at_stage(PlanStage::Lift))?;
        let (clear, q_clear) = self
            .line(q_lift, &at(high), m.fast_linear_speed_mps)
            .map_err(at_stage(PlanStage::Clear))?;
        let over = Point3::from(config.bin.over_m);
        let to_bin = self
            .joints_to_tcp(q_clear, &at(over), m.speed_scale)
            .map_err(at_stage(PlanStage::Transfer))?;
        let Step::Joints { goal: q_bin, .. } = to_bin else {
            unreachable!("joints_to_tcp plans a joint move")
        };
        let release = Point3::new(over.x, over.y, release_z.min(over.z));
        let (lower, q_release) = self
            .line(q_bin, &at(release), m.fast_linear_speed_mps)
            .map_err(at_stage(PlanStage::Lower))?;
        let (retreat, q_up) = self
            .line(q_release, &at(over), m.fast_linear_speed_mps)
            .map_err(at_stage(PlanStage::Retreat))?;
        let home = self
            .joints(q_up, config.home_joints, m.speed_scale)
            .map_err(at_stage(PlanStage::Home))?;
        let mut plan = PickPlan {
            rise,
            to_high,
            to_pre_grasp,
            descend,
            lift,
            clear,
            to_bin,
            lower,
            retreat,
            home,
            transfer_from: q_clear,
            home_from: q_up,
            lifted_at: q_lift,
            corners: Corners::default(),
            approach: None,
            carry: None,
            unblended: Vec::new(),
        };
        if let Some(input) = blends {
            self.blend(&mut plan, start_joints, input);
        }
        Ok(plan)
    }
}

/// The shipped gripper's TCP on the UR10, held to `config`'s envelope, with no arm body or
/// fixtures: the planner the unit tests plan with.
#[cfg(test)]
pub(crate) fn test_planner(config: &CellConfig) -> Planner {
    let mut planner = Planner::ur10(Isometry3::translation(0.0, 0.0, 0.16));
    planner.envelope = config.envelope;
    planner
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn planner(config: &CellConfig) -> Planner {
        test_planner(config)
    }

    fn line_end(step: &Step) -> Isometry3<f64> {
        match *step {
            Step::Line { tcp, .. } => tcp,
            Step::Joints { .. } => panic!("expected a straight move, got {step:?}"),
        }
    }

    fn joints_goal(step: &Step) -> [f64; 6] {
        match *step {
            Step::Joints { goal, .. } => goal,
            Step::Line { .. } => panic!("expected a joint move, got {step:?}"),
        }
    }

    #[test]
    fn a_pick_goes_straight_down_to_the_grasp_and_up_again_over_the_object() {
        let config = CellConfig::default();
        let planner = planner(&config);
        let grasp = Grasp {
            tcp_m: Point3::new(0.7, 0.1, 0.08),
            yaw_rad: 0.3,
        };
        let plan = planner
            .pick(config.home_joints, &grasp, 0.2, &config, None)
            .expect("a plan");
        let m = config.motion;
        let pre = grasp.tcp_m + Vector3::z() * m.approach_height_m;
        let at_grasp = line_end(&plan.descend);
        assert!((at_grasp.translation.vector - grasp.tcp_m.coords).norm() < 1e-9);
        assert!((tool_yaw(&at_grasp) - grasp.yaw_rad).abs() < 1e-9);
        for step in [&plan.to_pre_grasp, &plan.lift] {
            assert!((line_end(step).translation.vector - pre.coords).norm() < 1e-9);
        }
        let high = planner
            .tcp_of(&joints_goal(&plan.to_high))
            .translation
            .vector;
        assert!((high.xy() - pre.coords.xy()).norm() < 1e-6, "{high:?}");
        assert!((high.z - m.clearance_z_m).abs() < 1e-6, "{high:?}");
        assert!((line_end(&plan.clear).translation.vector - high).norm() < 1e-6);
        assert_eq!(joints_goal(&plan.home), config.home_joints);
        assert_eq!(plan.transfer_from, joints_goal(&plan.to_high));
    }

    #[test]
    fn the_time_to_the_grasp_is_the_moves_before_the_fingers_close() {
        let config = CellConfig::default();
        let grasp = Grasp {
            tcp_m: Point3::new(0.6, -0.2, 0.05),
            yaw_rad: -1.0,
        };
        let plan = planner(&config)
            .pick(config.home_joints, &grasp, 0.2, &config, None)
            .expect("a plan");
        let before = [&plan.to_high, &plan.to_pre_grasp, &plan.descend];
        assert!(before.iter().all(|s| s.duration_s() > 0.0), "{before:?}");
        let sum: f64 = before.iter().map(|s| s.duration_s()).sum();
        assert!((plan.time_to_grasp_s() - sum).abs() < 1e-12);
        let total: f64 = plan.steps().iter().map(|s| s.duration_s()).sum();
        assert!(total > plan.time_to_grasp_s() + 1.0, "{total}");
    }

    #[test]
    fn the_release_is_never_above_the_point_over_the_bin() {
        let config = CellConfig::default();
        let grasp = Grasp {
            tcp_m: Point3::new(0.7, 0.0, 0.1),
            yaw_rad: 0.0,
        };
        let plan = planner(&config)
            .pick(config.home_joints, &grasp, 5.0, &config, None)
            .expect("a plan");
        let over = Point3::from(config.bin.over_m);
        assert!((line_end(&plan.lower).translation.vector - over.coords).norm() < 1e-9);
        assert!((line_end(&plan.retreat).translation.vector - over.coords).norm() < 1e-9);
    }

    #[test]
    fn a_grasp_below_the_floor_is_refused_at_the_descent() {
        let config = CellConfig::default();
        let grasp = Grasp {
            tcp_m: Point3::new(0.7, 0.0, config.envelope.min_tcp_height_m - 0.03),
            yaw_rad: 0.0,
        };
        let reason = planner(&config)
            .pick(config.home_joints, &grasp, 0.2, &config, None)
            .expect_err("below the floor");
        assert_eq!(reason.stage, PlanStage::Descend, "{reason}");
        assert!(reason.to_string().starts_with("descend: "), "{reason}");
    }

    #[test]
    fn a_grasp_out_of_reach_is_refused_before_the_first_move() {
        let config = CellConfig::default();
        let grasp = Grasp {
            tcp_m: Point3::new(2.0, 0.0, 0.1),
            yaw_rad: 0.0,
        };
        let reason = planner(&config)
            .pick(config.home_joints, &grasp, 0.2, &config, None)
            .expect_err("out of reach");
        assert_eq!(reason.stage, PlanStage::PreGrasp, "{reason}");
        assert!(reason.to_string().starts_with("pre-grasp: "), "{reason}");
    }

    proptest! {
        #[test]
        fn the_tool_points_down_with_finger_zero_at_its_yaw(
            x in -1.0f64..1.0,
            y in -1.0f64..1.0,
            z in 0.0f64..1.0,
            yaw in -3.1f64..3.1,
        ) {
            let pose = tool_down(Point3::new(x, y, z), yaw);
            prop_assert!((tool_yaw(&pose) - yaw).abs() < 1e-9);
            prop_assert!((pose.rotation * Vector3::z() + Vector3::z()).norm() < 1e-9);
            prop_assert!((pose.translation.vector - Vector3::new(x, y, z)).norm() < 1e-12);
        }
    }
}
