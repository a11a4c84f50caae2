//! `Gripper` over the controller's I/O: a tool output closes it, a standard analog output sets
//! its force, and two tool inputs say whether the fingers have stopped and whether on an
//! object. Each command is a program of its own on the secondary interface.

use super::link::{LinkError, RobotState, UrLink};
use crate::arm::{Gripper, GripperError, GripperState};
use crate::urscript::{Instruction, OutputBank, Program};
use std::sync::Arc;

/// A controller shows a program's output within a few of its cycles; this long without it,
/// the command was lost.
const OUTPUT_SHOWN_S: f64 = 2.0;

fn lost(e: LinkError) -> GripperError {
    GripperError::ConnectionLost(e.0)
}

#[derive(Debug, Clone)]
pub struct UrGripper {
    link: Arc<UrLink>,
}

impl UrGripper {
    pub fn new(link: Arc<UrLink>) -> Self {
        UrGripper { link }
    }

    fn check_force(&self, force_n: f64) -> Result<(), GripperError> {
        let max = self.link.config.gripper.max_force_n;
        if !(force_n.is_finite() && force_n > 0.0 && force_n <= max) {
            return Err(GripperError::Fault(format!(
                "grip force {force_n} N: expected above 0 and at most the gripper's {max} N"
            )));
        }
        Ok(())
    }

    fn bit(bits: u64, bit: u8) -> bool {
        bits & (1 << bit) != 0
    }

    fn closing(&self, state: &RobotState) -> bool {
        // RTDE's output bits: standard 0–7, configurable 8–15, tool 16–17.
        Self::bit(
            state.digital_outputs,
            16 + self.link.config.gripper.close_tool_output,
        )
    }

    fn state_of(&self, state: &RobotState) -> GripperState {
        let io = &self.link.config.gripper;
        if !self.closing(state) {
            GripperState::Open
        } else if Self::bit(state.digital_inputs, io.holding_input_bit) {
            GripperState::Holding
        } else {
            GripperState::Closed
        }
    }

    /// Sets the outputs and waits until the controller shows them, and, when `settle`, until
    /// the fingers have stopped.
    fn command(
        &self,
        close: bool,
        force_n: f64,
        settle: bool,
        timeout_secs: f64,
    ) -> Result<GripperState, GripperError> {
        let io = self.link.config.gripper.clone();
        let start = self.link.state().map_err(lost)?;
        let mut body = Vec::new();
        if close {
            body.push((
                2,
                Instruction::AnalogOut {
                    pin: io.force_analog_output,
                    fraction: (force_n / io.max_force_n).clamp(0.0, 1.0),
                },
            ));
        }
        body.push((
            body.len() + 2,
            Instruction::DigitalOut {
                bank: OutputBank::Tool,
                pin: io.close_tool_output,
                on: close,
            },
        ));
        let program = Program {
            name: Some("twinpick_grip".into()),
            body,
        };
        let exceptions = self.link.exceptions_seen();
        self.link.send_script(&program.to_script()).map_err(lost)?;
        let deadline = start.timestamp_s + timeout_secs;
        loop {
            let state = self.link.next_state().map_err(lost)?;
            if let Some(e) = self.link.exception_since(exceptions) {
                return Err(GripperError::Fault(format!(
                    "the controller stopped the program: {e}"
                )));
            }
            // The inputs mean the new command only once the output shows it.
            if self.closing(&state) == close
                && (!settle || Self::bit(state.digital_inputs, io.settled_input_bit))
            {
                return Ok(self.state_of(&state));
            }
            if state.timestamp_s > deadline {
                return Err(GripperError::Timeout { timeout_secs });
            }
        }
    }
}

impl Gripper for UrGripper {
    fn open(&mut self, timeout_secs: f64) -> Result<GripperState, GripperError> {
        self.command(false, 0.0, true, timeout_secs)
    }

    /// Returns once the controller shows the output off: a program sent before it ran would
    /// replace the one that sets it.
    fn start_open(&mut self) -> Result<(), GripperError> {
        self.command(false, 0.0, false, OUTPUT_SHOWN_S).map(|_| ())
    }

    fn close(&mut self, force_n: f64, timeout_secs: f64) -> Result<GripperState, GripperError> {
        self.check_force(force_n)?;
        self.command(true, force_n, true, timeout_secs)
    }

    fn start_close(&mut self, force_n: f64) -> Result<(), GripperError> {
        self.check_force(force_n)?;
        self.command(true, force_n, false, OUTPUT_SHOWN_S)
            .map(|_| ())
    }

    fn state(&self) -> Result<GripperState, GripperError> {
        let state = self.link.state().map_err(lost)?;
        Ok(self.state_of(&state))
    }
}
