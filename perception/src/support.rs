//! Where a resting object's centre is, on its support plane.
//!
//! The centroid of the visible surface is pulled toward the camera: a tilted camera sees the
//! top and one side, so the side's points drag the mean sideways by several centimetres. Two
//! shape models cover what stands on a belt:
//! - **sphere** (balls, fruit): a least-squares sphere through the visible cap; accepted when it
//!   fits tightly, is seen from outside, spans the cluster and rests on the plane (centre
//!   height ≈ radius). Its centre is the answer.
//! - **top face** (anything upright with a flat top: cans, bottles' caps, boxes): from above,
//!   the whole top face is visible and is sampled evenly by the voxel grid, so the in-plane
//!   mean of the points that are both near the top and face up is the footprint centre.
//!
//! Objects that fit neither get the plane projection of their centroid, marked as such.

use crate::error::{Error, Result};
use crate::geometry::{Plane, fit_circle};
use crate::normals::estimate_normals_at;
use crate::search::NeighbourIndex;
use nalgebra::{Matrix4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupportConfig {
    /// Largest RMS distance of the points from a fitted sphere, as a fraction of its radius
    /// (default: `0.08`).
    pub sphere_max_rms_ratio: f64,
    /// ... and in metres: a large sphere loosely wrapped around a can or a box also fits within
    /// the ratio; a ball fits to within the sensor's noise (default: `0.004`).
    pub sphere_max_rms_m: f64,
    /// How far the sphere's centre height may differ from its radius, as a fraction of the
    /// radius, for it to be resting on the plane (default: `0.3`).
    pub sphere_rest_tolerance: f64,
    /// Points within this distance below the object's top belong to the top face, metres
    /// (default: `0.012`).
    pub top_band_m: f64,
    /// A top-face point's normal is within this angle of the plane normal, degrees (default: `30`).
    pub top_normal_deg: f64,
    /// Neighbourhood radius for those normals, metres (default: `0.012`).
    pub normal_radius_m: f64,
    /// Fewest top-face points for the top-face estimate (default: `8`).
    pub min_top_points: usize,
}

impl Default for SupportConfig {
    fn default() -> Self {
        SupportConfig {
            sphere_max_rms_ratio: 0.08,
            sphere_max_rms_m: 0.004,
            sphere_rest_tolerance: 0.3,
            top_band_m: 0.012,
            top_normal_deg: 30.0,
            normal_radius_m: 0.012,
            min_top_points: 8,
        }
    }
}

impl SupportConfig {
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("sphere_max_rms_ratio", self.sphere_max_rms_ratio),
            ("sphere_max_rms_m", self.sphere_max_rms_m),
            ("sphere_rest_tolerance", self.sphere_rest_tolerance),
            ("top_band_m", self.top_band_m),
            ("top_normal_deg", self.top_normal_deg),
            ("normal_radius_m", self.normal_radius_m),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::config(
                    format!("support.{name}"),
                    format!("must be positive, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupportMethod {
    Sphere,
    /// An open rim (a bowl's, a cup's): the centre of the circle through the highest points.
    Rim,
    TopFace,
    /// Neither model fitted: the centroid's projection, with the camera bias left in.
    CentroidProjection,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SupportEstimate {
    /// The point of the support plane under the object's centre.
    pub center_on_plane_m: [f64; 3],
    /// Height of the object's highest points above the plane.
    pub height_m: f64,
    /// Sphere radius when the sphere model was chosen.
    pub radius_m: Option<f64>,
    pub method: SupportMethod,
}

pub fn estimate_support(
    points: &[[f32; 3]],
    plane: &Plane,
    config: &SupportConfig,
) -> Option<SupportEstimate> {
    if points.len() < 4 {
        return None;
    }
    let heights: Vec<f64> = points.iter().map(|p| plane.signed_distance(*p)).collect();
    let mut sorted = heights.clone();
    let rank = ((sorted.len() - 1) as f64 * 0.98).round() as usize;
    // A high percentile rather than the maximum: one noisy point should not move the top.
    let (_, top, _) = sorted.select_nth_unstable_by(rank, f64::total_cmp);
    let top = *top;

    if let Some((center, radius, rms)) = fit_sphere(points) {
        let center_height = plane.signed_distance(center.map(|v| v as f32));
        // The sphere must also explain the cluster's size: its visible cap spans about a
        // diameter in the plane, and its centre lies over the points.
        let in_plane = plane.in_plane();
        let c2 = in_plane(center);
        let max_offset = points
            .iter()
            .map(|p| {
                let q = in_plane(p.map(f64::from));
                ((q[0] - c2[0]).powi(2) + (q[1] - c2[1]).powi(2)).sqrt()
            })
            .fold(0.0, f64::max);
        // A ball shows the camera its outside: its centre lies beyond the surface points. The
        // inside of a bowl fits a sphere as well, with the centre in front of them.
        let norm = |p: [f64; 3]| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let mean_range =
            points.iter().map(|p| norm(p.map(f64::from))).sum::<f64>() / points.len() as f64;
        if rms <= config.sphere_max_rms_ratio * radius
            && rms <= config.sphere_max_rms_m
            && norm(center) > mean_range
            && (center_height - radius).abs() <= config.sphere_rest_tolerance * radius
            && radius > 0.005
            && max_offset <= 1.25 * radius
            && max_offset >= 0.6 * radius
        {
            return Some(SupportEstimate {
                center_on_plane_m: plane.project(center),
                height_m: top,
                radius_m: Some(radius),
                method: SupportMethod::Sphere,
            });
        }
    }

    if let Some(center) = rim_center(points, &heights, top, plane, config) {
        return Some(SupportEstimate {
            center_on_plane_m: center,
            height_m: top,
            radius_m: None,
            method: SupportMethod::Rim,
        });
    }

    // Normals only where the top face can be: the band under the top.
    let band: Vec<usize> = (0..points.len())
        .filter(|&i| heights[i] >= top - config.top_band_m)
        .collect();
    let index = NeighbourIndex::new(points);
    let normals = estimate_normals_at(&index, &band, config.normal_radius_m as f32, [0.0; 3]);
    let up = plane.normal.map(|v| v as f32);
    let min_cos = config.top_normal_deg.to_radians().cos() as f32;
    let top_face: Vec<[f64; 3]> = band
        .iter()
        .zip(&normals)
        .filter(|(_, n)| n.normal[0] * up[0] + n.normal[1] * up[1] + n.normal[2] * up[2] >= min_cos)
        .map(|(&i, _)| points[i].map(f64::from))
        .collect();
    if top_face.len() >= config.min_top_points {
        return Some(SupportEstimate {
            center_on_plane_m: plane.project(face_center(&top_face, plane)),
            height_m: top,
            radius_m: None,
            method: SupportMethod::TopFace,
        });
    }
    let n = points.len() as f64;
    let mean = [0, 1, 2].map(|k| points.iter().map(|p| f64::from(p[k])).sum::<f64>() / n);
    Some(SupportEstimate {
        center_on_plane_m: plane.project(mean),
        height_m: top,
        radius_m: None,
        method: SupportMethod::CentroidProjection,
    })
}

/// The centre of an open rim: the highest points (within the top band, whatever their normals:
/// a rim a few millimetres wide has none of its own at the normal radius) fitted with a circle
/// in the plane (Kåsa's algebraic fit). Only a ring counts: most points near the circle and
/// spread around it; a lid or a box top fills its outline and is left to the top-face estimate.
fn rim_center(
    points: &[[f32; 3]],
    heights: &[f64],
    top: f64,
    plane: &Plane,
    config: &SupportConfig,
) -> Option<[f64; 3]> {
    let (u, v) = plane.basis();
    let band: Vec<[f64; 2]> = points
        .iter()
        .zip(heights)
        .filter(|(_, h)| **h >= top - config.top_band_m)
        .map(|(p, _)| {
            let q = Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
            [u.dot(&q), v.dot(&q)]
        })
        .collect();
    if band.len() < 12 {
        return None;
    }
    let (centre, _) = fit_circle(&band)?;
    let n = band.len() as f64;
    let radii: Vec<f64> = band
        .iter()
        .map(|q| (q[0] - centre[0]).hypot(q[1] - centre[1]))
        .collect();
    let r = radii.iter().sum::<f64>() / n;
    if r < 0.02 {
        return None;
    }
    let near = radii.iter().filter(|d| (*d - r).abs() <= 0.15 * r).count() as f64;
    // Spread around the circle: the points' mean direction from the centre stays short.
    let (cx, cy) = band
        .iter()
        .zip(&radii)
        .fold((0.0, 0.0), |(sx, sy), (q, d)| {
            let d = d.max(1e-9);
            (sx + (q[0] - centre[0]) / d, sy + (q[1] - centre[1]) / d)
        });
    let spread = (cx.hypot(cy) / n) < 0.5;
    if near < 0.85 * n || !spread {
        return None;
    }
    let centre_in_plane = centre;
    // Back to 3-D on the plane: the in-plane coordinates plus the plane's own offset.
    let origin = plane.project([0.0, 0.0, 0.0]);
    let o = Vector3::from(origin);
    let p = o + u * (centre_in_plane[0] - u.dot(&o)) + v * (centre_in_plane[1] - v.dot(&o));
    Some([p.x, p.y, p.z])
}

/// Centre of a flat face: the middle of its extent along its own principal axes, in the plane.
/// The extremes, unlike the mean, ignore side points that leak in just under the rim: those
/// project inside the footprint, on the camera's side only.
fn face_center(face: &[[f64; 3]], plane: &Plane) -> [f64; 3] {
    let (u, v) = plane.basis();
    let n = face.len() as f64;
    let mean = [0, 1, 2].map(|k| face.iter().map(|p| p[k]).sum::<f64>() / n);
    let uv: Vec<[f64; 2]> = face
        .iter()
        .map(|p| {
            let d = Vector3::new(p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]);
            [u.dot(&d), v.dot(&d)]
        })
        .collect();
    let (mut suu, mut suv, mut svv) = (0.0, 0.0, 0.0);
    for q in &uv {
        suu += q[0] * q[0];
        suv += q[0] * q[1];
        svv += q[1] * q[1];
    }
    let angle = 0.5 * (2.0 * suv).atan2(suu - svv);
    let axes = [[angle.cos(), angle.sin()], [-angle.sin(), angle.cos()]];
    let mut mid = [0.0; 2];
    for (k, a) in axes.iter().enumerate() {
        let (lo, hi) = uv
            .iter()
            .map(|q| q[0] * a[0] + q[1] * a[1])
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s), hi.max(s))
            });
        mid[k] = 0.5 * (lo + hi);
    }
    let du = mid[0] * axes[0][0] + mid[1] * axes[1][0];
    let dv = mid[0] * axes[0][1] + mid[1] * axes[1][1];
    [0, 1, 2].map(|k| mean[k] + du * u[k] + dv * v[k])
}

