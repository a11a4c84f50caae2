//! One world step with the UR10, the gripper and ten objects riding a moving belt, the arm
//! following a joint move. Prints steps per second and the real-time factor at 240 Hz.

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;
use std::time::{Duration, Instant};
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

/// Steps timed in fresh worlds, at most ten simulated seconds each, so that every timed step
/// has the ten objects on the belt (left running, they ride off its end onto the floor and
/// fall asleep, which is cheaper).
fn timed_steps(n: u64) -> Duration {
    let per_world = 2400;
    let mut total = Duration::ZERO;
    let mut left = n;
    let mut toggle = false;
    while left > 0 {
        let mut world = busy_world();
        let steps = left.min(per_world);
        let started = Instant::now();
        for _ in 0..steps {
            keep_moving(&mut world, &mut toggle);
            world.step();
        }
        total += started.elapsed();
        left -= steps;
    }
    total
}

fn bench(c: &mut Criterion) {
    c.bench_function("world_step/ur10_gripper_10_objects_moving_belt", |b| {
        b.iter_custom(timed_steps)
    });
    let steps = 2400;
    let wall = timed_steps(steps).as_secs_f64();
    println!(
        "10 s simulated ({steps} steps at 240 Hz, 10 objects on the belt): {wall:.3} s, {:.0} steps/s, {:.1}x real time",
        steps as f64 / wall,
        10.0 / wall
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
