//! ROS 2 messages as serde types whose CDR encoding is the one ROS 2's own type support gives
//! (fields in declaration order, fixed arrays without a length, sequences and strings with
//! one), each with its `.msg` definition so that a bag can carry its schema.

mod control;
mod geometry;
mod sensor;
mod std_msgs;
mod trajectory;

pub use control::{
    FollowJointTrajectoryFeedback, FollowJointTrajectoryGoal, FollowJointTrajectoryResult,
    JointComponentTolerance, JointTolerance, MultiDofJointTrajectory, MultiDofJointTrajectoryPoint,
    Twist,
};
pub use geometry::{Quaternion, TfMessage, Transform, TransformStamped, Vector3};
pub use sensor::{CameraInfo, Image, JointState, PointCloud2, PointField, RegionOfInterest};
pub use std_msgs::{Bool, Clock, StringMsg};
pub use trajectory::{JointTrajectory, JointTrajectoryPoint};

use serde::{Deserialize, Serialize};

/// A ROS 2 message type: its package, its name, and its definition in `.msg` syntax.
pub trait RosMessage: Serialize + std::fmt::Debug {
    const PACKAGE: &'static str;
    const NAME: &'static str;
    /// The type's own `.msg` text.
    const DEFINITION: &'static str;
    /// The types its fields use, nested ones included, as (`pkg/Name`, definition).
    const DEPENDENCIES: &'static [(&'static str, &'static str)];

    /// `pkg/msg/Name`, as bags and `ros2 topic` name the type.
    fn type_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }

    /// The schema a ROS 2 bag writes for the type (`ros2msg`): the type's definition, then
    /// each type it uses after a line of `=` and `MSG: pkg/Name`.
    fn schema() -> String {
        let mut text = Self::DEFINITION.to_string();
        for (name, definition) in Self::DEPENDENCIES {
            text.push_str(&"=".repeat(80));
            text.push_str("\nMSG: ");
            text.push_str(name);
            text.push('\n');
            text.push_str(definition);
        }
        text
    }
}

pub(crate) const TIME: (&str, &str) = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n");
pub(crate) const DURATION: (&str, &str) =
    ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n");
pub(crate) const HEADER: (&str, &str) = (
    "std_msgs/Header",
    "builtin_interfaces/Time stamp\nstring frame_id\n",
);

/// builtin_interfaces/Time: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// The time `seconds` after zero, to the nanosecond; negative or non-finite times are zero
    /// and times past i32's seconds are its last second.
    pub fn from_secs(seconds: f64) -> Time {
        if !seconds.is_finite() || seconds <= 0.0 {
            return Time::default();
        }
        let whole = seconds.floor().min(f64::from(i32::MAX));
        let nanosec = (((seconds - whole) * 1e9).round() as u32).min(999_999_999);
        Time {
            sec: whole as i32,
            nanosec,
        }
    }

    pub fn as_secs(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// Nanoseconds since zero, as bags log time.
    pub fn as_nanos(self) -> u64 {
        u64::try_from(self.sec).unwrap_or(0) * 1_000_000_000 + u64::from(self.nanosec)
    }
}

/// builtin_interfaces/Duration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

impl Duration {
    pub fn as_secs(self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    pub fn from_secs(seconds: f64) -> Duration {
        let t = Time::from_secs(seconds);
        Duration {
            sec: t.sec,
            nanosec: t.nanosec,
        }
    }
}

/// std_msgs/Header.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Header {
    pub fn new(stamp: Time, frame_id: &str) -> Header {
        Header {
            stamp,
            frame_id: frame_id.to_string(),
        }
    }
}

/// CDR as ROS 2 sends it: the 4-byte encapsulation header (little-endian plain CDR), then the
/// message. What a bag stores for each message.
pub fn to_cdr<M: Serialize>(message: &M) -> Result<Vec<u8>, cdr_encoding::Error> {
    let mut bytes = vec![0x00, 0x01, 0x00, 0x00];
    bytes.extend(cdr_encoding::to_vec::<M, byteorder::LittleEndian>(message)?);
    Ok(bytes)
}

/// The message in CDR with its encapsulation header, as [`to_cdr`] writes it.
pub fn from_cdr<M: for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<M, cdr_encoding::Error> {
    let body = bytes.get(4..).unwrap_or_default();
    let little = bytes.get(1).is_none_or(|b| b & 1 == 1);
    let (message, _) = if little {
        cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body)?
    } else {
        cdr_encoding::from_bytes::<M, byteorder::BigEndian>(body)?
    };
    Ok(message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_keep_their_nanoseconds() {
        let t = Time::from_secs(12.345_678_9);
        assert_eq!((t.sec, t.nanosec), (12, 345_678_900));
        assert!((t.as_secs() - 12.345_678_9).abs() < 1e-9);
        assert_eq!(Time::from_secs(-1.0), Time::default());
        assert_eq!(Time::from_secs(f64::NAN), Time::default());
        assert_eq!(t.as_nanos(), 12_345_678_900);
    }

    #[test]
    fn a_header_encodes_as_ros_2_does() {
        // Time (8 bytes), the string's length with its terminating zero, the bytes, the zero.
        let bytes = to_cdr(&Header::new(Time { sec: 1, nanosec: 2 }, "ab")).expect("encodes");
        assert_eq!(
            bytes,
            [
                0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0
            ]
        );
        let back: Header = from_cdr(&bytes).expect("decodes");
        assert_eq!(back.frame_id, "ab");
    }

    #[test]
    fn a_schema_names_each_type_it_uses() {
        let schema = JointState::schema();
        assert!(schema.starts_with("std_msgs/Header header\n"), "{schema}");
        assert!(schema.contains("\nMSG: std_msgs/Header\n"), "{schema}");
        assert!(
            schema.contains("\nMSG: builtin_interfaces/Time\n"),
            "{schema}"
        );
        assert_eq!(JointState::type_name(), "sensor_msgs/msg/JointState");
    }
}
