//! The synthetic Xtion: geometry (pixels where the intrinsics put them, depth on the true
//! surfaces), the noise model's published figures, projector shadows on the right side, and
//! rendered frames that the perception crate locates objects in.

use crate::support::{object, world};
use nalgebra::{Point3, Vector3};
use twinpick_frame::DepthImage;
use twinpick_sim::XtionSim;
use twinpick_sim::camera::{AxialModel, ID_CELL, ID_FIRST_OBJECT, noise};
use twinpick_sim::world::share;

/// A camera `height_m` over a wide still belt, looking straight down, with the given noise
/// switches (TOML lines for `[camera.noise]`).
fn scene(height_m: f64, noise: &str, objects: &str) -> String {
    format!(
        "[conveyor]\nwidth_m = 3.0\nlength_m = 4.0\nrail_height_m = 0.0\ncentre_m = [0.7, 0.0, 0.0]\n\
         [camera]\nposition_m = [0.7, 0.0, {height_m}]\nlook_at_m = [0.7, 0.0, 0.0]\n\
         [camera.noise]\n{noise}\n{objects}"
    )
}

const ALL_OFF: &str =
    "shadows = false\naxial = false\nlateral = false\nquantise = false\ngrazing_dropout = false\n";

fn depth_mm(frame: &twinpick_frame::RgbdFrame) -> &[u16] {
    match &frame.depth {
        DepthImage::Millimetres(d) => d,
        DepthImage::Metres(_) => panic!("the Xtion gives millimetres"),
    }
}

#[test]
fn a_plane_reads_its_distance_and_the_published_noise() {
    for z in [1.0, 2.0] {
        // Quantisation only: every pixel within one disparity step of the truth.
        let mut camera = XtionSim::new(share(world(&scene(
            z,
            "shadows = false\naxial = false\nlateral = false\ngrazing_dropout = false\n",
            "",
        ))))
        .expect("camera");
        let (frame, ids) = camera.capture_with_ids().expect("frame");
        let step = z * z * 0.125 / (570.3422 * 0.075);
        // The belt fills the view but for the robot at its side.
        let on_belt: Vec<u16> = depth_mm(&frame)
            .iter()
            .zip(&ids)
            .filter(|(_, id)| **id == ID_CELL)
            .map(|(d, _)| *d)
            .collect();
        assert!(on_belt.len() > 250_000, "{} belt pixels", on_belt.len());
        for &d in &on_belt {
            assert!(d > 0, "the plane reads everywhere");
            assert!(
                (f64::from(d) / 1000.0 - z).abs() <= step / 2.0 + 0.0006,
                "{d} mm at {z} m"
            );
        }
        // Axial noise only: its standard deviation is the model's within 15 %.
        let mut camera = XtionSim::new(share(world(&scene(
            z,
            "shadows = false\nlateral = false\nquantise = false\ngrazing_dropout = false\n",
            "",
        ))))
        .expect("camera");
        let (frame, ids) = camera.capture_with_ids().expect("frame");
        let errors: Vec<f64> = depth_mm(&frame)
            .iter()
            .zip(&ids)
            .filter(|(d, id)| **id == ID_CELL && **d > 0)
            .map(|(&v, _)| f64::from(v) / 1000.0 - z)
            .collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let sd =
            (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / errors.len() as f64).sqrt();
        // 1 mm output steps add 0.29 mm in quadrature.
        let sigma = noise::axial_sigma_of(AxialModel::default(), z, 0.0);
        let model = (sigma.powi(2) + 0.001f64.powi(2) / 12.0).sqrt();
        assert!(
            (sd / model - 1.0).abs() < 0.15,
            "at {z} m: sd {:.2} mm, model {:.2} mm",
            sd * 1e3,
            model * 1e3
        );
        assert!(mean.abs() < 0.0005, "unbiased: {mean}");
    }
}

