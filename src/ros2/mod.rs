//! The cell and the twin on ROS 2: what `twinpick twin --ros2` serves live and what
//! `twinpick run --mcap` writes as a bag, the same topics through the same
//! [`Broadcaster`]. The messages and the DDS node are the `twinpick-ros2` crate's; what
//! goes in them (the robot's frames, the objects, the camera's poses) is read from the world
//! here.
//!
//! - `state.rs`: the robot's joint states and transforms, and the objects' true poses;
//! - `trajectory.rs`: a joint trajectory taken from ROS 2, checked and made a path to follow;
//! - `goal.rs`: a FollowJointTrajectory goal watched as it runs;
//! - `serve.rs`: the twin's live node;
//! - `watch.rs`: a run's topics into a bag (`run --mcap`) or onto the domain (`run --ros2`).

mod goal;
mod serve;
mod state;
mod trajectory;
mod watch;

pub use serve::{Ros2Options, Ros2Server};
pub use state::{RobotFrames, WORLD_FRAME};
pub use trajectory::{TrajectoryError, trajectory_path};
pub use watch::{BagRecorder, TopicWatcher};

use nalgebra::Isometry3;
use twinpick_frame::RgbdFrame;
use twinpick_ros2::camera::{CameraFrames, CameraMessages, DepthEncoding, camera_messages};
use twinpick_ros2::msg::{Clock, StringMsg, TfMessage, Time};
use twinpick_ros2::robot::transform;
use twinpick_ros2::{Ros2Error, Sink, Topics};
use twinpick_sim::World;

#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Ros2(#[from] Ros2Error),
    #[error(transparent)]
    Sim(#[from] twinpick_sim::Error),
    #[error(transparent)]
    Robot(#[from] twinpick_robot::Error),
    #[error("cannot read {path}: {source}")]
    Read {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("robot description: {0}")]
    Urdf(String),
    #[error("{0}")]
    Sink(String),
}

/// The name the camera's frames are given, from its namespace.
pub fn camera_frames(topics_camera: &str) -> CameraFrames {
    CameraFrames::named(topics_camera.trim_matches('/'))
}

/// Turns the world's state and the camera's frames into the topics, into any sink.
#[derive(Debug, Clone)]
pub struct Broadcaster {
    pub topics: Topics,
    robot: RobotFrames,
    camera: CameraFrames,
    depth: DepthEncoding,
    /// Where the cell's calibration puts the camera, once it has one.
    calibrated: Option<Isometry3<f64>>,
}

impl Broadcaster {
    pub fn new(
        w: &World,
        topics: Topics,
        camera: CameraFrames,
        depth: DepthEncoding,
    ) -> Result<Broadcaster, BridgeError> {
        Ok(Broadcaster {
            topics,
            robot: RobotFrames::new(w)?,
            camera,
            depth,
            calibrated: None,
        })
    }

    pub fn robot(&self) -> &RobotFrames {
        &self.robot
    }

    /// The frame the calibrated camera pose is given as, beside the true one.
    pub fn calibrated_frame(&self) -> String {
        format!("{}_calibrated", self.camera.color)
    }

    pub fn set_calibrated(&mut self, base_from_camera: Isometry3<f64>) {
        self.calibrated = Some(base_from_camera);
    }

    /// The latched messages: the robot description, and every fixed transform in one
    /// `/tf_static` message (the robot's fixed joints, the camera where it truly is, and
    /// where the calibration put it, as a frame of its own).
    pub fn statics(&self, sink: &mut impl Sink, w: &World, stamp: Time) -> Result<(), BridgeError> {
        sink.write(
            &self.topics.robot_description,
            stamp,
            StringMsg {
                data: self.robot.description.clone(),
            },
        )?;
        sink.write(
            &self.topics.tf_static,
            stamp,
            self.static_transforms(w, stamp),
        )?;
        Ok(())
    }

    fn static_transforms(&self, w: &World, stamp: Time) -> TfMessage {
        let mut tf = self.robot.transforms(w, stamp, true);
        let base_from_camera = w.scene().camera.base_from_camera();
        tf.transforms.push(transform(
            stamp,
            WORLD_FRAME,
            &self.camera.color,
            &base_from_camera,
        ));
        tf.transforms.push(transform(
            stamp,
            &self.camera.color,
            &self.camera.depth,
            &Isometry3::identity(),
        ));
        if let Some(calibrated) = &self.calibrated {
            tf.transforms.push(transform(
                stamp,
                WORLD_FRAME,
                &self.calibrated_frame(),
                calibrated,
            ));
        }
        tf
    }

    /// The clock, the joints, the moving joints' transforms and the objects' true poses.
    pub fn state(&self, sink: &mut impl Sink, w: &World, stamp: Time) -> Result<(), BridgeError> {
        sink.write(&self.topics.clock, stamp, Clock { clock: stamp })?;
        sink.write(
            &self.topics.joint_states,
            stamp,
            self.robot.joint_state(w, stamp),
        )?;
        sink.write(
            &self.topics.tf,
            stamp,
            self.robot.transforms(w, stamp, false),
        )?;
        sink.write(&self.topics.truth, stamp, state::truth(w, stamp))?;
        Ok(())
    }

    /// One camera frame's messages: both images, their infos and the registered cloud.
    pub fn frame_messages(&self, frame: &RgbdFrame) -> CameraMessages {
        camera_messages(frame, &self.camera, self.depth)
    }

    /// A frame's messages, stamped `stamp` (a run's clock may not be the frame's).
    pub fn publish_frame(
        &self,
        sink: &mut impl Sink,
        mut m: CameraMessages,
        stamp: Time,
    ) -> Result<(), BridgeError> {
        let t = &self.topics;
        for header in [
            &mut m.color_info.header,
            &mut m.depth.header,
            &mut m.depth_info.header,
            &mut m.cloud.header,
        ] {
            header.stamp = stamp;
        }
        if let Some(mut color) = m.color {
            color.header.stamp = stamp;
            sink.write(&t.color_image, stamp, color)?;
        }
        sink.write(&t.color_info, stamp, m.color_info)?;
        sink.write(&t.depth_image, stamp, m.depth)?;
        sink.write(&t.depth_info, stamp, m.depth_info)?;
        sink.write(&t.cloud, stamp, m.cloud)?;
        Ok(())
    }

    /// [`Broadcaster::frame_messages`] then [`Broadcaster::publish_frame`].
    pub fn frame(
        &self,
        sink: &mut impl Sink,
        frame: &RgbdFrame,
        stamp: Time,
    ) -> Result<(), BridgeError> {
        self.publish_frame(sink, self.frame_messages(frame), stamp)
    }
}
