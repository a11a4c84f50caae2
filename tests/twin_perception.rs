//! Perception on the twin's frames: every rendered family located where ground truth has it.
//! Here rather than in the twin's own tests, because the twin knows nothing of perception.

use nalgebra::Point3;
use std::path::Path;
use twinpick_perception::{Pipeline, PipelineConfig};
use twinpick_sim::objects::Shape;
use twinpick_sim::world::share;
use twinpick_sim::{Scene, World, XtionSim};

/// The camera 1.2 m over a wide still belt, looking straight down, with `objects` on it.
fn world_with(objects: &[(&str, &str, [f64; 2])]) -> World {
    let mut text = String::from(
        "[conveyor]\nwidth_m = 3.0\nlength_m = 4.0\nrail_height_m = 0.0\ncentre_m = [0.7, 0.0, 0.0]\n\
         [camera]\nposition_m = [0.7, 0.0, 1.2]\nlook_at_m = [0.7, 0.0, 0.0]\n[camera.noise]\nseed = 3\n",
    );
    for (k, (family, instance, xy)) in objects.iter().enumerate() {
        text += &format!(
            "[[object]]\nfamily = \"{family}\"\ninstance = \"{instance}\"\nxy_m = [{}, {}]\nyaw_deg = {}\n",
            xy[0],
            xy[1],
            25.0 * k as f64
        );
    }
    let scene = Scene::from_toml(&text, Path::new("test-scene.toml")).expect("valid scene");
    World::new(scene).expect("world builds")
}

fn locate_within_5_mm(placed: &[(&str, &str, [f64; 2])]) {
    let shared = share(world_with(placed));
    shared.lock().expect("world").run_for(0.3);
    let truth: Vec<[f64; 2]> = {
        let w = shared.lock().expect("world");
        (0..placed.len())
            .map(|i| {
                let model = w.object_model(i).expect("model");
                let pose = w.object_pose(i).expect("pose");
                // The footprint's centre: the middle of the mesh's extent (a banana's lies
                // inside its curve), but a mug's is its cup's axis, handle aside.
                let (lo, hi) = model.mesh().bounds();
                let centre = match model.spec.shape {
                    Shape::Mug { .. } => [0.0, 0.0],
                    _ => [
                        f64::from(lo[0] + hi[0]) / 2.0,
                        f64::from(lo[1] + hi[1]) / 2.0,
                    ],
                };
                let h = model.spec.shape.height_m();
                let p = pose * Point3::new(centre[0], centre[1], h / 2.0);
                [p.x, p.y]
            })
            .collect()
    };
    let mut camera = XtionSim::new(shared).expect("camera");
    let base_from_camera = camera.config.base_from_camera();
    let (frame, _) = camera.capture_with_ids().expect("frame");
    let perception = Pipeline::new(PipelineConfig::default())
        .expect("pipeline")
        .run_frame(&frame)
        .expect("perceives");
    for (k, t) in truth.iter().enumerate() {
        let nearest = perception
            .objects
            .iter()
            .filter_map(|o| {
                let c = o.support.as_ref()?.center_on_plane_m;
                let p = base_from_camera * Point3::new(c[0], c[1], c[2]);
                Some((p.x - t[0]).hypot(p.y - t[1]))
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < 0.005,
            "{}: nearest detection {:.1} mm away",
            placed[k].1,
            nearest * 1e3
        );
    }
}

#[test]
fn perception_locates_every_rendered_object_within_5_mm() {
    locate_within_5_mm(&[
        ("soda_can", "soda_can_1", [0.6, -0.25]),
        ("food_can", "food_can_3", [0.85, -0.2]),
        ("cereal_box", "cereal_box_2", [0.65, 0.1]),
        ("ball", "ball_2", [0.85, 0.2]),
        ("bowl", "bowl_1", [0.6, 0.35]),
        ("water_bottle", "water_bottle_1", [0.85, 0.4]),
    ]);
    locate_within_5_mm(&[
        ("coffee_mug", "coffee_mug_1", [0.6, -0.3]),
        ("apple", "apple_1", [0.85, -0.25]),
        ("orange", "orange_2", [0.6, 0.0]),
        ("lemon", "lemon_1", [0.85, 0.05]),
        ("banana", "banana_1", [0.6, 0.3]),
    ]);
}
