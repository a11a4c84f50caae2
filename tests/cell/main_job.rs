//! README's main job, as a newcomer runs it: `twinpick run scenarios/mixed_static.toml
//! --rerun FILE` passes its thresholds, writes its report, with its pictures, where it says,
//! and a recording that rerun's own `rrd verify` accepts with every entity in it.

use crate::rerun_check::check_recording;
use std::path::Path;
use std::process::Command;

#[test]
fn the_main_job_passes_and_writes_its_report() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let report = out.path().join("report");
    let run = Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .current_dir(out.path())
        .arg("run")
        .arg(root.join("scenarios/mixed_static.toml"))
        .arg("--report")
        .arg(&report)
        .arg("--rerun")
        .arg(report.join("run.rrd"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(
        stdout.contains("mixed_static") && stdout.contains("PASSED"),
        "{stdout}"
    );
    // A run without errors prints none (.cargo/config.toml keeps the Vulkan device-select
    // layer from probing for a display that a headless machine does not have).
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!stderr.contains("error"), "{stderr}");
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(report.join("report.json")).unwrap_or_default(),
    )
    .unwrap_or_default();
    assert_eq!(json["passed"], true, "{json}");
    assert_eq!(json["totals"]["wrong_picks"], 0);
    // Two of its objects are the same bottle (two random blocks drew it): each has its name.
    let names: Vec<&str> = json["objects"]
        .as_array()
        .map(|objects| objects.iter().filter_map(|o| o["name"].as_str()).collect())
        .unwrap_or_default();
    let unique: std::collections::BTreeSet<&str> = names.iter().copied().collect();
    assert!(
        names.len() > 1 && unique.len() == names.len(),
        "object names {names:?}"
    );
    let pictures = [
        "first_frame.png",
        "positioning.png",
        "misses.png",
        "cycles.png",
        "frame_times.png",
    ];
    let markdown = std::fs::read_to_string(report.join("report.md")).unwrap_or_default();
    for file in pictures {
        assert!(report.join(file).is_file(), "{file} missing");
        assert!(
            markdown.contains(&format!("]({file})")),
            "report.md shows no {file}"
        );
    }
    // The verdict first, then the table and the pictures, before the attempts one by one.
    assert!(markdown.starts_with("# mixed_static: passed"), "{markdown}");
    let at = |heading: &str| markdown.find(heading).unwrap_or(usize::MAX);
    assert!(at("| measure | value |") < at("## Pictures"));
    assert!(at("## Pictures") < at("## Attempts"));
    check_recording(&report.join("run.rrd"));
}

#[test]
fn the_binary_finds_its_assets_from_anywhere() {
    // Run from an empty folder, with the assets named by the environment variable.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let run = Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .current_dir(out.path())
        .env("TWINPICK_ASSETS", root.join("assets"))
        .arg("run")
        .arg(root.join("scenarios/empty_belt.toml"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // The report goes under the folder it was run from.
    assert!(out.path().join("reports/empty_belt/report.json").is_file());
    let missing = Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .current_dir(out.path())
        .env("TWINPICK_ASSETS", out.path().join("nowhere"))
        .arg("run")
        .arg(root.join("scenarios/empty_belt.toml"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(
        !missing.status.success() && stderr.contains("nowhere"),
        "a missing assets folder is named: {stderr}"
    );
}
