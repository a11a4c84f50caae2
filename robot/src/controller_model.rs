//! Which UR controller a client talks to, as far as a client can tell: the software version it
//! reports everywhere, the control period and RTDE's fastest rate, the real-time packet's
//! size, and the arm behind it. A CB3 3.15 drives a UR10; an e-Series 5.11 a UR10e. Clients
//! branch on these (ur_rtde picks its RTDE rate, its output list, its dashboard checks and
//! the lines of its control script by the version), so the twin serves either.

use crate::planner::MotionModel;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerModel {
    /// A CB3 with software 3.15 and a UR10.
    #[default]
    Cb3,
    /// An e-Series with software 5.11 and a UR10e.
    ESeries,
}

impl ControllerModel {
    /// Its name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            ControllerModel::Cb3 => "cb3",
            ControllerModel::ESeries => "e-series",
        }
    }

    pub fn from_name(name: &str) -> Option<ControllerModel> {
        [ControllerModel::Cb3, ControllerModel::ESeries]
            .into_iter()
            .find(|m| m.name() == name)
    }

    /// The software version RTDE and the version message report: major, minor, bugfix, build.
    pub fn version(self) -> [u32; 4] {
        match self {
            ControllerModel::Cb3 => [3, 15, 8, 106339],
            // No particular build: the twin stands for 5.11 as clients see it.
            ControllerModel::ESeries => [5, 11, 0, 0],
        }
    }

    /// The dashboard's `PolyscopeVersion` reply.
    pub fn polyscope_version(self) -> &'static str {
        match self {
            ControllerModel::Cb3 => "URSoftware 3.15.8.106339 (Jun 23 2023)",
            ControllerModel::ESeries => "URSoftware 5.11.0.0 (twinpick)",
        }
    }

    /// The control period: what `sync()` waits for and the real-time packets' spacing, s.
    pub fn control_period_s(self) -> f64 {
        match self {
            ControllerModel::Cb3 => 0.008,
            ControllerModel::ESeries => 0.002,
        }
    }

    /// The fastest RTDE output rate it accepts, Hz.
    pub fn max_rtde_hz(self) -> f64 {
        1.0 / self.control_period_s()
    }

    /// The real-time packet's size, header included (3.14-3.15: 1,140; 5.10 on: 1,220).
    pub fn realtime_packet_bytes(self) -> usize {
        match self {
            ControllerModel::Cb3 => 1140,
            ControllerModel::ESeries => 1220,
        }
    }

    /// The arm's model as `get robot model` names it.
    pub fn robot_model(self) -> &'static str {
        match self {
            ControllerModel::Cb3 => "UR10",
            ControllerModel::ESeries => "UR10e",
        }
    }

    /// The arm's kinematics and limits.
    pub fn motion_model(self) -> MotionModel {
        match self {
            ControllerModel::Cb3 => MotionModel::UR10,
            ControllerModel::ESeries => MotionModel::UR10E,
        }
    }

    /// Whether this software has the dashboard commands of 5.x: `safetystatus` (5.4), `is in
    /// remote control` and `get serial number` (5.6 on an e-Series; the serial number from 3.12
    /// on a CB3).
    pub fn is_e_series(self) -> bool {
        self == ControllerModel::ESeries
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_back_and_the_rates_follow_the_period() {
        for m in [ControllerModel::Cb3, ControllerModel::ESeries] {
            assert_eq!(ControllerModel::from_name(m.name()), Some(m));
        }
        assert_eq!(ControllerModel::from_name("cb2"), None);
        assert_eq!(ControllerModel::Cb3.max_rtde_hz(), 125.0);
        assert_eq!(ControllerModel::ESeries.max_rtde_hz(), 500.0);
        // The version in the dashboard's reply is the one RTDE reports.
        for m in [ControllerModel::Cb3, ControllerModel::ESeries] {
            let v = m.version().map(|k| k.to_string()).join(".");
            assert!(m.polyscope_version().contains(&v), "{v}");
        }
    }
}
