//! A static 3-D KD-tree for fixed-radius neighbour search, the query clustering and normal
//! estimation make tens of thousands of times per frame.
//!
//! Built once over a slice of points: nodes split at the median of their widest axis, down to
//! leaves of at most `LEAF` points stored contiguously (coordinates in leaf order, so a leaf
//! scan reads consecutive memory). Queries write into a caller's buffer, so a flood fill over
//! a cloud allocates nothing per query. On our clouds it answers radius queries about twice
//! as fast as kiddo's immutable tree (`cargo bench --bench kdtree`).

const LEAF: usize = 16;

#[derive(Debug, Clone, Copy)]
enum Node {
    /// Children: indices into `nodes`; `left` holds coordinates at or below `value`.
    Split {
        axis: u8,
        value: f32,
        left: u32,
        right: u32,
    },
    /// Index into `leaves`.
    Leaf { leaf: u32 },
}

/// A leaf's range in leaf order and the bounding box of its points.
#[derive(Debug, Clone, Copy)]
struct LeafBox {
    start: u32,
    end: u32,
    lo: [f32; 3],
    hi: [f32; 3],
}

#[derive(Debug, Clone)]
pub struct KdTree {
    nodes: Vec<Node>,
    /// Leaves in leaf order (ascending `start`).
    leaves: Vec<LeafBox>,
    /// Coordinates in leaf order.
    xyz: Vec<[f32; 3]>,
    /// Original index of each leaf-ordered point.
    index: Vec<u32>,
}

