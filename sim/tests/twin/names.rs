//! Every object in a world has a name of its own in reports, also when two are of the same
//! instance.

use crate::support::{object, world};

#[test]
fn a_repeated_instance_is_numbered_in_the_order_the_objects_appeared() {
    let mut text = String::new();
    for (k, instance) in [
        "water_bottle_4",
        "water_bottle_2",
        "water_bottle_4",
        "water_bottle_4",
    ]
    .iter()
    .enumerate()
    {
        text += &object("water_bottle", instance, [0.5 + 0.15 * k as f64, 0.0], 0.0);
    }
    let w = world(&text);
    let names: Vec<String> = (0..w.object_count())
        .map(|i| w.object_name(i).expect("exists"))
        .collect();
    assert_eq!(
        names,
        [
            "water_bottle_4",
            "water_bottle_2",
            "water_bottle_4#2",
            "water_bottle_4#3"
        ]
    );
    assert_eq!(w.object_name(4), None);
}
