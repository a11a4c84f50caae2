//! The twin on its own: every object of `assets/scenes/cell.toml` picked from ground truth
//! into the bin (`twinpick sim assets/scenes/cell.toml --scripted-picks`).

use std::path::Path;
use twinpick::scene_run::{SceneRun, run_scene};
use twinpick_sim::scripted::ScriptedPickConfig;

#[test]
fn the_cell_scene_lands_all_nine_objects_in_the_bin() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/cell.toml");
    let run = SceneRun {
        picks: Some(ScriptedPickConfig::default()),
        ..SceneRun::default()
    };
    let report = run_scene(&scene, &run).unwrap_or_else(|e| panic!("{e}"));
    let picks = report.picks.as_deref().unwrap_or_default();
    let missed: Vec<String> = picks
        .iter()
        .filter(|p| !p.in_bin)
        .map(|p| format!("{} ({:?})", p.instance, p.error))
        .collect();
    assert_eq!(report.in_bin(), (9, 9), "missed: {missed:?}");
    assert!(picks.iter().all(|p| p.reached && !p.slipped), "{picks:#?}");
}
