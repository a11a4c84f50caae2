//! Small geometric helpers shared by the stages: principal axes, planes, rotations.

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// A plane `normal · p + offset = 0` with a unit normal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    pub normal: [f64; 3],
    pub offset: f64,
}

impl Plane {
    /// Signed distance, positive on the side the normal points to.
    pub fn signed_distance(&self, p: [f32; 3]) -> f64 {
        let n = self.normal;
        n[0] * f64::from(p[0]) + n[1] * f64::from(p[1]) + n[2] * f64::from(p[2]) + self.offset
    }

    /// The same plane with its normal turned toward `viewpoint` (so objects on it are positive).
    pub fn facing(self, viewpoint: [f64; 3]) -> Plane {
        let n = self.normal;
        let side = n[0] * viewpoint[0] + n[1] * viewpoint[1] + n[2] * viewpoint[2] + self.offset;
        if side < 0.0 {
            Plane {
                normal: n.map(|v| -v),
                offset: -self.offset,
            }
        } else {
            self
        }
    }

    /// Orthonormal in-plane axes (u, v) so that (u, v, normal) is right-handed.
    pub fn basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        let n = Vector3::from(self.normal);
        let helper = if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = helper.cross(&n).normalize();
        let v = n.cross(&u);
        (u, v)
    }

    /// A point's coordinates along the in-plane axes of [`Plane::basis`], for 2-D work on the
    /// plane (footprints, rims).
    pub fn in_plane(&self) -> impl Fn([f64; 3]) -> [f64; 2] + use<> {
        let (u, v) = self.basis();
        move |p| {
            [
                u.x * p[0] + u.y * p[1] + u.z * p[2],
                v.x * p[0] + v.y * p[1] + v.z * p[2],
            ]
        }
    }

    /// Orthogonal projection of `p` onto the plane.
    pub fn project(&self, p: [f64; 3]) -> [f64; 3] {
        let n = self.normal;
        let s = n[0] * p[0] + n[1] * p[1] + n[2] * p[2] + self.offset;
        [p[0] - s * n[0], p[1] - s * n[1], p[2] - s * n[2]]
    }
}

/// The circle through 2-D points by least squares on `x² + y² + D x + E y + F = 0` (Kåsa's
/// algebraic fit, about the points' mean for conditioning): its centre and radius.
pub fn fit_circle(pts: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|q| q[0]).sum::<f64>() / n,
        pts.iter().map(|q| q[1]).sum::<f64>() / n,
    );
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for q in pts {
        let (x, y) = (q[0] - mx, q[1] - my);
        let z = x * x + y * y;
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        sxz += x * z;
        syz += y * z;
    }
    let det = sxx * syy - sxy * sxy;
    if det.abs() < 1e-18 {
        return None;
    }
    // About the mean, the centre's offset (a, b) solves [sxx sxy; sxy syy] [a b]ᵀ = ½ [sxz syz]ᵀ.
    let a = (sxz * syy - syz * sxy) / (2.0 * det);
    let b = (syz * sxx - sxz * sxy) / (2.0 * det);
    let radius = (a * a + b * b + (sxx + syy) / n).sqrt();
    Some(([mx + a, my + b], radius))
}

/// Mean and covariance (divided by n) of a set of points, in f64.
pub fn mean_and_covariance(
    points: impl Iterator<Item = [f64; 3]>,
) -> Option<(Vector3<f64>, Matrix3<f64>, usize)> {
    // Shifted accumulation: subtracting the first point keeps the sums small and exact enough
    // even for clouds far from the origin.
    let mut shift: Option<Vector3<f64>> = None;
    let mut sum = Vector3::zeros();
    let mut outer = Matrix3::zeros();
    let mut n = 0usize;
    for p in points {
        let p = Vector3::from(p);
        let s = *shift.get_or_insert(p);
        let d = p - s;
        sum += d;
        outer += d * d.transpose();
        n += 1;
    }
    let shift = shift?;
    let nf = n as f64;
    let mean_d = sum / nf;
    let cov = outer / nf - mean_d * mean_d.transpose();
    Some((shift + mean_d, cov, n))
}

