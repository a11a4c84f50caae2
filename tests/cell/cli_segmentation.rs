//! `twinpick dataset clutter` and `twinpick score-segmentation` end to end.

use crate::common::twinpick;

#[test]
fn a_clutter_set_is_written_and_scored_in_its_two_parts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let set = dir.path().join("clutter");
    let set_s = set.to_string_lossy().into_owned();
    let (code, out, err) = twinpick(&["dataset", "clutter", &set_s, "--frames", "6"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("6 labelled frames, 3 held out"), "{out}");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/twin_frame.toml");
    let score = |mode: &str| -> serde_json::Value {
        let (code, out, err) = twinpick(&[
            "score-segmentation",
            &set_s,
            "--config",
            config,
            "--clustering",
            mode,
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
    };
    let parts = score("separate");
    let out = parts.to_string();
    assert_eq!(parts.as_array().map(Vec::len), Some(2), "{out}");
    let tuning = &parts[0]["at"][0][1];
    assert_eq!(tuning["frames"], 3);
    assert!(tuning["objects"].as_u64().unwrap_or(0) >= 12, "{out}");
    // These six frames (seeds 0-5) give 45 of 47 objects within 3 cm, in 48 clusters; the
    // Euclidean mode finds 27.
    let at_3cm = |parts: &serde_json::Value| {
        let sum = |field: &str| -> u64 {
            (0..2)
                .map(|k| parts[k]["at"][0][1][field].as_u64().unwrap_or(0))
                .sum()
        };
        (sum("matched"), sum("objects"), sum("clusters"))
    };
    let (matched, objects, clusters) = at_3cm(&parts);
    assert!(
        matched * 10 >= objects * 9 && matched * 10 >= clusters * 9,
        "{matched} matched of {objects} objects, {clusters} clusters"
    );
    let euclidean = score("euclidean");
    assert!(at_3cm(&euclidean).0 < matched, "{euclidean}");

    let mug = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/table_scene_mug_stereo_textured.pcd"
    );
    let (code, _, err) = twinpick(&["score-segmentation", mug]);
    assert_ne!(code, 0);
    assert!(err.contains("has no label field"), "{err}");
}
