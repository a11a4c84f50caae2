//! Every shipped scenario, run in the twin and held to its own thresholds. Each builds the
//! cell from the twin's camera, arm, gripper and clock and scores it against ground truth.

mod common;

use common::{classifier, scenario};
use twinpick::cell::Silent;
use twinpick::report::table;
use twinpick::run::{RunReport, run_scenario};
use twinpick::scenario::Scenario;

fn run(scenario: &Scenario) -> RunReport {
    run_scenario(scenario, None, classifier(), &mut (), &mut Silent)
        .unwrap_or_else(|e| panic!("{e}"))
        .report
}

fn passes(name: &str) -> RunReport {
    let report = run(&scenario(name));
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
fn full_speed_cycles_under_eight_seconds() {
    let r = passes("full_speed");
    assert!(
        r.totals.mean_cycle_s.is_some_and(|c| c <= 8.0),
        "{}",
        table(&r)
    );
}

#[test]
fn the_same_file_and_seed_give_the_same_report() {
    let s = scenario("static_two_bottles");
    let a = run(&s).without_timings();
    let b = run(&s).without_timings();
    assert_eq!(
        serde_json::to_value(&a).unwrap_or_default(),
        serde_json::to_value(&b).unwrap_or_default()
    );
}

#[test]
fn the_calibration_is_found_from_the_marker_within_3_mm_and_a_third_of_a_degree() {
    let r = run(&scenario("empty_belt"));
    let c = r.calibration.expect("marker calibration");
    assert!(
        c.translation_error_mm < 3.0 && c.rotation_error_deg < 0.3,
        "{c:?}"
    );
}
