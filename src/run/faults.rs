//! Injected faults scored: each fault the world reports taking effect, matched with what the
//! cell reported after it: whether the cell met it at all, how it noticed and how soon, and
//! what brought it back and how long after the fault.

use crate::cell::{CellEvent, PickStage};
use serde::{Deserialize, Serialize};
use twinpick_sim::scene::faults::FaultKind;
use twinpick_sim::{EventKind, WorldEvent};

/// Events this close before a fault's own are taken as after it (one physics step).
const SAME_MOMENT_S: f64 = 1e-6;

/// One injected fault of a trial, as the cell met it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultOutcome {
    pub trial: usize,
    pub kind: FaultKind,
    /// When it took effect, sim seconds into the trial, and what it did.
    pub at_s: f64,
    pub note: String,
    /// Whether it touched what the cell did: a dropout no capture fell in passes unmet.
    pub met: bool,
    /// How the cell noticed, and how long after the fault.
    pub detected: Option<String>,
    pub detected_after_s: Option<f64>,
    /// What showed the cell working again, and how long after the fault.
    pub recovered: Option<String>,
    pub recovered_after_s: Option<f64>,
    /// Of the time from the fault to the recovery, what went on waiting for frames, on a close
    /// that did nothing and on picks that failed, sim seconds.
    #[serde(default)]
    pub time_lost_s: Option<f64>,
}

impl FaultOutcome {
    /// Every fault the world reported in one trial, against the cell's events of that trial.
    pub fn of_trial(trial: usize, world: &[WorldEvent], cell: &[CellEvent]) -> Vec<FaultOutcome> {
        world
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Fault {
                    fault,
                    note,
                    lasts_s,
                } => Some(outcome(
                    trial,
                    Injected {
                        kind: *fault,
                        at_s: e.time_s,
                        lasts_s: *lasts_s,
                        note,
                        held_back_s: held_back(world, e.time_s, e.time_s + lasts_s.unwrap_or(0.0)),
                    },
                    cell,
                )),
                _ => None,
            })
            .collect()
    }

    /// Met and brought back from, or never in the cell's way.
    pub fn survived(&self) -> bool {
        !self.met || self.recovered.is_some()
    }
}

/// The first of the cell's events at or after `from_s` that `pick` accepts.
fn first_after(
    cell: &[CellEvent],
    from_s: f64,
    pick: impl Fn(&CellEvent) -> bool,
) -> Option<&CellEvent> {
    cell.iter()
        .find(|e| e.time_s() >= from_s - SAME_MOMENT_S && pick(e))
}

/// A fault as the world told it.
struct Injected<'a> {
    kind: FaultKind,
    at_s: f64,
    lasts_s: Option<f64>,
    note: &'a str,
    /// Path time the safety scanner cost the arm while the fault lasted, where it slowed or
    /// held the arm at all.
    held_back_s: Option<f64>,
}

/// The path time the world's safety scanner cost the arm from the first time it slowed or
/// held it within `[from_s, to_s]` to its fields' clearing after.
fn held_back(world: &[WorldEvent], from_s: f64, to_s: f64) -> Option<f64> {
    let modes = world.iter().filter_map(|e| match &e.kind {
        EventKind::SafetyMode { mode, slowed_s, .. } => Some((e.time_s, mode.as_str(), *slowed_s)),
        _ => None,
    });
    let mut began = None;
    let mut last = 0.0;
    for (t, mode, slowed_s) in modes.filter(|(t, ..)| *t >= from_s - SAME_MOMENT_S) {
        last = slowed_s;
        match (began, mode) {
            (None, "NORMAL") => {}
            (None, _) if t <= to_s + SAME_MOMENT_S => began = Some(slowed_s),
            (None, _) => return None,
            (Some(start), "NORMAL") => return Some(slowed_s - start),
            (Some(_), _) => {}
        }
    }
    // The trial ended with someone still in the fields: what it cost until its last change.
    began.map(|start| last - start)
}

