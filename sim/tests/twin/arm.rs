//! The simulated UR10 follows the robot crate's plans, as the controller does: within a
//! millimetre at the TCP, and it stops itself when it hits the cell.

use crate::support::world;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::f64::consts::PI;
use twinpick_robot::motion::{DynamicLimits, plan_joint_move};
use twinpick_robot::ur::{JointLimits, UrParameters, forward, inverse_on_branch};
use twinpick_robot::{Arm, ArmError, MoveSpeed, PathMove, PathTarget};
use twinpick_sim::world::ArmPath;
use twinpick_sim::world::{lock, share};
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

/// Steps until the arm has arrived at the end of what it follows; sim seconds taken.
fn time_to_arrive(w: &mut twinpick_sim::World) -> f64 {
    let t0 = w.time_s();
    while w.path_remaining_s() > 0.0 && w.time_s() - t0 < 60.0 {
        w.step();
    }
    w.time_s() - t0
}

/// Distance from `q` to the polyline through `path`, rad (joint space).
fn off_path(q: &[f64; 6], path: &[[f64; 6]]) -> f64 {
    path.windows(2)
        .map(|ab| {
            let (a, b) = (ab[0], ab[1]);
            let d: Vec<f64> = (0..6).map(|k| b[k] - a[k]).collect();
            let len2: f64 = d.iter().map(|v| v * v).sum();
            let t = if len2 > 0.0 {
                ((0..6).map(|k| (q[k] - a[k]) * d[k]).sum::<f64>() / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (0..6)
                .map(|k| (q[k] - (a[k] + t * d[k])).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_speed_slider_slows_the_move_along_the_same_path() {
    let goal = [PI * 0.9, -1.2, 1.9, -2.2, -PI / 2.0, 0.7];
    let run = |fraction: f64| {
        let mut w = world("");
        let start = w.joint_positions();
        let traj = plan_joint_move(start, goal, &DynamicLimits::UR10, 1.0).expect("plans");
        w.set_speed_fraction(fraction);
        w.follow(ArmPath::Joint(Box::new(traj.clone())));
        let mut path = vec![start];
        let mut fastest: f64 = 0.0;
        let t0 = w.time_s();
        while w.path_remaining_s() > 0.0 && w.time_s() - t0 < 60.0 {
            w.step();
            path.push(w.joint_positions());
            fastest = fastest.max(w.joint_velocities()[0].abs());
        }
        (w.time_s() - t0, traj.duration_secs, path, fastest)
    };
    let (full, planned, path_full, v_full) = run(1.0);
    let (half, _, path_half, v_half) = run(0.5);
    let off = path_half
        .iter()
        .map(|q| off_path(q, &path_full))
        .fold(0.0, f64::max);
    eprintln!(
        "planned {planned:.3} s; full {full:.3} s, half {half:.3} s; half speed off the full \
         speed path by {off:.2e} rad at most; fastest joint 1 {v_full:.3} and {v_half:.3} rad/s"
    );
    assert!((full - planned).abs() < 0.01, "{full} against {planned}");
    // The slider ramps down from full over its first steps: a little under twice as long.
    assert!(
        half > 1.9 * planned && half < 2.0 * planned + 0.01,
        "at half speed {half} s for a {planned} s plan"
    );
    assert!(
        (v_half - 0.5 * v_full).abs() < 0.05 * v_full,
        "{v_half} against {v_full}"
    );
    assert!(off < 2e-3, "the slowed arm left the path by {off} rad");
    let mut w = world("");
    let start = w.joint_positions();
    let traj = plan_joint_move(start, goal, &DynamicLimits::UR10, 1.0).expect("plans");
    // At 0 the arm waits on its path, and goes on when the slider comes back.
    w.set_speed_fraction(0.0);
    w.follow(ArmPath::Joint(Box::new(traj)));
    for _ in 0..480 {
        w.step();
    }
    let paused = w.joint_positions();
    assert!(w.path_remaining_s() > 0.0);
    w.step();
    let still = w
        .joint_positions()
        .iter()
        .zip(&paused)
        .all(|(a, b)| (a - b).abs() < 1e-4);
    assert!(still, "the arm moved at speed 0");
    w.set_speed_fraction(1.0);
    assert!(time_to_arrive(&mut w) < planned + 1.0);
}

/// A joint move over the belt and a line down from there, blended within `blend_m` into each
/// other.
fn over_and_down(blend_m: f64) -> ([f64; 6], Isometry3<f64>, Vec<PathMove>) {
    let over = [0.4, -1.2, 1.5, -1.87, -PI / 2.0, 0.0];
    let mut below = tcp_of(&over);
    below.translation.vector.z -= 0.3;
    let moves = vec![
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
    ];
    (over, below, moves)
}

fn quick() -> MoveSpeed {
    MoveSpeed {
        scale: 1.0,
        max_tool_speed_mps: 1.0,
        tool_acceleration_mps2: 4.0,
    }
}

#[test]
fn a_blended_path_ends_on_its_target_sooner_than_its_moves_one_by_one() {
    let (over, below, moves) = over_and_down(0.1);
    let one_by_one = {
        let shared = share(world(""));
        let mut arm = SimArm::new(shared.clone());
        arm.move_joints(over, quick(), 30.0).expect("over");
        arm.move_linear(below, quick(), 30.0).expect("down");
        lock(&shared).time_s()
    };
    let shared = share(world(""));
    let mut arm = SimArm::new(shared.clone());
    arm.move_path(&moves, quick(), 30.0).expect("the path runs");
    let blended = lock(&shared).time_s();
    let at = arm.tcp_pose().expect("tcp");
    let off = (at.translation.vector - below.translation.vector).norm();
    assert!(off < 2e-3, "ended {:.1} mm off its target", off * 1e3);
    assert!(
        blended < one_by_one - 0.1,
        "blended {blended:.2} s, one by one {one_by_one:.2} s"
    );
}

#[test]
fn a_path_with_a_goal_beyond_a_joint_limit_is_refused_before_it_moves() {
    let shared = share(world(""));
    let mut arm = SimArm::new(shared.clone());
    let (mut over, _, mut moves) = over_and_down(0.1);
    over[3] = 7.0;
    moves[0].target = PathTarget::Joints(over);
    let start = arm.joint_positions().expect("joints");
    let err = arm
        .move_path(&moves, quick(), 30.0)
        .expect_err("beyond joint 4's limit");
    assert!(
        matches!(err, ArmError::LimitViolation(ref m) if m.contains("joint 4")),
        "{err}"
    );
    assert_eq!(arm.joint_positions().expect("joints"), start);
    // Overlapping blends are the planner's refusal, named as such.
    let (_, _, mut moves) = over_and_down(0.1);
    moves[0].blend_m = 5.0;
    let err = arm.move_path(&moves, quick(), 30.0).expect_err("overlap");
    assert!(err.to_string().contains("would overlap"), "{err}");
}