#[test]
fn a_ball_lands_where_the_intrinsics_put_it_and_its_depth_lies_on_it() {
    let shared = share(world(&scene(
        1.2,
        ALL_OFF,
        &object("ball", "ball_3", [0.85, 0.1], 0.0),
    )));
    shared.lock().expect("world").run_for(0.3);
    let centre = {
        let w = shared.lock().expect("world");
        let pose = w.object_pose(0).expect("ball");
        pose.translation.vector + pose.rotation * Vector3::new(0.0, 0.0, 0.048)
    };
    let mut camera = XtionSim::new(shared).expect("camera");
    let camera_from_base = camera.config.base_from_camera().inverse();
    let k = camera.config.intrinsics;
    let c = camera_from_base * Point3::from(centre);
    let expected = [k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy];
    let (frame, ids) = camera.capture_with_ids().expect("frame");
    let d = depth_mm(&frame);
    let (mut su, mut sv, mut n) = (0.0, 0.0, 0.0);
    let mut worst: f64 = 0.0;
    for (i, &id) in ids.iter().enumerate() {
        if id != ID_FIRST_OBJECT {
            continue;
        }
        let (u, v) = ((i % k.width as usize) as f64, (i / k.width as usize) as f64);
        su += u;
        sv += v;
        n += 1.0;
        let p = k.back_project(u, v, f64::from(d[i]) / 1000.0);
        let off = (Vector3::from(p) - c.coords).norm() - 0.048;
        worst = worst.max(off.abs());
    }
    assert!(n > 100.0, "the ball is in view");
    // The silhouette of a sphere is an ellipse whose centre sits a little off the centre's
    // image; at this size and angle under a pixel.
    let (u, v) = (su / n, sv / n);
    assert!(
        (u - expected[0]).hypot(v - expected[1]) < 1.0,
        "({u:.2}, {v:.2}) vs {expected:?}"
    );
    // 1 mm depth steps, and the collider's sphere is the mesh's 32-gon.
    assert!(worst < 0.0025, "a point {worst:.4} m off the surface");
}

#[test]
fn projector_shadows_fall_beside_edges_on_the_side_away_from_the_projector() {
    let objects = object("cereal_box", "cereal_box_3", [0.7, 0.0], 0.0);
    let mut camera = XtionSim::new(share(world(&scene(
        1.0,
        "axial = false\nlateral = false\nquantise = false\ngrazing_dropout = false\n",
        &objects,
    ))))
    .expect("camera");
    // The projector sits 75 mm along the camera's +x (image right).
    let (frame, ids) = camera.capture_with_ids().expect("frame");
    let k = camera.config.intrinsics;
    let w = k.width as usize;
    let d = depth_mm(&frame);
    let (mut left, mut right) = (0, 0);
    for v in 0..k.height as usize {
        let row = &ids[v * w..(v + 1) * w];
        let Some(first) = row.iter().position(|&i| i == ID_FIRST_OBJECT) else {
            continue;
        };
        let last = w
            - 1
            - row
                .iter()
                .rev()
                .position(|&i| i == ID_FIRST_OBJECT)
                .unwrap_or(0);
        let holes = |range: std::ops::Range<usize>| range.filter(|&u| d[v * w + u] == 0).count();
        left += holes(first.saturating_sub(30)..first);
        right += holes(last + 1..(last + 31).min(w));
    }
    assert!(left > 200, "a shadow on the far side: {left} holes");
    assert_eq!(right, 0, "none on the projector's side");
}

#[test]
fn a_cans_top_lands_where_the_intrinsics_put_it_and_its_depth_lies_on_it() {
    let (radius, height) = (0.0495, 0.118);
    let shared = share(world(&scene(
        1.2,
        ALL_OFF,
        &object("food_can", "food_can_3", [0.6, -0.15], 0.0),
    )));
    shared.lock().expect("world").run_for(0.3);
    let (top_centre, axis_xy) = {
        let w = shared.lock().expect("world");
        let pose = w.object_pose(0).expect("can");
        (
            pose * Point3::new(0.0, 0.0, height),
            [pose.translation.x, pose.translation.y],
        )
    };
    let mut camera = XtionSim::new(shared).expect("camera");
    let base_from_camera = camera.config.base_from_camera();
    let k = camera.config.intrinsics;
    let c = base_from_camera.inverse() * top_centre;
    let expected = [k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy];
    let (frame, ids) = camera.capture_with_ids().expect("frame");
    let d = depth_mm(&frame);
    let (mut su, mut sv, mut n) = (0.0, 0.0, 0.0);
    let mut worst: f64 = 0.0;
    for (i, &id) in ids.iter().enumerate() {
        if id != ID_FIRST_OBJECT {
            continue;
        }
        let (u, v) = ((i % k.width as usize) as f64, (i / k.width as usize) as f64);
        let p = base_from_camera * Point3::from(k.back_project(u, v, f64::from(d[i]) / 1000.0));
        let r = (p.x - axis_xy[0]).hypot(p.y - axis_xy[1]);
        // Each point on the lid (z = height) or on the side (r = radius).
        let off = if (p.z - height).abs() < 0.003 {
            su += u;
            sv += v;
            n += 1.0;
            (r - radius).max(0.0)
        } else {
            (r - radius).abs()
        };
        worst = worst.max(off);
    }
    assert!(n > 100.0, "the lid is in view");
    let (u, v) = (su / n, sv / n);
    assert!(
        (u - expected[0]).hypot(v - expected[1]) < 1.0,
        "({u:.2}, {v:.2}) vs {expected:?}"
    );
    // The mesh's 32-gon lies up to 0.5 % inside the circle; depth comes in whole millimetres.
    assert!(worst < 0.003, "a point {worst:.4} m off the surface");
}

