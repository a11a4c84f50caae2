//! UR-type arm kinematics from the Denavit–Hartenberg parameters the controller itself uses:
//! forward kinematics from the controller's `base` frame to `tool0` (DH frame 6), and the
//! closed-form inverse with its eight branches (shoulder left/right × wrist up/down × elbow
//! up/down), after Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10
//! arms" (2013).
//!
//! Standard DH: `T_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)` with α = (π/2, 0, 0, π/2, −π/2, 0),
//! a = (0, a2, a3, 0, 0, 0), d = (d1, 0, 0, d4, d5, d6). Joints 2, 3 and 4 turn about parallel
//! axes, which is what makes the closed form possible:
//! 1. the wrist centre `p05 = p − d6·z` lies at height d4 along joint 2's axis: two θ1;
//! 2. the tool position along that axis is `d4 + d6·cos θ5`: two θ5 per θ1;
//! 3. the tool axes seen from frame 1 give θ6 (undetermined when sin θ5 = 0: the wrist
//!    singularity, which is refused);
//! 4. what remains is a planar two-link arm (a2, a3) plus the sum θ2 + θ3 + θ4: two θ3.

use crate::error::{Error, Result};
use nalgebra::{Isometry3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The arm's joints as every UR description and the UR ROS 2 driver name them, base to wrist.
pub const JOINT_NAMES: [&str; 6] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
];

/// The UR10's home in the shipped scenes and the cell's default: upper arm up, forearm out
/// towards -y beside the belt, tool down, out of the camera's view of the belt; radians.
pub const HOME_JOINTS: [f64; 6] = [
    FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, -FRAC_PI_2, 0.0,
];

/// DH lengths of a UR arm, metres (the alphas are the same for every UR).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UrParameters {
    pub d1: f64,
    pub a2: f64,
    pub a3: f64,
    pub d4: f64,
    pub d5: f64,
    pub d6: f64,
}

impl UrParameters {
    /// UR10 (CB3), as in the controller and ROS-I's `ur_kinematics`.
    pub const UR10: UrParameters = UrParameters {
        d1: 0.1273,
        a2: -0.612,
        a3: -0.5723,
        d4: 0.163941,
        d5: 0.1157,
        d6: 0.0922,
    };

    /// UR10e (e-Series), as in UR's DH article and ROS-I's `ur10e/default_kinematics.yaml`.
    pub const UR10E: UrParameters = UrParameters {
        d1: 0.1807,
        a2: -0.6127,
        a3: -0.57155,
        d4: 0.17415,
        d5: 0.11985,
        d6: 0.11655,
    };

    fn dh(&self) -> [(f64, f64, f64); 6] {
        // (a, d, alpha) per joint.
        [
            (0.0, self.d1, FRAC_PI_2),
            (self.a2, 0.0, 0.0),
            (self.a3, 0.0, 0.0),
            (0.0, self.d4, FRAC_PI_2),
            (0.0, self.d5, -FRAC_PI_2),
            (0.0, self.d6, 0.0),
        ]
    }
}

/// Below this, sines, cosines and distances count as zero.
const EPS: f64 = 1e-10;

