//! UR10 kinematics speed: forward kinematics of the full chain, and the closed-form inverse
//! (all eight branches, and the nearest solution within the joint limits).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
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
}

criterion_group!(kinematics, benches);
criterion_main!(kinematics);