/// Between `from_s` and `to_s`, the time spent waiting (for frames, for whole depth, for an
/// empty bin, for a safeguard stop to clear), on a close the gripper ignored (the grasp to the
/// close sent again), and on picks that failed (the choice of the object to home again). A
/// stretch that began before the fault counts from the fault.
fn time_lost(cell: &[CellEvent], from_s: f64, to_s: f64) -> f64 {
    let span = |start: Option<f64>, end: f64| {
        if end < from_s {
            0.0
        } else {
            end - start.unwrap_or(from_s).max(from_s)
        }
    };
    let mut lost = 0.0;
    let mut grasp_at = None;
    let mut chosen_at = None;
    let mut failed = false;
    for e in cell.iter().filter(|e| e.time_s() <= to_s + SAME_MOMENT_S) {
        match e {
            CellEvent::CameraBack { time_s, outage_s } => {
                lost += span(Some(time_s - outage_s), *time_s);
            }
            CellEvent::DepthWhole { time_s, waited_s }
            | CellEvent::BinEmptied { time_s, waited_s }
            | CellEvent::SafetyClear {
                time_s, waited_s, ..
            } => {
                lost += span(Some(time_s - waited_s), *time_s);
            }
            CellEvent::AtGrasp { time_s, .. } => grasp_at = Some(*time_s),
            CellEvent::CloseIgnored { time_s } => lost += span(grasp_at, *time_s),
            CellEvent::Chosen { time_s, .. } => {
                chosen_at = Some(*time_s);
                failed = false;
            }
            CellEvent::Failed { .. } => failed = true,
            CellEvent::Home { time_s, .. } if failed => {
                lost += span(chosen_at, *time_s);
                failed = false;
            }
            _ => {}
        }
    }
    lost
}

