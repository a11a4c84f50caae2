//! Perception on the twin's frames: every rendered family located where ground truth has it,
//! and the belt found as the support plane with no region of interest, from camera poses that
//! see the floor around it. Here rather than in the twin's own tests, because the twin knows
//! nothing of perception.

use nalgebra::Point3;
use std::path::Path;
use twinpick_perception::plane_choice::PlaneChoice;
use twinpick_perception::{Perception, Pipeline, PipelineConfig};
use twinpick_sim::objects::Shape;
use twinpick_sim::world::share;
use twinpick_sim::{Scene, World, XtionSim};

/// The camera 1.2 m over a belt wider than its view, looking straight down.
const WIDE_BELT: &str = "[conveyor]\nwidth_m = 3.0\nlength_m = 4.0\nrail_height_m = 0.0\n\
    centre_m = [0.7, 0.0, 0.0]\n[camera]\nposition_m = [0.7, 0.0, 1.2]\nlook_at_m = [0.7, 0.0, 0.0]\n\
    [camera.noise]\nseed = 3\n";

/// The scene `header` (conveyor and camera) with `objects` on its belt.
fn world_with(header: &str, objects: &[(&str, &str, [f64; 2])]) -> World {
    let mut text = String::from(header);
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

/// Perceives the scene with `config` and checks that every placed object was found within
/// 5 mm of where it stands.
fn locate_within_5_mm(
    header: &str,
    placed: &[(&str, &str, [f64; 2])],
    config: PipelineConfig,
) -> Perception {
    let shared = share(world_with(header, placed));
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
    let perception = Pipeline::new(config)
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
            "{}: nearest detection {:.1} mm away (support plane {:?})",
            placed[k].1,
            nearest * 1e3,
            perception.plane,
        );
    }
    perception
}

#[test]
fn perception_locates_every_rendered_object_within_5_mm() {
    let config = PipelineConfig::default;
    locate_within_5_mm(
        WIDE_BELT,
        &[
            ("soda_can", "soda_can_1", [0.6, -0.25]),
            ("food_can", "food_can_3", [0.85, -0.2]),
            ("cereal_box", "cereal_box_2", [0.65, 0.1]),
            ("ball", "ball_2", [0.85, 0.2]),
            ("bowl", "bowl_1", [0.6, 0.35]),
            ("water_bottle", "water_bottle_1", [0.85, 0.4]),
        ],
        config(),
    );
    locate_within_5_mm(
        WIDE_BELT,
        &[
            ("coffee_mug", "coffee_mug_1", [0.6, -0.3]),
            ("apple", "apple_1", [0.85, -0.25]),
            ("orange", "orange_2", [0.6, 0.0]),
            ("lemon", "lemon_1", [0.85, 0.05]),
            ("banana", "banana_1", [0.6, 0.3]),
        ],
        config(),
    );
}

/// The cell's own belt (0.6 m across, its top at z = 0) and floor (0.75 m below it), seen by a
/// camera at `position_m` looking at `look_at_m`.
fn cell_seen_from(position_m: [f64; 3], look_at_m: [f64; 3]) -> String {
    format!(
        "[camera]\nposition_m = {position_m:?}\nlook_at_m = {look_at_m:?}\n[camera.noise]\nseed = 5\n"
    )
}

const ON_THE_CELL_BELT: [(&str, &str, [f64; 2]); 4] = [
    ("soda_can", "soda_can_1", [0.6, -0.15]),
    ("coffee_mug", "coffee_mug_1", [0.8, 0.1]),
    ("apple", "apple_1", [0.6, 0.2]),
    ("cereal_box", "cereal_box_2", [0.8, -0.25]),
];

/// With no region of interest, from straight above (as `assets/scenes/cell.toml` has it),
/// from higher up and from two slanted poses, the floor in view around the belt each time: the
/// support plane is the belt's, every object is found where it stands, and nothing belt-sized
/// comes out as an object.
#[test]
fn the_belt_is_the_support_plane_with_the_floor_in_view() {
    let poses = [
        ([0.7, 0.0, 1.3], [0.7, 0.0, 0.0]),
        ([0.7, 0.0, 1.7], [0.7, 0.0, 0.0]),
        ([1.2, 0.0, 1.3], [0.7, 0.0, 0.0]),
        ([0.7, -0.45, 1.4], [0.7, 0.1, 0.0]),
    ];
    for (position, look_at) in poses {
        let header = cell_seen_from(position, look_at);
        let perception = locate_within_5_mm(&header, &ON_THE_CELL_BELT, PipelineConfig::default());
        // The camera's distance to the belt's top (z = 0) is its height, as the plane is level.
        let distance = perception.plane.offset;
        assert!(
            (distance - position[2]).abs() < 0.01,
            "from {position:?}: the support plane is {distance:.3} m from the camera, the belt {:.3} m",
            position[2]
        );
        // The rails are long thin clusters along the belt; the belt itself, with what stands
        // on it, would be wide in two directions.
        for object in &perception.objects {
            let mut extent = object.shape.obb.extent_m;
            extent.sort_by(f64::total_cmp);
            assert!(
                extent[1] < 0.3,
                "from {position:?}: an object {:.2} by {:.2} m, the belt taken for one",
                extent[2],
                extent[1]
            );
        }
    }
}

/// The case above that PCL's rule gets wrong: from straight above, the floor's voxels outnumber
/// the belt's, and the largest plane is the floor, 2.05 m away.
#[test]
fn the_largest_plane_in_view_of_the_cell_is_the_floor() {
    let header = cell_seen_from([0.7, 0.0, 1.3], [0.7, 0.0, 0.0]);
    let shared = share(world_with(&header, &ON_THE_CELL_BELT));
    shared.lock().expect("world").run_for(0.3);
    let (frame, _) = XtionSim::new(shared)
        .expect("camera")
        .capture_with_ids()
        .expect("frame");
    let mut config = PipelineConfig::default();
    config.plane.choice = PlaneChoice::Largest;
    let perception = Pipeline::new(config)
        .expect("pipeline")
        .run_frame(&frame)
        .expect("perceives");
    assert!(
        (perception.plane.offset - 2.05).abs() < 0.01,
        "the largest plane is {:.3} m away",
        perception.plane.offset
    );
}
