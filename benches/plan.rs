//! The cell's pick planner: a whole top-down pick (pre-grasp, approach, descend, lift, clear,
//! transfer, lower, retreat, home) planned from the home joints, every move sampled and held
//! to the safety envelope, and the arm's links kept clear of the cell's fixtures; and the
//! same pick with its corners blended (the two blended paths planned whole and checked too).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Isometry3, Point3};
use std::hint::black_box;
use std::sync::Arc;
use twinpick::cell::arm_body::ArmBody;
use twinpick::cell::blends::BlendInput;
use twinpick::cell::config::CellConfig;
use twinpick::cell::grasp::Grasp;
use twinpick::cell::plan::Planner;

fn benches(c: &mut Criterion) {
    let config = CellConfig::default();
    let body = Arc::new(ArmBody::for_cell(&config).expect("the shipped UR10 description"));
    let tool0_from_tcp = Isometry3::translation(0.0, 0.0, 0.16);
    let planner = Planner::for_cell(&config, tool0_from_tcp, body);
    let grasp = Grasp {
        tcp_m: Point3::new(0.6, -0.2, 0.08),
        yaw_rad: 0.0,
    };
    let release_z = config.bin.over_m[2] - 0.1;
    let blends = BlendInput {
        blend_m: 0.1,
        speed_scale: config.motion.speed_scale,
        held_below_tcp_m: 0.06,
        others_top_z_m: 0.1,
    };
    planner
        .pick(config.home_joints, &grasp, release_z, &config, None)
        .expect("the benched pick is plannable");
    let blended = planner
        .pick(
            config.home_joints,
            &grasp,
            release_z,
            &config,
            Some(&blends),
        )
        .expect("the benched pick is plannable");
    assert!(
        blended.approach.is_some() && blended.carry.is_some(),
        "{:?}",
        blended.unblended
    );
    c.bench_function("pick/plan_and_check", |b| {
        b.iter(|| {
            planner.pick(
                config.home_joints,
                black_box(&grasp),
                release_z,
                &config,
                None,
            )
        })
    });
    c.bench_function("pick/plan_and_check_blended", |b| {
        b.iter(|| {
            planner.pick(
                config.home_joints,
                black_box(&grasp),
                release_z,
                &config,
                Some(&blends),
            )
        })
    });
}

criterion_group!(plan, benches);
criterion_main!(plan);
