//! A bowl or a mug seen from the side falls into two pieces: the outer wall below the near rim,
//! and, beyond that rim, the inside. Between them the line of sight passes over the rim, so
//! no point lies between the two (2 to 4 cm apart on the mOSD scans). What the two pieces share
//! is their rim: the top edge of each is an arc of one circle, at one height above the table.
//! Two clusters whose top edges, taken together, lie on one circle of a bowl's size, with
//! both clusters inside it, are one object. Two cans' lids are discs, not arcs, and a box's
//! top edge is straight: neither fits.

use crate::error::{Error, Result};
use crate::geometry::{Plane, fit_circle};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RimConfig {
    /// Largest gap between the two pieces, metres (default: `0.06`).
    pub max_gap_m: f64,
    /// The band under a cluster's top that is its top edge, metres (default: `0.012`).
    pub band_m: f64,
    /// Radii a rim may have, metres (default: `0.03` to `0.15`).
    pub radius_range_m: [f64; 2],
    /// Largest RMS distance of the edges' points from the circle, metres (default: `0.004`).
    pub max_rms_m: f64,
    /// Smallest arc each piece's edge must span around the circle's centre, degrees
    /// (default: `60`).
    pub min_arc_deg: f64,
}

impl Default for RimConfig {
    fn default() -> Self {
        RimConfig {
            max_gap_m: 0.06,
            band_m: 0.012,
            radius_range_m: [0.03, 0.15],
            max_rms_m: 0.004,
            min_arc_deg: 60.0,
        }
    }
}

impl RimConfig {
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("max_gap_m", self.max_gap_m),
            ("band_m", self.band_m),
            ("max_rms_m", self.max_rms_m),
            ("min_arc_deg", self.min_arc_deg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::config(
                    format!("clustering.separate.rim.{name}"),
                    format!("must be positive, got {v}"),
                ));
            }
        }
        let [lo, hi] = self.radius_range_m;
        if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi) {
            return Err(Error::config(
                "clustering.separate.rim.radius_range_m",
                format!(
                    "must be [smallest, largest] with 0 < smallest < largest, got [{lo}, {hi}]"
                ),
            ));
        }
        Ok(())
    }
}

/// Clusters (indices into `points`) with the pieces of each rimmed object joined.
pub fn join_rims(
    mut clusters: Vec<Vec<u32>>,
    points: &[[f32; 3]],
    plane: &Plane,
    min_points: usize,
    config: &RimConfig,
) -> Vec<Vec<u32>> {
    let in_plane = plane.in_plane();
    let flat = |p: &[f32; 3]| in_plane(p.map(f64::from));
    let edges: Vec<Option<(f64, Vec<[f64; 2]>)>> = clusters
        .iter()
        .map(|c| {
            if c.len() < min_points {
                return None;
            }
            let mut heights: Vec<f64> = c
                .iter()
                .map(|&i| plane.signed_distance(points[i as usize]))
                .collect();
            let k = (heights.len() * 98 / 100).min(heights.len() - 1);
            let top = *heights.select_nth_unstable_by(k, f64::total_cmp).1;
            let edge = c
                .iter()
                .filter(|&&i| plane.signed_distance(points[i as usize]) >= top - config.band_m)
                .map(|&i| flat(&points[i as usize]))
                .collect();
            Some((top, edge))
        })
        .collect();
    let footprints: Vec<Vec<[f64; 2]>> = clusters
        .iter()
        .map(|c| c.iter().map(|&i| flat(&points[i as usize])).collect())
        .collect();

    let mut into: Vec<usize> = (0..clusters.len()).collect();
    for a in 0..clusters.len() {
        for b in a + 1..clusters.len() {
            let (Some((top_a, edge_a)), Some((top_b, edge_b))) = (&edges[a], &edges[b]) else {
                continue;
            };
            if into[a] != a || into[b] != b || (top_a - top_b).abs() > config.band_m {
                continue;
            }
            let both: Vec<[f64; 2]> = edge_a.iter().chain(edge_b).copied().collect();
            let Some((centre, radius, rms)) = circle_and_rms(&both) else {
                continue;
            };
            let [r_min, r_max] = config.radius_range_m;
            let inside_circle = |pts: &[[f64; 2]]| {
                pts.iter()
                    .all(|p| (p[0] - centre[0]).hypot(p[1] - centre[1]) <= radius + config.band_m)
            };
            let min_arc = config.min_arc_deg.to_radians();
            if (r_min..=r_max).contains(&radius)
                && rms <= config.max_rms_m
                && arc_span(edge_a, centre) >= min_arc
                && arc_span(edge_b, centre) >= min_arc
                && inside_circle(&footprints[a])
                && inside_circle(&footprints[b])
                && within(&footprints[a], &footprints[b], config.max_gap_m)
            {
                into[b] = a;
            }
        }
    }
    for b in 0..clusters.len() {
        let a = into[b];
        if a != b {
            let moved = std::mem::take(&mut clusters[b]);
            clusters[a].extend(moved);
        }
    }
    clusters.retain(|c| !c.is_empty());
    clusters
}

