//! The shipped classifier on objects that do not stand: tipped onto their side, as a bad move
//! leaves them, and leaning on a neighbour. Rendered in the twin with the belt's rails in view
//! and no region of interest, segmented by the default pipeline (the separating clustering
//! where objects touch) and classified as the cell classifies; every cluster that is one
//! object's is named after what it is. The model trained on standing objects alone named 0 of
//! the 5 lying objects and 1 of the 2 leaning ones right.

use twinpick::synth::{RestingPose, SynthConfig, crops};
use twinpick_perception::classifier::classify::{Classifier, ClassifierConfig};
use twinpick_perception::cluster::ClusteringMode;
use twinpick_perception::{Pipeline, PipelineConfig};
use twinpick_sim::XtionSim;
use twinpick_sim::scene::{ObjectPlacement, Scene};
use twinpick_sim::world::{World, lock, share};

fn put(instance: &str, xy_m: [f64; 2], yaw_deg: f64, tilt_deg: f64) -> ObjectPlacement {
    let family = instance
        .rsplit_once('_')
        .map_or(instance, |(family, _)| family);
    ObjectPlacement {
        family: family.to_string(),
        instance: instance.to_string(),
        xy_m,
        yaw_deg,
        tilt_deg,
        // A turn about its own axis, so that what lies shows its side at an odd angle.
        spin_deg: if tilt_deg == 0.0 { 0.0 } else { 35.0 },
        drop_m: 0.002,
        at_s: 0.0,
    }
}

/// Renders `objects` on the still belt under the camera 1.25 m over it; for each object the
/// pose it settled in and the label of the cluster that is it (`None` when no cluster is).
fn classify_scene(
    objects: Vec<ObjectPlacement>,
    clustering: ClusteringMode,
) -> Vec<(String, RestingPose, Option<String>)> {
    let mut scene = Scene {
        objects,
        ..Scene::default()
    };
    scene.camera.position_m = [0.7, 0.02, 1.25];
    scene.camera.look_at_m = [0.7, 0.0, 0.0];
    let placed = scene.objects.clone();
    let shared = share(World::new(scene).expect("the scene builds"));
    lock(&shared).run_for(0.6);
    let truth = lock(&shared).truth();
    let mut camera = XtionSim::new(shared.clone()).expect("camera");
    let (frame, ids) = camera.capture_with_ids().expect("a frame");
    let rgb = frame.rgb.as_ref().expect("colour");
    let mut segmentation = PipelineConfig::default();
    segmentation.clustering.mode = clustering;
    let perception = Pipeline::new(segmentation)
        .expect("pipeline")
        .run_frame(&frame)
        .expect("perception");
    let classifier = Classifier::load(
        &twinpick::assets::shipped_model_dir(),
        &ClassifierConfig::default(),
        &burn::tensor::Device::flex(),
    )
    .expect("the shipped model loads");
    let labels = classifier
        .classify_objects(&frame, &perception)
        .expect("classified");
    let config = SynthConfig::default();
    let mut named: Vec<Option<String>> = vec![None; placed.len()];
    for (object, label) in perception.objects.iter().zip(labels) {
        let owner = object
            .image_region
            .as_ref()
            .and_then(|region| crops::label(&ids, rgb.width, region, &config));
        if let (Some(k), Some(label)) = (owner, label) {
            named[k] = Some(label.label);
        }
    }
    placed
        .iter()
        .zip(named)
        .enumerate()
        .map(|(k, (p, label))| {
            let tilt = truth.objects[k].pose.tilt_deg();
            (p.family.clone(), RestingPose::of(true, tilt), label)
        })
        .collect()
}

fn assert_named(seen: &[(String, RestingPose, Option<String>)], pose: RestingPose) {
    for (family, settled, label) in seen {
        assert_eq!(*settled, pose, "{family} settled {settled:?}: {seen:?}");
        assert_eq!(label.as_deref(), Some(family.as_str()), "{seen:?}");
    }
}

#[test]
fn objects_knocked_onto_their_side_are_named_what_they_are() {
    let seen = classify_scene(
        vec![
            put("water_bottle_2", [0.55, -0.42], 0.0, 90.0),
            put("water_bottle_4", [0.55, -0.18], 10.0, 90.0),
            put("coffee_mug_3", [0.62, 0.05], 75.0, 90.0),
            put("soda_can_1", [0.82, 0.05], 0.0, 90.0),
            put("cereal_box_5", [0.6, 0.3], 0.0, 90.0),
        ],
        ClusteringMode::Euclidean,
    );
    assert_named(&seen, RestingPose::Lying);
}

#[test]
fn a_bottle_and_a_can_leaning_on_standing_boxes_are_named_what_they_are() {
    // Each leaner starts tipped toward a box's broad face, a few degrees past where it would
    // fall back, its top 6 mm clear of the face, and falls onto it.
    let seen = classify_scene(
        vec![
            put("cereal_box_1", [0.62, -0.2], 90.0, 0.0),
            put("water_bottle_3", [0.62, -0.045], 270.0, 27.0),
            put("cereal_box_2", [0.8, 0.25], 90.0, 0.0),
            put("soda_can_1", [0.8, 0.38], 270.0, 36.0),
        ],
        ClusteringMode::Separate,
    );
    let leaners: Vec<_> = seen.iter().skip(1).step_by(2).cloned().collect();
    assert_named(&leaners, RestingPose::Leaning);
    let standers: Vec<_> = seen.iter().step_by(2).cloned().collect();
    assert_named(&standers, RestingPose::Standing);
}
