//! Two round objects standing side by side, their tops at one height, are one smooth surface
//! with a notch where they touch: no crease and no concave groove separates them at the
//! normals' scale. Seen from the camera, though, their outline is two discs joined by a waist.
//! Here each cluster's footprint in the image (its points on a grid of the voxel leaf at the
//! cluster's depth) is cut along the watershed of its distance to the footprint's edge,
//! wherever that distance falls between two peaks by at least `min_depth_m`: the classic split
//! of touching discs. A box, a banana or a mug's ring has no such dip and stays whole. A bite
//! that a nearer object takes out of a footprint is not an edge: the object goes on behind it,
//! so the occluder's cells inside the footprint's hull count as footprint.

use crate::disjoint::DisjointSets;
use crate::floor::{convex_hull, inside};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

/// Clusters (indices into `points`, in the camera's frame) with every cluster cut at its
/// footprint's waists; a part under `min_part_points` stays with the part it touches most.
pub fn split_at_waists(
    clusters: Vec<Vec<u32>>,
    points: &[[f32; 3]],
    cell_m: f64,
    min_depth_m: f64,
    min_part_points: usize,
) -> Vec<Vec<u32>> {
    let mut owner = vec![usize::MAX; points.len()];
    for (c, cluster) in clusters.iter().enumerate() {
        for &i in cluster {
            owner[i as usize] = c;
        }
    }
    let mut out = Vec::with_capacity(clusters.len());
    for (c, cluster) in clusters.into_iter().enumerate() {
        let depth_sum: f64 = cluster
            .iter()
            .map(|&i| f64::from(points[i as usize][2]))
            .sum();
        let depth = depth_sum / cluster.len().max(1) as f64;
        let in_front = cluster.iter().all(|&i| points[i as usize][2] > 1e-3);
        if cluster.len() < 2 * min_part_points || !in_front {
            out.push(cluster);
            continue;
        }
        // Image coordinates, in metres at the cluster's depth.
        let cell_of = |p: &[f32; 3]| {
            let s = depth / f64::from(p[2]) / cell_m;
            (
                (f64::from(p[0]) * s).floor() as i32,
                (f64::from(p[1]) * s).floor() as i32,
            )
        };
        let cells: Vec<(i32, i32)> = cluster
            .iter()
            .map(|&i| cell_of(&points[i as usize]))
            .collect();
        let hull = convex_hull(
            cells
                .iter()
                .map(|&(x, y)| [f64::from(x), f64::from(y)])
                .collect(),
        );
        let occluded: Vec<(i32, i32)> = points
            .iter()
            .enumerate()
            .filter(|&(i, p)| owner[i] != c && p[2] > 1e-3 && f64::from(p[2]) < depth)
            .map(|(_, p)| cell_of(p))
            .filter(|&(x, y)| inside(&hull, [f64::from(x), f64::from(y)]))
            .collect();
        let basins = Basins::of(&cells, &occluded, min_depth_m / cell_m);
        if basins.count < 2 {
            out.push(cluster);
            continue;
        }
        out.extend(merge_small_parts(
            &basins,
            &cells,
            &cluster,
            min_part_points,
        ));
    }
    out
}