/// Eigenvalues ascending with their unit eigenvectors as columns.
pub fn principal_axes(cov: &Matrix3<f64>) -> ([f64; 3], Matrix3<f64>) {
    let eig = SymmetricEigen::new(*cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let values = order.map(|i| eig.eigenvalues[i].max(0.0));
    let mut axes = Matrix3::zeros();
    for (col, &i) in order.iter().enumerate() {
        axes.set_column(col, &eig.eigenvectors.column(i));
    }
    // Keep a right-handed frame so the axes can be used as a rotation.
    if axes.determinant() < 0.0 {
        let flipped = -axes.column(0);
        axes.set_column(0, &flipped);
    }
    (values, axes)
}

/// The eigenvalues of a symmetric 3x3 matrix, ascending, and a unit eigenvector of the
/// smallest: what a surface normal needs, in closed form (the trigonometric solution of the
/// characteristic cubic, then the largest cross product of two rows of `cov - λI`), several
/// times faster than the iterative decomposition [`principal_axes`] does. `None` when the
/// smallest eigenvalue is not separated from the middle one well enough to define its axis.
pub fn smallest_axis(cov: &Matrix3<f64>) -> Option<([f64; 3], Vector3<f64>)> {
    let (a00, a01, a02, a11, a12, a22) = (
        cov[(0, 0)],
        cov[(0, 1)],
        cov[(0, 2)],
        cov[(1, 1)],
        cov[(1, 2)],
        cov[(2, 2)],
    );
    let p1 = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a00 + a11 + a22) / 3.0;
    let p2 = (a00 - q).powi(2) + (a11 - q).powi(2) + (a22 - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    if !(p > 0.0 && p.is_finite()) {
        return None;
    }
    let b = (cov - Matrix3::identity() * q) / p;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let middle = 3.0 * q - largest - smallest;
    let m = cov - Matrix3::identity() * smallest;
    let rows = [
        m.row(0).transpose(),
        m.row(1).transpose(),
        m.row(2).transpose(),
    ];
    let candidates = [
        rows[0].cross(&rows[1]),
        rows[0].cross(&rows[2]),
        rows[1].cross(&rows[2]),
    ];
    let best = candidates
        .iter()
        .max_by(|x, y| x.norm_squared().total_cmp(&y.norm_squared()))?;
    let norm = best.norm();
    if norm.is_nan() || norm <= 1e-12 * (1.0 + largest.abs()).powi(2) {
        return None;
    }
    Some((
        [smallest.max(0.0), middle.max(0.0), largest.max(0.0)],
        best / norm,
    ))
}

/// Rotation from roll, pitch, yaw in degrees (applied about x, then y, then z: R = Rz·Ry·Rx).
pub fn rotation_from_rpy_deg(rpy_deg: [f64; 3]) -> Rotation3<f64> {
    let [r, p, y] = rpy_deg.map(f64::to_radians);
    Rotation3::from_euler_angles(r, p, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_closed_form_smallest_axis_is_the_decomposition_s() {
        let mut rng = twinpick_rng::SplitMix64::new(3);
        for _ in 0..200 {
            let m = Matrix3::from_fn(|_, _| rng.unit() - 0.5);
            let cov = m * m.transpose() + Matrix3::from_diagonal(&Vector3::new(0.0, 1e-3, 0.0));
            let (values, axes) = principal_axes(&cov);
            let Some((fast, normal)) = smallest_axis(&cov) else {
                continue;
            };
            for k in 0..3 {
                assert!((fast[k] - values[k]).abs() < 1e-9, "{fast:?} {values:?}");
            }
            let along = normal.dot(&axes.column(0)).abs();
            if values[1] - values[0] > 1e-6 {
                assert!((along - 1.0).abs() < 1e-6, "{along}");
            }
        }
    }

    #[test]
    fn covariance_of_a_line_has_one_large_axis() {
        let pts = (0..11).map(|i| [1000.0 + f64::from(i) * 0.1, 5.0, -3.0]);
        let (mean, cov, n) = mean_and_covariance(pts).expect("non-empty");
        assert_eq!(n, 11);
        assert!((mean.x - 1000.5).abs() < 1e-9);
        let (values, axes) = principal_axes(&cov);
        assert!(values[0] < 1e-12 && values[1] < 1e-12 && values[2] > 0.09);
        assert!((axes.column(2).x.abs() - 1.0).abs() < 1e-9);
        assert!((axes.determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn plane_faces_the_viewpoint() {
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            offset: -1.0,
        }
        .facing([0.0, 0.0, 0.0]);
        assert_eq!(plane.normal, [0.0, 0.0, -1.0]);
        assert!(plane.signed_distance([0.0, 0.0, 0.9]) > 0.0);
    }
}
