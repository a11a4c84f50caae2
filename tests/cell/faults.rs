//! The shipped fault scenarios, run in the twin: each fault the world injects is met by the
//! cell, noticed, and recovered from, and every wanted object still ends in the bin.

use crate::common::{classifier, scenario};
use twinpick::cell::{CellEvent, Silent};
use twinpick::report::table;
use twinpick::run::RunReport;
use twinpick::run::faults::FaultOutcome;
use twinpick::run::run_scenario;
use twinpick_sim::ObjectState;
use twinpick_sim::scene::faults::FaultKind;

fn passes(name: &str) -> RunReport {
    let scenario = scenario(name);
    let report = run_scenario(&scenario, None, classifier(), &mut (), &mut Silent)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .report;
    assert!(report.passed, "{}", table(&report));
    report
}

fn of_kind(r: &RunReport, kind: FaultKind) -> Vec<&FaultOutcome> {
    r.faults.iter().filter(|f| f.kind == kind).collect()
}

#[test]
fn the_cell_waits_out_a_camera_that_gives_no_frames() {
    let r = passes("faults_camera");
    let faults = of_kind(&r, FaultKind::CameraDropout);
    assert_eq!(faults.len(), 2 * r.trials, "{}", table(&r));
    // The first dropout covers the cell's first look in every trial.
    for first in faults.iter().filter(|f| f.at_s == 0.0) {
        assert!(first.met, "{first:?}");
        let back = first.recovered_after_s.expect("frames again");
        assert!(
            (4.0..5.0).contains(&back),
            "back {back} s after a 4 s dropout"
        );
    }
    assert!(faults.iter().all(|f| f.survived()), "{:?}", r.faults);
    // The second, drawn over the end of the first cycle, falls on the second cycle's look.
    assert!(faults.iter().all(|f| f.met), "{:?}", r.faults);
    assert_eq!(r.totals.grasp.successes, r.totals.grasp.trials);
    // The waiting shows in the cell's own log, one loss and one return per dropout met.
    let met = faults.iter().filter(|f| f.met).count();
    let lost = r
        .events
        .iter()
        .flatten()
        .filter(|e| matches!(e, CellEvent::CameraLost { .. }))
        .count();
    assert_eq!(lost, met);
}

#[test]
fn a_lost_close_is_seen_in_the_fingers_that_never_moved_and_sent_again() {
    let r = passes("faults_gripper");
    let faults = of_kind(&r, FaultKind::GripperNoClose);
    assert!(faults.len() >= r.trials, "{:?}", r.faults);
    for f in &faults {
        assert!(f.detected.is_some() && f.survived(), "{f:?}");
        // Found at the close itself, and the same pick went on to the bin: well within the
        // time a whole new cycle would take.
        assert!(f.detected_after_s.expect("detected") < 2.0, "{f:?}");
        assert!(f.recovered_after_s.expect("recovered") < 12.0, "{f:?}");
    }
    assert_eq!(r.totals.grasp.successes, r.totals.grasp.trials);
    // A lost close costs no attempt: the cell closed again in place.
    let wanted = r.objects.iter().filter(|o| o.wanted).count();
    assert_eq!(r.totals.attempts, wanted, "{}", table(&r));
}

#[test]
fn a_belt_that_stops_and_restarts_faster_is_seen_to_and_picked_on() {
    let r = passes("faults_belt");
    let faults = of_kind(&r, FaultKind::BeltSpeed);
    assert_eq!(faults.len(), 2 * r.trials);
    for f in &faults {
        assert!(f.met && f.detected.is_some() && f.survived(), "{f:?}");
    }
    // What the cell took the belt to do, in the order the faults did it.
    for trial in &r.events {
        let changes: Vec<(f64, f64)> = trial
            .iter()
            .filter_map(|e| match e {
                CellEvent::BeltChanged {
                    from_mps, to_mps, ..
                } => Some((*from_mps, *to_mps)),
                _ => None,
            })
            .collect();
        assert_eq!(changes.len(), 2, "{changes:?}");
        let [(from, stopped), (_, restarted)] = [changes[0], changes[1]];
        assert!((from - 0.1).abs() < 0.01 && stopped < 0.01, "{changes:?}");
        assert!((restarted - 0.15).abs() < 0.01, "{changes:?}");
    }
}