fn dh_matrix(theta: f64, a: f64, d: f64, alpha: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct,
        st,
        ct * ca,
        -ct * sa,
        a * st,
        0.0,
        sa,
        ca,
        d,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

fn to_isometry(m: &Matrix4<f64>) -> Isometry3<f64> {
    let r = Rotation3::from_matrix_unchecked(m.fixed_view::<3, 3>(0, 0).into_owned());
    Isometry3::from_parts(
        Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// `base` → `tool0` for joint angles `q` (radians).
pub fn forward(params: &UrParameters, q: &[f64; 6]) -> Isometry3<f64> {
    to_isometry(&forward_matrix(params, q))
}

/// The same as a homogeneous matrix (cheaper: no quaternion).
pub fn forward_matrix(params: &UrParameters, q: &[f64; 6]) -> Matrix4<f64> {
    let mut t = Matrix4::identity();
    for (qi, (a, d, alpha)) in q.iter().zip(params.dh()) {
        t *= dh_matrix(*qi, a, d, alpha);
    }
    t
}

/// Every joint solution for `base_from_tool0`, each angle in (−π, π]. Empty branches (out of
/// reach of that branch) are skipped; no solution at all is [`Error::Unreachable`], a target
/// on the wrist singularity (sin θ5 = 0) is [`Error::Singular`].
pub fn inverse(params: &UrParameters, base_from_tool0: &Isometry3<f64>) -> Result<Vec<[f64; 6]>> {
    let UrParameters {
        d1,
        a2,
        a3,
        d4,
        d5,
        d6,
    } = *params;
    let m = base_from_tool0.to_homogeneous();
    let x = Vector3::new(m[(0, 0)], m[(1, 0)], m[(2, 0)]);
    let y = Vector3::new(m[(0, 1)], m[(1, 1)], m[(2, 1)]);
    let z = Vector3::new(m[(0, 2)], m[(1, 2)], m[(2, 2)]);
    let p = Vector3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]);
    let p05 = p - z * d6;
    let r = p05.x.hypot(p05.y);
    if r < d4.abs() - EPS {
        return Err(Error::Unreachable(format!(
            "the wrist centre is {r:.4} m from the base axis, less than the shoulder offset d4 = {d4} m"
        )));
    }
    let phi = p05.y.atan2(p05.x);
    let delta = (d4 / r).clamp(-1.0, 1.0).asin();
    let mut solutions = Vec::with_capacity(8);
    let mut singular = false;
    for theta1 in [phi + delta, phi + PI - delta] {
        let (s1, c1) = theta1.sin_cos();
        let z1 = Vector3::new(s1, -c1, 0.0);
        let c5 = (z1.dot(&p) - d4) / d6;
        if c5.abs() > 1.0 + 1e-12 {
            continue;
        }
        let c5 = c5.clamp(-1.0, 1.0);
        for theta5 in [c5.acos(), -c5.acos()] {
            let s5 = theta5.sin();
            if s5.abs() < 1e-8 {
                singular = true;
                continue;
            }
            let theta6 = (-z1.dot(&y) / s5).atan2(z1.dot(&x) / s5);
            // Frame 1 from the base, and frames 4→6, to isolate the planar part T14.
            let t01 = dh_matrix(theta1, 0.0, d1, FRAC_PI_2);
            let t46 = dh_matrix(theta5, 0.0, d5, -FRAC_PI_2) * dh_matrix(theta6, 0.0, d6, 0.0);
            let (Some(t01_inv), Some(t46_inv)) = (t01.try_inverse(), t46.try_inverse()) else {
                continue;
            };
            let t14 = t01_inv * m * t46_inv;
            // T34 = Rz(θ4) Tz(d4) Rx(π/2): the d4 offset runs along frame 3's z, out of the
            // arm's plane, so the in-plane coordinates of T14's origin are frame 3's.
            let (px, py) = (t14[(0, 3)], t14[(1, 3)]);
            let theta234 = t14[(1, 0)].atan2(t14[(0, 0)]);
            let c3 = (px * px + py * py - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
            if c3.abs() > 1.0 + 1e-12 {
                continue;
            }
            let c3 = c3.clamp(-1.0, 1.0);
            for theta3 in [c3.acos(), -c3.acos()] {
                let s3 = theta3.sin();
                let theta2 = py.atan2(px) - (a3 * s3).atan2(a2 + a3 * c3);
                let theta4 = theta234 - theta2 - theta3;
                solutions.push([theta1, theta2, theta3, theta4, theta5, theta6].map(wrap));
            }
        }
    }
    if solutions.is_empty() {
        return Err(if singular {
            Error::Singular("wrist: joint 5 at 0 or π leaves joints 4 and 6 on one axis".into())
        } else {
            Error::Unreachable("the target is out of the arm's reach".into())
        });
    }
    Ok(solutions)
}

/// An angle in (−π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

/// Joint position limits, radians, per joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    pub lower: [f64; 6],
    pub upper: [f64; 6],
}

impl JointLimits {
    /// The UR10's: ±2π on every joint but the elbow, ±π there (ROS-I's `joint_limits.yaml`).
    pub const UR10: JointLimits = JointLimits {
        lower: [-TAU, -TAU, -PI, -TAU, -TAU, -TAU],
        upper: [TAU, TAU, PI, TAU, TAU, TAU],
    };
}

/// Which of the eight IK families a configuration belongs to: shoulder (wrist centre in front
/// of or behind the base's first axis), elbow (up or down) and wrist (flipped or not). Moving
/// between families means passing a singularity; a cell keeps its arm in one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Branch {
    pub shoulder_front: bool,
    pub elbow_positive: bool,
    pub wrist_positive: bool,
}

pub fn branch(params: &UrParameters, q: &[f64; 6]) -> Branch {
    let t = forward(params, q);
    let z = t.rotation * Vector3::z();
    let p05 = t.translation.vector - z * params.d6;
    let phi = p05.y.atan2(p05.x);
    Branch {
        shoulder_front: (q[0] - phi).cos() > 0.0,
        elbow_positive: q[2].sin() > 0.0,
        wrist_positive: q[4].sin() > 0.0,
    }
}

/// The IK solution nearest `current` (largest single-joint move smallest, then the sum), each
/// angle shifted by whole turns toward `current` inside the limits.
pub fn inverse_nearest(
    params: &UrParameters,
    limits: &JointLimits,
    base_from_tool0: &Isometry3<f64>,
    current: &[f64; 6],
) -> Result<[f64; 6]> {
    nearest_of(params, limits, base_from_tool0, current, |_| true).ok_or_else(|| {
        Error::LimitViolation("every IK solution is outside the joint limits".into())
    })
}

