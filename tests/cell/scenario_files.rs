//! Scenario files: every shipped one parses and validates; bad ones are refused with the file,
//! the line and the field.

use std::path::Path;
use twinpick::scenario::Scenario;

fn parse(text: &str) -> Result<Scenario, String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/inline.toml");
    Scenario::from_toml(text, &path).map_err(|e| e.to_string())
}

#[test]
fn every_shipped_scenario_is_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{e}")) {
        let path = entry.map(|e| e.path()).unwrap_or_default();
        if path.extension().is_some_and(|x| x == "toml") {
            Scenario::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 8, "{n} scenarios");
}

#[test]
fn an_unknown_key_names_its_line() {
    let err = parse("[scenario]\nseed = 1\nwantd = [\"ball\"]\n").expect_err("typo");
    assert!(err.starts_with("line 3:") && err.contains("wantd"), "{err}");
    assert!(err.ends_with("inline.toml"), "{err}");
}

#[test]
fn a_bad_value_names_its_line_and_field() {
    let err = parse("[scenario]\nspeed_scale = 1.5\n").expect_err("too fast");
    assert!(
        err.starts_with("line 2: scenario.speed_scale: expected a fraction"),
        "{err}"
    );
    let err = parse("[scenario]\n\n[scenario.pass]\ngrasp = 2\n").expect_err("not a fraction");
    assert!(err.starts_with("line 4: scenario.pass.grasp"), "{err}");
}

#[test]
fn an_unknown_class_is_refused_with_the_known_ones() {
    let err = parse("[scenario]\nwanted = [\"bottle\"]\n").expect_err("no such class");
    assert!(
        err.contains("line 2: scenario.wanted") && err.contains("water_bottle"),
        "{err}"
    );
}

#[test]
fn a_scene_error_inside_a_scenario_names_its_line() {
    let err = parse("[conveyor]\nwidth_m = -1\n\n[scenario]\n").expect_err("negative width");
    assert!(err.starts_with("line 2: conveyor.width_m"), "{err}");
}

#[test]
fn the_cell_table_overrides_only_what_it_gives() {
    let s = parse("[scenario]\n[cell.motion]\nspeed_scale = 0.5\n").expect("valid");
    // The scenario's own speed wins over the cell table's; the layout still comes from the scene.
    assert_eq!(s.cell.motion.speed_scale, 0.3);
    assert!(!s.cell.fixtures.is_empty());
    let err = parse("[scenario]\n[cell.motion]\nspeed = 0.5\n").expect_err("unknown key");
    assert!(err.starts_with("line 3:"), "{err}");
}

#[test]
fn the_checks_before_moving_refuse_settings_they_cannot_use() {
    let err = parse(
        "[scenario]\n\n[scenario.calibration]\nmethod = \"marker\"\n\
         [scenario.calibration.marker]\nraise_step_m = 0.0\n",
    )
    .expect_err("no step");
    assert!(
        err.contains("scenario.calibration.marker.raise_step_m") && err.contains("above 0"),
        "{err}"
    );
    let err = parse("[scenario]\n\n[cell.workspace]\nmargin_m = -0.01\n").expect_err("negative");
    assert!(err.contains("cell.workspace.margin_m"), "{err}");
    let err = parse("[scenario]\n\n[cell.camera_mount]\nposition = [0.7, 0.0, 1.3]\n")
        .expect_err("a misspelt key");
    assert!(err.contains("position"), "{err}");
}
