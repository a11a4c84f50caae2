//! Hardware mode against the twin: the cell on the UR client over TCP and the twin served as
//! a controller on loopback carries on through a cut connection and a protective stop with
//! every wanted object binned (that it scores the static scenarios as the in-process cell does
//! is in `scenarios.rs`, beside the in-process runs it compares with).
//! The commands a real cell's bring-up uses (`twin`, `cell --dry-run`, `record`) run end to
//! end.

use crate::common::{classifier, scenario, twinpick};
use twinpick::cell::{CellEvent, Silent};
use twinpick::report::table;
use twinpick::run::{Backend, Faults, RunReport, run_scenario_on};
use twinpick::scenario::Scenario;

fn run(scenario: &Scenario, backend: Backend) -> RunReport {
    run_scenario_on(backend, scenario, None, classifier(), &mut (), &mut Silent)
        .unwrap_or_else(|e| panic!("{}: {e}", scenario.name))
        .report
}

fn over_tcp(faults: Faults) -> Backend {
    Backend::Served {
        speed: None,
        faults,
    }
}

fn events(report: &RunReport) -> Vec<&CellEvent> {
    report.events.iter().flatten().collect()
}

#[test]
fn a_cut_connection_mid_move_is_reported_and_the_cell_carries_on() {
    let s = scenario("static_two_bottles");
    let report = run(
        &s,
        over_tcp(Faults {
            cut_connections_at_s: Some(3.0),
            ..Faults::default()
        }),
    );
    let lost = events(&report).into_iter().any(
        |e| matches!(e, CellEvent::Failed { reason, .. } if reason.contains("connection lost")),
    );
    assert!(
        lost,
        "no step failed on the cut connection: {}",
        table(&report)
    );
    assert!(report.trial_errors.is_empty(), "{:?}", report.trial_errors);
    assert_eq!(report.totals.grasp.successes, 2, "{}", table(&report));
}

#[test]
fn a_protective_stop_mid_move_is_unlocked_and_the_cycle_resumes() {
    let s = scenario("static_two_bottles");
    let report = run(
        &s,
        over_tcp(Faults {
            protective_stop_at_s: Some(3.0),
            ..Faults::default()
        }),
    );
    let unlocked = events(&report)
        .into_iter()
        .any(|e| matches!(e, CellEvent::Unlocked { .. }));
    assert!(unlocked, "the stop was not unlocked: {}", table(&report));
    assert!(report.trial_errors.is_empty(), "{:?}", report.trial_errors);
    assert_eq!(report.totals.grasp.successes, 2, "{}", table(&report));
}

/// A port offset whose ports are all free now, starting from one of this test process's own
/// so that parallel runs of the suite try different ones first. Every port stays below the
/// kernel's ephemeral range (from 32768), where any outgoing connection on the machine could
/// already hold it, and above the stock ports another test serves on.
pub(crate) fn offset() -> u16 {
    const FIRST: u16 = 200;
    const COUNT: u16 = 2400;
    let free = |off: u16| {
        twinpick_sim::server::ALL_PORTS
            .iter()
            .all(|p| std::net::TcpListener::bind(("127.0.0.1", p + off)).is_ok())
    };
    let start = (std::process::id() % u32::from(COUNT)) as u16;
    (0..COUNT)
        .map(|k| FIRST + (start + k) % COUNT)
        .find(|&off| free(off))
        .expect("a free port offset for the twin")
}

#[test]
fn the_bring_up_commands_work_against_a_served_twin() {
    let off = offset().to_string();
    let mut twin = std::process::Command::new(env!("CARGO_BIN_EXE_twinpick"))
        .args([
            "twin",
            "scenarios/static_two_bottles.toml",
            "--port-offset",
            &off,
            "--speed",
            "4",
            "--for",
            "120",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("twinpick twin starts");
    // The twin prints its ports once it listens.
    let mut banner = String::new();
    {
        use std::io::BufRead;
        let out = twin.stdout.take().expect("stdout");
        let mut reader = std::io::BufReader::new(out);
        reader.read_line(&mut banner).expect("banner");
        std::thread::spawn(move || for _ in reader.lines() {});
    }
    assert!(banner.contains("RTDE"), "{banner}");

    let (code, out, err) = twinpick(&[
        "cell",
        "--robot",
        "127.0.0.1",
        "--port-offset",
        &off,
        "--dry-run",
    ]);
    assert_eq!(code, 0, "{err}");
    let dry: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(dry["robot_mode"], "RUNNING", "{out}");
    assert_eq!(dry["safety_mode"], "NORMAL", "{out}");
    assert_eq!(dry["frame"]["width"], 640, "{out}");
    assert!(dry["not_ready"].is_null(), "{out}");

    let dir = tempfile::tempdir().expect("tempdir");
    let rec = dir.path().join("frames");
    let rec_s = rec.to_string_lossy().into_owned();
    let (code, out, err) = twinpick(&[
        "record",
        "--camera",
        "twin",
        &rec_s,
        "--frames",
        "2",
        "--port-offset",
        &off,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("2 frames"), "{out}");
    let recorded = format!("recorded:{rec_s}");
    let (code, out, err) = twinpick(&[
        "cell",
        "--robot",
        "127.0.0.1",
        "--port-offset",
        &off,
        "--camera",
        &recorded,
        "--dry-run",
    ]);
    assert_eq!(code, 0, "{err}");
    let dry: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(dry["frame"]["height"], 480, "{out}");

    let (code, _, err) = twinpick(&[
        "cell",
        "--robot",
        "127.0.0.1",
        "--port-offset",
        &off,
        "--camera",
        "openni2",
        "--for",
        "1",
    ]);
    assert_ne!(code, 0);
    // With the feature, OpenNI2 itself finds no device; without it, the build says so.
    let expected = if cfg!(feature = "openni2") {
        "plugged in"
    } else {
        "--features openni2"
    };
    assert!(err.contains("OpenNI2") && err.contains(expected), "{err}");
    let _ = twin.kill();
    let _ = twin.wait();

    let (code, _, err) = twinpick(&[
        "cell",
        "--robot",
        "127.0.0.1",
        "--port-offset",
        &off,
        "--dry-run",
    ]);
    assert_ne!(code, 0, "a dry run with no controller there succeeded");
    assert!(
        err.contains("cannot reach the controller at 127.0.0.1"),
        "{err}"
    );
}
