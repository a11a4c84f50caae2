//! A pick's corners blended: where the arm need not stop on a move's target it goes on into
//! the next within a radius, as a controller runs `movej`/`movel` with `r`. Each radius is
//! cut to half of either move it joins and, where an object is in hand, to what keeps its
//! underside over the objects left on the belt; the blended paths are planned whole and held
//! to the same envelope and fixtures as every move, and a path that fails is not blended.

use super::plan::{PickPlan, Planner, Step};
use super::refusal::MoveRefusal;
use nalgebra::Point3;
use twinpick_robot::path::{BlendedPath, PathMove, PathTarget, plan_path};

/// A held object's underside is kept this far over the tallest object left on the belt while
/// the carry blends into the swing to the bin, metres.
const HELD_CLEARANCE_M: f64 = 0.05;

/// The blend radius at each corner of a pick, metres of TCP way (0: the arm stops there).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Corners {
    /// Top of the rise out of the bin, into the move over the object.
    pub risen_m: f64,
    /// Over the object at the clearance height, into the way down to the pre-grasp.
    pub high_m: f64,
    /// At the clearance height over the object with it in hand, into the swing to the bin.
    pub cleared_m: f64,
    /// Over the bin, into the way down into it.
    pub over_bin_m: f64,
}

/// A step of a plan as one move of a path.
pub fn path_move(step: &Step, blend_m: f64) -> PathMove {
    let target = match *step {
        Step::Joints { goal, .. } => PathTarget::Joints(goal),
        Step::Line { tcp, speed_mps, .. } => PathTarget::Line {
            tcp,
            max_speed_mps: speed_mps,
        },
    };
    PathMove { target, blend_m }
}

impl PickPlan {
    /// From where the pick starts to the pre-grasp: the rise out of the bin (if any), the
    /// move over the object, the way down to the pre-grasp.
    pub fn approach_moves(&self) -> Vec<PathMove> {
        let c = self.corners;
        self.rise
            .iter()
            .map(|rise| path_move(rise, c.risen_m))
            .chain([
                path_move(&self.to_high, c.high_m),
                path_move(&self.to_pre_grasp, 0.0),
            ])
            .collect()
    }

    /// With the object lifted: up to the clearance height, the swing to the bin, down into it.
    pub fn carry_moves(&self) -> Vec<PathMove> {
        let c = self.corners;
        vec![
            path_move(&self.clear, c.cleared_m),
            path_move(&self.to_bin, c.over_bin_m),
            path_move(&self.lower, 0.0),
        ]
    }

    /// Whether the approach runs as one path (blended, or with a rise out of the bin first).
    pub fn approach_is_a_path(&self) -> bool {
        self.rise.is_some() || self.corners.high_m > 0.0
    }

    pub fn carry_is_blended(&self) -> bool {
        self.corners.cleared_m > 0.0 || self.corners.over_bin_m > 0.0
    }

    /// The approach unblended, because of `reason` (none: not blended where it is not
    /// wanted, on a running belt).
    pub fn unblend_approach(&mut self, reason: Option<String>) {
        let was = self.corners.risen_m > 0.0 || self.corners.high_m > 0.0;
        self.corners.risen_m = 0.0;
        self.corners.high_m = 0.0;
        self.approach = None;
        if let Some(reason) = reason.filter(|_| was) {
            self.unblended.push(("approach", reason));
        }
    }

    pub fn unblend_carry(&mut self, reason: String) {
        self.corners.cleared_m = 0.0;
        self.corners.over_bin_m = 0.0;
        self.carry = None;
        self.unblended.push(("carry", reason));
    }
}

/// What a pick's blends are chosen with.
#[derive(Debug, Clone, Copy)]
pub struct BlendInput {
    /// The radius asked for, metres.
    pub blend_m: f64,
    pub speed_scale: f64,
    /// How far the held object reaches below the TCP, metres.
    pub held_below_tcp_m: f64,
    /// The top of the tallest object left on the belt, base z, metres.
    pub others_top_z_m: f64,
}

/// The longest radius a move from `a` to `b` takes: short of half of it (the most a
/// controller takes) by as much as the arm may stand off the plan's start.
fn half_way(a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    0.45 * (b - a).norm()
}

