//! A sequence of moves run as one path, each move given a blend radius into the next: the
//! path a controller follows for a program of `movej`/`movel` with `r`. The next move begins
//! once the TCP is within the radius of the move's target, from the joints and speeds the arm
//! has there, by the blends of [`crate::blend`]; the last move ends at rest on its target.
//!
//! Planned here whole, before anything moves, so that the twin runs the very path the cell
//! checked, and the UR client checks the path it sends as a program.

use crate::blend::{blend_joint, blend_linear};
use crate::cartesian::LinearMove;
use crate::error::{Error, Result};
use crate::motion::{movej_arguments, plan_movej};
use crate::planner::MotionModel;
use crate::ur::forward;
use nalgebra::Isometry3;

/// The joint-space sample period, s: a CB3's control period.
const JOINT_SAMPLE_S: f64 = 0.008;

/// Where one move of a path goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PathTarget {
    /// A joint move to these joints, its `a` and `v` those a client sends so that no joint
    /// passes its own limits at the path's speed scale.
    Joints([f64; 6]),
    /// A straight line of the TCP to this pose (base frame), at most this fast.
    Line {
        tcp: Isometry3<f64>,
        max_speed_mps: f64,
    },
}

/// One move of a path and its blend radius into the next, metres of TCP way (0: it stops on
/// its target; the last move's radius is not used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathMove {
    pub target: PathTarget,
    pub blend_m: f64,
}

/// A move as planned: its target joints and TCP, and the URScript arguments it runs with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedMove {
    pub joints: [f64; 6],
    pub tcp: Isometry3<f64>,
    /// `movej`'s or `movel`'s `a` and `v` (rad or m).
    pub a: f64,
    pub v: f64,
    pub linear: bool,
    /// The radius it blends into the next move with (0 for the last).
    pub blend_m: f64,
    /// The index of the path's sample the move starts from.
    pub first_sample: usize,
}

/// A whole path: joint waypoints `(t, q)` from the start, and its moves.
#[derive(Debug, Clone, PartialEq)]
pub struct BlendedPath {
    pub samples: Vec<(f64, [f64; 6])>,
    pub moves: Vec<PlannedMove>,
}

impl BlendedPath {
    pub fn duration_s(&self) -> f64 {
        self.samples.last().map_or(0.0, |s| s.0)
    }

    /// The moves still ahead of an arm stopped at joints `q` on the path: from the one whose
    /// stretch holds the sample nearest `q`.
    pub fn ahead_of(&self, q: &[f64; 6]) -> usize {
        let distance = |s: &[f64; 6]| s.iter().zip(q).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        let nearest = self
            .samples
            .iter()
            .enumerate()
            .min_by(|a, b| distance(&a.1.1).total_cmp(&distance(&b.1.1)))
            .map_or(0, |(i, _)| i);
        self.moves
            .iter()
            .rposition(|m| m.first_sample <= nearest)
            .unwrap_or(0)
    }

    /// The joints the path ends on.
    pub fn end_joints(&self) -> Option<[f64; 6]> {
        self.samples.last().map(|s| s.1)
    }
}

