//! What the plane removal cut off an object: the floor inside a mug or a bowl lies within the
//! plane's distance threshold of the table, so RANSAC takes it for table, and the object's
//! cluster keeps only its rim and walls, its centroid centimetres too high. Here the plane's
//! inliers that stand a little above the plane and lie inside a cluster's footprint (the
//! convex hull of its points projected on the plane) go back to that cluster, for its shape.
//! Under a box or a can the camera sees no table, so nothing comes back there.

use crate::geometry::Plane;

/// 2D cross product of `o→a` and `o→b`.
fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Convex hull, counter-clockwise, by the monotone chain.
pub fn convex_hull(mut points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    points.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    points.dedup();
    if points.len() < 3 {
        return points;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * points.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Whether `p` is inside the counter-clockwise convex polygon `hull`.
pub fn inside(hull: &[[f64; 2]], p: [f64; 2]) -> bool {
    hull.len() >= 3 && (0..hull.len()).all(|i| cross(hull[i], hull[(i + 1) % hull.len()], p) >= 0.0)
}

/// For each cluster, the plane inliers (`inliers`, points) it gets back: those at least
/// `min_height_m` above `plane` and inside the cluster's footprint. An inlier inside two
/// footprints goes to neither.
pub fn recover_floors(
    clusters: &[Vec<[f32; 3]>],
    inliers: &[[f32; 3]],
    plane: &Plane,
    min_height_m: f64,
) -> Vec<Vec<[f32; 3]>> {
    let in_plane = plane.in_plane();
    let flat = |p: &[f32; 3]| in_plane(p.map(f64::from));
    let hulls: Vec<(Vec<[f64; 2]>, [f64; 4])> = clusters
        .iter()
        .map(|c| {
            let hull = convex_hull(c.iter().map(flat).collect());
            let bounds = hull.iter().fold(
                [
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ],
                |b, p| {
                    [
                        b[0].min(p[0]),
                        b[1].min(p[1]),
                        b[2].max(p[0]),
                        b[3].max(p[1]),
                    ]
                },
            );
            (hull, bounds)
        })
        .collect();
    let mut out = vec![Vec::new(); clusters.len()];
    for p in inliers {
        if plane.signed_distance(*p) < min_height_m {
            continue;
        }
        let q = flat(p);
        let mut owner = None;
        for (k, (hull, b)) in hulls.iter().enumerate() {
            if q[0] < b[0] || q[1] < b[1] || q[0] > b[2] || q[1] > b[3] || !inside(hull, q) {
                continue;
            }
            owner = match owner {
                None => Some(k),
                Some(_) => {
                    owner = None;
                    break;
                }
            };
        }
        if let Some(k) = owner {
            out[k].push(*p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mug_gets_its_floor_back_and_the_table_stays_table() {
        let plane = Plane {
            normal: [0.0, 0.0, 1.0],
            offset: 0.0,
        };
        // A ring (the mug's rim) of radius 4 cm at 10 cm, around the origin.
        let ring: Vec<[f32; 3]> = (0..36)
            .map(|i| {
                let a = f32::from(i as u8) * std::f32::consts::TAU / 36.0;
                [0.04 * a.cos(), 0.04 * a.sin(), 0.1]
            })
            .collect();
        let inliers = vec![
            [0.0, 0.0, 0.006],   // the mug's floor, inside: back
            [0.02, 0.01, 0.007], // inside: back
            [0.2, 0.0, 0.006],   // outside: table
            [0.01, 0.0, 0.001],  // inside but on the table's level: table
        ];
        let got = recover_floors(&[ring], &inliers, &plane, 0.004);
        assert_eq!(got[0], vec![[0.0, 0.0, 0.006], [0.02, 0.01, 0.007]]);
    }

    #[test]
    fn hulls_are_convex_and_hold_their_points() {
        let pts = vec![
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.5, 0.0],
        ];
        let hull = convex_hull(pts);
        assert_eq!(hull.len(), 4);
        assert!(inside(&hull, [0.5, 0.5]));
        assert!(!inside(&hull, [1.5, 0.5]));
    }
}