/// A part too small to stand as an object goes back to the neighbouring part it touches most.
fn merge_small_parts(
    basins: &Basins,
    cells: &[(i32, i32)],
    cluster: &[u32],
    min_part_points: usize,
) -> Vec<Vec<u32>> {
    let n = basins.count;
    let mut size = vec![0usize; n];
    for &c in cells {
        size[basins.at(c) as usize] += 1;
    }
    // Borders between basins, counted over the grid; basins of occluding cells only hold no
    // points and join nothing.
    let mut touching: HashMap<(usize, usize), u32> = HashMap::new();
    for (k, &b) in basins.label.iter().enumerate() {
        if b == NONE || size[b as usize] == 0 {
            continue;
        }
        let (x, y) = (k % basins.w, k / basins.w);
        for (dx, dy) in [(1isize, 0isize), (0, 1), (1, 1), (-1, 1)] {
            let (nx, ny) = (x as isize + dx, y as isize + dy);
            if nx < 0 || nx >= basins.w as isize || ny >= basins.h as isize {
                continue;
            }
            let c = basins.label[ny as usize * basins.w + nx as usize];
            if c != NONE && c != b && size[c as usize] > 0 {
                let (a, c) = (b as usize, c as usize);
                *touching.entry((a.min(c), a.max(c))).or_default() += 1;
            }
        }
    }
    let borders: Vec<(usize, usize, u32)> =
        touching.into_iter().map(|((a, b), n)| (a, b, n)).collect();
    let mut sets = DisjointSets::new(n);
    sets.absorb_small(&mut size, &borders, min_part_points);
    let mut groups: HashMap<usize, Vec<u32>> = HashMap::new();
    for (k, &c) in cells.iter().enumerate() {
        let part = basins.at(c) as usize;
        groups.entry(sets.find(part)).or_default().push(cluster[k]);
    }
    let mut groups: Vec<Vec<u32>> = groups.into_values().collect();
    groups.sort_by_key(|g| g[0]);
    groups
}

const NONE: u32 = u32::MAX;

/// The footprint's grid, with each cell's basin (`NONE` outside the footprint).
struct Basins {
    w: usize,
    h: usize,
    origin: (i32, i32),
    label: Vec<u32>,
    count: usize,
}

impl Basins {
    /// The basin of a cell of the footprint.
    fn at(&self, (x, y): (i32, i32)) -> u32 {
        let (gx, gy) = ((x - self.origin.0) as usize, (y - self.origin.1) as usize);
        self.label[gy * self.w + gx]
    }

