//! The dashboard server's line protocol (port 29999): the commands a cell uses to bring a UR
//! up, read its modes and unlock a protective stop, and the reply lines a CB3 gives, both
//! ways, so that the client and the twin that serves the port read them alike.

/// What the server says first on every connection.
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

impl SafetyMode {
    /// How much it holds the arm back: normal, reduced, then the stops, then the faults.
    pub fn restriction(self) -> u8 {
        match self {
            SafetyMode::Normal => 0,
            SafetyMode::Reduced => 1,
            SafetyMode::SafeguardStop => 2,
            SafetyMode::Recovery => 3,
            SafetyMode::ProtectiveStop => 4,
            SafetyMode::Violation | SafetyMode::Fault => 5,
            SafetyMode::SystemEmergencyStop | SafetyMode::RobotEmergencyStop => 6,
        }
    }
}

/// The commands a cell or a client library sends.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    PowerOn,
    PowerOff,
    BrakeRelease,
    RobotMode,
    SafetyMode,
    UnlockProtectiveStop,
    CloseSafetyPopup,
    Stop,
    Play,
    Pause,
    /// `load <program>`: the path as given, case kept.
    Load(String),
    ProgramState,
    Running,
    GetLoadedProgram,
    IsInRemoteControl,
    GetSerialNumber,
    GetRobotModel,
    SafetyStatus,
    PolyscopeVersion,
    Quit,
}

/// The commands that are one fixed line, with that line (lower case: the server reads any).
const FIXED: [(Command, &str); 19] = [
    (Command::PowerOn, "power on"),
    (Command::PowerOff, "power off"),
    (Command::BrakeRelease, "brake release"),
    (Command::RobotMode, "robotmode"),
    (Command::SafetyMode, "safetymode"),
    (Command::UnlockProtectiveStop, "unlock protective stop"),
    (Command::CloseSafetyPopup, "close safety popup"),
    (Command::Stop, "stop"),
    (Command::Play, "play"),
    (Command::Pause, "pause"),
    (Command::ProgramState, "programstate"),
    (Command::Running, "running"),
    (Command::GetLoadedProgram, "get loaded program"),
    (Command::IsInRemoteControl, "is in remote control"),
    (Command::GetSerialNumber, "get serial number"),
    (Command::GetRobotModel, "get robot model"),
    (Command::SafetyStatus, "safetystatus"),
    (Command::PolyscopeVersion, "polyscopeversion"),
    (Command::Quit, "quit"),
];

impl Command {
    /// The line to send, newline included.
    pub fn line(&self) -> String {
        match self {
            Command::Load(path) => format!("load {path}\n"),
            fixed => format!(
                "{}\n",
                FIXED.iter().find(|c| &c.0 == fixed).map_or("", |c| c.1)
            ),
        }
    }

    /// A line as the server reads it: case and surrounding blanks do not matter (but a
    /// program's path keeps its case); a line it does not know gives the reply a controller
    /// gives (`could not understand: '…'`).
    pub fn parse(line: &str) -> Result<Command, NotUnderstood> {
        let trimmed = line.trim();
        let words = trimmed.to_ascii_lowercase();
        if let Some(fixed) = FIXED.iter().find(|c| c.1 == words) {
            return Ok(fixed.0.clone());
        }
        match trimmed.split_once(char::is_whitespace) {
            Some((verb, path)) if verb.eq_ignore_ascii_case("load") && !path.trim().is_empty() => {
                Ok(Command::Load(path.trim().to_string()))
            }
            _ => Err(NotUnderstood(trimmed.to_string())),
        }
    }
}

/// A dashboard line no command matches; its words are the reply a controller gives.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("could not understand: '{0}'")]
pub struct NotUnderstood(pub String);

/// Where the loaded program is, as `programState` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgramState {
    Stopped,
    Playing,
    Paused,
}

impl ProgramState {
    pub fn name(self) -> &'static str {
        match self {
            ProgramState::Stopped => "STOPPED",
            ProgramState::Playing => "PLAYING",
            ProgramState::Paused => "PAUSED",
        }
    }
}

/// What the server's replies are made of: the controller as of the command.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServerState {
    pub robot: RobotMode,
    pub safety: SafetyMode,
    pub program: ProgramState,
    /// The loaded program's path, as `load` was given it.
    pub loaded: Option<String>,
    pub serial_number: String,
    pub robot_model: String,
    /// The `PolyscopeVersion` reply.
    pub polyscope_version: String,
    /// Safety status, as `safetystatus` names it; `None` on software without the command
    /// (before 5.4), which then does not understand it.
    pub safety_status: Option<String>,
}

/// Why a command that acts did not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// `play`, `pause` or `stop` with nothing for it to act on, or a robot that cannot.
    CannotExecute,
    /// `load` of a program that is not there.
    NotFound,
    /// `load` of a file that is not a program the controller can read.
    Unreadable,
}

