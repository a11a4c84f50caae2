//! Properties of the UR10's closed-form kinematics over random configurations away from the
//! singular sets (sin q5 = 0 wrist; sin q3 = 0 elbow stretched or folded; wrist centre near the
//! shoulder axis), where angles stop being determined and precision with them.

use nalgebra::Isometry3;
use proptest::prelude::*;
use std::f64::consts::{PI, TAU};
use twinpick_robot::ur::{JointLimits, UrParameters, forward, inverse, inverse_nearest};

fn regular(q: &[f64; 6]) -> bool {
    let p = UrParameters::UR10;
    let t = forward(&p, q);
    let z = t.rotation * nalgebra::Vector3::z();
    let wrist = t.translation.vector - z * p.d6;
    q[4].sin().abs() > 0.1 && q[2].sin().abs() > 0.05 && wrist.xy().norm() > p.d4 + 0.05
}

fn close(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let e = a.inverse() * b;
    (e.translation.vector.norm(), e.rotation.angle())
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn every_ik_solution_reaches_the_pose(q in prop::array::uniform6(-PI..PI)) {
        prop_assume!(regular(&q));
        let p = UrParameters::UR10;
        let target = forward(&p, &q);
        let solutions = inverse(&p, &target).expect("a pose the arm reached is reachable");
        prop_assert!(!solutions.is_empty() && solutions.len() <= 8);
        for s in &solutions {
            let (dp, da) = close(&forward(&p, s), &target);
            prop_assert!(dp < 1e-9 && da < 1e-9, "solution {s:?}: {dp} m, {da} rad");
        }
        // ... and the configuration it came from is among them.
        prop_assert!(solutions.iter().any(|s| (0..6).all(|j| angle_diff(s[j], q[j]) < 1e-7)));
    }

    #[test]
    fn nearest_solution_to_the_start_is_the_start(q in prop::array::uniform6(-PI..PI)) {
        prop_assume!(regular(&q));
        let p = UrParameters::UR10;
        let near = inverse_nearest(&p, &JointLimits::UR10, &forward(&p, &q), &q).expect("solves");
        prop_assert!((0..6).all(|j| (near[j] - q[j]).abs() < 1e-7), "{near:?} vs {q:?}");
    }
}
