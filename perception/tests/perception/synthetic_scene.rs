//! A ray-cast tabletop: every object is found once, the visible-surface centroid is within
//! 3 mm of the truth, and the support-plane centre within 5 mm of the true footprint centre.

use crate::support::raycast::{Scene, Shape};
use twinpick_perception::cluster::ClusteringMode;
use twinpick_perception::rng::SplitMix64;
use twinpick_perception::{
    CameraIntrinsics, DepthImage, Perception, Pipeline, PipelineConfig, RgbdFrame,
};

fn scene(tilt_deg: f64) -> Scene {
    Scene {
        shapes: vec![
            Shape::Cylinder {
                x: -0.22,
                y: 0.05,
                radius: 0.0325,
                height: 0.20,
            },
            Shape::Cylinder {
                x: 0.0,
                y: -0.14,
                radius: 0.033,
                height: 0.12,
            },
            Shape::Sphere {
                x: 0.17,
                y: 0.08,
                radius: 0.035,
            },
            Shape::Cuboid {
                x: 0.02,
                y: 0.12,
                size: [0.10, 0.06, 0.08],
                yaw: 0.5,
            },
            Shape::Cuboid {
                x: 0.22,
                y: -0.12,
                size: [0.07, 0.07, 0.05],
                yaw: -0.3,
            },
        ],
        height_m: 1.0,
        tilt_deg,
        table_half: [0.45, 0.3],
    }
}

/// Axial noise of a structured-light sensor, sigma = 1.2 mm + 1.9 mm * (z - 0.4)^2, then 1 mm steps.
fn add_noise(frame: &RgbdFrame, seed: u64) -> RgbdFrame {
    let DepthImage::Millimetres(depth) = &frame.depth else {
        unreachable!("rendered in mm")
    };
    let mut rng = SplitMix64::new(seed);
    let mut gauss = || {
        let u1 = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 + 1e-12;
        let u2 = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    };
    let noisy = depth
        .iter()
        .map(|&d| {
            if d == 0 {
                return 0;
            }
            let z = f64::from(d) / 1000.0;
            let sigma = 0.0012 + 0.0019 * (z - 0.4).powi(2);
            ((z + sigma * gauss()) * 1000.0).round() as u16
        })
        .collect();
    RgbdFrame {
        depth: DepthImage::Millimetres(noisy),
        ..frame.clone()
    }
}

fn check(scene: &Scene, frame: &RgbdFrame, ids: &[i32], centroid_tol_m: f64, support_tol_m: f64) {
    check_with(
        PipelineConfig::default(),
        scene,
        frame,
        ids,
        centroid_tol_m,
        support_tol_m,
    );
}

