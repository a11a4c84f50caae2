//! Why the cell will not make a move or a pick, each reason typed so that a caller can tell
//! them apart; their words are what the cell's events and reports carry.

use super::workspace::Blocked;
use std::fmt;

/// Why one planned move is refused.
#[derive(Debug, thiserror::Error)]
pub enum MoveRefusal {
    /// Out of reach, beyond a joint's limit or the safety envelope, or not plannable: the robot
    /// crate's own words.
    #[error(transparent)]
    Robot(#[from] twinpick_robot::Error),
    /// An arm link would pass too close to a fixture along the move.
    #[error("at t = {at_s:.2} s: {contact}")]
    Contact { at_s: f64, contact: LinkContact },
}

/// An arm link within the clearance of a fixture.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{link} would pass within {:.0} mm of fixture {fixture}", .margin_m * 1e3)]
pub struct LinkContact {
    pub link: String,
    /// The fixture's index in the cell's configuration.
    pub fixture: usize,
    pub margin_m: f64,
}

/// The moves of a pick, as a refusal names the one that failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanStage {
    PreGrasp,
    Approach,
    Descend,
    Lift,
    Clear,
    Transfer,
    Lower,
    Retreat,
    Home,
}

impl fmt::Display for PlanStage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PlanStage::PreGrasp => "pre-grasp",
            PlanStage::Approach => "approach",
            PlanStage::Descend => "descend",
            PlanStage::Lift => "lift",
            PlanStage::Clear => "clear",
            PlanStage::Transfer => "transfer",
            PlanStage::Lower => "lower into the bin",
            PlanStage::Retreat => "retreat",
            PlanStage::Home => "home",
        })
    }
}

/// A pick refused at one of its moves.
#[derive(Debug, thiserror::Error)]
#[error("{stage}: {refusal}")]
pub struct PickRefusal {
    pub stage: PlanStage,
    #[source]
    pub refusal: MoveRefusal,
}

/// The gripper's part that would touch something.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GripperPart {
    Palm,
    Finger(usize),
}

impl fmt::Display for GripperPart {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GripperPart::Palm => f.write_str("the palm"),
            GripperPart::Finger(k) => write!(f, "finger {k}"),
        }
    }
}

/// What the gripper would touch: another object in view or a fixture, by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Touched {
    Object(usize),
    Fixture(usize),
}

impl fmt::Display for Touched {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Touched::Object(i) => write!(f, "object {i}"),
            Touched::Fixture(k) => write!(f, "fixture {k}"),
        }
    }
}

/// One wrist angle the grasp tried, and what the gripper would touch there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YawBlocked {
    pub yaw_rad: f64,
    pub part: GripperPart,
    pub touched: Touched,
}

impl fmt::Display for YawBlocked {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "yaw {:.0}°: {} would touch {}",
            self.yaw_rad.to_degrees(),
            self.part,
            self.touched
        )
    }
}

/// No wrist angle lets the gripper down to the object without touching something.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("no yaw clears: {}", joined(.tried))]
pub struct NoClearYaw {
    pub tried: Vec<YawBlocked>,
}

/// Why an object in view is not picked.
#[derive(Debug, thiserror::Error)]
pub enum Unpickable {
    #[error(transparent)]
    Grasp(#[from] NoClearYaw),
    #[error(transparent)]
    Plan(#[from] PickRefusal),
    /// The transfer to the bin or the way home would pass through an object that stays.
    #[error("{stage}: {blocked}")]
    Passes { stage: PlanStage, blocked: Blocked },
}

/// Why no meeting with a moving (or still) object works, with `E` the planner's refusal.
#[derive(Debug, thiserror::Error)]
pub enum NoMeeting<E: fmt::Display + fmt::Debug> {
    #[error("it leaves the belt's region ({x:.2}, {y:.2}) before the arm can meet it")]
    LeavesRegion { x: f64, y: f64 },
    /// Every wrist angle tried at the meeting point was refused, each for its reason.
    #[error("at ({x:.2}, {y:.2}): {}", joined(.reasons))]
    Refused { x: f64, y: f64, reasons: Vec<E> },
}

fn joined<T: fmt::Display>(items: &[T]) -> String {
    items
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pick_refusal_names_its_move_then_the_reason() {
        let refusal = PickRefusal {
            stage: PlanStage::Lower,
            refusal: MoveRefusal::Contact {
                at_s: 1.234,
                contact: LinkContact {
                    link: "forearm".into(),
                    fixture: 2,
                    margin_m: 0.01,
                },
            },
        };
        assert_eq!(
            refusal.to_string(),
            "lower into the bin: at t = 1.23 s: forearm would pass within 10 mm of fixture 2"
        );
    }

    #[test]
    fn no_clear_yaw_lists_every_angle_tried() {
        let refusal = NoClearYaw {
            tried: vec![
                YawBlocked {
                    yaw_rad: 0.0,
                    part: GripperPart::Palm,
                    touched: Touched::Object(1),
                },
                YawBlocked {
                    yaw_rad: std::f64::consts::FRAC_PI_2,
                    part: GripperPart::Finger(2),
                    touched: Touched::Fixture(0),
                },
            ],
        };
        assert_eq!(
            refusal.to_string(),
            "no yaw clears: yaw 0°: the palm would touch object 1; \
             yaw 90°: finger 2 would touch fixture 0"
        );
    }

    #[test]
    fn no_meeting_names_where_and_joins_the_reasons() {
        let refused: NoMeeting<String> = NoMeeting::Refused {
            x: 0.7,
            y: -0.244,
            reasons: vec!["a".into(), "b".into()],
        };
        assert_eq!(refused.to_string(), "at (0.70, -0.24): a; b");
    }
}
