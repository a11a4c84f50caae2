//! Every shipped scenario, run in the twin and held to its own thresholds. Each builds the
//! cell from the twin's camera, arm, gripper and clock and scores it against ground truth.
//! The static scenarios run once more in hardware mode (the cell on the UR client over TCP,
//! the twin served as a controller on loopback) and must score as they do in process; each
//! in-process run is made once for every test here that reads it.

use crate::common::{classifier, scenario};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use twinpick::cell::{CellEvent, Silent};
use twinpick::report::table;
use twinpick::run::{Backend, Faults, RunReport, run_scenario_on};
use twinpick::scenario::Scenario;

fn run_on(backend: Backend, scenario: &Scenario) -> RunReport {
    run_scenario_on(backend, scenario, None, classifier(), &mut (), &mut Silent)
        .unwrap_or_else(|e| panic!("{}: {e}", scenario.name))
        .report
}

fn run(scenario: &Scenario) -> RunReport {
    run_on(Backend::InProcess, scenario)
}

/// `scenarios/NAME.toml` run in process, once per test binary: a second test asking for it
/// waits for the first's run instead of making its own.
fn in_process(name: &str) -> Arc<RunReport> {
    type Runs = Mutex<HashMap<String, Arc<OnceLock<Arc<RunReport>>>>>;
    static RUNS: OnceLock<Runs> = OnceLock::new();
    let slot = RUNS
        .get_or_init(Runs::default)
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .entry(name.to_string())
        .or_default()
        .clone();
    slot.get_or_init(|| Arc::new(run(&scenario(name)))).clone()
}

fn passes(name: &str) -> Arc<RunReport> {
    let report = in_process(name);
    assert!(report.passed, "{}", table(&report));
    report
}

#[test]
fn static_two_bottles_both_go_to_the_bin() {
    let r = passes("static_two_bottles");
    assert_eq!(r.totals.grasp.successes, 2, "{}", table(&r));
}

#[test]
fn mixed_static_moves_only_the_wanted_objects() {
    let r = passes("mixed_static");
    assert_eq!(r.totals.wrong_picks, 0);
    assert!(
        r.objects.iter().any(|o| !o.wanted),
        "the scene has unwanted objects"
    );
}

#[test]
fn trials_50_meets_the_papers_protocol() {
    let r = passes("trials_50");
    assert_eq!(r.totals.positioning.trials, 50);
}

#[test]
fn moving_belt_picks_at_the_intercept() {
    let r = passes("moving_belt");
    assert!(
        r.attempts.iter().all(|a| a.intercept_s.is_some()),
        "{}",
        table(&r)
    );
    // Every pick decided on what its track's frames added up to, the true class on this
    // seed, and none of its standing objects knocked over on the way down.
    let d = r.totals.decisions;
    assert_eq!((d.successes, d.trials), (9, 9), "{}", table(&r));
    assert_eq!(r.totals.knocked_over, 0, "{}", table(&r));
    // The last look finds tall objects too, beside the arm's depth shadow.
    let looks: Vec<usize> = r
        .events
        .iter()
        .flatten()
        .filter_map(|e| match e {
            CellEvent::Refined { found, .. } => Some(*found),
            _ => None,
        })
        .collect();
    assert!(
        looks.iter().all(|f| *f > 0),
        "last looks found {looks:?}\n{}",
        table(&r)
    );
}

#[test]
fn a_faster_belt_is_met_by_a_tool_that_goes_down_with_each_object() {
    let r = passes("moving_belt_fast");
    let rode = r
        .events
        .iter()
        .flatten()
        .filter(|e| matches!(e, CellEvent::AtGrasp { riding: true, .. }))
        .count();
    assert_eq!(rode, r.totals.attempts, "{}", table(&r));
    assert_eq!(r.totals.knocked_over, 0, "{}", table(&r));
    // At 0.3 m/s too, most objects are binned (before the tool went down with them, 2 of 6).
    let fastest = r.objects.iter().filter(|o| o.trial == 2);
    let binned = fastest.clone().filter(|o| o.in_bin).count();
    assert!(
        binned >= 4,
        "{binned} of {}\n{}",
        fastest.count(),
        table(&r)
    );
}