    /// The footprint of `cells` and `occluded`, closed by one cell (so that gaps between
    /// projected points, which an oblique view leaves, are not edges) and with its holes filled
    /// (a mug's ring is as wide as the mug), flooded from the peaks of its distance to the edge
    /// whose dynamic (how far the distance falls before their flood meets a higher peak's) is
    /// at least `min_depth` cells, deepest cells first.
    fn of(cells: &[(i32, i32)], occluded: &[(i32, i32)], min_depth: f64) -> Basins {
        let (mut x0, mut y0, mut x1, mut y1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
        for &(x, y) in cells {
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        // A margin of two cells keeps the dilation inside and the outside connected.
        let origin = (x0 - 2, y0 - 2);
        let (w, h) = ((x1 - x0 + 5) as usize, (y1 - y0 + 5) as usize);
        let mut grid = vec![false; w * h];
        for &(x, y) in cells.iter().chain(occluded) {
            let (gx, gy) = (x - origin.0, y - origin.1);
            if gx >= 2 && gy >= 2 && (gx as usize) < w - 2 && (gy as usize) < h - 2 {
                grid[gy as usize * w + gx as usize] = true;
            }
        }
        let inside = close_and_fill(&grid, w, h);
        let depth = chamfer_depth(&inside, w, h);

        // Peaks' dynamics, by flooding from the top with a union-find over the cells.
        let mut order: Vec<usize> = (0..w * h).filter(|&k| inside[k]).collect();
        order.sort_by(|&a, &b| depth[b].total_cmp(&depth[a]).then(a.cmp(&b)));
        let mut sets = DisjointSets::new(w * h);
        let mut peak_of = vec![usize::MAX; w * h];
        let mut flooded = vec![false; w * h];
        let mut markers = Vec::new();
        for &k in &order {
            let mut roots: Vec<usize> = neighbours(k, w, h)
                .filter(|&j| flooded[j])
                .map(|j| sets.find(j))
                .collect();
            flooded[k] = true;
            roots.sort_unstable();
            roots.dedup();
            roots.sort_by(|&a, &b| {
                depth[peak_of[b]]
                    .total_cmp(&depth[peak_of[a]])
                    .then(peak_of[a].cmp(&peak_of[b]))
            });
            let Some(&highest) = roots.first() else {
                peak_of[k] = k;
                continue;
            };
            let top = peak_of[highest];
            for &r in &roots[1..] {
                if depth[peak_of[r]] - depth[k] >= min_depth {
                    markers.push(peak_of[r]);
                }
            }
            for &r in &roots {
                sets.union(r, k);
            }
            let root = sets.find(k);
            peak_of[root] = top;
        }
        let mut label = vec![NONE; w * h];
        if markers.is_empty() {
            for &k in &order {
                label[k] = 0;
            }
            return Basins {
                w,
                h,
                origin,
                label,
                count: 1,
            };
        }
        // The highest peak of each piece of footprint (one, unless the projection falls apart).
        for &k in &order {
            if sets.find(k) == k {
                markers.push(peak_of[k]);
            }
        }
        // Flood from the markers, deepest cells first: each cell takes the basin that reaches
        // it first.
        let mut heap = BinaryHeap::new();
        for (b, &m) in markers.iter().enumerate() {
            label[m] = b as u32;
            heap.push((Depth(depth[m]), Reverse(m)));
        }
        while let Some((_, Reverse(k))) = heap.pop() {
            for j in neighbours(k, w, h) {
                if inside[j] && label[j] == NONE {
                    label[j] = label[k];
                    heap.push((Depth(depth[j]), Reverse(j)));
                }
            }
        }
        Basins {
            w,
            h,
            origin,
            label,
            count: markers.len(),
        }
    }
}

/// The 8 neighbours of cell `k` inside a `w` x `h` grid.
fn neighbours(k: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = ((k % w) as isize, (k / w) as isize);
    [
        (-1, -1),
        (0, -1),
        (1, -1),
        (-1, 0),
        (1, 0),
        (-1, 1),
        (0, 1),
        (1, 1),
    ]
    .into_iter()
    .filter_map(move |(dx, dy)| {
        let (nx, ny) = (x + dx, y + dy);
        (nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h)
            .then(|| ny as usize * w + nx as usize)
    })
}

/// Closing by one cell (dilate, then erode), then every cell the border cannot reach.
fn close_and_fill(grid: &[bool], w: usize, h: usize) -> Vec<bool> {
    let dilated: Vec<bool> = (0..w * h)
        .map(|k| grid[k] || neighbours(k, w, h).any(|j| grid[j]))
        .collect();
    let closed: Vec<bool> = (0..w * h)
        .map(|k| dilated[k] && neighbours(k, w, h).all(|j| dilated[j]))
        .collect();
    let mut outside = vec![false; w * h];
    let mut stack = vec![0usize];
    outside[0] = true;
    while let Some(k) = stack.pop() {
        let (x, y) = (k % w, k / w);
        let next = [
            (x > 0).then(|| k - 1),
            (x + 1 < w).then(|| k + 1),
            (y > 0).then(|| k - w),
            (y + 1 < h).then(|| k + w),
        ];
        for j in next.into_iter().flatten() {
            if !closed[j] && !outside[j] {
                outside[j] = true;
                stack.push(j);
            }
        }
    }
    outside.iter().map(|&o| !o).collect()
}

/// Each cell's distance to the nearest cell outside, in cells, by the two-pass chamfer with
/// steps 1 and √2 (within 8 % of the Euclidean distance).
fn chamfer_depth(inside: &[bool], w: usize, h: usize) -> Vec<f64> {
    const DIAGONAL: f64 = std::f64::consts::SQRT_2;
    let mut d: Vec<f64> = inside
        .iter()
        .map(|&i| if i { f64::INFINITY } else { 0.0 })
        .collect();
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            if d[k] == 0.0 {
                continue;
            }
            let mut best = d[k];
            if x > 0 {
                best = best.min(d[k - 1] + 1.0);
            }
            if y > 0 {
                best = best.min(d[k - w] + 1.0);
                if x > 0 {
                    best = best.min(d[k - w - 1] + DIAGONAL);
                }
                if x + 1 < w {
                    best = best.min(d[k - w + 1] + DIAGONAL);
                }
            }
            d[k] = best;
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let k = y * w + x;
            if d[k] == 0.0 {
                continue;
            }
            let mut best = d[k];
            if x + 1 < w {
                best = best.min(d[k + 1] + 1.0);
            }
            if y + 1 < h {
                best = best.min(d[k + w] + 1.0);
                if x + 1 < w {
                    best = best.min(d[k + w + 1] + DIAGONAL);
                }
                if x > 0 {
                    best = best.min(d[k + w - 1] + DIAGONAL);
                }
            }
            d[k] = best;
        }
    }
    d
}

