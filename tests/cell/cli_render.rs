//! `twinpick render` end to end: a rendered frame is the RGB-D pair `twinpick perceive` reads.

use crate::common::twinpick;

#[test]
fn a_rendered_frame_goes_straight_into_perception() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[[object]]\nfamily = \"soda_can\"\ninstance = \"soda_can_1\"\nxy_m = [0.7, -0.2]\n\
         [[object]]\nfamily = \"orange\"\ninstance = \"orange_1\"\nxy_m = [0.7, 0.2]\n",
    )
    .expect("writes");
    let out = dir.path().join("frame");
    let (code, stdout, stderr) = twinpick(&[
        "render",
        scene.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--at",
        "0.3",
    ]);
    assert_eq!(code, 0, "{stderr}");
    // A render without errors prints none: nor the software driver's display probing
    // (.cargo/config.toml turns Mesa's device-select layer off for what cargo runs).
    assert!(!stderr.contains("error"), "{stderr}");
    assert!(stdout.contains("t = 0.300 s"), "{stdout}");
    for file in ["rgb.png", "depth.png", "ids.png", "intrinsics.toml"] {
        assert!(out.join(file).is_file(), "{file}");
    }
    let (code, stdout, stderr) = twinpick(&[
        "perceive",
        "--rgb",
        out.join("rgb.png").to_str().expect("utf-8"),
        "--depth",
        out.join("depth.png").to_str().expect("utf-8"),
        "--intrinsics",
        out.join("intrinsics.toml").to_str().expect("utf-8"),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    // The belt is the plane 1.3 m below the camera.
    let offset = report["plane"]["offset"].as_f64().expect("plane offset");
    assert!((offset.abs() - 1.3).abs() < 0.01, "{offset}");
    // Both objects, at least: small clusters on the belt 1.2-1.3 m away.
    let near: Vec<&serde_json::Value> = report["objects"]
        .as_array()
        .expect("objects")
        .iter()
        .filter(|o| {
            let z = o["centroid"][2].as_f64().unwrap_or(0.0);
            (1.15..1.3).contains(&z) && o["points"].as_u64().unwrap_or(0) < 5000
        })
        .collect();
    assert!(near.len() >= 2, "{near:?}");
}
