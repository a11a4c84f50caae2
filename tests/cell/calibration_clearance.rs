//! The marker routine on a belt that is not clear, as a user who forgot to clear it runs it:
//! the cell looks before it moves, and either plans every point clear of what stands there
//! (each object is where it stood afterwards, and the fit is as good as on a clear belt) or
//! refuses before the arm moves at all. The truth of where the objects are is read only here.

use crate::common::{classifier, scenario};
use nalgebra::Isometry3;
use twinpick::cell::calibrate::CalibrationError;
use twinpick::cell::sight::Perceiver;
use twinpick::run::{
    Backend, CalibrationReport, calibrate_with_marker_in, calibrate_with_marker_in_twin,
};
use twinpick::scenario::Scenario;
use twinpick_sim::World;
use twinpick_sim::world::{SharedWorld, lock, share};

/// The perception the routine looks with: the camera where the cell's drawing puts it.
fn drawn(s: &Scenario) -> Perceiver {
    Perceiver::new(
        &s.cell,
        classifier(),
        s.cell.camera_mount.base_from_camera(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn poses(world: &SharedWorld) -> Vec<Isometry3<f64>> {
    let w = lock(world);
    (0..w.object_count())
        .map(|i| w.object_pose(i).expect("every object has a pose"))
        .collect()
}

/// The scenario's first trial's belt, objects settled, and where each one stands.
fn belt_with_objects(s: &Scenario) -> (SharedWorld, Vec<Isometry3<f64>>) {
    let world = share(World::new(s.trial_scene(s.seed, 0)).unwrap_or_else(|e| panic!("{e}")));
    {
        let mut w = lock(&world);
        let steps = (0.5 / w.dt()).ceil() as usize;
        for _ in 0..steps {
            w.step();
        }
    }
    let before = poses(&world);
    (world, before)
}

fn assert_all_stand_where_they_stood(
    name: &str,
    before: &[Isometry3<f64>],
    after: &[Isometry3<f64>],
) {
    for (i, (a, b)) in before.iter().zip(after).enumerate() {
        let moved_m = (a.translation.vector - b.translation.vector).norm();
        let turned_deg = (a.rotation.inverse() * b.rotation).angle().to_degrees();
        assert!(
            moved_m < 0.005 && turned_deg < 2.0,
            "{name}: object {i} moved {:.1} mm and turned {turned_deg:.1}° while calibrating",
            moved_m * 1e3
        );
    }
}

/// Runs the routine on the scenario's belt with its objects; returns the fit's report, or
/// `None` when it refused (having moved nothing).
fn calibrate_among_objects(name: &str) -> Option<CalibrationReport> {
    let s = scenario(name);
    let perceiver = drawn(&s);
    let (world, before) = belt_with_objects(&s);
    let q0 = lock(&world).joint_positions();
    let result = calibrate_with_marker_in(&world, &s, Backend::InProcess, &perceiver);
    assert_all_stand_where_they_stood(name, &before, &poses(&world));
    match result {
        Ok(fit) => {
            let truth = lock(&world).scene().camera.base_from_camera();
            Some(CalibrationReport::of_marker(&fit, &truth))
        }
        Err(twinpick::Error::Calibration(e @ CalibrationError::Blocked { .. })) => {
            let q1 = lock(&world).joint_positions();
            let moved = q0
                .iter()
                .zip(&q1)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(
                moved < 1e-3,
                "{name}: refused ({e}) after moving {moved} rad"
            );
            let text = e.to_string();
            assert!(
                text.contains("--calibration") && text.contains("in view"),
                "{text}"
            );
            eprintln!("{name}: refused before moving: {text}");
            None
        }
        Err(e) => panic!("{name}: {e}"),
    }
}

fn clear_belt_report(name: &str) -> CalibrationReport {
    let s = scenario(name);
    let (fit, truth) = calibrate_with_marker_in_twin(&s, s.seed, Backend::InProcess, &drawn(&s))
        .unwrap_or_else(|e| panic!("{e}"));
    CalibrationReport::of_marker(&fit, &truth)
}

// "As good as on a clear belt": within 1 mm and 0.1° of the clear belt's fit. A point raised
// over an object narrows the points' spread in height, which the fit's rotation feels (on the
// crowded belt 0.045° against 0.007°, 1.3 mm against 0.6 mm at the camera); a routine that
// lost its geometry altogether, or fitted a marker half hidden behind an object, lands mm off.

#[test]
fn two_standing_bottles_are_calibrated_around_and_left_standing() {
    let around = calibrate_among_objects("static_two_bottles")
        .expect("two bottles leave room for a clear routine");
    let clear = clear_belt_report("static_two_bottles");
    eprintln!("around the bottles: {around:?}\nclear belt: {clear:?}");
    assert!(
        !around.moved.is_empty(),
        "no point had to be moved: {around:?}"
    );
    assert!(around.points >= 4, "{around:?}");
    assert!(
        around.translation_error_mm < clear.translation_error_mm + 1.0
            && around.rotation_error_deg < clear.rotation_error_deg + 0.1,
        "around the bottles {around:?}, on a clear belt {clear:?}"
    );
}

#[test]
fn a_crowded_belt_is_calibrated_around_or_refused_before_moving() {
    if let Some(around) = calibrate_among_objects("mixed_static") {
        let clear = clear_belt_report("mixed_static");
        eprintln!("around the objects: {around:?}\nclear belt: {clear:?}");
        assert!(
            around.translation_error_mm < clear.translation_error_mm + 1.0
                && around.rotation_error_deg < clear.rotation_error_deg + 0.1,
            "around the objects {around:?}, on a clear belt {clear:?}"
        );
    }
}
