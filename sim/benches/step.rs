//! One world step with the UR10, the gripper and ten objects riding a moving belt, the arm
//! following a joint move. Prints steps per second and the real-time factor at 240 Hz.

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;
use std::time::Instant;
use twinpick_robot::motion::{DynamicLimits, plan_joint_move};
use twinpick_sim::world::ArmPath;
use twinpick_sim::{Scene, World};

fn busy_world() -> World {
    let scene = Scene::from_toml(
        "[conveyor]\nspeed_mps = 0.1\nlength_m = 8.0\n\
         [[random]]\ncount = 10\nregion_min_m = [0.5, -3.6]\nregion_max_m = [0.9, -1.6]\nseed = 5\n",
        Path::new("bench-scene.toml"),
    )
    .expect("scene");
    let mut world = World::new(scene).expect("world");
    world.run_for(1.0);
    world
}

/// Keeps the arm moving: a new joint move whenever the last one ends.
fn keep_moving(world: &mut World, toggle: &mut bool) {
    if world.path_remaining_s() > 0.0 {
        return;
    }
    let home = world.scene().robot.home_joints;
    let away = [
        home[0] + 1.5,
        home[1] + 0.4,
        home[2] - 0.5,
        home[3],
        home[4],
        home[5] + 1.0,
    ];
    let goal = if *toggle { home } else { away };
    *toggle = !*toggle;
    let start = world.joint_positions();
    if let Ok(traj) = plan_joint_move(start, goal, &DynamicLimits::UR10, 0.3) {
        world.follow(ArmPath::Joint(Box::new(traj)));
    }
}

fn bench(c: &mut Criterion) {
    let mut world = busy_world();
    let mut toggle = false;
    c.bench_function("world_step/ur10_gripper_10_objects_moving_belt", |b| {
        b.iter(|| {
            keep_moving(&mut world, &mut toggle);
            world.step();
        })
    });
    // The same stepping timed over ten simulated seconds, for the real-time factor.
    let mut world = busy_world();
    let steps = (10.0 / world.dt()).round() as u32;
    let started = Instant::now();
    for _ in 0..steps {
        keep_moving(&mut world, &mut toggle);
        world.step();
    }
    let wall = started.elapsed().as_secs_f64();
    let on_belt = world.truth().objects.len();
    println!(
        "10 s simulated ({steps} steps, {on_belt} objects) in {wall:.3} s: {:.0} steps/s, {:.1}x real time",
        f64::from(steps) / wall,
        10.0 / wall
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
