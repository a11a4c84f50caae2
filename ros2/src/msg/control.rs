//! control_msgs/action/FollowJointTrajectory as Jazzy defines it (control_msgs 5): the goal,
//! result and feedback, and the types they use. Field order is the CDR layout, so it follows
//! the `.action` file exactly, the multi-DOF parts and component tolerances included.

use super::{Duration, Header, JointTrajectory, JointTrajectoryPoint, Transform, Vector3};
use serde::{Deserialize, Serialize};

/// control_msgs/JointTolerance: 0 leaves a bound to the controller's default, -1 removes it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTolerance {
    pub name: String,
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
}

/// control_msgs/JointComponentTolerance, for multi-DOF joints.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointComponentTolerance {
    pub joint_name: String,
    pub component: u16,
    pub position: f64,
    pub velocity: f64,
    pub acceleration: f64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDofJointTrajectoryPoint {
    pub transforms: Vec<Transform>,
    pub velocities: Vec<Twist>,
    pub accelerations: Vec<Twist>,
    pub time_from_start: Duration,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDofJointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<MultiDofJointTrajectoryPoint>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryGoal {
    pub trajectory: JointTrajectory,
    pub multi_dof_trajectory: MultiDofJointTrajectory,
    pub path_tolerance: Vec<JointTolerance>,
    pub component_path_tolerance: Vec<JointComponentTolerance>,
    pub goal_tolerance: Vec<JointTolerance>,
    pub component_goal_tolerance: Vec<JointComponentTolerance>,
    pub goal_time_tolerance: Duration,
}

/// The result: `error_code` is one of the constants below.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryResult {
    pub error_code: i32,
    pub error_string: String,
}

impl FollowJointTrajectoryResult {
    pub const SUCCESSFUL: i32 = 0;
    pub const INVALID_GOAL: i32 = -1;
    pub const INVALID_JOINTS: i32 = -2;
    pub const OLD_HEADER_TIMESTAMP: i32 = -3;
    pub const PATH_TOLERANCE_VIOLATED: i32 = -4;
    pub const GOAL_TOLERANCE_VIOLATED: i32 = -5;
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FollowJointTrajectoryFeedback {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub desired: JointTrajectoryPoint,
    pub actual: JointTrajectoryPoint,
    pub error: JointTrajectoryPoint,
    pub multi_dof_joint_names: Vec<String>,
    pub multi_dof_desired: MultiDofJointTrajectoryPoint,
    pub multi_dof_actual: MultiDofJointTrajectoryPoint,
    pub multi_dof_error: MultiDofJointTrajectoryPoint,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Time, from_cdr, to_cdr};

    #[test]
    fn an_empty_goal_is_the_layout_ros_2_gives_it() {
        // JointTrajectory: header (stamp 8, frame_id "" as length 1 and its zero), then empty
        // sequences, each a 4-byte length aligned to 4.
        let bytes = to_cdr(&FollowJointTrajectoryGoal::default()).expect("encodes");
        let body = &bytes[4..];
        assert_eq!(&body[..8], &[0; 8], "stamp");
        assert_eq!(&body[8..13], &[1, 0, 0, 0, 0], "frame_id");
        let back: FollowJointTrajectoryGoal = from_cdr(&bytes).expect("decodes");
        assert_eq!(back, FollowJointTrajectoryGoal::default());
        let mut goal = FollowJointTrajectoryGoal::default();
        goal.trajectory.header.stamp = Time { sec: 3, nanosec: 4 };
        goal.goal_tolerance.push(JointTolerance {
            name: "elbow_joint".into(),
            position: 0.01,
            ..JointTolerance::default()
        });
        let back: FollowJointTrajectoryGoal =
            from_cdr(&to_cdr(&goal).expect("encodes")).expect("decodes");
        assert_eq!(back, goal);
    }
}
