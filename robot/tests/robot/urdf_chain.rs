//! The UR10 URDF (assets/ur10/ur10.urdf) read through urdf-rs: its chain from `base` to `tool0`
//! is the controller's DH kinematics, its limits are the UR10's, and its Jacobian is the
//! derivative of its forward kinematics.

use nalgebra::Isometry3;
use proptest::prelude::*;
use std::f64::consts::PI;
use std::path::PathBuf;
use twinpick_robot::chain::SerialChain;
use twinpick_robot::ur::{UrParameters, forward};

fn urdf() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/ur10/ur10.urdf")
}

fn chain(tip: &str) -> SerialChain {
    SerialChain::from_urdf_file(&urdf(), "base", tip).unwrap_or_else(|e| panic!("{e}"))
}

fn gap(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let e = a.inverse() * b;
    (e.translation.vector.norm(), e.rotation.angle())
}

#[test]
fn names_and_limits_are_the_ur10s() {
    let c = chain("tool0");
    let names: Vec<&str> = c.movable().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint"
        ]
    );
    let velocity: Vec<f64> = c.movable().map(|j| j.max_velocity).collect();
    let effort: Vec<f64> = c.movable().map(|j| j.max_effort).collect();
    assert!((velocity[0] - 2.0 * PI / 3.0).abs() < 1e-6 && (velocity[5] - PI).abs() < 1e-6);
    assert_eq!(effort, [330.0, 330.0, 150.0, 56.0, 56.0, 56.0]);
    let elbow = c.movable().nth(2).expect("elbow");
    assert!((elbow.upper - PI).abs() < 1e-9);
    // The TCP sits 0.16 m along tool0's z.
    let tcp = chain("tcp").forward(&[0.0; 6]).expect("six values");
    let tool0 = c.forward(&[0.0; 6]).expect("six values");
    let offset = tool0.inverse() * tcp;
    assert!((offset.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 0.16)).norm() < 1e-12);
}

#[test]
fn wrong_inputs_are_named() {
    let err = SerialChain::from_urdf_file(&urdf(), "base", "gripper")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no link named `gripper`") && err.ends_with("ur10.urdf"),
        "{err}"
    );
    let err = chain("tool0").forward(&[0.0; 5]).unwrap_err().to_string();
    assert!(err.contains("6 moving joints, got 5"), "{err}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn base_to_tool0_equals_the_dh_kinematics(q in prop::array::uniform6(-2.0 * PI..2.0 * PI)) {
        let (dp, da) = gap(&chain("tool0").forward(&q).expect("six values"), &forward(&UrParameters::UR10, &q));
        prop_assert!(dp < 1e-9 && da < 1e-9, "{dp} m, {da} rad");
    }

    #[test]
    fn jacobian_is_the_derivative_of_forward_kinematics(q in prop::array::uniform6(-PI..PI)) {
        let c = chain("tcp");
        let jac = c.jacobian(&q).expect("six values");
        let t0 = c.forward(&q).expect("six values");
        let h = 1e-6;
        for j in 0..6 {
            let mut qh = q;
            qh[j] += h;
            let t1 = c.forward(&qh).expect("six values");
            let lin = (t1.translation.vector - t0.translation.vector) / h;
            let ang = (t1.rotation * t0.rotation.inverse()).scaled_axis() / h;
            for k in 0..3 {
                prop_assert!((jac[(k, j)] - lin[k]).abs() < 1e-5, "linear {k} of joint {j}");
                prop_assert!((jac[(k + 3, j)] - ang[k]).abs() < 1e-5, "angular {k} of joint {j}");
            }
        }
    }
}

#[test]
fn damped_least_squares_reaches_what_the_closed_form_reaches() {
    use twinpick_robot::chain::DlsConfig;
    let c = chain("tool0");
    let q = [0.3, -1.2, 1.4, -1.9, -1.5, 0.7];
    let target = forward(&UrParameters::UR10, &q);
    let start = [0.4, -1.1, 1.3, -2.0, -1.4, 0.8];
    let solved = c
        .inverse_dls(&target, &start, &DlsConfig::default())
        .expect("converges");
    let (dp, da) = gap(&c.forward(&solved).expect("six values"), &target);
    assert!(dp < 1e-9 && da < 1e-9, "{dp} m, {da} rad");
    let far = Isometry3::translation(3.0, 0.0, 0.5);
    let err = c
        .inverse_dls(&far, &start, &DlsConfig::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("no convergence"), "{err}");
}
