//! Blends between moves, as a controller blends a move given a blend radius `r` into the one
//! after it: once the tool is within `r` of the corner (the first move's target), the rest
//! of the way to the corner is cut by a curve, a quadratic Bézier with the corner as its
//! control point, that joins the next move's line as far past the corner as it left the
//! first one before it (at most half the next line). The tool enters the curve at the speed
//! it has and ramps to the next move's own speed along the way, so it never stops at the
//! corner. `movel` blends in tool space; `movej` in joint space.

use crate::cartesian::{LinearMove, tool_waypoints};
use crate::error::{Error, Result};
use crate::motion::DynamicLimits;
use crate::ur::{JointLimits, UrParameters, forward};
use nalgebra::{Isometry3, SVector, Vector3};

/// The path's samples along the curve for its arc length: enough that a corner's curve is
/// timed within a fraction of a millimetre.
const CURVE_SAMPLES: usize = 64;

/// The joint-space blend's sample period, s: a CB3's control period.
const JOINT_SAMPLE_S: f64 = 0.008;

/// A speed profile along a path of `length` from speed `v0`: to `peak` (up or down) at the
/// acceleration, cruise, and down to rest at the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp {
    length: f64,
    v0: f64,
    peak: f64,
    /// The first phase's acceleration (negative when it slows down).
    first_a: f64,
    /// The last phase's deceleration.
    last_a: f64,
    first_s: f64,
    cruise_s: f64,
    pub duration_s: f64,
}

impl Ramp {
    /// `v` and `a` the cruise speed and acceleration; a start too fast to stop in `length` at
    /// `a` stops at the deceleration that does.
    pub fn new(length: f64, v0: f64, v: f64, a: f64) -> Ramp {
        let v0 = v0.max(0.0);
        if length <= 0.0 {
            return Ramp {
                length: 0.0,
                v0,
                peak: 0.0,
                first_a: 0.0,
                last_a: a,
                first_s: 0.0,
                cruise_s: 0.0,
                duration_s: 0.0,
            };
        }
        if v0 * v0 / (2.0 * a) >= length {
            let last_a = v0 * v0 / (2.0 * length);
            return Ramp {
                length,
                v0,
                peak: v0,
                first_a: 0.0,
                last_a,
                first_s: 0.0,
                cruise_s: 0.0,
                duration_s: v0 / last_a,
            };
        }
        // Up to at most v, or to the speed from which stopping takes the rest of the way.
        let peak = if v0 > v {
            v
        } else {
            v.min((a * length + 0.5 * v0 * v0).sqrt())
        };
        let first_s = (peak - v0).abs() / a;
        let first_d = 0.5 * (v0 + peak) * first_s;
        let last_d = peak * peak / (2.0 * a);
        let cruise_s = ((length - first_d - last_d) / peak).max(0.0);
        Ramp {
            length,
            v0,
            peak,
            first_a: if peak >= v0 { a } else { -a },
            last_a: a,
            first_s,
            cruise_s,
            duration_s: first_s + cruise_s + peak / a,
        }
    }

    /// The distance covered `t` seconds in, within `[0, length]`.
    pub fn distance(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration_s);
        let d = if t < self.first_s {
            self.v0 * t + 0.5 * self.first_a * t * t
        } else if t < self.first_s + self.cruise_s {
            0.5 * (self.v0 + self.peak) * self.first_s + self.peak * (t - self.first_s)
        } else {
            let left = self.duration_s - t;
            self.length - 0.5 * self.last_a * left * left
        };
        d.clamp(0.0, self.length)
    }
}

/// A curve from `from` through the corner's Bézier and on along the line to `goal`, indexed by
/// arc length.
#[derive(Debug, Clone)]
struct CornerPath<const N: usize> {
    /// `(arc length, point)` along the curve, from `from` to where it joins the line.
    curve: Vec<(f64, SVector<f64, N>)>,
    goal: SVector<f64, N>,
    length: f64,
}

