//! Camera-to-base calibration from point pairs: a marker on the end effector seen at known
//! points, both in the camera frame (perception) and in the robot base frame (the controller).
//!
//! Two methods:
//! - **four-point** (spec section 6, the paper's): from a, b, c, d build an intermediate frame
//!   in each of the two frames — x along a−b, y the part of a−c orthogonal to x, z the part of
//!   a−d orthogonal to both, origin a — and chain them: `base_from_camera = T_RW · T_CW⁻¹`.
//!   Exact for exact points, but it trusts the four points unevenly (a fixes the origin).
//! - **least squares** over N >= 3 pairs (Kabsch: SVD of the cross-covariance), which spreads
//!   the sensor's noise over all points. The default.
//!
//! Both report the residual at every point and the RMS.

use crate::error::{Error, FormatError, Location, Result};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One marker position in both frames, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointPair {
    pub camera: [f64; 3],
    pub base: [f64; 3],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CalibrationMethod {
    /// The paper's construction from exactly four points.
    FourPoint,
    /// Kabsch over all points (the default).
    #[default]
    LeastSquares,
}

/// A calibration method's name that is neither of the two.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown method `{0}`: expected four-point or least-squares")]
pub struct UnknownMethod(pub String);

impl std::str::FromStr for CalibrationMethod {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> std::result::Result<Self, UnknownMethod> {
        match s {
            "four-point" | "four_point" => Ok(CalibrationMethod::FourPoint),
            "least-squares" | "least_squares" => Ok(CalibrationMethod::LeastSquares),
            other => Err(UnknownMethod(other.to_string())),
        }
    }
}

/// A fitted camera-to-base transform with its residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Maps camera-frame coordinates to base-frame coordinates.
    pub base_from_camera: Isometry3<f64>,
    pub method: CalibrationMethod,
    /// |base_from_camera · camera − base| for each pair, metres.
    pub residuals_m: Vec<f64>,
}

impl Calibration {
    pub fn fit(pairs: &[PointPair], method: CalibrationMethod) -> Result<Self> {
        let base_from_camera = match method {
            CalibrationMethod::FourPoint => four_point(pairs)?,
            CalibrationMethod::LeastSquares => least_squares(pairs)?,
        };
        let residuals_m = pairs
            .iter()
            .map(|p| (base_from_camera * Point3::from(p.camera) - Point3::from(p.base)).norm())
            .collect();
        Ok(Calibration {
            base_from_camera,
            method,
            residuals_m,
        })
    }

    pub fn rms_m(&self) -> f64 {
        if self.residuals_m.is_empty() {
            return 0.0;
        }
        (self.residuals_m.iter().map(|r| r * r).sum::<f64>() / self.residuals_m.len() as f64).sqrt()
    }

    /// The transform as a UR pose: translation and rotation vector (axis · angle), as URScript's
    /// `p[x, y, z, rx, ry, rz]`.
    pub fn ur_pose(&self) -> [f64; 6] {
        let t = self.base_from_camera.translation.vector;
        let r = self.base_from_camera.rotation.scaled_axis();
        [t.x, t.y, t.z, r.x, r.y, r.z]
    }

    /// The 4x4 homogeneous matrix, row by row.
    pub fn matrix(&self) -> [[f64; 4]; 4] {
        let m = self.base_from_camera.to_homogeneous();
        [0, 1, 2, 3].map(|r| [0, 1, 2, 3].map(|c| m[(r, c)]))
    }

    /// Writes the transform (matrix and UR pose) and its residuals as TOML.
    pub fn save(&self, path: &Path) -> Result<()> {
        let file = CalibrationFile {
            method: self.method,
            base_from_camera: self.matrix(),
            ur_pose: self.ur_pose(),
            rms_m: self.rms_m(),
            residuals_m: self.residuals_m.clone(),
        };
        let text = toml::to_string(&file).map_err(|e| {
            FormatError::new(
                path,
                Location::File,
                format!("cannot encode the calibration: {e}"),
            )
        })?;
        Ok(twinpick_files::write(path, "write calibration", text)?)
    }

