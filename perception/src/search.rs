//! Radius search over a cloud with a KD-tree (kiddo's immutable tree: built once, queried
//! from many threads).

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;

pub struct NeighbourIndex<'a> {
    tree: ImmutableKdTree<f32, u32, 3, 32>,
    points: &'a [[f32; 3]],
}

impl std::fmt::Debug for NeighbourIndex<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NeighbourIndex")
            .field("points", &self.points.len())
            .finish()
    }
}

impl<'a> NeighbourIndex<'a> {
    pub fn new(points: &'a [[f32; 3]]) -> Self {
        NeighbourIndex {
            tree: ImmutableKdTree::new_from_slice(points),
            points,
        }
    }

    pub fn points(&self) -> &'a [[f32; 3]] {
        self.points
    }

    /// Indices of the points within `radius_m` of `query` (itself included), unordered.
    pub fn within(&self, query: &[f32; 3], radius_m: f32, out: &mut Vec<u32>) {
        out.clear();
        out.extend(
            self.tree
                .within_unsorted::<SquaredEuclidean>(query, radius_m * radius_m)
                .into_iter()
                .map(|n| n.item),
        );
    }
}
