//! `twinpick sweep` as users run it: slices merged equal the whole sweep (timings aside) of
//! scenarios sharing one calibration file, and a run that crashes is reported as crashed while
//! the others go on.

use std::path::{Path, PathBuf};
use std::process::Command;
use twinpick::sweep::{JobStatus, SweepReport, read_sweep};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn twinpick(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{e}"))
}

fn ok(output: &std::process::Output) -> String {
    let stdout = String::from_utf8_lossy(&output.stdout).to_string();
    assert!(
        output.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

/// `scenarios/NAME.toml` copied into `dir`, loading the calibration in `calibration` instead
/// of calibrating with the marker before its trials.
fn with_calibration_file(name: &str, dir: &Path, calibration: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join(format!("scenarios/{name}.toml")))
        .unwrap_or_else(|e| panic!("{e}"));
    let path = dir.join(format!("{name}.toml"));
    let text = format!(
        "{text}\n[scenario.calibration]\nmethod = \"file\"\nfile = \"{}\"\n",
        calibration.display()
    );
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
    path
}

#[test]
fn merged_slices_equal_the_whole_sweep() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let dir = tmp.path();
    // As a sweep of one cell is run: calibrated once, every job loading the file. (Each job
    // would otherwise repeat the same marker routine, most of a short scenario's run.)
    let calibration = dir.join("calibration.toml");
    ok(&twinpick(
        &[
            "calibrate-twin",
            root()
                .join("scenarios/empty_belt.toml")
                .to_str()
                .unwrap_or_default(),
            "--out",
            calibration.to_str().unwrap_or_default(),
        ],
        dir,
    ));
    let scenarios = [
        with_calibration_file("empty_belt", dir, &calibration),
        with_calibration_file("static_two_bottles", dir, &calibration),
    ];
    let scenarios: Vec<&str> = scenarios.iter().filter_map(|p| p.to_str()).collect();
    let sweep = |extra: &[&str]| {
        let mut args = vec!["sweep"];
        args.extend(&scenarios);
        args.extend(["--seeds", "2", "--jobs", "2"]);
        args.extend(extra);
        ok(&twinpick(&args, dir))
    };
    let table = sweep(&["--out", "whole"]);
    assert!(table.contains("static_two_bottles"), "{table}");
    sweep(&["--shard", "0/3", "--out", "s0"]);
    sweep(&["--shard", "1/3", "--out", "s1"]);
    sweep(&["--shard", "2/3", "--out", "s2"]);
    let merged_table = ok(&twinpick(
        &["sweep", "merge", "s0", "s1", "s2", "--out", "merged"],
        dir,
    ));
    let whole = read_sweep(&dir.join("whole")).unwrap_or_else(|e| panic!("{e}"));
    let merged = read_sweep(&dir.join("merged")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(whole.jobs.len(), 4);
    assert!(
        whole.jobs.iter().all(|j| j.status == JobStatus::Passed),
        "{table}"
    );
    assert_eq!(merged.without_timings(), whole.without_timings());
    for job in &whole.jobs {
        let report = dir.join("whole").join(&job.report).join("report.json");
        let text = std::fs::read_to_string(&report).unwrap_or_else(|e| panic!("{report:?}: {e}"));
        let report: serde_json::Value =
            serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(report["calibration"]["method"], "file", "{}", job.report);
    }
    for sweep in ["whole", "merged"] {
        for picture in ["rates.png", "wall.png"] {
            let path = dir.join(sweep).join(picture);
            let size = image::image_dimensions(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(size.0 >= 600 && size.1 == 460, "{path:?}: {size:?}");
        }
    }
    let slice = read_sweep(&dir.join("s1")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(slice.jobs.len(), 1, "job 1 of 4 only");
    // The tables differ only in their timings' line.
    let rows = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| l.starts_with("| static") || l.starts_with("| empty"))
            .map(String::from)
            .collect()
    };
    assert_eq!(rows(&merged_table), rows(&table));
    let missing = twinpick(&["sweep", "merge", "s0", "s1", "--out", "m"], dir);
    assert!(!missing.status.success());
    assert!(
        String::from_utf8_lossy(&missing.stderr).contains("in none of the folders"),
        "{}",
        String::from_utf8_lossy(&missing.stderr)
    );
}

#[test]
fn a_crashed_run_is_reported_and_the_sweep_goes_on() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let dir = tmp.path();
    let text = std::fs::read_to_string(root().join("scenarios/empty_belt.toml"))
        .unwrap_or_else(|e| panic!("{e}"));
    // A calibration file that is not there: the run stops on it, with no report.
    let broken = format!(
        "{}\n[scenario.calibration]\nmethod = \"file\"\nfile = \"{}\"\n",
        text.replace("[scenario]", "[scenario]\nname = \"broken\""),
        dir.join("no_such_calibration.toml").display()
    );
    let broken_path = dir.join("broken.toml");
    std::fs::write(&broken_path, broken).unwrap_or_else(|e| panic!("{e}"));
    let empty = root().join("scenarios/empty_belt.toml");
    let out = twinpick(
        &[
            "sweep",
            broken_path.to_str().unwrap_or_default(),
            empty.to_str().unwrap_or_default(),
            "--seeds",
            "1",
            "--out",
            "out",
        ],
        dir,
    );
    let stdout = ok(&out);
    let report: SweepReport = read_sweep(&dir.join("out")).unwrap_or_else(|e| panic!("{e}"));
    let [crashed, fine] = &report.jobs[..] else {
        panic!("two jobs: {stdout}")
    };
    match &crashed.status {
        JobStatus::Crashed { reason } => {
            assert!(reason.contains("no_such_calibration"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(fine.status, JobStatus::Passed);
    assert!(stdout.contains("## Crashed"), "{stdout}");
}