/// Colours of an object's pixels in a straight-down view of it alone on the belt.
fn object_colours(family: &str, instance: &str) -> Vec<[u8; 3]> {
    let shared = share(world(&scene(
        1.2,
        ALL_OFF,
        &object(family, instance, [0.7, 0.0], 0.0),
    )));
    shared.lock().expect("world").run_for(0.3);
    let mut camera = XtionSim::new(shared).expect("camera");
    let (frame, ids) = camera.capture_with_ids().expect("frame");
    let rgb = frame.rgb.expect("the Xtion gives colour");
    ids.iter()
        .zip(&rgb.pixels)
        .filter(|(id, _)| **id == ID_FIRST_OBJECT)
        .map(|(_, &c)| c)
        .collect()
}

fn reddish(c: &[u8; 3]) -> bool {
    u16::from(c[0]) > 2 * u16::from(c[1]) + 20
}

#[test]
fn family_traits_show_from_above() {
    // food_can_3 has a green label and a grey ridged end: seen from above, the end is most of
    // what shows, grey (not the label's green) in two shades (the rings).
    let can = object_colours("food_can", "food_can_3");
    assert!(can.len() > 500, "the can is in view");
    let grey = |c: &[u8; 3]| {
        let (lo, hi) = (c.iter().min().unwrap(), c.iter().max().unwrap());
        hi - lo < 20 && *hi > 40
    };
    let on_end: Vec<u8> = can.iter().filter(|c| grey(c)).map(|c| c[1]).collect();
    assert!(
        on_end.len() * 10 > can.len() * 7,
        "{} of {} pixels grey",
        on_end.len(),
        can.len()
    );
    let mean = on_end.iter().map(|&g| f64::from(g)).sum::<f64>() / on_end.len() as f64;
    let darker = on_end
        .iter()
        .filter(|&&g| f64::from(g) < 0.9 * mean)
        .count();
    let lighter = on_end
        .iter()
        .filter(|&&g| f64::from(g) > 1.05 * mean)
        .count();
    assert!(
        darker * 10 > on_end.len() && lighter * 10 > on_end.len(),
        "rings: {darker} darker, {lighter} lighter of {}",
        on_end.len()
    );

    // ball_2 is white with red seams.
    let ball = object_colours("ball", "ball_2");
    assert!(ball.len() > 500, "the ball is in view");
    let seams = ball.iter().filter(|c| reddish(c)).count();
    assert!(
        seams * 20 > ball.len() && seams * 3 < ball.len(),
        "{seams} of {} pixels on the seams",
        ball.len()
    );

    // apple_2 is green with pale speckle; its stem is brown, the only red-over-green there.
    let apple = object_colours("apple", "apple_2");
    assert!(apple.len() > 500, "the apple is in view");
    let stem = apple
        .iter()
        .filter(|c| u16::from(c[0]) * 10 > u16::from(c[1]) * 12)
        .count();
    assert!((3..60).contains(&stem), "{stem} stem pixels");

    // water_bottle_4 is white with blue stripes; standing, its red cap shows over the neck.
    let bottle = object_colours("water_bottle", "water_bottle_4");
    assert!(bottle.len() > 500, "the bottle is in view");
    let cap = bottle.iter().filter(|c| reddish(c)).count();
    assert!((40..600).contains(&cap), "{cap} cap pixels");
}