#[test]
fn a_fed_belt_is_picked_and_every_object_accounted_for() {
    let r = passes("feeder");
    let feed = r.totals.feed.expect("a fed belt's figures");
    assert!(feed.arrived >= 5, "{}", table(&r));
    // What is not in the bin has ridden off the belt's end into the reject bin: nothing is
    // left on the belt, on the floor or unknown.
    let lost: Vec<_> = r
        .objects
        .iter()
        .filter(|o| !(o.in_bin || o.rejected))
        .map(|o| o.name.as_str())
        .collect();
    assert!(
        lost.is_empty(),
        "not accounted for: {lost:?}\n{}",
        table(&r)
    );
    // The reject bin is past the belt's downstream end (y 1.2 m), the bin beside its start.
    for o in &r.objects {
        let [_, y, _] = o.ended_xyz_m.expect("where each object ended");
        assert!(
            if o.rejected { y > 1.1 } else { y < -0.5 },
            "{} ended at y = {y} m",
            o.name
        );
    }
    let unwanted = r.objects.iter().filter(|o| !o.wanted).count();
    assert_eq!(feed.rejected_unwanted, unwanted, "{}", table(&r));
    let split = r.totals.time_split;
    assert!(split.motion_s > 0.0 && split.grasp_s > 0.0 && split.perception_s > 0.0);
}

#[test]
fn clutter_clears_touching_objects() {
    passes("clutter");
}

#[test]
fn sensor_stress_still_picks() {
    passes("sensor_stress");
}

#[test]
fn empty_belt_never_leaves_home() {
    let r = passes("empty_belt");
    assert_eq!(r.totals.attempts, 0);
    assert!(!r.frames.is_empty(), "the cell kept looking");
}

#[test]
fn full_speed_cycles_under_five_seconds() {
    let r = passes("full_speed");
    assert!(
        r.totals.mean_cycle_s.is_some_and(|c| c < 5.0),
        "{}",
        table(&r)
    );
    // Every pick ran its corners blended and went on from the bin, never by way of home.
    let events = &r.events[0];
    let count = |f: fn(&CellEvent) -> bool| events.iter().filter(|e| f(e)).count();
    let picks = count(|e| matches!(e, CellEvent::Released { .. }));
    assert_eq!(picks, r.totals.grasp.successes, "{}", table(&r));
    assert_eq!(count(|e| matches!(e, CellEvent::InBin { .. })), picks);
    assert_eq!(count(|e| matches!(e, CellEvent::Home { .. })), 0);
    assert_eq!(count(|e| matches!(e, CellEvent::Unblended { .. })), 0);
}

#[test]
fn the_same_file_and_seed_give_the_same_report() {
    let a = in_process("static_two_bottles").without_timings();
    let b = run(&scenario("static_two_bottles")).without_timings();
    assert_eq!(
        serde_json::to_value(&a).unwrap_or_default(),
        serde_json::to_value(&b).unwrap_or_default()
    );
}

#[test]
fn the_calibration_is_found_from_the_marker_within_3_mm_and_a_third_of_a_degree() {
    let r = in_process("empty_belt");
    let c = r.calibration.as_ref().expect("marker calibration");
    assert!(
        c.translation_error_mm < 3.0 && c.rotation_error_deg < 0.3,
        "{c:?}"
    );
}

#[test]
fn the_static_scenarios_score_over_tcp_as_in_process() {
    for name in [
        "static_two_bottles",
        "mixed_static",
        "clutter",
        "sensor_stress",
        "full_speed",
        "empty_belt",
    ] {
        let s = scenario(name);
        let there = run_on(
            Backend::Served {
                speed: None,
                faults: Faults::default(),
            },
            &s,
        );
        let here = in_process(name);
        eprintln!(
            "{name}\n in process: {}\n over TCP: {}",
            table(&here),
            table(&there)
        );
        let (a, b) = (&here.totals, &there.totals);
        for (what, x, y) in [
            (
                "positioned",
                a.positioning.successes,
                b.positioning.successes,
            ),
            ("binned", a.grasp.successes, b.grasp.successes),
        ] {
            assert!(
                x.abs_diff(y) <= 1,
                "{name}: {what} {x} in process, {y} over TCP"
            );
        }
        assert_eq!(a.positioning.trials, b.positioning.trials, "{name}");
        assert!(
            there.trial_errors.is_empty(),
            "{name}: {:?}",
            there.trial_errors
        );
        assert_eq!(b.wrong_picks, 0, "{name}");
        let (c_here, c_there) = (
            here.calibration.as_ref().expect("calibrated"),
            there.calibration.as_ref().expect("calibrated over TCP"),
        );
        assert!(
            (c_here.translation_error_mm - c_there.translation_error_mm).abs() < 0.5,
            "{name}: calibration {c_here:?} in process, {c_there:?} over TCP"
        );
    }
}
