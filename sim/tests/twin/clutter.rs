//! The labelled clutter set: each frame is the same for the same seed, every label is an
//! object the id image shows, and objects touch and lean as the set means them to.

use twinpick_sim::clutter::{ClutterConfig, OBJECT_ID_BASE, render_frame};

#[test]
fn clutter_frames_are_labelled_and_repeat_for_their_seed() {
    let config = ClutterConfig::default();
    let a = render_frame(&config, 3).expect("renders");
    let b = render_frame(&config, 3).expect("renders");
    assert_eq!(a.objects, b.objects, "the same seed gave other labels");
    assert!(a.objects.len() >= 4, "{:?}", a.objects);
    for o in &a.objects {
        assert!(o.id >= OBJECT_ID_BASE);
        let pixels = a.ids.iter().filter(|&&id| id == o.id).count();
        assert!(
            pixels >= o.visible_pixels,
            "{o:?}: {pixels} pixels in the id image"
        );
        // On the belt under the camera, 1.3 m away: 1.0 to 1.3 m deep.
        assert!((1.0..1.31).contains(&o.centroid_m[2]), "{o:?}");
    }
    let leaning = (0..6)
        .map(|k| render_frame(&config, k).expect("renders"))
        .filter(|f| f.objects.iter().any(|o| o.leaning))
        .count();
    assert!(
        leaning >= 1,
        "no frame of six had an object dropped onto another"
    );
}