impl<const N: usize> CornerPath<N> {
    fn new(from: SVector<f64, N>, corner: SVector<f64, N>, goal: SVector<f64, N>) -> Self {
        let entry = (corner - from).norm();
        let leg = (goal - corner).norm();
        let exit = if leg > 0.0 {
            corner + (goal - corner) * (entry.min(0.5 * leg) / leg)
        } else {
            corner
        };
        let mut curve = Vec::with_capacity(CURVE_SAMPLES + 1);
        let mut length = 0.0;
        let mut last = from;
        for k in 0..=CURVE_SAMPLES {
            let u = k as f64 / CURVE_SAMPLES as f64;
            let p =
                from * ((1.0 - u) * (1.0 - u)) + corner * (2.0 * u * (1.0 - u)) + exit * (u * u);
            length += (p - last).norm();
            curve.push((length, p));
            last = p;
        }
        let length = length + (goal - exit).norm();
        CornerPath {
            curve,
            goal,
            length,
        }
    }

    /// The point `s` along the path.
    fn at(&self, s: f64) -> SVector<f64, N> {
        let curve_length = self.curve.last().map_or(0.0, |c| c.0);
        if s >= curve_length {
            let exit = self.curve.last().map_or(self.goal, |c| c.1);
            let rest = self.length - curve_length;
            if rest <= 0.0 {
                return self.goal;
            }
            let f = ((s - curve_length) / rest).min(1.0);
            return exit + (self.goal - exit) * f;
        }
        let k = self.curve.partition_point(|(d, _)| *d <= s).max(1);
        let ((d0, p0), (d1, p1)) = (self.curve[k - 1], self.curve[k]);
        let f = if d1 > d0 { (s - d0) / (d1 - d0) } else { 0.0 };
        p0 + (p1 - p0) * f
    }
}

/// The speed of `tool0` at joints `q` turning at `qd`, m/s.
pub fn tool_speed(params: &UrParameters, q: &[f64; 6], qd: &[f64; 6]) -> f64 {
    let h = 1e-4;
    let ahead: [f64; 6] = std::array::from_fn(|k| q[k] + qd[k] * h);
    (forward(params, &ahead).translation.vector - forward(params, q).translation.vector).norm() / h
}

/// Joint waypoints `(t, q)` blending the move under way, at joints `start` turning at
/// `start_velocity`, out of its corner (`tool0` there) into a straight line to `goal`, at
/// `motion`'s speed and acceleration: the orientation turns from the start's to the goal's
/// along the whole way.
#[allow(clippy::too_many_arguments)]
pub fn blend_linear(
    params: &UrParameters,
    limits: &JointLimits,
    dynamics: &DynamicLimits,
    start: [f64; 6],
    start_velocity: [f64; 6],
    corner: &Isometry3<f64>,
    goal: &Isometry3<f64>,
    motion: &LinearMove,
) -> Result<Vec<(f64, [f64; 6])>> {
    let from = forward(params, &start);
    let path = CornerPath::<3>::new(
        from.translation.vector,
        corner.translation.vector,
        goal.translation.vector,
    );
    let angle = (from.rotation.inverse() * goal.rotation).angle();
    let length = path.length.max(angle * motion.rotation_radius_m);
    if length < 1e-9 {
        return Ok(vec![(0.0, start)]);
    }
    let v0 = tool_speed(params, &start, &start_velocity) * length / path.length.max(1e-9);
    let ramp = Ramp::new(
        length,
        v0,
        motion.max_speed_mps,
        motion.max_acceleration_mps2,
    );
    let steps = (length / motion.step_m).ceil().max(1.0) as usize;
    tool_waypoints(
        params,
        limits,
        dynamics,
        start,
        ramp.duration_s,
        steps,
        |t| {
            let s = ramp.distance(t) / length;
            let p: Vector3<f64> = path.at(s * path.length);
            (
                Isometry3::from_parts(p.into(), from.rotation.slerp(&goal.rotation, s)),
                s,
            )
        },
    )
}