/// Plans `moves` from joints `start`, for an arm whose TCP is `tool0_from_tcp` off its
/// flange: joint moves at `speed_scale` of every joint's limits, lines at `acceleration_mps2`.
/// A radius longer than half of either move it joins is refused, as it would make the blends
/// overlap (a UR's controller stops such a program too).
pub fn plan_path(
    model: &MotionModel,
    tool0_from_tcp: &Isometry3<f64>,
    start: [f64; 6],
    moves: &[PathMove],
    speed_scale: f64,
    acceleration_mps2: f64,
) -> Result<BlendedPath> {
    let tcp_at = |q: &[f64; 6]| forward(&model.params, q) * tool0_from_tcp;
    let mut samples = vec![(0.0, start)];
    let mut planned: Vec<PlannedMove> = Vec::with_capacity(moves.len());
    // Where the previous move was going (its joints and flange pose), when the next one blends
    // out of it.
    let mut corner: Option<([f64; 6], Isometry3<f64>)> = None;
    let mut q = start;
    let mut qd = [0.0; 6];
    let mut previous_end = start;
    for (k, m) in moves.iter().enumerate() {
        if !(m.blend_m >= 0.0 && m.blend_m.is_finite()) {
            return Err(Error::LimitViolation(format!(
                "move {}: blend radius {} m, expected a finite length of 0 or more",
                k + 1,
                m.blend_m
            )));
        }
        let (leg, mut planned_move) = match m.target {
            PathTarget::Joints(goal) => {
                let (a, v) = movej_arguments(previous_end, goal, &model.dynamics, speed_scale);
                let leg = match corner {
                    None => plan_movej(q, goal, a, v)?.samples(JOINT_SAMPLE_S),
                    Some((corner_q, _)) => {
                        blend_joint(&model.dynamics, q, qd, corner_q, goal, a, v)?
                    }
                };
                let tcp = tcp_at(&goal);
                (
                    leg,
                    PlannedMove {
                        joints: goal,
                        tcp,
                        a,
                        v,
                        linear: false,
                        blend_m: 0.0,
                        first_sample: 0,
                    },
                )
            }
            PathTarget::Line { tcp, max_speed_mps } => {
                let motion = LinearMove::at(max_speed_mps, acceleration_mps2);
                let goal_tool0 = tcp * tool0_from_tcp.inverse();
                let leg = match corner {
                    None => model.straight_line(q, &goal_tool0, &motion)?,
                    Some((_, corner_tool0)) => blend_linear(
                        &model.params,
                        &model.limits,
                        &model.dynamics,
                        q,
                        qd,
                        &corner_tool0,
                        &goal_tool0,
                        &motion,
                    )?,
                };
                let joints = leg.last().map_or(q, |s| s.1);
                (
                    leg,
                    PlannedMove {
                        joints,
                        tcp,
                        a: acceleration_mps2,
                        v: max_speed_mps,
                        linear: true,
                        blend_m: 0.0,
                        first_sample: 0,
                    },
                )
            }
        };
        let last = k + 1 == moves.len();
        let radius = if last { 0.0 } else { m.blend_m };
        if radius > 0.0 {
            let from = tcp_at(&previous_end).translation.vector;
            let target = planned_move.tcp.translation.vector;
            let next = match moves[k + 1].target {
                PathTarget::Joints(goal) => tcp_at(&goal).translation.vector,
                PathTarget::Line { tcp, .. } => tcp.translation.vector,
            };
            let shortest = (target - from).norm().min((next - target).norm());
            if radius > 0.5 * shortest + 1e-9 {
                return Err(Error::LimitViolation(format!(
                    "move {}: blend radius {radius:.3} m is more than half of the {shortest:.3} m \
                     move it joins; the blends would overlap",
                    k + 1
                )));
            }
        }
        // Where this move hands over to the next: the first waypoint within the radius of its
        // target (its end when it has none).
        let target = planned_move.tcp.translation.vector;
        let cut = if radius > 0.0 {
            leg.iter()
                .position(|(_, q)| (tcp_at(q).translation.vector - target).norm() <= radius)
                .unwrap_or(leg.len() - 1)
                .max(1)
                .min(leg.len() - 1)
        } else {
            leg.len() - 1
        };
        planned_move.first_sample = samples.len() - 1;
        let offset = samples.last().map_or(0.0, |s| s.0);
        samples.extend(leg[1..=cut].iter().map(|(t, q)| (offset + t, *q)));
        q = leg[cut].1;
        qd = if cut > 0 && radius > 0.0 {
            let (t0, q0) = leg[cut - 1];
            let dt = (leg[cut].0 - t0).max(1e-9);
            std::array::from_fn(|j| (q[j] - q0[j]) / dt)
        } else {
            [0.0; 6]
        };
        planned_move.blend_m = radius;
        corner = (radius > 0.0).then(|| {
            (
                planned_move.joints,
                planned_move.tcp * tool0_from_tcp.inverse(),
            )
        });
        previous_end = planned_move.joints;
        planned.push(planned_move);
    }
    Ok(BlendedPath {
        samples,
        moves: planned,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ur::HOME_JOINTS;
    use nalgebra::{Translation3, Vector3};

    fn tcp_offset() -> Isometry3<f64> {
        Isometry3::translation(0.0, 0.0, 0.16)
    }

    fn tcp_of(q: &[f64; 6]) -> Isometry3<f64> {
        forward(&UrParameters::UR10, q) * tcp_offset()
    }

    use crate::ur::UrParameters;

    /// A corner in tool space: down 0.2 m from `start`'s TCP, then across 0.2 m.
    fn down_and_across(start: [f64; 6], blend_m: f64) -> Vec<PathMove> {
        let from = tcp_of(&start);
        let shift = |v: Vector3<f64>| {
            Isometry3::from_parts(
                Translation3::from(from.translation.vector + v),
                from.rotation,
            )
        };
        vec![
            PathMove {
                target: PathTarget::Line {
                    tcp: shift(Vector3::new(0.0, 0.0, -0.2)),
                    max_speed_mps: 0.5,
                },
                blend_m,
            },
            PathMove {
                target: PathTarget::Line {
                    tcp: shift(Vector3::new(0.0, 0.2, -0.2)),
                    max_speed_mps: 0.5,
                },
                blend_m: 0.0,
            },
        ]
    }

    fn plan(moves: &[PathMove]) -> BlendedPath {
        plan_path(
            &MotionModel::UR10,
            &tcp_offset(),
            HOME_JOINTS,
            moves,
            1.0,
            2.0,
        )
        .expect("plans")
    }

    #[test]
    fn a_blended_corner_is_quicker_than_stopping_and_never_stops_on_the_way() {
        let stopped = plan(&down_and_across(HOME_JOINTS, 0.0));
        let blended = plan(&down_and_across(HOME_JOINTS, 0.05));
        assert!(
            blended.duration_s() < stopped.duration_s() - 0.1,
            "{} s blended, {} s stopping",
            blended.duration_s(),
            stopped.duration_s()
        );
        let goal = down_and_across(HOME_JOINTS, 0.0)[1].target;
        let PathTarget::Line { tcp: goal, .. } = goal else {
            unreachable!()
        };
        let end = tcp_of(&blended.end_joints().expect("samples"));
        assert!((end.translation.vector - goal.translation.vector).norm() < 1e-6);
        // Between the start and the end the tool keeps moving: no waypoint-to-waypoint speed
        // under 0.1 m/s from a tenth of the way to nine tenths.
        let n = blended.samples.len();
        for w in blended.samples[n / 10..n * 9 / 10].windows(2) {
            let d =
                (tcp_of(&w[1].1).translation.vector - tcp_of(&w[0].1).translation.vector).norm();
            let speed = d / (w[1].0 - w[0].0);
            assert!(speed > 0.1, "{speed} m/s at {} s", w[0].0);
        }
        // The stopping path passes through the corner; the blended one cuts it.
        let corner = tcp_of(&HOME_JOINTS).translation.vector + Vector3::new(0.0, 0.0, -0.2);
        let closest = |p: &BlendedPath| {
            p.samples
                .iter()
                .map(|(_, q)| (tcp_of(q).translation.vector - corner).norm())
                .fold(f64::INFINITY, f64::min)
        };
        assert!(closest(&stopped) < 1e-6);
        assert!(closest(&blended) > 0.005, "{}", closest(&blended));
        assert_eq!(blended.moves[0].blend_m, 0.05);
        assert_eq!(blended.moves[1].blend_m, 0.0);
    }

    #[test]
    fn a_joint_move_blends_into_a_line_down() {
        let over = [0.4, -1.2, 1.5, -1.87, -1.57, 0.0];
        let above = tcp_of(&over);
        let below = Isometry3::from_parts(
            Translation3::from(above.translation.vector - Vector3::new(0.0, 0.0, 0.3)),
            above.rotation,
        );
        let moves = |blend_m| {
            vec![
                PathMove {
                    target: PathTarget::Joints(over),
                    blend_m,
                },
                PathMove {
                    target: PathTarget::Line {
                        tcp: below,
                        max_speed_mps: 1.0,
                    },
                    blend_m: 0.0,
                },
            ]
        };
        let stopped = plan(&moves(0.0));
        let blended = plan(&moves(0.1));
        assert!(blended.duration_s() < stopped.duration_s() - 0.05);
        let end = tcp_of(&blended.end_joints().expect("samples"));
        assert!((end.translation.vector - below.translation.vector).norm() < 1e-6);
        assert!(!blended.moves[0].linear && blended.moves[1].linear);
    }

    #[test]
    fn an_arm_stopped_on_the_path_has_the_moves_from_the_one_it_stopped_on_ahead() {
        let path = plan(&down_and_across(HOME_JOINTS, 0.05));
        let second = path.moves[1].first_sample;
        assert!(second > 0 && second < path.samples.len() - 1);
        assert_eq!(path.ahead_of(&path.samples[1].1), 0);
        assert_eq!(path.ahead_of(&path.samples[second - 1].1), 0);
        assert_eq!(path.ahead_of(&path.samples[second + 1].1), 1);
        assert_eq!(path.ahead_of(&path.end_joints().expect("samples")), 1);
    }

    #[test]
    fn a_radius_longer_than_half_a_move_is_refused() {
        let err = plan_path(
            &MotionModel::UR10,
            &tcp_offset(),
            HOME_JOINTS,
            &down_and_across(HOME_JOINTS, 0.15),
            1.0,
            2.0,
        )
        .expect_err("overlapping blends");
        assert!(err.to_string().contains("more than half"), "{err}");
        let err = plan_path(
            &MotionModel::UR10,
            &tcp_offset(),
            HOME_JOINTS,
            &down_and_across(HOME_JOINTS, f64::NAN),
            1.0,
            2.0,
        )
        .expect_err("no radius");
        assert!(err.to_string().contains("blend radius NaN"), "{err}");
    }
}