#[test]
fn a_protective_stop_is_unlocked_and_the_pick_resumed_or_made_again() {
    let r = passes("faults_stop");
    let faults = of_kind(&r, FaultKind::ProtectiveStop);
    assert_eq!(faults.len(), 2 * r.trials, "{:?}", r.faults);
    for f in &faults {
        assert!(f.detected.is_some() && f.survived(), "{f:?}");
    }
    assert_eq!(r.totals.grasp.successes, r.totals.grasp.trials);
    // The stop on the first approach fails that pick, and the object is picked again; a stop
    // with an object in hand is resumed, so no other attempt fails.
    let failed: Vec<_> = r.attempts.iter().filter(|a| a.failure.is_some()).collect();
    assert_eq!(failed.len(), r.trials, "{}", table(&r));
    assert!(
        failed.iter().all(|a| a
            .failure
            .as_deref()
            .is_some_and(|f| f.contains("protective stop"))),
        "{failed:?}"
    );
}

/// Every object ends somewhere the report names: nothing moving, nothing lost from the cell.
fn all_accounted_for(r: &RunReport) {
    for o in &r.objects {
        let ended = o.ended.unwrap_or_else(|| panic!("{o:?}"));
        assert!(
            !matches!(ended, ObjectState::Moving | ObjectState::Lost),
            "{} ended {ended:?}",
            o.instance
        );
    }
}

#[test]
fn holes_in_the_depth_over_the_objects_are_waited_out_and_never_picked_on() {
    let r = passes("faults_depth");
    let faults = of_kind(&r, FaultKind::DepthHoles);
    assert_eq!(faults.len(), 2 * r.trials, "{:?}", r.faults);
    // The first holes cover the cell's first look in every trial.
    for first in faults.iter().filter(|f| f.at_s == 0.0) {
        assert!(first.met, "{first:?}");
        // At the first look, after the arm's first move home.
        assert!(first.detected_after_s.expect("detected") < 2.0, "{first:?}");
        let whole = first.recovered_after_s.expect("whole again");
        assert!((5.0..6.5).contains(&whole), "whole {whole} s after 5 s");
    }
    assert!(faults.iter().all(|f| f.survived()), "{:?}", r.faults);
    // A holed view decides no pick: every wanted object binned, none on a bad position.
    assert_eq!(r.totals.grasp.successes, r.totals.grasp.trials);
    for trial in &r.events {
        let holes = trial
            .iter()
            .filter(|e| matches!(e, CellEvent::DepthHoles { .. }))
            .count();
        let whole = trial
            .iter()
            .filter(|e| matches!(e, CellEvent::DepthWhole { .. }))
            .count();
        assert!(holes >= 1 && holes == whole, "{holes} holed, {whole} whole");
    }
    all_accounted_for(&r);
}

#[test]
fn an_object_that_slips_mid_transfer_is_missed_at_once_and_looked_for_again() {
    let r = passes("faults_slip");
    let faults = of_kind(&r, FaultKind::GraspSlip);
    assert_eq!(faults.len(), 2 * r.trials, "{:?}", r.faults);
    for f in &faults {
        assert!(f.detected.is_some() && f.survived(), "{f:?}");
        // The grip is read at the end of every move of the transfer: the slip shows at the
        // end of the move it came in.
        assert!(f.detected_after_s.expect("detected") < 6.0, "{f:?}");
    }
    // Each slip fails the transfer it came in; a bottle that fell lying and is tried again
    // slips at the lift, out of the fingers' hold, and is left on the belt after two tries.
    let slipped = r
        .attempts
        .iter()
        .filter(|a| {
            a.failure
                .as_deref()
                .is_some_and(|f| f.starts_with("transfer: slip"))
        })
        .count();
    assert_eq!(slipped, faults.len(), "{}", table(&r));
    all_accounted_for(&r);
}