impl Planner {
    fn tcp_point(&self, q: &[f64; 6]) -> Point3<f64> {
        Point3::from(self.tcp_of(q).translation.vector)
    }

    /// The whole path of `moves` from joints `from`, held to the envelope and the fixtures.
    pub fn checked_path(
        &self,
        from: [f64; 6],
        moves: &[PathMove],
        speed_scale: f64,
    ) -> Result<BlendedPath, MoveRefusal> {
        let path = plan_path(
            &self.model,
            &self.tool0_from_tcp,
            from,
            moves,
            speed_scale,
            self.linear_acceleration_mps2,
        )?;
        self.check(&path.samples)?;
        Ok(path)
    }

    /// Chooses `plan`'s radii and plans its blended paths from joints `q0`; a path that
    /// cannot be planned or checked is left unblended.
    pub fn blend(&self, plan: &mut PickPlan, q0: [f64; 6], input: &BlendInput) {
        let b = input.blend_m;
        if b <= 0.0 {
            return;
        }
        let tcp_of_step = |step: &Step| match *step {
            Step::Joints { goal, .. } => self.tcp_point(&goal),
            Step::Line { tcp, .. } => Point3::from(tcp.translation.vector),
        };
        let start = self.tcp_point(&q0);
        let top = plan.rise.as_ref().map_or(start, &tcp_of_step);
        let high = tcp_of_step(&plan.to_high);
        let pre = tcp_of_step(&plan.to_pre_grasp);
        let over = tcp_of_step(&plan.to_bin);
        let release = tcp_of_step(&plan.lower);
        let held_limit = high.z - input.held_below_tcp_m - input.others_top_z_m - HELD_CLEARANCE_M;
        plan.corners = Corners {
            risen_m: if plan.rise.is_some() {
                b.min(half_way(&start, &top)).min(half_way(&top, &high))
            } else {
                0.0
            },
            high_m: b.min(half_way(&top, &high)).min(half_way(&high, &pre)),
            cleared_m: b
                .min(half_way(&pre, &high))
                .min(half_way(&high, &over))
                .min(held_limit)
                .max(0.0),
            over_bin_m: b.min(half_way(&high, &over)).min(half_way(&over, &release)),
        };
        if plan.approach_is_a_path() {
            match self.checked_path(q0, &plan.approach_moves(), input.speed_scale) {
                Ok(path) => plan.approach = Some(path),
                Err(e) => plan.unblend_approach(Some(e.to_string())),
            }
        }
        if plan.carry_is_blended() {
            match self.checked_path(plan.lifted_at, &plan.carry_moves(), input.speed_scale) {
                Ok(path) => plan.carry = Some(path),
                Err(e) => plan.unblend_carry(e.to_string()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cell::config::CellConfig;
    use crate::cell::grasp::Grasp;
    use crate::cell::plan::test_planner as planner;

    fn input(blend_m: f64, held_below_tcp_m: f64, others_top_z_m: f64) -> BlendInput {
        BlendInput {
            blend_m,
            speed_scale: CellConfig::default().motion.speed_scale,
            held_below_tcp_m,
            others_top_z_m,
        }
    }

    fn plan(config: &CellConfig, blends: &BlendInput) -> PickPlan {
        let grasp = Grasp {
            tcp_m: Point3::new(0.7, 0.1, 0.08),
            yaw_rad: 0.3,
        };
        planner(config)
            .pick(config.home_joints, &grasp, 0.2, config, Some(blends))
            .expect("a plan")
    }

    fn end_of(path: &BlendedPath, planner: &Planner) -> Point3<f64> {
        planner.tcp_point(&path.end_joints().expect("samples"))
    }

    #[test]
    fn the_blended_paths_end_where_the_moves_do_and_take_less_time() {
        let config = CellConfig::default();
        let p = planner(&config);
        let plan = plan(&config, &input(0.1, 0.06, 0.1));
        let c = plan.corners;
        assert!(
            c.high_m > 0.0 && c.cleared_m > 0.0 && c.over_bin_m > 0.0,
            "{c:?}"
        );
        assert_eq!(c.risen_m, 0.0, "the pick starts at home, not in the bin");
        let approach = plan.approach.as_ref().expect("the approach is blended");
        let pre = match plan.to_pre_grasp {
            Step::Line { tcp, .. } => Point3::from(tcp.translation.vector),
            Step::Joints { .. } => unreachable!("a line"),
        };
        assert!((end_of(approach, &p) - pre).norm() < 1e-6);
        let unblended = plan.to_high.duration_s() + plan.to_pre_grasp.duration_s();
        assert!(approach.duration_s() < unblended, "{approach:?}");
        let carry = plan.carry.as_ref().expect("the carry is blended");
        let release = match plan.lower {
            Step::Line { tcp, .. } => Point3::from(tcp.translation.vector),
            Step::Joints { .. } => unreachable!("a line"),
        };
        assert!((end_of(carry, &p) - release).norm() < 1e-6);
        // Each radius is short of half of either move it joins.
        let high = p.tcp_point(&plan.transfer_from);
        assert!(c.high_m <= 0.45 * (high - pre).norm() + 1e-12);
    }

    #[test]
    fn a_held_object_that_would_swing_into_the_others_is_carried_up_before_the_swing() {
        let config = CellConfig::default();
        let free = plan(&config, &input(0.2, 0.05, 0.05)).corners;
        // Its underside 5 cm under the clearance height once up: no room for a blend.
        let high_z = config.motion.clearance_z_m;
        let tall = plan(&config, &input(0.2, 0.2, high_z - 0.25)).corners;
        assert!(free.cleared_m > 0.1, "{free:?}");
        assert_eq!(tall.cleared_m, 0.0, "{tall:?}");
        let between = plan(&config, &input(0.2, 0.1, high_z - 0.25)).corners;
        // At the blend's start the underside is 5 cm over the others' top.
        assert!((between.cleared_m - 0.1).abs() < 1e-9, "{between:?}");
    }

    #[test]
    fn a_blended_path_the_envelope_refuses_runs_unblended_and_says_why() {
        let config = CellConfig::default();
        let fast = BlendInput {
            speed_scale: 1.0,
            ..input(0.1, 0.06, 0.1)
        };
        let plan = plan(&config, &fast);
        assert!(plan.carry.is_none() && !plan.carry_is_blended());
        let (path, reason) = plan
            .unblended
            .iter()
            .find(|(path, _)| *path == "carry")
            .expect("the carry's refusal is told");
        assert_eq!(*path, "carry");
        assert!(reason.contains("m/s"), "{reason}");
    }

    #[test]
    fn with_no_radius_nothing_is_blended() {
        let config = CellConfig::default();
        let plan = plan(&config, &input(0.0, 0.05, 0.05));
        assert_eq!(plan.corners, Corners::default());
        assert!(plan.approach.is_none() && plan.carry.is_none());
        assert!(!plan.approach_is_a_path() && !plan.carry_is_blended());
    }

    #[test]
    fn a_pick_from_the_bin_rises_out_of_it_first() {
        let mut config = CellConfig::default();
        config.motion.next_from_bin = true;
        let p = planner(&config);
        let home = config.home_joints;
        let in_bin = {
            let mut at = p.tcp_of(&home);
            at.translation.vector.z = config.motion.clearance_z_m - 0.3;
            match p.joints_to_tcp(home, &at, 1.0).expect("reachable") {
                Step::Joints { goal, .. } => goal,
                Step::Line { .. } => unreachable!("a joint move"),
            }
        };
        let grasp = Grasp {
            tcp_m: Point3::new(0.7, 0.1, 0.08),
            yaw_rad: 0.3,
        };
        let plan = p
            .pick(in_bin, &grasp, 0.2, &config, Some(&input(0.1, 0.06, 0.1)))
            .expect("a plan");
        let rise = plan.rise.expect("up out of the bin first");
        let Step::Line { tcp, .. } = rise else {
            panic!("a straight rise, got {rise:?}");
        };
        let start = p.tcp_point(&in_bin);
        assert!((tcp.translation.vector.xy() - start.coords.xy()).norm() < 1e-9);
        assert!((tcp.translation.z - config.motion.clearance_z_m).abs() < 1e-9);
        assert!(plan.corners.risen_m > 0.0 && plan.approach_is_a_path());
        assert!(plan.time_to_grasp_s() > rise.duration_s() + plan.to_high.duration_s());
    }
}
