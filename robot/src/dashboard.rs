//! The dashboard server's line protocol (port 29999): the commands a cell uses to bring a UR
//! up, read its modes and unlock a protective stop, and the reply lines a CB3 gives, both
//! ways, so that the client and the twin that serves the port read them alike.

/// What the server says first on every connection.
/// What the twin answers `PolyscopeVersion` with: the CB3 release it reports over RTDE too.
pub const POLYSCOPE_VERSION: &str = "URSoftware 3.15.8.106339 (Jun 23 2023)";

pub const GREETING: &str = "Connected: Universal Robots Dashboard Server";

/// An enumeration with RTDE's number and the dashboard's name for each value, and the
/// lookups both ways; the two mode types differ only in their tables.
macro_rules! modes {
    ($(#[$doc:meta])* $name:ident, unknown = $unknown:expr, { $($variant:ident = $code:expr, $text:expr;)* }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $name {
            $($variant,)*
        }

        impl $name {
            const ALL: &[($name, i32, &'static str)] = &[$(($name::$variant, $code, $text),)*];

            /// RTDE's number for it.
            pub fn code(self) -> i32 {
                Self::ALL.iter().find(|m| m.0 == self).map_or($unknown, |m| m.1)
            }

            pub fn from_code(code: i32) -> Option<$name> {
                Self::ALL.iter().find(|m| m.1 == code).map(|m| m.0)
            }

            /// The dashboard's name for it.
            pub fn name(self) -> &'static str {
                Self::ALL.iter().find(|m| m.0 == self).map_or("", |m| m.2)
            }

            pub fn from_name(name: &str) -> Option<$name> {
                Self::ALL.iter().find(|m| m.2 == name).map(|m| m.0)
            }
        }
    };
}

modes!(
    /// A UR's robot mode, as RTDE's `robot_mode` numbers it and `robotmode` names it.
    RobotMode, unknown = -1, {
        NoController = -1, "NO_CONTROLLER";
        Disconnected = 0, "DISCONNECTED";
        ConfirmSafety = 1, "CONFIRM_SAFETY";
        Booting = 2, "BOOTING";
        PowerOff = 3, "POWER_OFF";
        PowerOn = 4, "POWER_ON";
        Idle = 5, "IDLE";
        Backdrive = 6, "BACKDRIVE";
        Running = 7, "RUNNING";
    }
);

modes!(
    /// A UR's safety mode, as RTDE's `safety_mode` numbers it and `safetymode` names it.
    SafetyMode, unknown = 11, {
        Normal = 1, "NORMAL";
        Reduced = 2, "REDUCED";
        ProtectiveStop = 3, "PROTECTIVE_STOP";
        Recovery = 4, "RECOVERY";
        SafeguardStop = 5, "SAFEGUARD_STOP";
        SystemEmergencyStop = 6, "SYSTEM_EMERGENCY_STOP";
        RobotEmergencyStop = 7, "ROBOT_EMERGENCY_STOP";
        Violation = 8, "VIOLATION";
        Fault = 9, "FAULT";
    }
);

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
    PolyscopeVersion,
    Quit,
}

impl Command {
    const ALL: [(Command, &'static str); 10] = [
        (Command::PowerOn, "power on"),
        (Command::PowerOff, "power off"),
        (Command::BrakeRelease, "brake release"),
        (Command::RobotMode, "robotmode"),
        (Command::SafetyMode, "safetymode"),
        (Command::UnlockProtectiveStop, "unlock protective stop"),
        (Command::CloseSafetyPopup, "close safety popup"),
        (Command::Stop, "stop"),
        (Command::PolyscopeVersion, "polyscopeversion"),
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
    pub fn parse(line: &str) -> Result<Command, NotUnderstood> {
        let words = line.trim().to_ascii_lowercase();
        Self::ALL
            .iter()
            .find(|c| c.1 == words)
            .map(|c| c.0)
            .ok_or_else(|| NotUnderstood(line.trim().to_string()))
    }
}

/// A dashboard line no command matches; its words are the reply a controller gives.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("could not understand: '{0}'")]
pub struct NotUnderstood(pub String);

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
        Command::PolyscopeVersion => POLYSCOPE_VERSION.into(),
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
        let refused = Command::parse("fly away").expect_err("no such command");
        assert_eq!(refused.to_string(), "could not understand: 'fly away'");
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