/// The server's reply line to `command` (no newline): `state` is the controller as of the
/// command, `refused` why it did not act (`None`: it did).
pub fn reply(command: &Command, state: &ServerState, refused: Option<Refusal>) -> String {
    let failed = |verb: &str| format!("Failed to execute: {verb}");
    match command {
        Command::PowerOn => "Powering on".into(),
        Command::PowerOff => "Powering off".into(),
        Command::BrakeRelease => "Brake releasing".into(),
        Command::RobotMode => format!("Robotmode: {}", state.robot.name()),
        Command::SafetyMode => format!("Safetymode: {}", state.safety.name()),
        Command::UnlockProtectiveStop => {
            if state.safety == SafetyMode::ProtectiveStop {
                "Protective stop releasing".into()
            } else {
                "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before unlocking".into()
            }
        }
        Command::CloseSafetyPopup => "closing safety popup".into(),
        Command::Stop if refused.is_some() => failed("stop"),
        Command::Stop => "Stopped".into(),
        Command::Play if refused.is_some() => failed("play"),
        Command::Play => "Starting program".into(),
        Command::Pause if refused.is_some() => failed("pause"),
        Command::Pause => "Pausing program".into(),
        Command::Load(path) => match refused {
            None => format!("Loading program: {path}"),
            Some(Refusal::NotFound) => format!("File not found: {path}"),
            Some(_) => format!("Error while loading program: {path}"),
        },
        Command::ProgramState => format!(
            "{} {}",
            state.program.name(),
            state.loaded.as_deref().map_or("<unnamed>", program_name)
        ),
        Command::Running => format!(
            "Program running: {}",
            state.program == ProgramState::Playing
        ),
        Command::GetLoadedProgram => match &state.loaded {
            Some(path) => format!("Loaded program: {path}"),
            None => "No program loaded".into(),
        },
        // The twin takes commands from the network at all times, as a robot in remote control.
        Command::IsInRemoteControl => "true".into(),
        Command::GetSerialNumber => state.serial_number.clone(),
        Command::GetRobotModel => state.robot_model.clone(),
        Command::PolyscopeVersion => state.polyscope_version.clone(),
        Command::SafetyStatus => match &state.safety_status {
            Some(status) => format!("Safetystatus: {status}"),
            None => NotUnderstood("safetystatus".into()).to_string(),
        },
        Command::Quit => "Disconnected".into(),
    }
}

/// A program's file name, without its folders: what `programState` shows.
pub fn program_name(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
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

    fn state(robot: RobotMode, safety: SafetyMode) -> ServerState {
        ServerState {
            robot,
            safety,
            program: ProgramState::Stopped,
            loaded: None,
            serial_number: "2018300001".into(),
            robot_model: "UR10".into(),
            polyscope_version: "URSoftware 3.15.8.106339 (Jun 23 2023)".into(),
            safety_status: None,
        }
    }

    #[test]
    fn commands_and_replies_read_back() {
        for (c, _) in FIXED {
            assert_eq!(Command::parse(&c.line()), Ok(c));
        }
        let load = Command::Load("/programs/Pick Cans.urp".into());
        assert_eq!(Command::parse(&load.line()), Ok(load));
        assert_eq!(Command::parse("  Power On \r"), Ok(Command::PowerOn));
        assert_eq!(
            Command::parse("PolyscopeVersion"),
            Ok(Command::PolyscopeVersion)
        );
        let refused = Command::parse("fly away").expect_err("no such command");
        assert_eq!(refused.to_string(), "could not understand: 'fly away'");
        assert!(Command::parse("load ").is_err());
        let s = state(RobotMode::Running, SafetyMode::Normal);
        let mode = reply(&Command::RobotMode, &s, None);
        assert_eq!(mode, "Robotmode: RUNNING");
        assert_eq!(robot_mode_of(&mode), Some(RobotMode::Running));
        let stopped = state(RobotMode::Idle, SafetyMode::ProtectiveStop);
        let safety = reply(&Command::SafetyMode, &stopped, None);
        assert_eq!(safety_mode_of(&safety), Some(SafetyMode::ProtectiveStop));
        assert_eq!(
            reply(&Command::UnlockProtectiveStop, &stopped, None),
            "Protective stop releasing"
        );
        assert_eq!(robot_mode_of("Robotmode: FLYING"), None);
    }

    #[test]
    fn program_commands_say_what_became_of_them() {
        let mut s = state(RobotMode::Running, SafetyMode::Normal);
        let load = Command::Load("/programs/pick.urp".into());
        assert_eq!(
            reply(&load, &s, Some(Refusal::NotFound)),
            "File not found: /programs/pick.urp"
        );
        assert_eq!(reply(&Command::ProgramState, &s, None), "STOPPED <unnamed>");
        assert_eq!(
            reply(&Command::GetLoadedProgram, &s, None),
            "No program loaded"
        );
        assert_eq!(
            reply(&Command::Play, &s, Some(Refusal::CannotExecute)),
            "Failed to execute: play"
        );
        assert_eq!(
            reply(&load, &s, None),
            "Loading program: /programs/pick.urp"
        );
        s.loaded = Some("/programs/pick.urp".into());
        s.program = ProgramState::Playing;
        assert_eq!(reply(&Command::ProgramState, &s, None), "PLAYING pick.urp");
        assert_eq!(reply(&Command::Running, &s, None), "Program running: true");
        assert_eq!(
            reply(&Command::GetLoadedProgram, &s, None),
            "Loaded program: /programs/pick.urp"
        );
        s.program = ProgramState::Paused;
        assert_eq!(reply(&Command::Running, &s, None), "Program running: false");
        assert_eq!(reply(&Command::GetSerialNumber, &s, None), "2018300001");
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
