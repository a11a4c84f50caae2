//! Radius search over a cloud's points, shared by clustering, normals and support fitting.

use crate::kdtree::KdTree;

#[derive(Debug, Clone)]
pub struct NeighbourIndex<'a> {
    tree: KdTree,
    points: &'a [[f32; 3]],
}

impl<'a> NeighbourIndex<'a> {
    pub fn new(points: &'a [[f32; 3]]) -> Self {
        NeighbourIndex {
            tree: KdTree::new(points),
            points,
        }
    }

    pub fn points(&self) -> &'a [[f32; 3]] {
        self.points
    }

    /// Replaces `out` with the indices of the points within `radius_m` of `query` (itself
    /// included), unordered.
    pub fn within(&self, query: &[f32; 3], radius_m: f32, out: &mut Vec<u32>) {
        out.clear();
        self.tree.within(query, radius_m, out);
    }

    /// Every unordered pair of distinct points within `radius_m` of each other, once.
    pub fn for_each_pair_within(&self, radius_m: f32, f: impl FnMut(u32, u32)) {
        self.tree.for_each_pair_within(radius_m, f);
    }

    /// The pairs of [`Self::for_each_pair_within`] split into `parts` disjoint shares, for
    /// threads to take one each.
    pub fn for_each_pair_within_part(
        &self,
        radius_m: f32,
        part: usize,
        parts: usize,
        f: impl FnMut(u32, u32),
    ) {
        let leaves = self.tree.leaf_count();
        let range = leaves * part / parts..leaves * (part + 1) / parts;
        self.tree.for_each_pair_within_from(range, radius_m, f);
    }
}