fn check_with(
    config: PipelineConfig,
    scene: &Scene,
    frame: &RgbdFrame,
    ids: &[i32],
    centroid_tol_m: f64,
    support_tol_m: f64,
) {
    let k = frame.intrinsics;
    let result = Pipeline::new(config)
        .expect("valid")
        .run_frame(frame)
        .expect("runs");
    assert_eq!(
        result.objects.len(),
        scene.shapes.len(),
        "one cluster per object, no extras"
    );
    let up = {
        let a = scene.to_camera([0.0, 0.0, 0.0]);
        let b = scene.to_camera([0.0, 0.0, 1.0]);
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
    };
    let table_offset = -(up[0] * scene.to_camera([0.0; 3])[0]
        + up[1] * scene.to_camera([0.0; 3])[1]
        + up[2] * scene.to_camera([0.0; 3])[2]);
    let mut seen = vec![false; scene.shapes.len()];
    for object in &result.objects {
        let region = object
            .image_region
            .as_ref()
            .expect("frames give image regions");
        // The object is the id most of its pixels show.
        let mut votes = vec![0usize; scene.shapes.len()];
        for y in 0..region.height {
            for x in 0..region.width {
                if region.mask[(y * region.width + x) as usize] {
                    let id = ids[((region.y + y) * k.width + region.x + x) as usize];
                    if id >= 0 {
                        votes[id as usize] += 1;
                    }
                }
            }
        }
        let id = (0..votes.len())
            .max_by_key(|&i| votes[i])
            .expect("objects exist");
        assert!(!seen[id], "object {id} found twice");
        seen[id] = true;

        // Truth for the visible surface: the object's pixels more than 1 cm above the table
        // (what survives plane removal), averaged per 5 mm voxel, then over voxels.
        let mut voxels: std::collections::BTreeMap<[i64; 3], ([f64; 3], usize)> =
            Default::default();
        let DepthImage::Millimetres(depth) = &frame.depth else {
            unreachable!()
        };
        for (i, &d) in depth.iter().enumerate() {
            if ids[i] != id as i32 || d == 0 {
                continue;
            }
            let (u, v) = ((i % k.width as usize) as f64, (i / k.width as usize) as f64);
            let p = k
                .back_project(u, v, f64::from(d) / 1000.0)
                .map(|c| c as f32 as f64);
            let height = up[0] * p[0] + up[1] * p[1] + up[2] * p[2] + table_offset;
            if height <= 0.01 {
                continue;
            }
            let key = p.map(|c| (c as f32 * (1.0 / 0.005f32)).floor() as i64);
            let e = voxels.entry(key).or_insert(([0.0; 3], 0));
            for (sum, v) in e.0.iter_mut().zip(p) {
                *sum += v;
            }
            e.1 += 1;
        }
        let n = voxels.len() as f64;
        let truth =
            [0, 1, 2].map(|c| voxels.values().map(|(s, m)| s[c] / *m as f64).sum::<f64>() / n);
        let err = (0..3)
            .map(|c| (object.shape.centroid_m[c] - truth[c]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            err < centroid_tol_m,
            "object {id}: visible centroid off by {:.2} mm",
            err * 1e3
        );

        let support = object
            .support
            .expect("every object gets a support estimate");
        let foot = scene.to_camera(scene.shapes[id].footprint());
        let d = [0, 1, 2].map(|c| support.center_on_plane_m[c] - foot[c]);
        // Distance within the plane: remove the component along the table normal.
        let along = d[0] * up[0] + d[1] * up[1] + d[2] * up[2];
        let in_plane = (d.iter().map(|v| v * v).sum::<f64>() - along * along)
            .max(0.0)
            .sqrt();
        let naive = {
            let c = object.shape.centroid_m;
            let dd = [0, 1, 2].map(|i| c[i] - foot[i]);
            let a = dd[0] * up[0] + dd[1] * up[1] + dd[2] * up[2];
            (dd.iter().map(|v| v * v).sum::<f64>() - a * a)
                .max(0.0)
                .sqrt()
        };
        eprintln!(
            "object {id} {:?}: support centre {:.1} mm from the footprint centre (centroid: {:.1} mm)",
            support.method,
            in_plane * 1e3,
            naive * 1e3
        );
        assert!(
            in_plane < support_tol_m,
            "object {id}: support centre off by {:.1} mm",
            in_plane * 1e3
        );
    }
}

fn perceive(frame: &RgbdFrame, mode: ClusteringMode) -> Perception {
    let mut config = PipelineConfig::default();
    config.clustering.mode = mode;
    Pipeline::new(config)
        .expect("valid")
        .run_frame(frame)
        .expect("runs")
}

#[test]
fn noise_free_scene_every_object_found_and_located() {
    for tilt in [10.0, 20.0] {
        let s = scene(tilt);
        let (frame, ids) = s.render(&CameraIntrinsics::XTION);
        check(&s, &frame, &ids, 0.003, 0.005);
    }
}

#[test]
fn noisy_scene_still_within_targets() {
    let s = scene(15.0);
    let (frame, ids) = s.render(&CameraIntrinsics::XTION);
    check(&s, &add_noise(&frame, 3), &ids, 0.003, 0.005);
}

#[test]
fn touching_cylinders_merge_in_euclidean_mode_and_split_in_separating_mode() {
    let s = Scene {
        shapes: vec![
            Shape::Cylinder {
                x: 0.0,
                y: 0.02,
                radius: 0.0325,
                height: 0.20,
            },
            Shape::Cylinder {
                x: 0.0655,
                y: 0.02,
                radius: 0.033,
                height: 0.12,
            },
        ],
        height_m: 1.0,
        tilt_deg: 20.0,
        table_half: [0.45, 0.3],
    };
    let (frame, ids) = s.render(&CameraIntrinsics::XTION);
    let frame = add_noise(&frame, 11);
    assert_eq!(perceive(&frame, ClusteringMode::Euclidean).objects.len(), 1);
    let split = perceive(&frame, ClusteringMode::Separate);
    assert_eq!(split.objects.len(), 2);
    // Each cluster holds one cylinder's pixels, nearly all of them.
    for object in &split.objects {
        let region = object
            .image_region
            .as_ref()
            .expect("frames give image regions");
        let mut votes = [0usize; 2];
        for y in 0..region.height {
            for x in 0..region.width {
                let id = ids[((region.y + y) * 640 + region.x + x) as usize];
                if region.mask[(y * region.width + x) as usize] && id >= 0 {
                    votes[id as usize] += 1;
                }
            }
        }
        let (major, minor) = (votes[0].max(votes[1]), votes[0].min(votes[1]));
        assert!(
            minor * 20 < major,
            "a cluster mixes both cylinders: {votes:?}"
        );
    }
}

#[test]
fn separating_mode_keeps_each_separate_object_whole() {
    let s = scene(15.0);
    let (frame, ids) = s.render(&CameraIntrinsics::XTION);
    let mut config = PipelineConfig::default();
    config.clustering.mode = ClusteringMode::Separate;
    check_with(config, &s, &add_noise(&frame, 5), &ids, 0.003, 0.005);
}

#[test]
fn touching_boxes_and_cylinders_split_in_separating_mode() {
    let s = Scene {
        shapes: vec![
            Shape::Cylinder {
                x: -0.15,
                y: 0.0,
                radius: 0.033,
                height: 0.12,
            },
            Shape::Cuboid {
                x: -0.15 + 0.033 + 0.04,
                y: 0.0,
                size: [0.08, 0.07, 0.07],
                yaw: 0.0,
            },
            Shape::Cylinder {
                x: 0.12,
                y: 0.02,
                radius: 0.0325,
                height: 0.20,
            },
            Shape::Cylinder {
                x: 0.12 + 0.0655,
                y: 0.02,
                radius: 0.033,
                height: 0.12,
            },
            Shape::Sphere {
                x: 0.0,
                y: 0.15,
                radius: 0.035,
            },
            Shape::Cuboid {
                x: 0.2,
                y: -0.15,
                size: [0.07, 0.07, 0.05],
                yaw: -0.3,
            },
        ],
        height_m: 1.0,
        tilt_deg: 20.0,
        table_half: [0.45, 0.3],
    };
    let (frame, _) = s.render(&CameraIntrinsics::XTION);
    for (name, frame) in [
        ("noise-free", frame.clone()),
        ("noisy", add_noise(&frame, 11)),
    ] {
        let count = |mode| perceive(&frame, mode).objects.len();
        assert_eq!(count(ClusteringMode::Euclidean), 4, "{name}");
        assert_eq!(count(ClusteringMode::Separate), 6, "{name}");
    }
}

#[test]
fn every_object_of_a_frame_gives_a_classifier_input() {
    use twinpick_perception::crop::{CropConfig, classifier_input};
    let s = scene(15.0);
    let (frame, _) = s.render(&CameraIntrinsics::XTION);
    let result = perceive(&frame, ClusteringMode::Euclidean);
    let rgb = frame.rgb.as_ref().expect("rendered with colour");
    for object in &result.objects {
        let region = object
            .image_region
            .as_ref()
            .expect("frames give image regions");
        let input = classifier_input(
            rgb,
            &frame.depth,
            region.pixel_box(),
            &CropConfig::default(),
        )
        .expect("fits");
        assert_eq!((input.rgb.len(), input.depth.len()), (3 * 64 * 64, 64 * 64));
        // The object's own pixels are in the crop: its colour (red channel 200) is present.
        let red = (200.0 / 255.0 - 0.5446) / 0.2094;
        assert!(input.rgb[..64 * 64].iter().any(|v| (v - red).abs() < 1e-4));
        assert!(input.depth.iter().all(|v| v.is_finite()));
    }
}
