//! The simulated UR10 follows the robot crate's plans, as the controller does: within a
//! millimetre at the TCP, and it stops itself when it hits the cell.

use crate::support::world;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::f64::consts::PI;
use twinpick_robot::motion::{DynamicLimits, plan_joint_move};
use twinpick_robot::ur::{JointLimits, UrParameters, forward, inverse_on_branch};
use twinpick_robot::{Arm, ArmError, MoveSpeed};
use twinpick_sim::world::ArmPath;
use twinpick_sim::world::share;
use twinpick_sim::{EventKind, SimArm};

fn tcp_of(q: &[f64; 6]) -> Isometry3<f64> {
    forward(&UrParameters::UR10, q) * Translation3::new(0.0, 0.0, 0.16)
}

/// Largest TCP distance from the plan while following it, metres.
fn tracking_error(speed_scale: f64) -> f64 {
    let mut w = world("");
    let start = w.joint_positions();
    let goal = [PI * 0.9, -1.2, 1.9, -2.2, -PI / 2.0, 0.7];
    let traj = plan_joint_move(start, goal, &DynamicLimits::UR10, speed_scale).expect("plans");
    let duration = traj.duration_secs;
    w.follow(ArmPath::Joint(Box::new(traj.clone())));
    let dt = w.dt();
    let mut worst: f64 = 0.0;
    let steps = (duration / dt).ceil() as usize + 120;
    for k in 1..=steps {
        w.step();
        // The servo's target for this step was the plan at its start; the joints get there
        // by its end, so compare with the plan one step on.
        let planned = tcp_of(&traj.position((k as f64 * dt).min(duration)));
        let actual = w.tcp_pose();
        let e = (actual.translation.vector - planned.translation.vector).norm();
        worst = worst.max(e);
    }
    worst
}

#[test]
fn the_tcp_follows_a_joint_move_within_a_millimetre() {
    for scale in [0.3, 1.0] {
        let e = tracking_error(scale);
        eprintln!("scale {scale}: {:.3} mm", e * 1e3);
        assert!(
            e < 1e-3,
            "at {scale} of full speed the TCP strayed {:.3} mm",
            e * 1e3
        );
    }
}

#[test]
fn the_world_and_the_robot_crate_agree_on_the_tcp() {
    let w = world("");
    let q = w.joint_positions();
    let d = (w.tcp_pose().translation.vector - tcp_of(&q).translation.vector).norm();
    assert!(d < 1e-5, "{d}");
}

fn down_at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(PI, 0.0, 0.0),
    )
}

#[test]
fn driving_the_gripper_into_the_belt_is_a_protective_stop() {
    let shared = share(world(""));
    let mut arm = SimArm::new(shared.clone());
    let p = UrParameters::UR10;
    let q = arm.joint_positions().expect("joints");
    let above = inverse_on_branch(
        &p,
        &JointLimits::UR10,
        &(down_at(0.7, 0.0, 0.3) * Translation3::new(0.0, 0.0, -0.16)),
        &q,
    )
    .expect("reachable");
    arm.move_joints(above, MoveSpeed::default(), 30.0)
        .expect("moves");
    // 3 cm into the belt's surface.
    let err = arm
        .move_linear(down_at(0.7, 0.0, -0.03), MoveSpeed::default(), 30.0)
        .unwrap_err();
    assert!(
        matches!(err, ArmError::ProtectiveStop(ref m) if m.contains("belt")),
        "{err}"
    );
    {
        let w = shared.lock().expect("world");
        assert!(
            w.events()
                .iter()
                .any(|e| matches!(e.kind, EventKind::ProtectiveStop { .. }))
        );
        let z = w.tcp_pose().translation.z;
        assert!(
            z > -0.025,
            "it stopped when the fingertips met the surface, at {z}"
        );
    }
    // Refused until unlocked, as on the real controller; then it backs off.
    let up = down_at(0.7, 0.0, 0.3);
    assert!(matches!(
        arm.move_linear(up, MoveSpeed::default(), 30.0),
        Err(ArmError::ProtectiveStop(_))
    ));
    shared.lock().expect("world").unlock_protective_stop();
    arm.move_linear(up, MoveSpeed::default(), 30.0)
        .expect("moves after unlock");
    let z = arm.tcp_pose().expect("pose").translation.z;
    assert!((z - 0.3).abs() < 1e-3, "{z}");
}

#[test]
fn a_goal_outside_the_joint_limits_is_refused_before_moving() {
    let mut arm = SimArm::new(share(world("")));
    let err = arm
        .move_joints([0.0, 0.0, 4.0, 0.0, 0.0, 0.0], MoveSpeed::default(), 5.0)
        .unwrap_err();
    assert!(
        matches!(err, ArmError::LimitViolation(ref m) if m.contains("joint 3")),
        "{err}"
    );
}

#[test]
fn a_move_that_cannot_finish_in_time_times_out() {
    let mut arm = SimArm::new(share(world("")));
    let q = arm.joint_positions().expect("joints");
    let goal = [q[0] + 2.0, q[1], q[2], q[3], q[4], q[5]];
    let err = arm
        .move_joints(goal, MoveSpeed::default(), 0.5)
        .unwrap_err();
    assert!(matches!(err, ArmError::Timeout { .. }), "{err}");
}

#[test]
fn lowering_the_gripper_onto_the_bin_wall_is_a_protective_stop() {
    let shared = share(world(""));
    let mut arm = SimArm::new(shared.clone());
    let (x, y, rim) = {
        let w = shared.lock().expect("world");
        let bin = &w.scene().bin;
        // Over the middle of the bin's +x wall.
        (
            bin.centre_m[0] + (bin.size_m[0] + bin.wall_m) / 2.0,
            bin.centre_m[1],
            bin.centre_m[2] + bin.size_m[2],
        )
    };
    let q = arm.joint_positions().expect("joints");
    let above = inverse_on_branch(
        &UrParameters::UR10,
        &JointLimits::UR10,
        &(down_at(x, y, rim + 0.3) * Translation3::new(0.0, 0.0, -0.16)),
        &q,
    )
    .expect("reachable");
    arm.move_joints(above, MoveSpeed::default(), 30.0)
        .expect("moves");
    let err = arm
        .move_linear(down_at(x, y, rim - 0.2), MoveSpeed::default(), 30.0)
        .unwrap_err();
    assert!(
        matches!(err, ArmError::ProtectiveStop(ref m) if m.contains("bin")),
        "{err}"
    );
}
