//! The robot crate plans in f64 nalgebra; rapier runs in f32 glam. Conversions live here only.

use nalgebra::{Isometry3, Vector3};
use rapier3d::math::{Pose, Rotation, Vector};

pub fn pose_from_iso(iso: &Isometry3<f64>) -> Pose {
    Pose::from(iso.cast::<f32>())
}

pub fn iso_from_pose(pose: &Pose) -> Isometry3<f64> {
    let iso: Isometry3<f32> = (*pose).into();
    iso.cast::<f64>()
}

pub fn vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

pub fn vector3(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// The rotation taking rapier's shape axis (y, for cylinders, cones and capsules) onto z, the
/// axis URDF and our object files use.
pub fn y_to_z() -> Rotation {
    Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_survive_the_round_trip_to_single_precision() {
        let iso = Isometry3::from_parts(
            nalgebra::Translation3::new(0.3, -0.2, 1.1),
            nalgebra::UnitQuaternion::from_euler_angles(0.1, -0.4, 2.0),
        );
        let back = iso_from_pose(&pose_from_iso(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
    }

    #[test]
    fn shape_axis_goes_to_z() {
        let z = y_to_z() * Vector::Y;
        assert!((z - Vector::Z).length() < 1e-6, "{z:?}");
    }
}
