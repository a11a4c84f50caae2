//! Pieces of an object that touch nothing else of it: a standing bottle's cap, seen from above,
//! is a disc a neck's height over the shoulder, and the neck's walls face away from the camera,
//! so no point bridges the two. Nothing floats: a fragment too small to be an object that lies
//! over another cluster's footprint (the convex hull of its points projected on the plane),
//! and higher than that cluster's points on average, is part of it.

use crate::floor::{convex_hull, inside};
use crate::geometry::Plane;

/// Clusters (indices into `points`) with each floating fragment, under `max_fragment_points`
/// points, merged into the cluster it stands over; over two footprints, into the one whose
/// points are on average highest (the one right under it). The rest are returned unchanged.
pub fn attach_floating(
    mut clusters: Vec<Vec<u32>>,
    points: &[[f32; 3]],
    plane: &Plane,
    max_fragment_points: usize,
) -> Vec<Vec<u32>> {
    let in_plane = plane.in_plane();
    let flat = |p: &[f32; 3]| in_plane(p.map(f64::from));
    let mean_height = |c: &[u32]| {
        c.iter()
            .map(|&i| plane.signed_distance(points[i as usize]))
            .sum::<f64>()
            / c.len().max(1) as f64
    };
    let is_fragment = |c: &[u32]| !c.is_empty() && c.len() < max_fragment_points;
    let hulls: Vec<Option<Vec<[f64; 2]>>> = clusters
        .iter()
        .map(|c| {
            (!is_fragment(c))
                .then(|| convex_hull(c.iter().map(|&i| flat(&points[i as usize])).collect()))
        })
        .collect();
    let heights: Vec<f64> = clusters.iter().map(|c| mean_height(c)).collect();

    let mut owner: Vec<Option<usize>> = vec![None; clusters.len()];
    for (f, fragment) in clusters.iter().enumerate() {
        if !is_fragment(fragment) {
            continue;
        }
        let n = fragment.len() as f64;
        let centre = fragment
            .iter()
            .map(|&i| flat(&points[i as usize]))
            .fold([0.0; 2], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
        owner[f] = hulls
            .iter()
            .enumerate()
            .filter(|(g, hull)| {
                hull.as_ref()
                    .is_some_and(|h| inside(h, centre) && heights[f] > heights[*g])
            })
            .max_by(|(a, _), (b, _)| heights[*a].total_cmp(&heights[*b]).then(b.cmp(a)))
            .map(|(g, _)| g);
    }
    // Owners are never fragments themselves, so no move depends on another.
    for (f, to) in owner.iter().enumerate() {
        if let Some(g) = *to {
            let moved = std::mem::take(&mut clusters[f]);
            clusters[g].extend(moved);
        }
    }
    clusters.retain(|c| !c.is_empty());
    clusters
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_shapes::disc;

    #[test]
    fn a_cap_over_its_bottle_joins_it_and_a_small_neighbour_stays() {
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            offset: 0.0,
        };
        let body = disc([0.0, 0.0], 0.035, 0.17);
        let cap = disc([0.002, 0.0], 0.012, 0.21);
        let lemon = disc([0.08, 0.0], 0.02, 0.05);
        let points: Vec<[f32; 3]> = body.iter().chain(&cap).chain(&lemon).copied().collect();
        let ids = |from: usize, n: usize| (from as u32..(from + n) as u32).collect::<Vec<_>>();
        let clusters = vec![
            ids(0, body.len()),
            ids(body.len(), cap.len()),
            ids(body.len() + cap.len(), lemon.len()),
        ];
        assert!(cap.len() < 30 && lemon.len() < 60 && body.len() > 60);
        let out = attach_floating(clusters, &points, &plane, 60);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].len(), body.len() + cap.len());
        assert_eq!(out[1].len(), lemon.len());
    }

    #[test]
    fn a_fragment_under_a_cluster_is_not_attached() {
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            offset: 0.0,
        };
        let top = disc([0.0, 0.0], 0.035, 0.17);
        let low = disc([0.0, 0.0], 0.01, 0.02);
        let points: Vec<[f32; 3]> = top.iter().chain(&low).copied().collect();
        let clusters = vec![
            (0..top.len() as u32).collect(),
            (top.len() as u32..points.len() as u32).collect(),
        ];
        let out = attach_floating(clusters, &points, &plane, 30);
        assert_eq!(out.len(), 2);
    }
}