fn outcome(trial: usize, fault: Injected, cell: &[CellEvent]) -> FaultOutcome {
    let Injected {
        kind,
        at_s,
        lasts_s,
        note,
        held_back_s,
    } = fault;
    let ends_s = at_s + lasts_s.unwrap_or(0.0);
    let released = |from: f64| {
        first_after(cell, from, |e| matches!(e, CellEvent::Released { .. })).map(|e| {
            (
                "the next pick released over the bin".to_string(),
                e.time_s(),
            )
        })
    };
    let (detected, recovered) = match kind {
        FaultKind::CameraDropout => {
            let lost = first_after(cell, at_s, |e| matches!(e, CellEvent::CameraLost { .. }));
            let back = lost.and_then(|l| {
                first_after(cell, l.time_s(), |e| {
                    matches!(e, CellEvent::CameraBack { .. })
                })
            });
            (
                lost.map(|e| ("a capture gave no frame".to_string(), e.time_s())),
                back.map(|e| ("frames again".to_string(), e.time_s())),
            )
        }
        FaultKind::GripperNoClose => {
            let noticed = first_after(cell, at_s, |e| {
                matches!(
                    e,
                    CellEvent::CloseIgnored { .. }
                        | CellEvent::Failed {
                            stage: PickStage::Close,
                            ..
                        }
                )
            });
            (
                noticed.map(|e| {
                    let how = match e {
                        CellEvent::CloseIgnored { .. } => {
                            "the gripper still reported open after the close"
                        }
                        _ => "the grip check after the close found it empty",
                    };
                    (how.to_string(), e.time_s())
                }),
                noticed.and_then(|e| released(e.time_s())),
            )
        }
        FaultKind::ProtectiveStop => {
            let unlocked = first_after(cell, at_s, |e| matches!(e, CellEvent::Unlocked { .. }));
            (
                unlocked.map(|e| {
                    (
                        "the arm reported a protective stop; the cell unlocked it".to_string(),
                        e.time_s(),
                    )
                }),
                unlocked.and_then(|e| released(e.time_s())),
            )
        }
        FaultKind::DepthHoles => {
            let holes = first_after(cell, at_s, |e| matches!(e, CellEvent::DepthHoles { .. }))
                .filter(|e| e.time_s() <= ends_s + SAME_MOMENT_S);
            let whole = holes.and_then(|h| {
                first_after(cell, h.time_s(), |e| {
                    matches!(e, CellEvent::DepthWhole { .. })
                })
            });
            (
                holes.map(|e| {
                    (
                        "objects' boxes in the image read no depth past the limit".to_string(),
                        e.time_s(),
                    )
                }),
                whole.map(|e| ("whole depth again".to_string(), e.time_s())),
            )
        }
        FaultKind::GraspSlip => {
            let slipped = first_after(cell, at_s, |e| {
                matches!(
                    e,
                    CellEvent::Failed {
                        stage: PickStage::Lift | PickStage::Transfer,
                        ..
                    }
                )
            });
            (
                slipped.map(|e| {
                    (
                        "the gripper reported closed on nothing mid-transfer".to_string(),
                        e.time_s(),
                    )
                }),
                slipped.and_then(|e| released(e.time_s())),
            )
        }
        FaultKind::ObjectPushed => {
            // A push the fingers still catch fails nothing; one past them fails the pick it
            // came in, which the next release over the bin recovers from.
            let next_release = released(at_s);
            let failed = first_after(cell, at_s, |e| matches!(e, CellEvent::Failed { .. }))
                .filter(|f| next_release.as_ref().is_none_or(|(_, r)| f.time_s() <= *r));
            (
                failed.map(|e| {
                    let how = match e {
                        CellEvent::Failed {
                            stage: PickStage::Close,
                            ..
                        } => "the fingers closed on nothing where the object had been",
                        _ => "the pick failed where the object had been",
                    };
                    (how.to_string(), e.time_s())
                }),
                failed.map_or(next_release.clone(), |f| released(f.time_s())),
            )
        }
        FaultKind::BinFull => {
            let full = first_after(cell, at_s, |e| matches!(e, CellEvent::BinFull { .. }))
                .filter(|e| e.time_s() <= ends_s + SAME_MOMENT_S);
            let emptied = full.and_then(|f| {
                first_after(cell, f.time_s(), |e| {
                    matches!(e, CellEvent::BinEmptied { .. })
                })
            });
            (
                full.map(|e| {
                    let input = match e {
                        CellEvent::BinFull { input, .. } => *input,
                        _ => 0,
                    };
                    (
                        format!("the bin's fill-level sensor said full (digital input {input})"),
                        e.time_s(),
                    )
                }),
                emptied.and_then(|e| released(e.time_s())),
            )
        }
        FaultKind::PersonEnters => {
            let seen = first_after(cell, at_s, |e| matches!(e, CellEvent::Safeguarded { .. }));
            let clear = seen.and_then(|s| {
                first_after(cell, s.time_s(), |e| {
                    matches!(e, CellEvent::SafetyClear { .. })
                })
            });
            // Every mode the cell was told of until the fields cleared, in turn.
            let until = clear.map_or(f64::INFINITY, |c| c.time_s());
            let modes: Vec<&str> = cell
                .iter()
                .filter(|e| seen.is_some_and(|s| e.time_s() >= s.time_s()) && e.time_s() <= until)
                .filter_map(|e| match e {
                    CellEvent::Safeguarded { mode, .. } => Some(mode.as_str()),
                    _ => None,
                })
                .collect();
            (
                seen.map(|e| {
                    (
                        format!(
                            "the controller reported {}: someone in the scanner's fields",
                            modes.join(", then ")
                        ),
                        e.time_s(),
                    )
                }),
                clear.map(|e| {
                    (
                        "the scanner's fields clear: moves at full speed again".to_string(),
                        e.time_s(),
                    )
                }),
            )
        }
        FaultKind::BeltSpeed => {
            let changed = first_after(cell, at_s, |e| matches!(e, CellEvent::BeltChanged { .. }));
            (
                changed.map(|e| {
                    (
                        "every object in view moved at the new speed".to_string(),
                        e.time_s(),
                    )
                }),
                released(changed.map_or(at_s, CellEvent::time_s)),
            )
        }
    };
    let met = match kind {
        FaultKind::CameraDropout => detected.is_some(),
        // Met where the cell looked while the holes lasted, whether or not it saw them.
        FaultKind::DepthHoles => cell.iter().any(|e| {
            matches!(e, CellEvent::Perceived { .. })
                && (at_s - SAME_MOMENT_S..=ends_s).contains(&e.time_s())
        }),
        FaultKind::GripperNoClose
        | FaultKind::BeltSpeed
        | FaultKind::ProtectiveStop
        | FaultKind::GraspSlip
        | FaultKind::ObjectPushed => true,
        // Met where the cell looked at the sensor while the bin was full.
        FaultKind::BinFull => detected.is_some(),
        // Met where the scanner slowed or held the arm while the person was in the cell.
        FaultKind::PersonEnters => held_back_s.is_some(),
    };
    // Of a person, also the path time the arm ran short of while the scanner held it back.
    let time_lost_s = recovered
        .as_ref()
        .map(|(_, t)| time_lost(cell, at_s, *t) + held_back_s.unwrap_or(0.0));
    let (detected, detected_at) = detected.unzip();
    let (recovered, recovered_at) = recovered.unzip();
    FaultOutcome {
        trial,
        kind,
        at_s,
        note: note.to_string(),
        met,
        detected,
        detected_after_s: detected_at.map(|t| t - at_s),
        recovered,
        recovered_after_s: recovered_at.map(|t| t - at_s),
        time_lost_s,
    }
}

