//! A robot's joints and frames as `/joint_states` and `/tf` carry them.

use crate::msg::{Header, JointState, Quaternion, Time, Transform, TransformStamped, Vector3};
use nalgebra::Isometry3;

/// Positions and velocities by name; efforts are not modelled, so none are sent (an empty
/// array is how `sensor_msgs/JointState` says so).
pub fn joint_state(
    stamp: Time,
    names: &[String],
    positions: &[f64],
    velocities: &[f64],
) -> JointState {
    JointState {
        header: Header::new(stamp, ""),
        name: names.to_vec(),
        position: positions.to_vec(),
        velocity: velocities.to_vec(),
        effort: Vec::new(),
    }
}

/// `child`'s pose in `parent`.
pub fn transform(
    stamp: Time,
    parent: &str,
    child: &str,
    parent_from_child: &Isometry3<f64>,
) -> TransformStamped {
    let t = parent_from_child.translation.vector;
    let q = parent_from_child.rotation;
    TransformStamped {
        header: Header::new(stamp, parent),
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            rotation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        },
    }
}

/// The pose a transform carries.
pub fn pose_of(t: &Transform) -> Isometry3<f64> {
    let r = &t.rotation;
    Isometry3::from_parts(
        nalgebra::Translation3::new(t.translation.x, t.translation.y, t.translation.z),
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn a_transform_round_trips_its_pose() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
        );
        let t = transform(Time::default(), "base_link", "tool0", &pose);
        assert_eq!(t.header.frame_id, "base_link");
        let back = pose_of(&t.transform);
        assert!((back.translation.vector - pose.translation.vector).norm() < 1e-12);
        assert!(back.rotation.angle_to(&pose.rotation) < 1e-12);
    }
}
