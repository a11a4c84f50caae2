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
                EventKind::Fault { fault, note } => {
                    Some(outcome(trial, *fault, e.time_s, note, cell))
                }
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

/// Between `from_s` and `to_s`, the time spent waiting for frames (a loss to frames again),
/// on a close the gripper ignored (the grasp to the close sent again), and on picks that failed
/// (the choice of the object to home again). A stretch that began before the fault counts
/// from the fault.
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
            CellEvent::AtGrasp { time_s } => grasp_at = Some(*time_s),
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

fn outcome(
    trial: usize,
    kind: FaultKind,
    at_s: f64,
    note: &str,
    cell: &[CellEvent],
) -> FaultOutcome {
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
        FaultKind::GripperNoClose | FaultKind::BeltSpeed | FaultKind::ProtectiveStop => true,
    };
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
        time_lost_s: recovered_at.map(|t| time_lost(cell, at_s, t)),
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
            CellEvent::AtGrasp { time_s: 7.9 },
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
}
