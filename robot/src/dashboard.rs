//! The dashboard server's line protocol (port 29999): the commands a cell uses to bring a UR
//! up, read its modes and unlock a protective stop, and the reply lines a CB3 gives, both
//! ways, so that the client and the twin that serves the port read them alike.

/// What the server says first on every connection.
pub const GREETING: &str = "Connected: Universal Robots Dashboard Server";

/// A UR's robot mode, as RTDE's `robot_mode` numbers it and `robotmode` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotMode {
    NoController,
    Disconnected,
    ConfirmSafety,
    Booting,
    PowerOff,
    PowerOn,
    Idle,
    Backdrive,
    Running,
}

impl RobotMode {
    const ALL: [(RobotMode, i32, &'static str); 9] = [
        (RobotMode::NoController, -1, "NO_CONTROLLER"),
        (RobotMode::Disconnected, 0, "DISCONNECTED"),
        (RobotMode::ConfirmSafety, 1, "CONFIRM_SAFETY"),
        (RobotMode::Booting, 2, "BOOTING"),
        (RobotMode::PowerOff, 3, "POWER_OFF"),
        (RobotMode::PowerOn, 4, "POWER_ON"),
        (RobotMode::Idle, 5, "IDLE"),
        (RobotMode::Backdrive, 6, "BACKDRIVE"),
        (RobotMode::Running, 7, "RUNNING"),
    ];

    pub fn code(self) -> i32 {
        Self::ALL.iter().find(|m| m.0 == self).map_or(-1, |m| m.1)
    }

    pub fn from_code(code: i32) -> Option<RobotMode> {
        Self::ALL.iter().find(|m| m.1 == code).map(|m| m.0)
    }

    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|m| m.0 == self).map_or("", |m| m.2)
    }

    pub fn from_name(name: &str) -> Option<RobotMode> {
        Self::ALL.iter().find(|m| m.2 == name).map(|m| m.0)
    }
}

/// A UR's safety mode, as RTDE's `safety_mode` numbers it and `safetymode` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafetyMode {
    Normal,
    Reduced,
    ProtectiveStop,
    Recovery,
    SafeguardStop,
    SystemEmergencyStop,
    RobotEmergencyStop,
    Violation,
    Fault,
}

impl SafetyMode {
    const ALL: [(SafetyMode, i32, &'static str); 9] = [
        (SafetyMode::Normal, 1, "NORMAL"),
        (SafetyMode::Reduced, 2, "REDUCED"),
        (SafetyMode::ProtectiveStop, 3, "PROTECTIVE_STOP"),
        (SafetyMode::Recovery, 4, "RECOVERY"),
        (SafetyMode::SafeguardStop, 5, "SAFEGUARD_STOP"),
        (SafetyMode::SystemEmergencyStop, 6, "SYSTEM_EMERGENCY_STOP"),
        (SafetyMode::RobotEmergencyStop, 7, "ROBOT_EMERGENCY_STOP"),
        (SafetyMode::Violation, 8, "VIOLATION"),
        (SafetyMode::Fault, 9, "FAULT"),
    ];

    pub fn code(self) -> i32 {
        Self::ALL.iter().find(|m| m.0 == self).map_or(11, |m| m.1)
    }

    pub fn from_code(code: i32) -> Option<SafetyMode> {
        Self::ALL.iter().find(|m| m.1 == code).map(|m| m.0)
    }

    pub fn name(self) -> &'static str {
        Self::ALL.iter().find(|m| m.0 == self).map_or("", |m| m.2)
    }

    pub fn from_name(name: &str) -> Option<SafetyMode> {
        Self::ALL.iter().find(|m| m.2 == name).map(|m| m.0)
    }
}

/// The commands a cell sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    PowerOn,
    PowerOff,
    BrakeRelease,
    RobotMode,
    SafetyMode,
    UnlockProtectiveStop,
    CloseSafetyPopup,
    Stop,
    Quit,
}