/// Whether some point of `a` is within `gap` of some point of `b` (both projected).
fn within(a: &[[f64; 2]], b: &[[f64; 2]], gap: f64) -> bool {
    let bounds = |pts: &[[f64; 2]]| {
        pts.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |m, p| {
                [
                    m[0].min(p[0]),
                    m[1].min(p[1]),
                    m[2].max(p[0]),
                    m[3].max(p[1]),
                ]
            },
        )
    };
    let (ba, bb) = (bounds(a), bounds(b));
    if ba[0] > bb[2] + gap || bb[0] > ba[2] + gap || ba[1] > bb[3] + gap || bb[1] > ba[3] + gap {
        return false;
    }
    let g2 = gap * gap;
    a.iter().any(|p| {
        b.iter()
            .any(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) <= g2)
    })
}

/// The circle through `pts` (Kåsa's fit) and the RMS of the points' distances from it.
fn circle_and_rms(pts: &[[f64; 2]]) -> Option<([f64; 2], f64, f64)> {
    let (centre, radius) = fit_circle(pts)?;
    let sum: f64 = pts
        .iter()
        .map(|p| ((p[0] - centre[0]).hypot(p[1] - centre[1]) - radius).powi(2))
        .sum();
    Some((centre, radius, (sum / pts.len() as f64).sqrt()))
}

/// The angle around `centre` that `pts` cover: 2π less the widest gap between their bearings.
fn arc_span(pts: &[[f64; 2]], centre: [f64; 2]) -> f64 {
    let mut bearings: Vec<f64> = pts
        .iter()
        .map(|p| (p[1] - centre[1]).atan2(p[0] - centre[0]))
        .collect();
    if bearings.len() < 2 {
        return 0.0;
    }
    bearings.sort_by(f64::total_cmp);
    let mut widest = bearings[0] + std::f64::consts::TAU - bearings[bearings.len() - 1];
    for w in bearings.windows(2) {
        widest = widest.max(w[1] - w[0]);
    }
    std::f64::consts::TAU - widest
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_shapes::disc;

    /// Points of a bowl's wall (radius 5 cm at its foot, 8 cm at its rim 9 cm up) between two
    /// heights and two bearings, degrees.
    fn wall(heights: [f64; 2], bearings: [f64; 2]) -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        for i in 0..=12 {
            let h = heights[0] + (heights[1] - heights[0]) * f64::from(i) / 12.0;
            let r = 0.05 + 0.03 * h / 0.09;
            for j in 0..=30 {
                let a =
                    (bearings[0] + (bearings[1] - bearings[0]) * f64::from(j) / 30.0).to_radians();
                pts.push([(r * a.cos()) as f32, (r * a.sin()) as f32, h as f32]);
            }
        }
        pts
    }

    #[test]
    fn a_bowls_outer_wall_and_inside_are_one_object_and_two_lids_are_two() {
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            offset: 0.0,
        };
        let outer = wall([0.03, 0.09], [-150.0, -30.0]);
        let inside = wall([0.01, 0.09], [20.0, 160.0]);
        let left = disc([0.3, 0.0], 0.033, 0.12);
        let right = disc([0.366, 0.0], 0.033, 0.12);
        let mut points = Vec::new();
        let mut clusters = Vec::new();
        for piece in [&outer, &inside, &left, &right] {
            let from = points.len() as u32;
            points.extend_from_slice(piece);
            clusters.push((from..points.len() as u32).collect::<Vec<u32>>());
        }
        let out = join_rims(clusters, &points, &plane, 30, &RimConfig::default());
        let sizes: Vec<usize> = out.iter().map(Vec::len).collect();
        assert_eq!(
            sizes,
            vec![outer.len() + inside.len(), left.len(), right.len()]
        );
    }

    #[test]
    fn a_bad_radius_range_is_refused_by_name() {
        let config = RimConfig {
            radius_range_m: [0.2, 0.1],
            ..Default::default()
        };
        let err = config.validate().unwrap_err().to_string();
        assert!(
            err.contains("clustering.separate.rim.radius_range_m"),
            "{err}"
        );
        RimConfig::default().validate().expect("defaults are valid");
    }

    #[test]
    fn a_circle_is_fitted_exactly() {
        let pts: Vec<[f64; 2]> = (0..20)
            .map(|k| {
                let a = 0.2 * f64::from(k);
                [0.3 + 0.08 * a.cos(), -0.1 + 0.08 * a.sin()]
            })
            .collect();
        let (centre, radius, rms) = circle_and_rms(&pts).expect("fits");
        assert!((centre[0] - 0.3).abs() < 1e-9 && (centre[1] + 0.1).abs() < 1e-9);
        assert!((radius - 0.08).abs() < 1e-9 && rms < 1e-9);
        assert!((arc_span(&pts, centre) - 3.8).abs() < 1e-9);
    }
}
