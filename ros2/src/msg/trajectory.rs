use super::{DURATION, Duration, HEADER, Header, RosMessage, TIME};
use serde::{Deserialize, Serialize};

const POINT: (&str, &str) = (
    "trajectory_msgs/JointTrajectoryPoint",
    "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\nbuiltin_interfaces/Duration time_from_start\n",
);

/// trajectory_msgs/JointTrajectoryPoint: where the joints are `time_from_start` after the
/// trajectory's start; velocities, accelerations and efforts may be empty.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    pub positions: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub effort: Vec<f64>,
    pub time_from_start: Duration,
}

/// trajectory_msgs/JointTrajectory, what a joint trajectory controller's topic takes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<JointTrajectoryPoint>,
}

impl RosMessage for JointTrajectory {
    const PACKAGE: &'static str = "trajectory_msgs";
    const NAME: &'static str = "JointTrajectory";
    const DEFINITION: &'static str =
        "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n";
    const DEPENDENCIES: &'static [(&'static str, &'static str)] = &[HEADER, TIME, POINT, DURATION];
}

impl JointTrajectory {
    /// Positions only (the controller derives the rest), each point `(t, positions)` reached
    /// `t` seconds after the start.
    pub fn through(joint_names: &[&str], points: &[(f64, &[f64])]) -> JointTrajectory {
        JointTrajectory {
            joint_names: joint_names.iter().map(|s| s.to_string()).collect(),
            points: points
                .iter()
                .map(|(t, q)| JointTrajectoryPoint {
                    positions: q.to_vec(),
                    time_from_start: Duration::from_secs(*t),
                    ..JointTrajectoryPoint::default()
                })
                .collect(),
            ..JointTrajectory::default()
        }
    }
}
