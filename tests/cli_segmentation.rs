//! `twinpick dataset clutter` and `twinpick score-segmentation` end to end.

mod common;

use common::twinpick;

#[test]
fn a_clutter_set_is_written_and_scored_in_its_two_parts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let set = dir.path().join("clutter");
    let set_s = set.to_string_lossy().into_owned();
    let (code, out, err) = twinpick(&["dataset", "clutter", &set_s, "--frames", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("2 labelled frames, 1 held out"), "{out}");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/twin_frame.toml");
    let (code, out, err) = twinpick(&[
        "score-segmentation",
        &set_s,
        "--config",
        config,
        "--clustering",
        "separate",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let parts: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(parts.as_array().map(Vec::len), Some(2), "{out}");
    let tuning = &parts[0]["at"][0][1];
    assert_eq!(tuning["frames"], 1);
    assert!(tuning["objects"].as_u64().unwrap_or(0) >= 4, "{out}");
    assert!(tuning["matched"].as_u64().unwrap_or(0) >= 1, "{out}");

    let mug = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/table_scene_mug_stereo_textured.pcd"
    );
    let (code, _, err) = twinpick(&["score-segmentation", mug]);
    assert_ne!(code, 0);
    assert!(err.contains("has no label field"), "{err}");
}
