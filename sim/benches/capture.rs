//! `XtionSim::capture()` at 640x480 with the UR10 and ten objects in view: frames per second
//! on whatever Vulkan adapter there is (Mesa's software lavapipe on a machine without a GPU).

use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;
use std::time::Instant;
use twinpick_frame::Camera;
use twinpick_sim::world::share;
use twinpick_sim::{Scene, World, XtionSim};

fn camera() -> XtionSim {
    // The arm reaching over the belt, ten objects under it.
    let scene = Scene::from_toml(
        "[robot]\nhome_joints = [2.9, -1.3, 1.7, -1.97, -1.57, 0.0]\n\
         [[random]]\ncount = 10\nregion_min_m = [0.55, -0.45]\nregion_max_m = [0.85, 0.45]\nseed = 2\n",
        Path::new("bench-scene.toml"),
    )
    .expect("scene");
    let world = share(World::new(scene).expect("world"));
    world.lock().expect("world").run_for(0.2);
    XtionSim::new(world).expect("a Vulkan adapter")
}

fn bench(c: &mut Criterion) {
    let mut camera = camera();
    let adapter = camera.adapter_name().to_string();
    // Warm-up: the first frame allocates the targets.
    camera.capture().expect("frame");
    c.bench_function("xtion_capture/640x480_ur10_10_objects", |b| {
        b.iter(|| camera.capture().expect("frame"))
    });
    let frames = 30;
    let started = Instant::now();
    for _ in 0..frames {
        camera.capture().expect("frame");
    }
    let wall = started.elapsed().as_secs_f64();
    println!(
        "{frames} frames on {adapter}: {:.1} ms per frame, {:.1} frames/s",
        wall * 1e3 / f64::from(frames),
        f64::from(frames) / wall
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
