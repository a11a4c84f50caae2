//! Objects placed tipped over: on their side they appear just above the belt and lie still
//! there; a tipped angle outside [0, 180] is refused by name.

use std::path::Path;
use twinpick_sim::{Scene, World};

fn scene_with(objects: &str) -> Result<Scene, twinpick_sim::Error> {
    Scene::from_toml(objects, Path::new("tipped.toml"))
}

#[test]
fn objects_on_their_side_appear_over_the_belt_and_lie_still() {
    let mut text = String::new();
    for (k, (instance, tilt)) in [
        ("water_bottle_2", 90.0),
        ("soda_can_3", 90.0),
        ("cereal_box_4", 90.0),
        ("coffee_mug_1", 90.0),
        ("bowl_2", 180.0),
        ("water_bottle_5", 0.0),
    ]
    .iter()
    .enumerate()
    {
        let family = instance.rsplit_once('_').map_or("", |(f, _)| f);
        text += &format!(
            "[[object]]\nfamily = \"{family}\"\ninstance = \"{instance}\"\nxy_m = [{}, {}]\nyaw_deg = {}\ntilt_deg = {tilt}\nspin_deg = 30.0\n",
            0.62 + 0.16 * (k % 2) as f64,
            -1.0 + 0.36 * k as f64,
            // Along the belt, so that what lies down stays on it.
            90.0 + 15.0 * k as f64
        );
    }
    let mut world = World::new(scene_with(&text).expect("valid scene")).expect("world");
    world.run_for(0.02);
    let early = world.truth();
    // The standing bottle's base is where every lowest point starts: 2 mm over the belt, not
    // sunk into it (and thrown off) or dropped from higher.
    let standing = world.object_bottom_z(5).expect("object");
    for (k, o) in early.objects.iter().enumerate() {
        let lowest = world.object_bottom_z(k).expect("object");
        assert!(
            (lowest - standing).abs() < 0.003,
            "{} lowest at {lowest}, the standing bottle's base at {standing}",
            o.instance
        );
    }
    world.run_for(1.0);
    let settled = world.truth();
    let expected = [90.0, 90.0, 90.0, 90.0, 180.0, 0.0];
    for (o, want) in settled.objects.iter().zip(expected) {
        let tilt = o.pose.tilt_deg();
        // A mug on its side rests on its handle and rim, tipped a little short of 90.
        assert!((tilt - want).abs() < 20.0, "{} at {tilt} deg", o.instance);
        let speed = o.linvel_mps.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(speed < 0.02, "{} still moving at {speed} m/s", o.instance);
    }
}

#[test]
fn a_tilt_outside_a_half_turn_is_refused_by_name() {
    let text = "[[object]]\nfamily = \"soda_can\"\ninstance = \"soda_can_1\"\nxy_m = [0.7, 0.0]\ntilt_deg = 200.0\n";
    let e = scene_with(text).expect_err("refused").to_string();
    assert!(
        e.contains("tipped.toml") && e.contains("object[0].tilt_deg") && e.contains("[0, 180]"),
        "{e}"
    );
}

fn pair(tilt_deg: f64) -> String {
    format!(
        "[[object]]\nfamily = \"cereal_box\"\ninstance = \"cereal_box_1\"\nxy_m = [0.62, -0.2]\nyaw_deg = 90.0\n\
         [[object]]\nfamily = \"water_bottle\"\ninstance = \"water_bottle_3\"\nxy_m = [0.62, -0.045]\nyaw_deg = 270.0\ntilt_deg = {tilt_deg}\n"
    )
}

#[test]
fn a_tipped_object_may_start_close_to_another_but_not_inside_it() {
    // Tipped 27 degrees toward the box, the bottle's top starts 6 mm short of its face: well
    // inside both footprint circles, clear of the box itself.
    assert!(scene_with(&pair(27.0)).and_then(World::new).is_ok());
    // Tipped 60 degrees, its top would appear inside the box.
    let Err(e) = scene_with(&pair(60.0)).and_then(World::new) else {
        panic!("a bottle appearing inside a box was accepted");
    };
    let e = e.to_string();
    assert!(
        e.contains("object[1].xy_m") && e.contains("overlaps object[0]"),
        "{e}"
    );
}
