//! What the cell drives: an arm and a gripper. The twin and the real UR10 implement the same
//! traits, so the cell never knows which one it has. Calls block until the motion ends, fails
//! or runs out of time, as a controller's `movej`/`movel` do.

pub use crate::dashboard::SafetyMode;
pub use crate::path::{PathMove, PathTarget};
use nalgebra::Isometry3;
use std::sync::{Arc, Mutex};

/// How fast a move may go, as the controller's speed slider and move arguments do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveSpeed {
    /// Fraction of every joint's velocity limit, (0, 1]; accelerations scale with its square.
    pub scale: f64,
    /// Cap on the tool speed for linear moves, m/s.
    pub max_tool_speed_mps: f64,
    /// Tool acceleration for linear moves, m/s² (URScript `movel`'s `a`).
    pub tool_acceleration_mps2: f64,
}

impl Default for MoveSpeed {
    /// 30 % of nominal speed, as in the paper's cell; tool at most 0.25 m/s, 1 m/s².
    fn default() -> Self {
        MoveSpeed {
            scale: 0.3,
            max_tool_speed_mps: 0.25,
            tool_acceleration_mps2: 1.0,
        }
    }
}

impl MoveSpeed {
    /// Refuses a speed no arm can take: a scale outside (0, 1], a tool speed or acceleration
    /// that is not a finite positive number. Every `Arm` checks with this before it moves, so
    /// that the twin and the real controller refuse the same moves with the same words.
    pub fn check(&self) -> Result<(), ArmError> {
        if !(self.scale > 0.0 && self.scale <= 1.0) {
            return Err(ArmError::LimitViolation(format!(
                "speed scale {} outside (0, 1]",
                self.scale
            )));
        }
        let positive = |v: f64| v > 0.0 && v.is_finite();
        if !(positive(self.max_tool_speed_mps) && positive(self.tool_acceleration_mps2)) {
            return Err(ArmError::LimitViolation(format!(
                "tool speed {} m/s and acceleration {} m/s²: expected both finite and above 0",
                self.max_tool_speed_mps, self.tool_acceleration_mps2
            )));
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ArmError {
    #[error("unreachable: {0}")]
    Unreachable(String),
    /// A plan or command that would leave the safety envelope: which limit, and by how much.
    #[error("limit violation: {0}")]
    LimitViolation(String),
    #[error("no completion within {timeout_secs} s")]
    Timeout { timeout_secs: f64 },
    /// The arm stopped itself (collision, force limit), as a UR's protective stop.
    #[error("protective stop: {0}")]
    ProtectiveStop(String),
    #[error("connection lost: {0}")]
    ConnectionLost(String),
    /// The controller's emergency stop is pressed: nothing moves until an operator releases it.
    #[error("emergency stop: {0}")]
    EmergencyStop(String),
    /// The robot is not in a mode that moves (powered off, brakes on, safeguard stop).
    #[error("not ready: {0}")]
    NotReady(String),
    /// The controller refused or aborted the program (a runtime error).
    #[error("rejected: {0}")]
    Rejected(String),
}

impl MoveSpeed {
    /// `moves` with every line's speed capped at `max_tool_speed_mps`.
    pub fn cap_lines(&self, moves: &[PathMove]) -> Vec<PathMove> {
        moves
            .iter()
            .map(|m| match m.target {
                PathTarget::Line { tcp, max_speed_mps } => PathMove {
                    target: PathTarget::Line {
                        tcp,
                        max_speed_mps: max_speed_mps.min(self.max_tool_speed_mps),
                    },
                    ..*m
                },
                PathTarget::Joints(_) => *m,
            })
            .collect()
    }
}

impl ArmError {
    /// A planning failure as a move reports it: no reach, or a limit it would break.
    pub fn from_planning(e: crate::Error) -> ArmError {
        match e {
            crate::Error::Unreachable(m) | crate::Error::Singular(m) => ArmError::Unreachable(m),
            other => ArmError::LimitViolation(other.to_string()),
        }
    }
}

pub trait Arm: Send {
    /// Moves in joint space to `goal` (radians).
    fn move_joints(
        &mut self,
        goal: [f64; 6],
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError>;
    /// Moves the TCP along a straight line to `base_from_tcp`.
    fn move_linear(
        &mut self,
        base_from_tcp: Isometry3<f64>,
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError>;
    /// Moves along `moves` as one path, each blended into the next within its radius (a
    /// program of `movej`/`movel` with `r`), stopping only on the last target: joint moves
    /// at `speed.scale`, lines no faster than their own speed or `speed.max_tool_speed_mps`.
    /// The whole path is planned and checked before the arm moves.
    fn move_path(
        &mut self,
        moves: &[PathMove],
        speed: MoveSpeed,
        timeout_secs: f64,
    ) -> Result<(), ArmError>;
    /// Stops as fast as the limits allow.
    fn stop(&mut self) -> Result<(), ArmError>;
    /// Clears a protective stop, as an operator does from the teach pendant or the dashboard
    /// server (`unlock protective stop`); a later move may go.
    fn unlock_protective_stop(&mut self) -> Result<(), ArmError>;
    fn joint_positions(&self) -> Result<[f64; 6], ArmError>;
    fn tcp_pose(&self) -> Result<Isometry3<f64>, ArmError>;
    /// What the controller's safety system did since the last reading: `Reduced` (someone in
    /// a safety scanner's warning field: moves run slower), `SafeguardStop` (someone in its
    /// protective field: the arm halts on its path and goes on by itself when they leave, a
    /// move under way included), a protective stop; the mode now and the most restrictive
    /// one since, so that a move the scanner held shows though the mode is normal again.
    fn safety(&mut self) -> Result<SafetyReading, ArmError>;
    /// One of the controller's digital inputs (0 to 7 standard, 8 to 15 configurable, 16 and
    /// 17 the tool's), as RTDE's `actual_digital_input_bits` gives them: a cell's sensors
    /// wired to the controller (a bin's fill level, say).
    fn digital_input(&mut self, index: u8) -> Result<bool, ArmError>;
}

/// One reading of the controller's safety mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SafetyReading {
    pub now: SafetyMode,
    /// The most restrictive mode since the last reading, now's included.
    pub worst: SafetyMode,
}

impl SafetyReading {
    /// A controller that has been and is in `mode`.
    pub fn steady(mode: SafetyMode) -> SafetyReading {
        SafetyReading {
            now: mode,
            worst: mode,
        }
    }
}

/// The most restrictive safety mode an arm's backend saw while it followed the controller
/// (every state of a move, not only its end), until a reading takes it; shared by the clones
/// of one handle.
#[derive(Debug, Clone, Default)]
pub struct SafetyLatch(Arc<Mutex<Option<SafetyMode>>>);

impl SafetyLatch {
    pub fn note(&self, mode: SafetyMode) {
        let mut seen = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if seen.is_none_or(|m| mode.restriction() > m.restriction()) {
            *seen = Some(mode);
        }
    }

    /// The reading with `now`, and the latch emptied.
    pub fn take(&self, now: SafetyMode) -> SafetyReading {
        let seen = self.0.lock().unwrap_or_else(|e| e.into_inner()).take();
        let worst = seen
            .filter(|m| m.restriction() > now.restriction())
            .unwrap_or(now);
        SafetyReading { now, worst }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GripperState {
    Open,
    /// Closed on nothing.
    Closed,
    /// Stopped on an object before closing fully.
    Holding,
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GripperError {
    #[error("no completion within {timeout_secs} s")]
    Timeout { timeout_secs: f64 },
    #[error("gripper fault: {0}")]
    Fault(String),
    #[error("connection lost: {0}")]
    ConnectionLost(String),
}

pub trait Gripper: Send {
    fn open(&mut self, timeout_secs: f64) -> Result<GripperState, GripperError>;
    /// Commands the fingers open and returns at once, as setting a controller's output does:
    /// the arm may leave while they open. `open` waits for them.
    fn start_open(&mut self) -> Result<(), GripperError>;
    /// Commands the fingers closed with at most `force_n` newtons and returns at once: the arm
    /// may finish its descent while they swing in. `close` waits for them.
    fn start_close(&mut self, force_n: f64) -> Result<(), GripperError>;
    /// Closes with at most `force_n` newtons; returns `Holding` when it stopped on an object.
    fn close(&mut self, force_n: f64, timeout_secs: f64) -> Result<GripperState, GripperError>;
    fn state(&self) -> Result<GripperState, GripperError>;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_latch_keeps_the_most_restrictive_mode_until_a_reading_takes_it() {
        let latch = SafetyLatch::default();
        for mode in [
            SafetyMode::Reduced,
            SafetyMode::SafeguardStop,
            SafetyMode::Normal,
        ] {
            latch.note(mode);
        }
        let reading = latch.take(SafetyMode::Normal);
        assert_eq!(reading.worst, SafetyMode::SafeguardStop);
        assert_eq!(reading.now, SafetyMode::Normal);
        // Taken: the next reading is of what came since, and now's mode counts.
        assert_eq!(
            latch.take(SafetyMode::Reduced),
            SafetyReading::steady(SafetyMode::Reduced)
        );
        latch.note(SafetyMode::ProtectiveStop);
        assert_eq!(
            latch.clone().take(SafetyMode::Normal).worst,
            SafetyMode::ProtectiveStop
        );
    }

    #[test]
    fn the_default_speed_is_one_every_arm_takes() {
        assert!(MoveSpeed::default().check().is_ok());
    }

    #[test]
    fn a_speed_no_arm_can_take_is_refused_naming_what_is_wrong() {
        let bad = [
            (
                MoveSpeed {
                    scale: 0.0,
                    ..MoveSpeed::default()
                },
                "speed scale 0",
            ),
            (
                MoveSpeed {
                    scale: 1.5,
                    ..MoveSpeed::default()
                },
                "speed scale 1.5",
            ),
            (
                MoveSpeed {
                    max_tool_speed_mps: f64::INFINITY,
                    ..MoveSpeed::default()
                },
                "tool speed inf m/s",
            ),
            (
                MoveSpeed {
                    tool_acceleration_mps2: -1.0,
                    ..MoveSpeed::default()
                },
                "acceleration -1 m/s²",
            ),
            (
                MoveSpeed {
                    tool_acceleration_mps2: f64::NAN,
                    ..MoveSpeed::default()
                },
                "acceleration NaN m/s²",
            ),
        ];
        for (speed, says) in bad {
            match speed.check() {
                Err(ArmError::LimitViolation(reason)) => {
                    assert!(reason.contains(says), "{reason} should say {says}")
                }
                other => panic!("{speed:?}: expected a limit violation, got {other:?}"),
            }
        }
    }
}