/// As [`inverse_nearest`], but only among solutions on `current`'s [`Branch`], so the arm
/// keeps its shoulder, elbow and wrist configuration (nearest in joint space can flip it over
/// the top, sweeping the upper arm through the cell).
pub fn inverse_on_branch(
    params: &UrParameters,
    limits: &JointLimits,
    base_from_tool0: &Isometry3<f64>,
    current: &[f64; 6],
) -> Result<[f64; 6]> {
    let want = branch(params, current);
    nearest_of(params, limits, base_from_tool0, current, |q| {
        branch(params, q) == want
    })
    .ok_or_else(|| {
        Error::Unreachable(format!(
            "no IK solution within the joint limits on the current arm configuration ({want:?})"
        ))
    })
}

fn nearest_of(
    params: &UrParameters,
    limits: &JointLimits,
    base_from_tool0: &Isometry3<f64>,
    current: &[f64; 6],
    accept: impl Fn(&[f64; 6]) -> bool,
) -> Option<[f64; 6]> {
    let mut best: Option<([f64; 6], f64, f64)> = None;
    for sol in inverse(params, base_from_tool0).ok()? {
        let mut q = [0.0; 6];
        let mut ok = true;
        for j in 0..6 {
            // Candidates θ + 2πk within the limits; the nearest to the current angle.
            let mut pick: Option<f64> = None;
            for k in -2..=2 {
                let v = sol[j] + TAU * f64::from(k);
                if v >= limits.lower[j] - EPS
                    && v <= limits.upper[j] + EPS
                    && pick.is_none_or(|p| (v - current[j]).abs() < (p - current[j]).abs())
                {
                    pick = Some(v);
                }
            }
            match pick {
                Some(v) => q[j] = v,
                None => ok = false,
            }
        }
        if !ok || !accept(&q) {
            continue;
        }
        let worst = (0..6)
            .map(|j| (q[j] - current[j]).abs())
            .fold(0.0, f64::max);
        let total: f64 = (0..6).map(|j| (q[j] - current[j]).abs()).sum();
        if best.is_none_or(|(_, w, t)| (worst, total) < (w, t)) {
            best = Some((q, worst, total));
        }
    }
    best.map(|(q, _, _)| q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_pose_matches_the_dh_closed_form() {
        // At q = 0 the UR10 stretches along −x: x = a2 + a3, y = −(d4 + d6), z = d1 − d5.
        let p = UrParameters::UR10;
        let t = forward(&p, &[0.0; 6]);
        let v = t.translation.vector;
        assert!((v.x - (p.a2 + p.a3)).abs() < 1e-12);
        assert!((v.y + p.d4 + p.d6).abs() < 1e-12);
        assert!((v.z - (p.d1 - p.d5)).abs() < 1e-12);
    }

    #[test]
    fn a_generic_pose_has_eight_solutions_that_all_reach_it() {
        let p = UrParameters::UR10;
        let q = [0.3, -1.2, 1.4, -1.9, -1.5, 0.7];
        let target = forward(&p, &q);
        let sols = inverse(&p, &target).expect("reachable");
        assert_eq!(sols.len(), 8);
        for s in &sols {
            let err = forward(&p, s).inverse() * target;
            assert!(
                err.translation.vector.norm() < 1e-9 && err.rotation.angle() < 1e-9,
                "{s:?}"
            );
        }
        assert!(
            sols.iter()
                .any(|s| (0..6).all(|j| (wrap(s[j] - q[j])).abs() < 1e-9))
        );
    }

    #[test]
    fn out_of_reach_targets_are_errors_and_singular_branches_are_left_out() {
        let p = UrParameters::UR10;
        let far = Isometry3::translation(3.0, 0.0, 0.5);
        assert!(matches!(inverse(&p, &far), Err(Error::Unreachable(_))));
        let inside = Isometry3::translation(0.0, 0.0, 0.3);
        assert!(matches!(inverse(&p, &inside), Err(Error::Unreachable(_))));
        // Joint 5 at zero: that shoulder branch is singular; the other still reaches the pose.
        let target = forward(&p, &[0.2, -1.0, 1.0, -1.0, 0.0, 0.3]);
        let sols = inverse(&p, &target).expect("the other branch reaches it");
        assert!(!sols.is_empty() && sols.len() <= 4);
        for s in &sols {
            assert!(s[4].sin().abs() > 1e-8);
            let err = forward(&p, s).inverse() * target;
            assert!(err.translation.vector.norm() < 1e-9 && err.rotation.angle() < 1e-9);
        }
    }

    #[test]
    fn nearest_solution_prefers_the_current_branch_and_turn() {
        let p = UrParameters::UR10;
        let q = [0.3 - TAU, -1.2, 1.4, -1.9, -1.5, 0.7 - TAU];
        let target = forward(&p, &q);
        let near = inverse_nearest(&p, &JointLimits::UR10, &target, &q).expect("solves");
        assert!((0..6).all(|j| (near[j] - q[j]).abs() < 1e-9), "{near:?}");
    }
}