/// Joint waypoints `(t, q)` blending the joint move under way, at `start` turning at
/// `start_velocity`, out of its corner (the joints it was heading for) into a joint move to
/// `goal`, no joint faster than `v` (rad/s) or accelerating more than `a` (rad/s²) on the
/// straight parts.
pub fn blend_joint(
    dynamics: &DynamicLimits,
    start: [f64; 6],
    start_velocity: [f64; 6],
    corner: [f64; 6],
    goal: [f64; 6],
    a: f64,
    v: f64,
) -> Result<Vec<(f64, [f64; 6])>> {
    if !(a > 0.0 && a.is_finite() && v > 0.0 && v.is_finite()) {
        return Err(Error::LimitViolation(format!(
            "movej needs a and v above 0, got a = {a}, v = {v}"
        )));
    }
    let path = CornerPath::<6>::new(
        SVector::from(start),
        SVector::from(corner),
        SVector::from(goal),
    );
    if path.length < 1e-9 {
        return Ok(vec![(0.0, start)]);
    }
    // The path's speed is its Euclidean rate; the leading joint's share of it is the largest
    // component of the direction, steepest where the path turns most toward one joint.
    let steepest = (1..=CURVE_SAMPLES)
        .map(|k| {
            let (s0, s1) = (
                path.length * (k - 1) as f64 / CURVE_SAMPLES as f64,
                path.length * k as f64 / CURVE_SAMPLES as f64,
            );
            (path.at(s1) - path.at(s0)).amax() / (s1 - s0)
        })
        .fold(0.0_f64, f64::max)
        .max(1e-9);
    let v0 = SVector::<f64, 6>::from(start_velocity).norm();
    let ramp = Ramp::new(path.length, v0, v / steepest, a / steepest);
    let steps = (ramp.duration_s / JOINT_SAMPLE_S).ceil().max(1.0) as usize;
    let dt = ramp.duration_s / steps as f64;
    let mut out = Vec::with_capacity(steps + 1);
    let mut last = start;
    out.push((0.0, start));
    for k in 1..=steps {
        let t = k as f64 * dt;
        let q: [f64; 6] = path.at(ramp.distance(t)).into();
        for j in 0..6 {
            let w = (q[j] - last[j]).abs() / dt;
            if w > dynamics.max_velocity[j] * 1.001 {
                return Err(Error::LimitViolation(format!(
                    "joint {} would turn at {w:.2} rad/s through the blend, above its {:.2} rad/s",
                    j + 1,
                    dynamics.max_velocity[j]
                )));
            }
        }
        out.push((t, q));
        last = q;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const START: [f64; 6] = [0.3, -1.4, 1.6, -1.8, -1.57, 0.2];

    #[test]
    fn a_ramp_from_rest_is_the_trapezoid() {
        let r = Ramp::new(0.2, 0.0, 0.25, 1.0);
        assert!((r.duration_s - 1.05).abs() < 1e-12, "{}", r.duration_s);
        assert!((r.distance(0.1) - 0.005).abs() < 1e-12);
        assert_eq!(r.distance(2.0), 0.2);
    }

    #[test]
    fn a_start_too_fast_to_stop_stops_harder_at_the_end() {
        let r = Ramp::new(0.01, 0.5, 0.25, 1.0);
        assert!((r.distance(r.duration_s) - 0.01).abs() < 1e-12);
        // Never backwards.
        let ds: Vec<f64> = (0..=100)
            .map(|k| r.distance(r.duration_s * k as f64 / 100.0))
            .collect();
        assert!(ds.windows(2).all(|w| w[1] >= w[0] - 1e-15), "{ds:?}");
    }

    proptest! {
        #[test]
        fn every_ramp_covers_its_length_without_going_back(
            length in 1e-4..2.0_f64, v0 in 0.0..1.5_f64, v in 0.01..1.0_f64, a in 0.1..3.0_f64,
        ) {
            let r = Ramp::new(length, v0, v, a);
            prop_assert!((r.distance(r.duration_s) - length).abs() < 1e-9);
            let mut last = 0.0;
            for k in 0..=200 {
                let d = r.distance(r.duration_s * k as f64 / 200.0);
                prop_assert!(d >= last - 1e-12, "backwards at {k}: {d} < {last}");
                last = d;
            }
            // It starts at the speed it was given.
            let h = r.duration_s * 1e-6;
            if h > 0.0 {
                prop_assert!((r.distance(h) / h - v0).abs() < 1e-3 + 1e-3 * v0);
            }
        }
    }

    #[test]
    fn a_tool_space_blend_cuts_the_corner_and_ends_on_the_goal() {
        let p = UrParameters::UR10;
        let from = forward(&p, &START);
        let shift = |x: f64, y: f64, z: f64| {
            Isometry3::from_parts(
                (from.translation.vector + Vector3::new(x, y, z)).into(),
                from.rotation,
            )
        };
        // The tool 3 cm before a corner, going -z at 0.2 m/s; the next line goes +x.
        let corner = shift(0.0, 0.0, -0.03);
        let goal = shift(0.15, 0.0, -0.03);
        let down = Vector3::new(0.0, 0.0, -0.2);
        // Joint speeds that move the tool at `down`, by the kinematics' finite differences.
        let qd = joint_rates_for(&p, &START, &down);
        let path = blend_linear(
            &p,
            &JointLimits::UR10,
            &DynamicLimits::UR10,
            START,
            qd,
            &corner,
            &goal,
            &LinearMove::at(0.2, 1.0),
        )
        .expect("plans");
        let end = forward(&p, &path.last().expect("waypoints").1);
        assert!((end.translation.vector - goal.translation.vector).norm() < 1e-6);
        // The curve passes inside the corner: never at it, and closest about 9 mm away (a
        // Bézier's middle is a quarter of the way from the corner to its chord's middle).
        let closest = path
            .iter()
            .map(|(_, q)| (forward(&p, q).translation.vector - corner.translation.vector).norm())
            .fold(f64::INFINITY, f64::min);
        assert!((0.005..0.015).contains(&closest), "{closest}");
        // It starts at the speed the tool had: the first step covers about 0.2 m/s of way.
        let (t1, q1) = path[1];
        let first = (forward(&p, &q1).translation.vector - from.translation.vector).norm() / t1;
        assert!((first - 0.2).abs() < 0.02, "{first} m/s");
    }

    #[test]
    fn a_joint_blend_keeps_within_the_speed_and_reaches_the_goal() {
        let corner = [0.5, -1.4, 1.6, -1.8, -1.57, 0.2];
        let goal = [0.5, -1.0, 1.2, -1.8, -1.57, 0.2];
        let start = [0.45, -1.4, 1.6, -1.8, -1.57, 0.2];
        let path = blend_joint(
            &DynamicLimits::UR10,
            start,
            [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
            corner,
            goal,
            1.4,
            0.6,
        )
        .expect("plans");
        let end = path.last().expect("waypoints").1;
        assert!(end.iter().zip(goal).all(|(a, b)| (a - b).abs() < 1e-9));
        for w in path.windows(2) {
            let dt = w[1].0 - w[0].0;
            for j in 0..6 {
                let speed = (w[1].1[j] - w[0].1[j]).abs() / dt;
                assert!(speed <= 0.6 * 1.02, "joint {j} at {speed} rad/s");
            }
        }
        // Never at the corner: the base joint turns on while the shoulder starts.
        let at_corner = path
            .iter()
            .any(|(_, q)| q.iter().zip(corner).all(|(a, b)| (a - b).abs() < 1e-3));
        assert!(!at_corner);
    }

    /// Joint rates moving `tool0` at linear velocity `v` without turning it, by the
    /// numerical Jacobian.
    fn joint_rates_for(p: &UrParameters, q: &[f64; 6], v: &Vector3<f64>) -> [f64; 6] {
        let h = 1e-6;
        let base = forward(p, q);
        let mut jac = nalgebra::SMatrix::<f64, 6, 6>::zeros();
        for k in 0..6 {
            let mut qk = *q;
            qk[k] += h;
            let moved = forward(p, &qk);
            let dp = (moved.translation.vector - base.translation.vector) / h;
            let dr = (moved.rotation * base.rotation.inverse()).scaled_axis() / h;
            for r in 0..3 {
                jac[(r, k)] = dp[r];
                jac[(r + 3, k)] = dr[r];
            }
        }
        let twist = nalgebra::SVector::<f64, 6>::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
        let qd = jac.lu().solve(&twist).expect("not singular");
        qd.into()
    }
}
