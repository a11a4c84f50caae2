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