/// Sphere through the points: algebraic fit, then Gauss-Newton on the geometric distance.
/// Returns centre, radius and RMS residual.
fn fit_sphere(points: &[[f32; 3]]) -> Option<([f64; 3], f64, f64)> {
    // Centre the data so the normal equations stay well conditioned.
    let n = points.len() as f64;
    let shift = [0, 1, 2].map(|k| points.iter().map(|p| f64::from(p[k])).sum::<f64>() / n);
    let local: Vec<Vector3<f64>> = points
        .iter()
        .map(|p| {
            Vector3::new(
                f64::from(p[0]) - shift[0],
                f64::from(p[1]) - shift[1],
                f64::from(p[2]) - shift[2],
            )
        })
        .collect();
    // |p|^2 = 2 c·p + (r^2 - |c|^2): linear in (c, k).
    let mut ata = Matrix4::<f64>::zeros();
    let mut atb = Vector4::<f64>::zeros();
    for p in &local {
        let row = Vector4::new(2.0 * p.x, 2.0 * p.y, 2.0 * p.z, 1.0);
        ata += row * row.transpose();
        atb += row * p.norm_squared();
    }
    let sol = ata.lu().solve(&atb)?;
    let mut c = Vector3::new(sol[0], sol[1], sol[2]);
    let r2 = sol[3] + c.norm_squared();
    if !(r2.is_finite() && r2 > 0.0) {
        return None;
    }
    let mut r = r2.sqrt();
    for _ in 0..10 {
        let mut jtj = Matrix4::<f64>::zeros();
        let mut jtr = Vector4::<f64>::zeros();
        for p in &local {
            let d = p - c;
            let dist = d.norm();
            if dist < 1e-12 {
                continue;
            }
            let u = d / dist;
            let j = Vector4::new(-u.x, -u.y, -u.z, -1.0);
            let res = dist - r;
            jtj += j * j.transpose();
            jtr += j * res;
        }
        let Some(step) = jtj.lu().solve(&(-jtr)) else {
            break;
        };
        c += Vector3::new(step[0], step[1], step[2]);
        r += step[3];
        if step.norm() < 1e-9 {
            break;
        }
    }
    if !(r.is_finite() && r > 0.0) {
        return None;
    }
    let rms = (local
        .iter()
        .map(|p| ((p - c).norm() - r).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    Some(([c.x + shift[0], c.y + shift[1], c.z + shift[2]], r, rms))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_cap_gives_its_centre() {
        let (c, r) = ([0.1, 0.05, 1.0], 0.04);
        let mut pts = Vec::new();
        // The half facing the camera at the origin (negative z side of the centre).
        for i in 0..30 {
            for j in 0..30 {
                let theta = std::f64::consts::PI * (0.5 + 0.5 * f64::from(i) / 29.0);
                let phi = 2.0 * std::f64::consts::PI * f64::from(j) / 30.0;
                let d = [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ];
                pts.push([0, 1, 2].map(|k| (c[k] + r * d[k]) as f32));
            }
        }
        let (center, radius, rms) = fit_sphere(&pts).expect("fits");
        assert!((radius - r).abs() < 1e-5 && rms < 1e-5);
        assert!(
            (0..3).all(|k| (center[k] - c[k]).abs() < 1e-5),
            "{center:?}"
        );
    }
}
