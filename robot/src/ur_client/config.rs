//! How the cell reaches a UR controller: its ports, how long it waits, how fast it moves, and
//! which of the controller's I/O the gripper is wired to. The defaults are a stock CB3's.

use crate::safety::SafetyEnvelope;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UrConfig {
    /// The controller's address: a host name or IP.
    pub host: String,
    /// The secondary interface: URScript programs in, robot messages out.
    pub secondary_port: u16,
    pub rtde_port: u16,
    pub dashboard_port: u16,
    /// The longest a connect, a handshake reply or a dashboard reply may take, seconds.
    pub connect_timeout_s: f64,
    /// A move with no state from the controller for this long is stopped (`stopj`) and
    /// reported as a lost connection, wall seconds (a CB3 streams every 8 ms).
    pub state_silence_s: f64,
    /// After a lost connection, how many times a later call tries to connect again, and how
    /// long it waits between tries (seconds).
    pub reconnect_attempts: u32,
    pub reconnect_interval_s: f64,
    /// The controller's speed slider: every move's joint speed scale is multiplied by it.
    pub speed_scale: f64,
    /// A joint move has arrived when every joint is this close to its goal, rad.
    pub joint_tolerance_rad: f64,
    /// A linear move has arrived when the TCP is this close to its goal, metres and rad.
    pub position_tolerance_m: f64,
    pub rotation_tolerance_rad: f64,
    /// ... and every joint is slower than this, rad/s.
    pub still_rad_per_s: f64,
    /// How fast `stopj` brakes, rad/s².
    pub stop_deceleration_rad_s2: f64,
    /// How long an unlocked protective stop may take to clear, controller seconds.
    pub unlock_timeout_s: f64,
    /// Every plan is checked against it before anything is sent.
    pub envelope: SafetyEnvelope,
    pub gripper: GripperIo,
}

impl Default for UrConfig {
    fn default() -> Self {
        UrConfig {
            host: "127.0.0.1".into(),
            secondary_port: 30002,
            rtde_port: 30004,
            dashboard_port: 29999,
            connect_timeout_s: 2.0,
            state_silence_s: 0.25,
            reconnect_attempts: 5,
            reconnect_interval_s: 0.5,
            speed_scale: 1.0,
            joint_tolerance_rad: 1e-3,
            position_tolerance_m: 1e-3,
            rotation_tolerance_rad: 5e-3,
            still_rad_per_s: 0.02,
            stop_deceleration_rad_s2: 3.0,
            unlock_timeout_s: 5.0,
            envelope: SafetyEnvelope::default(),
            gripper: GripperIo::default(),
        }
    }
}

/// A gripper on the tool flange's I/O: one tool output closes it, a standard analog output
/// sets its force, and two tool inputs report back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperIo {
    /// `set_tool_digital_out(pin, True)` closes, `False` opens (tool output 0 or 1).
    pub close_tool_output: u8,
    /// `set_standard_analog_out(pin, f)` sets the force to `f` times `max_force_n`.
    pub force_analog_output: u8,
    pub max_force_n: f64,
    /// Bit of RTDE's `actual_digital_input_bits` that is on while the fingers stopped on an
    /// object (16 and 17 are the tool inputs 0 and 1).
    pub holding_input_bit: u8,
    /// Bit that is on once the fingers have stopped moving.
    pub settled_input_bit: u8,
}

impl Default for GripperIo {
    fn default() -> Self {
        GripperIo {
            close_tool_output: 0,
            force_analog_output: 0,
            max_force_n: 200.0,
            holding_input_bit: 16,
            settled_input_bit: 17,
        }
    }
}

/// A connection setting out of range: which, what it must be, what it was.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: expected {expected}, got {got}")]
pub struct SettingError {
    pub field: &'static str,
    pub expected: &'static str,
    pub got: String,
}

impl UrConfig {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), SettingError> {
        let bad = |field: &'static str, expected: &'static str, got: String| SettingError {
            field,
            expected,
            got,
        };
        let positive = [
            ("connect_timeout_s", self.connect_timeout_s),
            ("state_silence_s", self.state_silence_s),
            ("reconnect_interval_s", self.reconnect_interval_s),
            ("joint_tolerance_rad", self.joint_tolerance_rad),
            ("position_tolerance_m", self.position_tolerance_m),
            ("rotation_tolerance_rad", self.rotation_tolerance_rad),
            ("still_rad_per_s", self.still_rad_per_s),
            ("stop_deceleration_rad_s2", self.stop_deceleration_rad_s2),
            ("unlock_timeout_s", self.unlock_timeout_s),
            ("gripper.max_force_n", self.gripper.max_force_n),
        ];
        if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Err(bad(name, "a number above 0", v.to_string()));
        }
        if !(self.speed_scale > 0.0 && self.speed_scale <= 1.0) {
            return Err(bad(
                "speed_scale",
                "a fraction in (0, 1]",
                self.speed_scale.to_string(),
            ));
        }
        if self.host.trim().is_empty() {
            return Err(bad("host", "a host name or address", "nothing".into()));
        }
        let g = &self.gripper;
        if g.close_tool_output > 1 {
            return Err(bad(
                "gripper.close_tool_output",
                "tool output 0 or 1",
                g.close_tool_output.to_string(),
            ));
        }
        if g.force_analog_output > 1 {
            return Err(bad(
                "gripper.force_analog_output",
                "analog output 0 or 1",
                g.force_analog_output.to_string(),
            ));
        }
        for (name, bit) in [
            ("gripper.holding_input_bit", g.holding_input_bit),
            ("gripper.settled_input_bit", g.settled_input_bit),
        ] {
            if bit > 17 {
                return Err(bad(
                    name,
                    "an input bit 0..17 (16 and 17 are the tool's)",
                    bit.to_string(),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_validate() {
        assert_eq!(UrConfig::default().validate(), Ok(()));
    }

    #[test]
    fn a_setting_out_of_range_is_named_with_what_it_must_be() {
        let slow = UrConfig {
            connect_timeout_s: 0.0,
            ..UrConfig::default()
        };
        let err = slow.validate().expect_err("zero timeout");
        assert_eq!(err.field, "connect_timeout_s");
        assert_eq!(
            err.to_string(),
            "connect_timeout_s: expected a number above 0, got 0"
        );
        let nowhere = UrConfig {
            host: " ".into(),
            ..UrConfig::default()
        };
        assert_eq!(
            nowhere.validate().expect_err("no host").to_string(),
            "host: expected a host name or address, got nothing"
        );
    }
}
