//! Union-find over `0..n`, the merge structure of clustering and segment merging.

#[derive(Debug, Clone)]
pub struct DisjointSets {
    parent: Vec<u32>,
}

impl DisjointSets {
    pub fn new(n: usize) -> Self {
        DisjointSets {
            parent: (0..n as u32).collect(),
        }
    }

    pub fn find(&mut self, x: usize) -> usize {
        let mut x = x as u32;
        while self.parent[x as usize] != x {
            // Path halving: every other node on the way points to its grandparent.
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x as usize
    }

    pub fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            // The smaller root wins, so the result does not depend on the order of unions.
            let (lo, hi) = (ra.min(rb), ra.max(rb));
            self.parent[hi] = lo as u32;
        }
    }
}

impl DisjointSets {
    /// Merges each group under `min_size` points, smallest first, into the neighbouring group
    /// it shares the most border with (ties: the lower root). `size` holds each root's point
    /// count and is kept up to date; `borders` are `(a, b, count)` between members of any
    /// groups. A group that has grown past `min_size` by absorbing others stays itself, and one
    /// with no neighbour stays alone.
    pub fn absorb_small(
        &mut self,
        size: &mut [usize],
        borders: &[(usize, usize, u32)],
        min_size: usize,
    ) {
        let mut small: Vec<usize> = (0..size.len())
            .filter(|&g| self.find(g) == g && size[g] > 0 && size[g] < min_size)
            .collect();
        small.sort_by_key(|&g| (size[g], g));
        for g in small {
            let root = self.find(g);
            if size[root] >= min_size {
                continue;
            }
            let mut shared: std::collections::HashMap<usize, u32> = Default::default();
            for &(a, b, count) in borders {
                let (ra, rb) = (self.find(a), self.find(b));
                if ra == root && rb != root {
                    *shared.entry(rb).or_default() += count;
                } else if rb == root && ra != root {
                    *shared.entry(ra).or_default() += count;
                }
            }
            let best = shared
                .into_iter()
                .max_by_key(|&(to, count)| (count, std::cmp::Reverse(to)))
                .map(|(to, _)| to);
            if let Some(to) = best {
                let merged = size[root] + size[to];
                self.union(root, to);
                let new_root = self.find(root);
                size[new_root] = merged;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unions_are_order_independent() {
        let mut a = DisjointSets::new(6);
        a.union(4, 5);
        a.union(1, 4);
        a.union(2, 3);
        let mut b = DisjointSets::new(6);
        b.union(1, 5);
        b.union(3, 2);
        b.union(5, 4);
        let roots = |s: &mut DisjointSets| (0..6).map(|i| s.find(i)).collect::<Vec<_>>();
        assert_eq!(roots(&mut a), vec![0, 1, 2, 2, 1, 1]);
        assert_eq!(roots(&mut a), roots(&mut b));
    }
}