/// A distance ordered for the flood's heap (never NaN: distances between cells).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Depth(f64);

impl Eq for Depth {}

impl PartialOrd for Depth {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Depth {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_shapes::disc;

    fn one_cluster(points: &[[f32; 3]]) -> Vec<Vec<u32>> {
        vec![(0..points.len() as u32).collect()]
    }

    #[test]
    fn two_touching_cans_are_cut_apart_at_their_waist() {
        let left = disc([0.0, 0.0], 0.033, 1.18);
        let right = disc([0.066, 0.0], 0.033, 1.18);
        let points: Vec<[f32; 3]> = left.iter().chain(&right).copied().collect();
        let out = split_at_waists(one_cluster(&points), &points, 0.005, 0.012, 50);
        assert_eq!(
            out.len(),
            2,
            "{:?}",
            out.iter().map(Vec::len).collect::<Vec<_>>()
        );
        for part in &out {
            let mean_x: f32 =
                part.iter().map(|&i| points[i as usize][0]).sum::<f32>() / part.len() as f32;
            assert!(
                (mean_x - 0.0).abs() < 0.006 || (mean_x - 0.066).abs() < 0.006,
                "a part's centre is at x = {mean_x}"
            );
        }
    }

    #[test]
    fn a_box_top_and_a_ring_stay_whole() {
        let mut top = Vec::new();
        for i in 0..40 {
            for j in 0..24 {
                top.push([0.005 * i as f32, 0.005 * j as f32, 1.1]);
            }
        }
        assert_eq!(
            split_at_waists(one_cluster(&top), &top, 0.005, 0.012, 50).len(),
            1
        );
        let ring: Vec<[f32; 3]> = disc([0.0, 0.0], 0.05, 1.2)
            .into_iter()
            .filter(|p| p[0].hypot(p[1]) > 0.04)
            .collect();
        assert_eq!(
            split_at_waists(one_cluster(&ring), &ring, 0.005, 0.012, 50).len(),
            1
        );
    }

    #[test]
    fn a_bite_taken_by_a_nearer_object_is_not_a_waist() {
        // A box top with a can standing on it, nearer the camera, hiding a strip across it.
        let mut top = Vec::new();
        for i in 0..40 {
            for j in 0..24 {
                let x = 0.005 * i as f32;
                if !(0.08..0.12).contains(&x) || j < 6 {
                    top.push([x, 0.005 * j as f32, 1.1]);
                }
            }
        }
        let can = disc([0.1, 0.06], 0.03, 0.95);
        let points: Vec<[f32; 3]> = top.iter().chain(&can).copied().collect();
        let clusters = vec![
            (0..top.len() as u32).collect(),
            (top.len() as u32..points.len() as u32).collect(),
        ];
        let out = split_at_waists(clusters.clone(), &points, 0.005, 0.012, 50);
        assert_eq!(out, clusters);
        // Without the can, the strip is a real gap's waist and the top is cut.
        let alone = split_at_waists(one_cluster(&top), &top, 0.005, 0.012, 50);
        assert_eq!(alone.len(), 2);
    }

    #[test]
    fn a_small_part_stays_with_its_neighbour() {
        let big = disc([0.0, 0.0], 0.05, 1.2);
        // A lemon against a bowl, joined by a bridge of points one row wide.
        let small = disc([0.095, 0.0], 0.03, 1.2);
        let bridge = [[0.055, 0.0, 1.2], [0.06, 0.0, 1.2]];
        let points: Vec<[f32; 3]> = big.iter().chain(&small).chain(&bridge).copied().collect();
        assert!(small.len() < 150);
        let out = split_at_waists(one_cluster(&points), &points, 0.005, 0.012, 150);
        assert_eq!(out.len(), 1);
        let split = split_at_waists(one_cluster(&points), &points, 0.005, 0.012, 20);
        assert_eq!(split.len(), 2);
    }
}