impl KdTree {
    pub fn new(points: &[[f32; 3]]) -> Self {
        let mut entries: Vec<([f32; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (*p, i as u32))
            .collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        let mut leaves = Vec::with_capacity(points.len() / LEAF + 1);
        if !entries.is_empty() {
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            for p in points {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            build(&mut entries, 0, (lo, hi), &mut nodes, &mut leaves);
        }
        KdTree {
            nodes,
            leaves,
            xyz: entries.iter().map(|e| e.0).collect(),
            index: entries.iter().map(|e| e.1).collect(),
        }
    }

    pub fn len(&self) -> usize {
        self.xyz.len()
    }

    pub fn is_empty(&self) -> bool {
        self.xyz.is_empty()
    }

    /// Appends to `out` the original indices of the points within `radius` of `query`
    /// (inclusive), in no particular order.
    pub fn within(&self, query: &[f32; 3], radius: f32, out: &mut Vec<u32>) {
        if self.nodes.is_empty() {
            return;
        }
        let r2 = radius * radius;
        let mut stack: [u32; 64] = [0; 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            match self.nodes[stack[top] as usize] {
                Node::Leaf { leaf } => {
                    let LeafBox { start, end, .. } = self.leaves[leaf as usize];
                    for k in start as usize..end as usize {
                        let p = self.xyz[k];
                        let (dx, dy, dz) = (p[0] - query[0], p[1] - query[1], p[2] - query[2]);
                        if dx * dx + dy * dy + dz * dz <= r2 {
                            out.push(self.index[k]);
                        }
                    }
                }
                Node::Split {
                    axis,
                    value,
                    left,
                    right,
                } => {
                    let d = query[axis as usize] - value;
                    // Near side last, so it is popped first; the far side only if the ball crosses.
                    let (near, far) = if d <= 0.0 {
                        (left, right)
                    } else {
                        (right, left)
                    };
                    if d * d <= r2 {
                        stack[top] = far;
                        top += 1;
                    }
                    stack[top] = near;
                    top += 1;
                }
            }
        }
    }

    /// Calls `f(i, j)` once for every unordered pair of distinct points (original indices)
    /// within `radius` of each other. Works leaf against leaf: one traversal per leaf instead
    /// of one per point, which is what makes whole-cloud connectivity cheap.
    pub fn for_each_pair_within(&self, radius: f32, f: impl FnMut(u32, u32)) {
        self.for_each_pair_within_from(0..self.leaves.len(), radius, f);
    }

    /// Number of leaves; [`Self::for_each_pair_within_from`] splits the work by leaf ranges.
    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }

    /// The pairs whose first point (in leaf order) lies in the given leaves; the ranges of a
    /// partition of `0..leaf_count()` together give every pair once.
    pub fn for_each_pair_within_from(
        &self,
        leaves: std::ops::Range<usize>,
        radius: f32,
        mut f: impl FnMut(u32, u32),
    ) {
        let r2 = radius * radius;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        for li in leaves {
            let leaf = &self.leaves[li];
            let lo = leaf.lo.map(|v| v - radius);
            let hi = leaf.hi.map(|v| v + radius);
            stack.clear();
            stack.push(0);
            while let Some(node) = stack.pop() {
                match self.nodes[node as usize] {
                    Node::Leaf { leaf: other } => {
                        if (other as usize) < li
                            || box_distance2(leaf, &self.leaves[other as usize]) > r2
                        {
                            continue;
                        }
                        let same = other as usize == li;
                        let theirs = &self.leaves[other as usize];
                        for a in leaf.start as usize..leaf.end as usize {
                            let p = self.xyz[a];
                            let from = if same { a + 1 } else { theirs.start as usize };
                            for b in from..theirs.end as usize {
                                let q = self.xyz[b];
                                let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                                if dx * dx + dy * dy + dz * dz <= r2 {
                                    f(self.index[a], self.index[b]);
                                }
                            }
                        }
                    }
                    Node::Split {
                        axis,
                        value,
                        left,
                        right,
                    } => {
                        let a = axis as usize;
                        if lo[a] <= value {
                            stack.push(left);
                        }
                        if hi[a] >= value {
                            stack.push(right);
                        }
                    }
                }
            }
        }
    }
}

fn box_distance2(a: &LeafBox, b: &LeafBox) -> f32 {
    (0..3)
        .map(|k| {
            let gap = (a.lo[k] - b.hi[k]).max(b.lo[k] - a.hi[k]).max(0.0);
            gap * gap
        })
        .sum()
}

/// Builds the subtree over `entries` (which start at `offset` in leaf order) inside the cell
/// `cell_lo..cell_hi`, returning its node index. Splits use the cell, not the points' own
/// bounds, so no level rescans its points; leaves store their points' exact bounds.
fn build(
    entries: &mut [([f32; 3], u32)],
    offset: usize,
    cell: ([f32; 3], [f32; 3]),
    nodes: &mut Vec<Node>,
    leaves: &mut Vec<LeafBox>,
) -> u32 {
    let id = nodes.len() as u32;
    if entries.len() <= LEAF {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (p, _) in entries.iter() {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let (start, end) = (offset as u32, (offset + entries.len()) as u32);
        nodes.push(Node::Leaf {
            leaf: leaves.len() as u32,
        });
        leaves.push(LeafBox { start, end, lo, hi });
        return id;
    }
    let (lo, hi) = cell;
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    let mid = entries.len() / 2;
    entries.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    let value = entries[mid].0[axis];
    nodes.push(Node::Split {
        axis: axis as u8,
        value,
        left: 0,
        right: 0,
    });
    let (left_part, right_part) = entries.split_at_mut(mid);
    let mut left_hi = hi;
    left_hi[axis] = value;
    let mut right_lo = lo;
    right_lo[axis] = value;
    let left = build(left_part, offset, (lo, left_hi), nodes, leaves);
    let right = build(right_part, offset + mid, (right_lo, hi), nodes, leaves);
    nodes[id as usize] = Node::Split {
        axis: axis as u8,
        value,
        left,
        right,
    };
    id
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn radius_queries_match_brute_force() {
        let mut rng = SplitMix64::new(1);
        let mut unit = || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        let mut points: Vec<[f32; 3]> = (0..3000).map(|_| [unit(), unit(), unit() * 0.1]).collect();
        // Duplicates and a coplanar sheet, which make median splits degenerate.
        points.extend(std::iter::repeat_n([0.5, 0.5, 0.05], 40));
        points.extend((0..200).map(|i| [i as f32 * 0.001, 0.2, 0.0]));
        let tree = KdTree::new(&points);
        let mut out = Vec::new();
        for (qi, q) in points.iter().enumerate().step_by(37) {
            for r in [0.0, 0.01, 0.05, 0.2] {
                out.clear();
                tree.within(q, r, &mut out);
                out.sort_unstable();
                let truth: Vec<u32> = (0..points.len() as u32)
                    .filter(|&j| {
                        let p = points[j as usize];
                        (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
                            <= r * r
                    })
                    .collect();
                assert_eq!(out, truth, "query {qi} radius {r}");
            }
        }
    }

    #[test]
    fn pairs_within_match_brute_force() {
        let mut rng = SplitMix64::new(2);
        let mut unit = || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        let mut points: Vec<[f32; 3]> = (0..800)
            .map(|_| [unit() * 0.3, unit() * 0.3, unit() * 0.05])
            .collect();
        points.extend(std::iter::repeat_n([0.1, 0.1, 0.01], 20));
        let tree = KdTree::new(&points);
        let r = 0.02f32;
        let mut pairs = Vec::new();
        tree.for_each_pair_within(r, |i, j| pairs.push((i.min(j), i.max(j))));
        pairs.sort_unstable();
        let mut truth = Vec::new();
        for i in 0..points.len() {
            for j in i + 1..points.len() {
                let (p, q) = (points[i], points[j]);
                if (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2) <= r * r {
                    truth.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(pairs, truth);
    }

    #[test]
    fn empty_and_tiny_trees() {
        let mut out = Vec::new();
        KdTree::new(&[]).within(&[0.0; 3], 1.0, &mut out);
        assert!(out.is_empty());
        KdTree::new(&[[1.0, 1.0, 1.0]]).within(&[1.0, 1.0, 1.5], 0.5, &mut out);
        assert_eq!(out, vec![0]);
    }
}
