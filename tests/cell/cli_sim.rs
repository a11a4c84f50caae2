//! `twinpick sim` end to end: a scene runs and reports its objects; scripted picks report each
//! pick and the rate per family; a bad scene is named with its key.

use crate::common::twinpick;

#[test]
fn a_scene_runs_and_reports_where_everything_is() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[conveyor]\nspeed_mps = 0.2\n[[object]]\nfamily = \"soda_can\"\ninstance = \"soda_can_1\"\nxy_m = [0.7, -0.5]\n",
    )
    .expect("writes");
    let (code, stdout, stderr) = twinpick(&[
        "sim",
        scene.to_str().expect("utf-8"),
        "--seconds",
        "1",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).expect("json");
    let object = &report["truth"]["objects"][0];
    assert_eq!(object["state"], "on_belt");
    let y = object["pose"]["xyz_m"][1].as_f64().expect("y");
    // 1 s at 0.2 m/s, less the moment it takes to land and come up to speed.
    assert!((-0.32..=-0.29).contains(&y), "{y}");
}

#[test]
fn scripted_picks_score_every_object() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[[object]]\nfamily = \"food_can\"\ninstance = \"food_can_1\"\nxy_m = [0.7, 0.1]\n",
    )
    .expect("writes");
    let (code, text, stderr) = twinpick(&[
        "sim",
        scene.to_str().expect("utf-8"),
        "--scripted-picks",
        "--seconds",
        "0.5",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(text.contains("food_can_1"), "{text}");
    assert!(
        text.lines()
            .any(|l| l.starts_with("food_can") && l.contains("100.0%")),
        "{text}"
    );
}

#[test]
fn a_bad_scene_is_named_with_its_key() {
    let dir = tempfile::tempdir().expect("temp dir");
    let scene = dir.path().join("bad.toml");
    std::fs::write(&scene, "[bin]\nsize_m = [0.4, 0.0, 0.3]\n").expect("writes");
    let (code, _, err) = twinpick(&["sim", scene.to_str().expect("utf-8")]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.toml") && err.contains("bin.size_m"),
        "{err}"
    );
}