#[test]
fn an_object_pushed_from_under_the_tool_is_found_where_it_went_and_binned() {
    let r = passes("faults_push");
    let faults = of_kind(&r, FaultKind::ObjectPushed);
    assert_eq!(faults.len(), 2 * r.trials, "{:?}", r.faults);
    for f in &faults {
        assert!(f.detected.is_some() && f.survived(), "{f:?}");
        assert!(f.detected_after_s.expect("detected") < 5.0, "{f:?}");
    }
    // Each push costs the pick it came in, and the next look finds the object again.
    assert_eq!(r.totals.grasp.successes, r.totals.grasp.trials);
    for o in r.objects.iter().filter(|o| o.wanted) {
        assert!(o.in_bin, "{o:?}");
    }
    all_accounted_for(&r);
}

#[test]
fn a_person_in_the_cell_halts_or_slows_the_arm_until_they_leave_and_the_picks_go_on() {
    let r = passes("faults_person");
    let faults = of_kind(&r, FaultKind::PersonEnters);
    assert_eq!(faults.len(), 2 * r.trials, "{:?}", r.faults);
    for f in &faults {
        assert!(f.met && f.detected.is_some() && f.survived(), "{f:?}");
    }
    // Into the protective field, through the warning field: the arm slowed, then held about
    // as long as they stood there.
    for first in faults.iter().filter(|f| f.at_s == 3.0) {
        assert!(
            first
                .detected
                .as_deref()
                .is_some_and(|d| d.contains("REDUCED, then SAFEGUARD_STOP")),
            "{first:?}"
        );
        let lost = first.time_lost_s.expect("lost");
        assert!((8.0..14.0).contains(&lost), "{lost} s lost to an 8 s stay");
    }
    // Kept to the warning field: slowed, never held.
    for second in faults.iter().filter(|f| f.at_s != 3.0) {
        assert!(
            second
                .detected
                .as_deref()
                .is_some_and(|d| d.contains("REDUCED") && !d.contains("SAFEGUARD_STOP")),
            "{second:?}"
        );
    }
    assert_eq!(r.totals.grasp.successes, r.totals.grasp.trials);
    assert!(
        r.attempts.iter().all(|a| a.failure.is_none()),
        "{}",
        table(&r)
    );
    all_accounted_for(&r);
}

#[test]
fn nothing_goes_into_a_full_bin_and_the_picks_go_on_once_it_is_emptied() {
    let r = passes("faults_bin");
    let faults = of_kind(&r, FaultKind::BinFull);
    assert_eq!(faults.len(), 2 * r.trials, "{:?}", r.faults);
    for f in &faults {
        assert!(f.met && f.detected.is_some() && f.survived(), "{f:?}");
    }
    // Every object the cell let go of went into an empty bin: none on the full one's top.
    assert_eq!(r.totals.grasp.successes, r.totals.grasp.trials);
    for o in r.objects.iter().filter(|o| o.wanted) {
        assert_eq!(o.ended, Some(ObjectState::InBin), "{o:?}");
    }
    // The cell waited as long as the bin was full from when it first looked.
    for trial in &r.events {
        let waits: Vec<f64> = trial
            .iter()
            .filter_map(|e| match e {
                CellEvent::BinEmptied { waited_s, .. } => Some(*waited_s),
                _ => None,
            })
            .collect();
        assert!(
            !waits.is_empty() && waits.iter().all(|w| *w <= 20.5),
            "{waits:?}"
        );
    }
    all_accounted_for(&r);
}
