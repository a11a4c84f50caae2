//! UR10 kinematics speed: forward kinematics of the full chain, and the closed-form inverse
//! (all eight branches, and the nearest solution within the joint limits), and a planned pick.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use twinpick_robot::pick::{PickConfig, PickPlanner};
use twinpick_robot::ur::{
    JointLimits, UrParameters, forward, forward_matrix, inverse, inverse_nearest,
};

fn benches(c: &mut Criterion) {
    let p = UrParameters::UR10;
    let q = [0.3, -1.2, 1.4, -1.9, -1.5, 0.7];
    let target = forward(&p, &q);
    c.bench_function("fk/matrix", |b| {
        b.iter(|| forward_matrix(&p, black_box(&q)))
    });
    c.bench_function("fk/isometry", |b| b.iter(|| forward(&p, black_box(&q))));
    c.bench_function("ik/all_solutions", |b| {
        b.iter(|| inverse(&p, black_box(&target)))
    });
    c.bench_function("ik/nearest_within_limits", |b| {
        b.iter(|| inverse_nearest(&p, &JointLimits::UR10, black_box(&target), &q))
    });
    // A whole top-down pick: pre-grasp, descend, lift, transfer, retreat, home, sampled at
    // 100 Hz with IK every 5 mm on the lines, and every sample checked against the envelope.
    let planner = PickPlanner::ur10(PickConfig::default());
    let home = PickConfig::default().home_joints;
    c.bench_function("pick/plan_and_check", |b| {
        b.iter(|| planner.plan(home, black_box([0.6, -0.2, 0.08])))
    });
}

criterion_group!(kinematics, benches);
criterion_main!(kinematics);