impl Command {
    const ALL: [(Command, &'static str); 9] = [
        (Command::PowerOn, "power on"),
        (Command::PowerOff, "power off"),
        (Command::BrakeRelease, "brake release"),
        (Command::RobotMode, "robotmode"),
        (Command::SafetyMode, "safetymode"),
        (Command::UnlockProtectiveStop, "unlock protective stop"),
        (Command::CloseSafetyPopup, "close safety popup"),
        (Command::Stop, "stop"),
        (Command::Quit, "quit"),
    ];

    /// The line to send, newline included.
    pub fn line(self) -> String {
        format!(
            "{}\n",
            Self::ALL.iter().find(|c| c.0 == self).map_or("", |c| c.1)
        )
    }

    /// A line as the server reads it: case and surrounding blanks do not matter; a line it
    /// does not know gives the reply a controller gives (`could not understand: '…'`).
    pub fn parse(line: &str) -> Result<Command, String> {
        let words = line.trim().to_ascii_lowercase();
        Self::ALL
            .iter()
            .find(|c| c.1 == words)
            .map(|c| c.0)
            .ok_or_else(|| format!("could not understand: '{}'", line.trim()))
    }
}

/// The server's reply line to `command` on a robot in `robot` and `safety` modes (no newline).
pub fn reply(command: Command, robot: RobotMode, safety: SafetyMode) -> String {
    match command {
        Command::PowerOn => "Powering on".into(),
        Command::PowerOff => "Powering off".into(),
        Command::BrakeRelease => "Brake releasing".into(),
        Command::RobotMode => format!("Robotmode: {}", robot.name()),
        Command::SafetyMode => format!("Safetymode: {}", safety.name()),
        Command::UnlockProtectiveStop => {
            if safety == SafetyMode::ProtectiveStop {
                "Protective stop releasing".into()
            } else {
                "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before unlocking".into()
            }
        }
        Command::CloseSafetyPopup => "closing safety popup".into(),
        Command::Stop => "Stopped".into(),
        Command::Quit => "Disconnected".into(),
    }
}

/// The mode a `robotmode` or `safetymode` reply names.
pub fn robot_mode_of(reply: &str) -> Option<RobotMode> {
    reply
        .trim()
        .strip_prefix("Robotmode: ")
        .and_then(RobotMode::from_name)
}

pub fn safety_mode_of(reply: &str) -> Option<SafetyMode> {
    reply
        .trim()
        .strip_prefix("Safetymode: ")
        .and_then(SafetyMode::from_name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_and_replies_read_back() {
        for (c, _) in Command::ALL {
            assert_eq!(Command::parse(&c.line()), Ok(c));
        }
        assert_eq!(Command::parse("  Power On \r"), Ok(Command::PowerOn));
        assert_eq!(
            Command::parse("fly away"),
            Err("could not understand: 'fly away'".into())
        );
        let mode = reply(Command::RobotMode, RobotMode::Running, SafetyMode::Normal);
        assert_eq!(mode, "Robotmode: RUNNING");
        assert_eq!(robot_mode_of(&mode), Some(RobotMode::Running));
        let safety = reply(
            Command::SafetyMode,
            RobotMode::Idle,
            SafetyMode::ProtectiveStop,
        );
        assert_eq!(safety_mode_of(&safety), Some(SafetyMode::ProtectiveStop));
        assert_eq!(
            reply(
                Command::UnlockProtectiveStop,
                RobotMode::Running,
                SafetyMode::ProtectiveStop
            ),
            "Protective stop releasing"
        );
        assert_eq!(robot_mode_of("Robotmode: FLYING"), None);
    }

    #[test]
    fn modes_carry_rtde_s_numbers() {
        assert_eq!(RobotMode::Running.code(), 7);
        assert_eq!(RobotMode::from_code(-1), Some(RobotMode::NoController));
        assert_eq!(RobotMode::from_code(8), None);
        assert_eq!(SafetyMode::ProtectiveStop.code(), 3);
        assert_eq!(SafetyMode::from_code(1), Some(SafetyMode::Normal));
    }
}