/// The faults of a run, counted.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FaultTotals {
    pub injected: usize,
    pub met: usize,
    pub detected: usize,
    pub recovered: usize,
    /// Mean time from a met fault to the cell's recovery, seconds.
    pub mean_recovery_s: Option<f64>,
    /// The time lost to the faults met, seconds in all.
    #[serde(default)]
    pub time_lost_s: f64,
}

impl FaultTotals {
    pub fn of(faults: &[FaultOutcome]) -> Self {
        let met: Vec<&FaultOutcome> = faults.iter().filter(|f| f.met).collect();
        let recovery: Vec<f64> = met.iter().filter_map(|f| f.recovered_after_s).collect();
        FaultTotals {
            injected: faults.len(),
            met: met.len(),
            detected: met.iter().filter(|f| f.detected.is_some()).count(),
            recovered: recovery.len(),
            mean_recovery_s: (!recovery.is_empty())
                .then(|| recovery.iter().sum::<f64>() / recovery.len() as f64),
            time_lost_s: met.iter().filter_map(|f| f.time_lost_s).sum(),
        }
    }

    /// Recovered over met; 1 when none was met.
    pub fn recovered_share(&self) -> f64 {
        if self.met == 0 {
            1.0
        } else {
            self.recovered as f64 / self.met as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(kind: FaultKind, time_s: f64) -> WorldEvent {
        WorldEvent {
            time_s,
            object: None,
            kind: EventKind::Fault {
                fault: kind,
                note: String::new(),
                lasts_s: None,
            },
        }
    }

    #[test]
    fn a_dropout_is_met_only_where_a_capture_fell_in_it() {
        let cell = [
            CellEvent::Idle { time_s: 1.0 },
            CellEvent::CameraLost {
                time_s: 12.5,
                reason: "stalled".into(),
            },
            CellEvent::CameraBack {
                time_s: 16.0,
                outage_s: 3.5,
            },
        ];
        let world = [
            fault(FaultKind::CameraDropout, 12.0),
            fault(FaultKind::CameraDropout, 20.0),
        ];
        let faults = FaultOutcome::of_trial(0, &world, &cell);
        assert!(faults[0].met && faults[0].survived());
        assert_eq!(faults[0].detected_after_s, Some(0.5));
        assert_eq!(faults[0].recovered_after_s, Some(4.0));
        assert_eq!(faults[0].time_lost_s, Some(3.5));
        assert!(!faults[1].met && faults[1].survived() && faults[1].detected.is_none());
        let totals = FaultTotals::of(&faults);
        assert_eq!((totals.injected, totals.met, totals.recovered), (2, 1, 1));
        assert_eq!(totals.recovered_share(), 1.0);
    }

    #[test]
    fn a_close_sent_again_is_how_a_lost_one_is_noticed() {
        let world = [fault(FaultKind::GripperNoClose, 8.0)];
        let cell = [
            CellEvent::AtGrasp {
                time_s: 7.9,
                riding: false,
            },
            CellEvent::CloseIgnored { time_s: 8.5 },
            CellEvent::Released { time_s: 15.0 },
        ];
        let f = &FaultOutcome::of_trial(0, &world, &cell)[0];
        assert_eq!(f.detected_after_s, Some(0.5));
        assert!(
            f.detected
                .as_deref()
                .is_some_and(|d| d.contains("still reported open"))
        );
        assert_eq!(f.recovered_after_s, Some(7.0));
        // From the fault on: the close it lost came just after the grasp pose was reached.
        assert!((f.time_lost_s.expect("lost") - 0.5).abs() < 1e-9);
    }

    #[test]
    fn a_lost_close_is_recovered_by_a_later_release_only() {
        let failed = CellEvent::Failed {
            time_s: 9.0,
            stage: PickStage::Close,
            reason: "empty grip".into(),
        };
        let world = [fault(FaultKind::GripperNoClose, 8.0)];
        let unrecovered = FaultOutcome::of_trial(0, &world, std::slice::from_ref(&failed));
        assert!(unrecovered[0].met && !unrecovered[0].survived());
        assert_eq!(unrecovered[0].detected_after_s, Some(1.0));
        let cell = [
            CellEvent::Released { time_s: 7.0 },
            failed,
            CellEvent::Home {
                time_s: 14.0,
                cycle_s: 8.0,
            },
            CellEvent::Released { time_s: 30.0 },
        ];
        let recovered = FaultOutcome::of_trial(0, &world, &cell);
        assert_eq!(recovered[0].recovered_after_s, Some(22.0));
        // The failed pick's time from the fault to home again.
        assert_eq!(recovered[0].time_lost_s, Some(6.0));
        assert_eq!(FaultTotals::of(&unrecovered).recovered_share(), 0.0);
    }

    fn lasting(kind: FaultKind, time_s: f64, lasts_s: f64) -> WorldEvent {
        let mut e = fault(kind, time_s);
        if let EventKind::Fault { lasts_s: l, .. } = &mut e.kind {
            *l = Some(lasts_s);
        }
        e
    }

    fn perceived(time_s: f64) -> CellEvent {
        CellEvent::Perceived {
            time_s,
            objects: Vec::new(),
            segmentation_ms: 0.0,
            classification_ms: 0.0,
        }
    }

    #[test]
    fn holes_are_seen_while_they_last_and_recovered_when_the_depth_is_whole() {
        let world = [
            lasting(FaultKind::DepthHoles, 0.0, 5.0),
            lasting(FaultKind::DepthHoles, 20.0, 6.0),
        ];
        let cell = [
            perceived(1.0),
            CellEvent::DepthHoles {
                time_s: 1.0,
                objects: 2,
                worst_missing: 0.8,
            },
            perceived(5.5),
            CellEvent::DepthWhole {
                time_s: 5.5,
                waited_s: 4.5,
            },
            // The second spell begins while the cell carries an object, and a look falls in
            // it only after it is over: unmet, and the holes the cell sees later are not its.
            perceived(27.0),
            CellEvent::DepthHoles {
                time_s: 27.0,
                objects: 1,
                worst_missing: 0.5,
            },
        ];
        let faults = FaultOutcome::of_trial(0, &world, &cell);
        assert!(faults[0].met && faults[0].survived(), "{:?}", faults[0]);
        assert_eq!(faults[0].detected_after_s, Some(1.0));
        assert_eq!(faults[0].recovered_after_s, Some(5.5));
        assert_eq!(faults[0].time_lost_s, Some(4.5));
        assert!(
            !faults[1].met && faults[1].detected.is_none(),
            "{:?}",
            faults[1]
        );
    }

    #[test]
    fn a_slip_is_a_transfer_that_failed_and_a_later_release_recovers_it() {
        let world = [fault(FaultKind::GraspSlip, 10.0)];
        let slipped = CellEvent::Failed {
            time_s: 13.0,
            stage: PickStage::Transfer,
            reason: "slip".into(),
        };
        let cell = [
            CellEvent::Released { time_s: 8.0 },
            slipped.clone(),
            CellEvent::Released { time_s: 30.0 },
        ];
        let f = &FaultOutcome::of_trial(0, &world, &cell)[0];
        assert_eq!(f.detected_after_s, Some(3.0));
        assert_eq!(f.recovered_after_s, Some(20.0));
        // A failed close is not a slip: the fault goes undetected.
        let closed_on_nothing = CellEvent::Failed {
            time_s: 13.0,
            stage: PickStage::Close,
            reason: "empty grip".into(),
        };
        let f = &FaultOutcome::of_trial(0, &world, &[closed_on_nothing])[0];
        assert!(f.detected.is_none() && !f.survived(), "{f:?}");
    }

    #[test]
    fn a_push_is_seen_in_the_pick_that_failed_before_the_next_release() {
        let world = [fault(FaultKind::ObjectPushed, 10.0)];
        let cell = [
            CellEvent::Failed {
                time_s: 12.0,
                stage: PickStage::Close,
                reason: "empty grip".into(),
            },
            CellEvent::Released { time_s: 25.0 },
        ];
        let f = &FaultOutcome::of_trial(0, &world, &cell)[0];
        assert_eq!(f.detected_after_s, Some(2.0));
        assert!(
            f.detected
                .as_deref()
                .is_some_and(|d| d.contains("closed on nothing"))
        );
        assert_eq!(f.recovered_after_s, Some(15.0));
        // A failure after the next release is another pick's: the push was caught anyway.
        let cell = [
            CellEvent::Released { time_s: 18.0 },
            CellEvent::Failed {
                time_s: 40.0,
                stage: PickStage::Close,
                reason: "empty grip".into(),
            },
        ];
        let f = &FaultOutcome::of_trial(0, &world, &cell)[0];
        assert!(f.detected.is_none() && f.survived(), "{f:?}");
        assert_eq!(f.recovered_after_s, Some(8.0));
    }

    fn safety(time_s: f64, mode: &str, slowed_s: f64) -> WorldEvent {
        WorldEvent {
            time_s,
            object: None,
            kind: EventKind::SafetyMode {
                mode: mode.into(),
                separation_m: None,
                slowed_s,
            },
        }
    }

    #[test]
    fn a_person_costs_the_path_time_the_scanner_held_back_and_the_waits_for_it() {
        let world = [
            lasting(FaultKind::PersonEnters, 10.0, 12.0),
            safety(11.4, "REDUCED", 2.0),
            safety(12.0, "SAFEGUARD_STOP", 2.3),
            safety(20.7, "REDUCED", 9.0),
            safety(21.3, "NORMAL", 9.4),
            // A later person who keeps out of both fields is not met.
            lasting(FaultKind::PersonEnters, 40.0, 6.0),
        ];
        let cell = [
            CellEvent::Safeguarded {
                time_s: 21.0,
                mode: "SAFEGUARD_STOP".into(),
            },
            CellEvent::SafetyClear {
                time_s: 22.0,
                after_s: 1.0,
                waited_s: 0.5,
            },
        ];
        let faults = FaultOutcome::of_trial(0, &world, &cell);
        let f = &faults[0];
        assert!(f.met && f.survived(), "{f:?}");
        assert_eq!(f.detected_after_s, Some(11.0));
        assert!(
            f.detected
                .as_deref()
                .is_some_and(|d| d.contains("SAFEGUARD_STOP"))
        );
        assert_eq!(f.recovered_after_s, Some(12.0));
        assert!((f.time_lost_s.expect("lost") - 7.9).abs() < 1e-9, "{f:?}");
        assert!(!faults[1].met && faults[1].survived(), "{:?}", faults[1]);
    }

    #[test]
    fn a_full_bin_is_seen_on_its_sensor_and_recovered_by_the_release_after_it_is_emptied() {
        let world = [
            lasting(FaultKind::BinFull, 10.0, 15.0),
            lasting(FaultKind::BinFull, 60.0, 5.0),
        ];
        let cell = [
            CellEvent::BinFull {
                time_s: 13.0,
                input: 0,
            },
            CellEvent::BinEmptied {
                time_s: 25.0,
                waited_s: 12.0,
            },
            CellEvent::Released { time_s: 27.0 },
            // The second bin was full and emptied while the cell was in a pick that never
            // came over the bin: it went unmet.
            CellEvent::Released { time_s: 70.0 },
        ];
        let faults = FaultOutcome::of_trial(0, &world, &cell);
        let f = &faults[0];
        assert!(f.met && f.survived(), "{f:?}");
        assert_eq!(f.detected_after_s, Some(3.0));
        assert_eq!(f.recovered_after_s, Some(17.0));
        assert_eq!(f.time_lost_s, Some(12.0));
        assert!(!faults[1].met && faults[1].survived(), "{:?}", faults[1]);
    }
}