    /// Reads a file [`Calibration::save`] wrote; the matrix must be a rigid transform.
    pub fn load(path: &Path) -> Result<Self> {
        let file: CalibrationFile =
            twinpick_files::read_toml::<_, Error>(path, "read calibration")?;
        let m = file.base_from_camera;
        let r = Matrix3::from_fn(|i, j| m[i][j]);
        let orthonormal =
            (r.transpose() * r - Matrix3::identity()).norm() < 1e-6 && r.determinant() > 0.0;
        let bottom = m[3] == [0.0, 0.0, 0.0, 1.0];
        if !(orthonormal && bottom) {
            return Err(FormatError::new(
                path,
                Location::field("base_from_camera"),
                "expected a rigid transform (rotation orthonormal with determinant 1, last row 0 0 0 1)",
            )
            .into());
        }
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        Ok(Calibration {
            base_from_camera: Isometry3::from_parts(
                Translation3::new(m[0][3], m[1][3], m[2][3]),
                rotation,
            ),
            method: file.method,
            residuals_m: file.residuals_m,
        })
    }
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    method: CalibrationMethod,
    /// Row-major 4x4.
    base_from_camera: [[f64; 4]; 4],
    ur_pose: [f64; 6],
    rms_m: f64,
    residuals_m: Vec<f64>,
}

/// The point pairs of a calibration session, as `[[pair]]` tables with `camera` and `base`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PointsFile {
    pair: Vec<PointPair>,
}

