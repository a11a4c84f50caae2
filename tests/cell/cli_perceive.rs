//! `twinpick perceive` end to end: the real scans in ../shared/data, JSON and text output,
//! RGB-D pairs, configs, and errors that name the file and what was wrong.

use std::path::PathBuf;

use crate::common::twinpick;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel)
}

#[test]
fn json_output_has_objects_and_stage_times() {
    let path = data("mOSD/test55.pcd");
    let (code, stdout, stderr) = twinpick(&[
        "perceive",
        path.to_str().expect("utf8"),
        "--clustering",
        "separate",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON object");
    let objects = v["objects"].as_array().expect("objects");
    assert!(objects.len() >= 12, "{} objects", objects.len());
    for o in objects {
        let c = o["centroid"].as_array().expect("centroid");
        assert_eq!(c.len(), 3);
        // Camera frame: everything is in front of the camera, within a couple of metres.
        let z = c[2].as_f64().expect("number");
        assert!(z > 0.3 && z < 2.0, "{o}");
        assert_eq!(o["extent"].as_array().expect("extent").len(), 3);
        assert!(o["points"].as_u64().expect("points") >= 50);
        assert!(
            o["image_box"]["width"]
                .as_u64()
                .expect("organised input has pixels")
                > 0
        );
    }
    let stages: Vec<&String> = v["stage_ms"]
        .as_object()
        .expect("stage_ms")
        .keys()
        .collect();
    assert_eq!(stages, ["roi", "voxel", "plane", "clustering", "objects"]);
    assert!(v["total_ms"].as_f64().expect("total") > 0.0);
}

#[test]
fn text_output_for_every_real_scan() {
    for rel in [
        "table_scene_mug_stereo_textured.pcd",
        "milk_cartoon_all_small_clorox.pcd",
        "mOSD/test31.pcd",
        "mOSD/test43.pcd",
    ] {
        let (code, stdout, stderr) = twinpick(&["perceive", data(rel).to_str().expect("utf8")]);
        assert_eq!(code, 0, "{rel}: {stderr}");
        assert!(stdout.contains("centroid ("), "{rel}: {stdout}");
        assert!(stdout.contains("time (ms): roi"), "{rel}: {stdout}");
    }
}

#[test]
fn rgbd_pair_and_config_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    // A flat floor 1 m away with a 10 cm box 5 cm tall on it, as a depth PNG.
    let (w, h) = (640u32, 480u32);
    let mut depth = vec![1000u16; (w * h) as usize];
    for v in 200..280 {
        for u in 280..360 {
            depth[(v * w + u) as usize] = 950;
        }
    }
    let depth_path = dir.path().join("depth.png");
    twinpick_perception::io::rgbd::write_depth_png(&depth_path, w, h, &depth).expect("writes");
    let config = dir.path().join("perception.toml");
    std::fs::write(&config, "[clustering.euclidean]\nmin_points = 20\n").expect("writes");
    let (code, stdout, stderr) = twinpick(&[
        "perceive",
        "--depth",
        depth_path.to_str().expect("utf8"),
        "--config",
        config.to_str().expect("utf8"),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    let objects = v["objects"].as_array().expect("objects");
    assert_eq!(objects.len(), 1, "{stdout}");
    let b = &objects[0]["image_box"];
    assert_eq!((b["x"].as_u64(), b["y"].as_u64()), (Some(280), Some(200)));
    assert!(v["stage_ms"]["back_project"].as_f64().is_some());
}

#[test]
fn bad_inputs_fail_with_the_file_and_the_reason() {
    let dir = tempfile::tempdir().expect("temp dir");
    let bad = dir.path().join("broken.pcd");
    std::fs::write(&bad, "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3\n").expect("writes");
    let (code, _, stderr) = twinpick(&["perceive", bad.to_str().expect("utf8")]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("truncated ASCII data") && stderr.contains("broken.pcd"),
        "{stderr}"
    );

    let config = dir.path().join("bad.toml");
    std::fs::write(&config, "[voxel]\nleaf_m = 0.02\n").expect("writes");
    let path = data("mOSD/test31.pcd");
    let (code, _, stderr) = twinpick(&[
        "perceive",
        path.to_str().expect("utf8"),
        "--config",
        config.to_str().expect("utf8"),
    ]);
    assert_eq!(code, 2);
    assert!(stderr.contains("clustering.euclidean.radius_m"), "{stderr}");

    let missing = dir.path().join("missing.pcd");
    let (code, _, stderr) = twinpick(&["perceive", missing.to_str().expect("utf8")]);
    assert_eq!(code, 2);
    assert!(
        stderr.contains("cannot read point cloud") && stderr.trim_end().ends_with("missing.pcd"),
        "{stderr}"
    );
    assert_eq!(
        stderr.matches("os error").count(),
        1,
        "the OS error is said once: {stderr}"
    );

    let (code, _, stderr) = twinpick(&["perceive", "cloud.xyz"]);
    assert_eq!(code, 2);
    assert!(stderr.contains("expected a .pcd or .ply"), "{stderr}");
}

#[test]
fn print_config_round_trips() {
    let (code, stdout, _) = twinpick(&["perceive", "--print-config"]);
    assert_eq!(code, 0);
    let parsed: twinpick_perception::PipelineConfig =
        toml::from_str(&stdout).expect("valid TOML config");
    assert_eq!(parsed, twinpick_perception::PipelineConfig::default());
}
