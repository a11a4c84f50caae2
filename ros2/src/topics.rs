//! The topics the twin publishes and takes, named as a UR10's ROS 2 driver and an RGB-D
//! camera's driver name them, with the quality of service each uses.

use serde::{Deserialize, Serialize};

/// How a topic is delivered, as the drivers deliver it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Delivery {
    /// Images and clouds: best effort, the last few kept (ROS 2's sensor-data profile). A
    /// subscriber must ask for best effort too.
    SensorData,
    /// Joint states, the clock, trajectories: reliable, volatile, the last 10 kept.
    State,
    /// `/tf`: reliable, volatile, the last 100 kept.
    Transforms,
    /// Static things (`/tf_static`, `/robot_description`): reliable and transient local, so
    /// that a subscriber that joins late gets the last one.
    Latched,
}

/// A topic: its full name and how it is delivered.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Topic {
    pub name: String,
    pub delivery: Delivery,
}

impl Topic {
    pub fn new(name: impl Into<String>, delivery: Delivery) -> Topic {
        Topic {
            name: name.into(),
            delivery,
        }
    }
}

/// What the names are built from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopicsConfig {
    /// The camera's namespace and the prefix of its frames' names.
    pub camera: String,
    /// The joint trajectory controller's name, as the UR driver's launch names it.
    pub trajectory_controller: String,
    /// Where the twin's ground truth goes.
    pub truth: String,
    /// The gripper's command and state topics' namespace.
    pub gripper: String,
}

impl Default for TopicsConfig {
    fn default() -> Self {
        TopicsConfig {
            camera: "camera".into(),
            trajectory_controller: "scaled_joint_trajectory_controller".into(),
            truth: "twin".into(),
            gripper: "gripper".into(),
        }
    }
}

/// Every topic's name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    pub clock: Topic,
    pub joint_states: Topic,
    pub tf: Topic,
    pub tf_static: Topic,
    pub robot_description: Topic,
    pub color_image: Topic,
    pub color_info: Topic,
    pub depth_image: Topic,
    pub depth_info: Topic,
    pub cloud: Topic,
    /// The objects' true poses, as transforms named by object and class.
    pub truth: Topic,
    /// Taken: a joint trajectory to run.
    pub joint_trajectory: Topic,
    /// Served: the FollowJointTrajectory action (its services and topics under this name).
    pub follow_joint_trajectory: String,
    /// Taken: `true` closes the gripper, `false` opens it.
    pub gripper_command: Topic,
}

impl Topics {
    pub fn new(config: &TopicsConfig) -> Topics {
        let camera = format!("/{}", config.camera.trim_matches('/'));
        let controller = format!("/{}", config.trajectory_controller.trim_matches('/'));
        let gripper = format!("/{}", config.gripper.trim_matches('/'));
        let truth = format!("/{}", config.truth.trim_matches('/'));
        use Delivery::*;
        Topics {
            clock: Topic::new("/clock", State),
            joint_states: Topic::new("/joint_states", State),
            tf: Topic::new("/tf", Transforms),
            tf_static: Topic::new("/tf_static", Latched),
            robot_description: Topic::new("/robot_description", Latched),
            color_image: Topic::new(format!("{camera}/color/image_raw"), SensorData),
            color_info: Topic::new(format!("{camera}/color/camera_info"), SensorData),
            depth_image: Topic::new(format!("{camera}/depth/image_raw"), SensorData),
            depth_info: Topic::new(format!("{camera}/depth/camera_info"), SensorData),
            cloud: Topic::new(format!("{camera}/depth_registered/points"), SensorData),
            truth: Topic::new(format!("{truth}/ground_truth"), State),
            joint_trajectory: Topic::new(format!("{controller}/joint_trajectory"), State),
            follow_joint_trajectory: format!("{controller}/follow_joint_trajectory"),
            gripper_command: Topic::new(format!("{gripper}/command"), State),
        }
    }
}

impl Default for Topics {
    fn default() -> Self {
        Topics::new(&TopicsConfig::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_drivers() {
        let t = Topics::default();
        assert_eq!(t.color_image.name, "/camera/color/image_raw");
        assert_eq!(t.cloud.name, "/camera/depth_registered/points");
        assert_eq!(
            t.joint_trajectory.name,
            "/scaled_joint_trajectory_controller/joint_trajectory"
        );
        let other = Topics::new(&TopicsConfig {
            camera: "/xtion/".into(),
            ..TopicsConfig::default()
        });
        assert_eq!(other.depth_info.name, "/xtion/depth/camera_info");
    }
}