/// A camera's optical frame (z forward along its axis, x to the image's right, y down) in the
/// base frame, from where it is, a point it looks at, and which way its image's right points
/// (made square to the axis): how a layout drawing or a scene places a camera.
pub fn base_from_camera_looking_at(
    position_m: [f64; 3],
    look_at_m: [f64; 3],
    right_m: [f64; 3],
) -> Isometry3<f64> {
    let p = Vector3::from(position_m);
    let z = (Vector3::from(look_at_m) - p)
        .try_normalize(1e-9)
        .unwrap_or(-Vector3::z());
    let hint = Vector3::from(right_m);
    let x = (hint - z * hint.dot(&z))
        .try_normalize(1e-9)
        .unwrap_or_else(|| z.cross(&Vector3::x()).normalize());
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Isometry3::from_parts(
        Translation3::from(p),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

pub fn read_points(path: &Path) -> Result<Vec<PointPair>> {
    let text = twinpick_files::read_text(path, "read calibration points")?;
    let file: PointsFile = twinpick_files::parse_toml(path, &text).map_err(|e| {
        FormatError::new(
            path,
            e.at,
            format!("{}; expected [[pair]] tables with `camera = [x, y, z]` and `base = [x, y, z]` in metres", e.reason),
        )
    })?;
    for (i, p) in file.pair.iter().enumerate() {
        if p.camera.iter().chain(&p.base).any(|v| !v.is_finite()) {
            return Err(FormatError::new(
                path,
                Location::field(format!("pair[{i}]")),
                "expected finite coordinates",
            )
            .into());
        }
    }
    Ok(file.pair)
}

/// Smallest distance treated as a real separation between calibration points.
const MIN_SEPARATION_M: f64 = 1e-6;

/// The paper's frame through a, b, c, d: rotation columns and origin a; and whether its z axis
/// had to be flipped to make it right-handed.
fn intermediate_frame(p: [Vector3<f64>; 4], which: &str) -> Result<(Isometry3<f64>, bool)> {
    let [a, b, c, d] = p;
    let ab = a - b;
    if ab.norm() < MIN_SEPARATION_M {
        return Err(Error::Degenerate(format!(
            "points a and b coincide in the {which} frame"
        )));
    }
    let x = ab.normalize();
    let ac = a - c;
    let y_raw = ac - x * x.dot(&ac);
    if y_raw.norm() < MIN_SEPARATION_M {
        return Err(Error::Degenerate(format!(
            "points a, b and c are colinear in the {which} frame"
        )));
    }
    let y = y_raw.normalize();
    let ad = a - d;
    let z_raw = ad - x * x.dot(&ad) - y * y.dot(&ad);
    if z_raw.norm() < MIN_SEPARATION_M {
        return Err(Error::Degenerate(format!(
            "points a, b, c and d are coplanar in the {which} frame"
        )));
    }
    let z = z_raw.normalize();
    // The construction may give a left-handed frame (d on the other side); flipping z in both
    // frames alike keeps the chained rotation the same and makes each a rotation.
    let flipped = Matrix3::from_columns(&[x, y, z]).determinant() < 0.0;
    let r = Matrix3::from_columns(&[x, y, if flipped { -z } else { z }]);
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok((
        Isometry3::from_parts(Translation3::from(a), rotation),
        flipped,
    ))
}

fn four_point(pairs: &[PointPair]) -> Result<Isometry3<f64>> {
    if pairs.len() != 4 {
        return Err(Error::Degenerate(format!(
            "the four-point method takes exactly 4 pairs, got {}",
            pairs.len()
        )));
    }
    let cam = [0, 1, 2, 3].map(|i| Vector3::from(pairs[i].camera));
    let base = [0, 1, 2, 3].map(|i| Vector3::from(pairs[i].base));
    let (camera_from_w, flipped_c) = intermediate_frame(cam, "camera")?;
    let (base_from_w, flipped_b) = intermediate_frame(base, "base")?;
    if flipped_c != flipped_b {
        // One frame flipped and the other not: the two point sets are mirror images.
        return Err(Error::Degenerate(
            "the camera and base points are mirror images of each other (check the pairing and axis signs)".into(),
        ));
    }
    Ok(base_from_w * camera_from_w.inverse())
}

fn least_squares(pairs: &[PointPair]) -> Result<Isometry3<f64>> {
    if pairs.len() < 3 {
        return Err(Error::Degenerate(format!(
            "least squares needs at least 3 pairs, got {}",
            pairs.len()
        )));
    }
    let n = pairs.len() as f64;
    let cam_mean = pairs
        .iter()
        .map(|p| Vector3::from(p.camera))
        .sum::<Vector3<f64>>()
        / n;
    let base_mean = pairs
        .iter()
        .map(|p| Vector3::from(p.base))
        .sum::<Vector3<f64>>()
        / n;
    let mut h = Matrix3::zeros();
    for p in pairs {
        h += (Vector3::from(p.camera) - cam_mean) * (Vector3::from(p.base) - base_mean).transpose();
    }
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Err(Error::Degenerate(
            "the SVD of the point cloud did not converge".into(),
        ));
    };
    let mut sv: Vec<f64> = svd.singular_values.iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    // Spread of the camera points: on a line, the rotation about it is undetermined.
    let spread = pairs
        .iter()
        .map(|p| (Vector3::from(p.camera) - cam_mean).norm_squared())
        .sum::<f64>();
    if spread < MIN_SEPARATION_M * MIN_SEPARATION_M || sv[1] < 1e-9 * sv[0].max(1e-300) {
        return Err(Error::Degenerate(
            "the points are colinear or coincide: at least 3 points off one line are needed".into(),
        ));
    }
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = base_mean - rotation * cam_mean;
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn known() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.4, -0.7, 1.1),
            UnitQuaternion::from_euler_angles(2.9, 0.2, -1.3),
        )
    }

    fn pairs_for(t: &Isometry3<f64>, camera: &[[f64; 3]]) -> Vec<PointPair> {
        camera
            .iter()
            .map(|c| PointPair {
                camera: *c,
                base: (t * Point3::from(*c)).coords.into(),
            })
            .collect()
    }

    const CORNERS: [[f64; 3]; 4] = [
        [0.1, 0.0, 1.0],
        [-0.2, 0.1, 1.1],
        [0.0, -0.25, 0.9],
        [0.05, 0.05, 1.3],
    ];

    #[test]
    fn both_methods_recover_an_exact_transform() {
        let t = known();
        for method in [
            CalibrationMethod::FourPoint,
            CalibrationMethod::LeastSquares,
        ] {
            let cal = Calibration::fit(&pairs_for(&t, &CORNERS), method).expect("fits");
            let err = cal.base_from_camera.inverse() * t;
            assert!(err.translation.vector.norm() < 1e-9, "{method:?}");
            assert!(err.rotation.angle() < 1e-9, "{method:?}");
            assert!(cal.rms_m() < 1e-9);
        }
    }

    #[test]
    fn degenerate_points_are_named() {
        let t = known();
        let mut dup = CORNERS;
        dup[1] = dup[0];
        let colinear = [
            [0.0, 0.0, 1.0],
            [0.1, 0.0, 1.0],
            [0.2, 0.0, 1.0],
            [0.0, 0.1, 1.2],
        ];
        let coplanar = [
            [0.0, 0.0, 1.0],
            [0.1, 0.0, 1.0],
            [0.0, 0.1, 1.0],
            [0.1, 0.1, 1.0],
        ];
        for (points, expect) in [
            (dup, "coincide"),
            (colinear, "colinear"),
            (coplanar, "coplanar"),
        ] {
            let err = Calibration::fit(&pairs_for(&t, &points), CalibrationMethod::FourPoint)
                .unwrap_err();
            assert!(err.to_string().contains(expect), "{err}");
        }
        let line = [
            [0.0, 0.0, 1.0],
            [0.1, 0.0, 1.0],
            [0.2, 0.0, 1.0],
            [0.3, 0.0, 1.0],
        ];
        let err =
            Calibration::fit(&pairs_for(&t, &line), CalibrationMethod::LeastSquares).unwrap_err();
        assert!(err.to_string().contains("colinear"), "{err}");
        let err = Calibration::fit(
            &pairs_for(&t, &CORNERS[..2]),
            CalibrationMethod::LeastSquares,
        )
        .unwrap_err();
        assert!(err.to_string().contains("at least 3"), "{err}");
    }

    #[test]
    fn mirrored_points_are_refused() {
        let mut pairs = pairs_for(&Isometry3::identity(), &CORNERS);
        for p in &mut pairs {
            p.base[2] = -p.base[2];
        }
        let err = Calibration::fit(&pairs, CalibrationMethod::FourPoint).unwrap_err();
        assert!(err.to_string().contains("mirror"), "{err}");
    }

    #[test]
    fn save_and_load_round_trip() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("calibration.toml");
        let cal = Calibration::fit(
            &pairs_for(&known(), &CORNERS),
            CalibrationMethod::LeastSquares,
        )
        .expect("fits");
        cal.save(&path).expect("saves");
        let back = Calibration::load(&path).expect("loads");
        assert!(
            (back.base_from_camera.inverse() * cal.base_from_camera)
                .translation
                .vector
                .norm()
                < 1e-12
        );
        assert_eq!(back.residuals_m, cal.residuals_m);
        let scaled = "method = \"least_squares\"\nbase_from_camera = [[2.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]\nur_pose = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\nrms_m = 0.0\nresiduals_m = []\n";
        std::fs::write(&path, scaled).expect("write");
        let err = Calibration::load(&path).unwrap_err().to_string();
        assert!(
            err.starts_with("base_from_camera: expected a rigid transform")
                && err.ends_with("calibration.toml"),
            "{err}"
        );
    }

    #[test]
    fn ur_pose_is_translation_and_rotation_vector() {
        let t = Isometry3::from_parts(
            Translation3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.5),
        );
        let cal = Calibration::fit(&pairs_for(&t, &CORNERS), CalibrationMethod::LeastSquares)
            .expect("fits");
        let pose = cal.ur_pose();
        let expect = [1.0, 2.0, 3.0, 0.0, 0.0, 0.5];
        assert!(
            pose.iter().zip(expect).all(|(a, b)| (a - b).abs() < 1e-9),
            "{pose:?}"
        );
    }
}
