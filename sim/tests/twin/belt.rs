//! The conveyor: what lies on it rides at its speed, never sinks into it or falls through it,
//! and lies still when it stands still.

use crate::support::{object, world};

const CARRIED: [(&str, &str); 4] = [
    ("soda_can", "soda_can_1"),
    ("cereal_box", "cereal_box_2"),
    ("food_can", "food_can_3"),
    ("apple", "apple_1"),
];

#[test]
fn objects_ride_at_the_belt_speed_without_sinking() {
    for speed in [0.05, 0.2, 0.5] {
        let mut text = format!("[conveyor]\nspeed_mps = {speed}\nlength_m = 6.0\n");
        for (k, (family, instance)) in CARRIED.iter().enumerate() {
            text += &object(
                family,
                instance,
                [0.7, -2.6 + 0.25 * k as f64],
                20.0 * k as f64,
            );
        }
        let mut w = world(&text);
        // Let each object come up to speed, then measure over one second.
        w.run_for(1.0);
        let start: Vec<f64> = (0..CARRIED.len())
            .map(|i| w.object_pose(i).expect("exists").translation.y)
            .collect();
        let mut lowest = f64::INFINITY;
        for _ in 0..240 {
            w.step();
            for i in 0..CARRIED.len() {
                lowest = lowest.min(w.object_bottom_z(i).expect("exists"));
            }
        }
        for (i, (_, instance)) in CARRIED.iter().enumerate() {
            let travelled = w.object_pose(i).expect("exists").translation.y - start[i];
            assert!(
                (travelled / speed - 1.0).abs() < 0.05,
                "{instance} at {speed} m/s: {travelled:.4} m in 1 s"
            );
        }
        // Contacts settle within a couple of millimetres of the surface (z = 0).
        assert!(
            lowest > -0.003,
            "at {speed} m/s something sank to {lowest:.4} m"
        );
    }
}

#[test]
fn a_ball_settles_to_the_belt_speed() {
    let speed = 0.2;
    let mut w = world(&format!(
        "[conveyor]\nspeed_mps = {speed}\nlength_m = 6.0\n{}",
        object("ball", "ball_2", [0.7, -2.5], 0.0)
    ));
    // Rolling resistance takes longer than friction to bring a ball to speed.
    w.run_for(3.0);
    let truth = w.truth();
    let v = truth.objects[0].linvel_mps[1];
    assert!((v / speed - 1.0).abs() < 0.05, "ball at {v:.4} m/s");
}

#[test]
fn objects_on_a_still_belt_lie_still() {
    let mut text = String::new();
    for (k, (family, instance)) in CARRIED.iter().enumerate() {
        text += &object(
            family,
            instance,
            [0.7, -0.45 + 0.3 * k as f64],
            33.0 * k as f64,
        );
    }
    text += &object("banana", "banana_1", [0.7, 0.8], 10.0);
    let mut w = world(&text);
    w.run_for(1.0);
    let n = w.object_count();
    let before: Vec<_> = (0..n).map(|i| w.object_pose(i).expect("exists")).collect();
    w.run_for(2.0);
    for (i, b) in before.iter().enumerate() {
        let a = w.object_pose(i).expect("exists");
        let moved = (a.translation.vector - b.translation.vector).norm();
        let turned = a.rotation.angle_to(&b.rotation);
        assert!(
            moved < 2e-4 && turned < 2e-3,
            "object {i} drifted {moved:.2e} m, {turned:.2e} rad"
        );
    }
}

#[test]
fn objects_fall_off_the_end_onto_the_floor() {
    let mut w = world(&format!(
        "[conveyor]\nspeed_mps = 0.5\n{}",
        object("soda_can", "soda_can_1", [0.7, 0.9], 0.0)
    ));
    w.run_for(2.0);
    assert_eq!(w.object_state(0), Some(twinpick_sim::ObjectState::OnFloor));
    assert!(w.events().iter().any(|e| matches!(
        e.kind,
        twinpick_sim::EventKind::StateChanged {
            to: twinpick_sim::ObjectState::OnFloor,
            ..
        }
    )));
}
