//! The bake's one union-find (disjoint sets over `0..n`, `u32` ids): union by size,
//! path halving. It serves the in-core MST's Kruskal and components
//! ([`crate::orient`]), a tile's pieces of confident orientation (`tiled::tile`) and
//! the merge's Kruskal over pieces, where each element also carries its parity (a
//! flip) relative to its set's root (`tiled::merge`): [`UnionFind<()>`] carries
//! nothing (a `Vec<()>` takes no memory), [`UnionFind<bool>`] carries the parity.
//!
//! Which element becomes a root is an implementation detail: every caller derives
//! its output from set membership (labels by lowest index or by first appearance,
//! seeds by a key) and from parities relative to a common root, which do not
//! depend on the root chosen.

/// What an element carries relative to its parent: nothing (`()`) or a parity (`bool`).
pub(crate) trait Relation: Copy + Default {
    /// The relation composed along two links (`a → b`, `b → c` gives `a → c`).
    fn then(self, next: Self) -> Self;
}

impl Relation for () {
    #[inline]
    fn then(self, _: ()) {}
}

impl Relation for bool {
    #[inline]
    fn then(self, next: bool) -> bool {
        self ^ next
    }
}

/// Disjoint sets over `0..n`, each element with its relation `R` to its root.
#[derive(Clone, Debug)]
pub(crate) struct UnionFind<R: Relation = ()> {
    parent: Vec<u32>,
    size: Vec<u32>,
    /// Relation of each element to its parent (a root's is `R::default()`).
    rel: Vec<R>,
}

impl<R: Relation> UnionFind<R> {
    /// `n` singletons.
    pub(crate) fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
            rel: vec![R::default(); n],
        }
    }

    /// The root of `x`'s set and `x`'s relation to it.
    #[inline]
    pub(crate) fn find_rel(&mut self, mut x: u32) -> (u32, R) {
        let mut acc = R::default();
        loop {
            let p = self.parent[x as usize];
            if p == x {
                return (x, acc);
            }
            // Halving: `x` skips to its grandparent (a root's relation is the
            // default, so this is right when `p` is the root too).
            let g = self.parent[p as usize];
            let r = self.rel[x as usize].then(self.rel[p as usize]);
            self.rel[x as usize] = r;
            self.parent[x as usize] = g;
            acc = acc.then(r);
            x = g;
        }
    }

    /// The root of `x`'s set.
    #[inline]
    pub(crate) fn find(&mut self, x: u32) -> u32 {
        self.find_rel(x).0
    }

    /// Join the sets of `a` and `b` with `a`'s relation to `b` being `rel`; false
    /// (and nothing changes) when they are one set already.
    #[inline]
    pub(crate) fn union_rel(&mut self, a: u32, b: u32, rel: R) -> bool {
        let (mut ra, mut pa) = self.find_rel(a);
        let (mut rb, mut pb) = self.find_rel(b);
        if ra == rb {
            return false;
        }
        if self.size[ra as usize] < self.size[rb as usize] {
            std::mem::swap(&mut ra, &mut rb);
            std::mem::swap(&mut pa, &mut pb);
        }
        // rb → ra: rb → b (pb, its own inverse for parities) → a (rel) → ra (pa).
        self.parent[rb as usize] = ra;
        self.rel[rb as usize] = pb.then(rel).then(pa);
        self.size[ra as usize] += self.size[rb as usize];
        true
    }
}

impl UnionFind<()> {
    /// Join the sets of `a` and `b`; false when they are one set already.
    #[inline]
    pub(crate) fn union(&mut self, a: u32, b: u32) -> bool {
        self.union_rel(a, b, ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tiny deterministic generator (splitmix64) for the random unions.
    fn next(s: &mut u64) -> u64 {
        *s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn sets_match_a_naive_labelling_and_parities_stay_consistent() {
        let n = 500usize;
        let mut uf: UnionFind<bool> = UnionFind::new(n);
        // Naive model: a label per element and a sign per element.
        let mut label: Vec<usize> = (0..n).collect();
        let mut sign = vec![false; n];
        let mut s = 7u64;
        for _ in 0..700 {
            let a = (next(&mut s) % n as u64) as usize;
            let b = (next(&mut s) % n as u64) as usize;
            let rel = next(&mut s) & 1 == 1;
            let joined = uf.union_rel(a as u32, b as u32, rel);
            assert_eq!(joined, label[a] != label[b], "union of {a} and {b}");
            if joined {
                // Relabel b's set into a's, signs so that sign[a] ^ sign[b] == rel.
                let (la, lb) = (label[a], label[b]);
                let turn = sign[a] ^ sign[b] ^ rel;
                for i in 0..n {
                    if label[i] == lb {
                        label[i] = la;
                        sign[i] ^= turn;
                    }
                }
            }
            // Every pair's relation agrees with the model.
            let c = (next(&mut s) % n as u64) as u32;
            let d = (next(&mut s) % n as u64) as u32;
            let ((rc, pc), (rd, pd)) = (uf.find_rel(c), uf.find_rel(d));
            assert_eq!(rc == rd, label[c as usize] == label[d as usize]);
            if rc == rd {
                assert_eq!(pc ^ pd, sign[c as usize] ^ sign[d as usize]);
            }
        }
        let sets = (0..n as u32).filter(|&i| uf.find(i) == i).count();
        let mut labels = label.clone();
        labels.sort_unstable();
        labels.dedup();
        assert_eq!(sets, labels.len());
        assert!(sets > 1 && sets < n / 2, "{sets} sets: the test joins some");
    }

    #[test]
    fn plain_union_reports_joins_once() {
        let mut uf = UnionFind::<()>::new(4);
        assert!(uf.union(0, 1));
        assert!(uf.union(2, 3));
        assert!(!uf.union(1, 0));
        assert!(uf.union(1, 3));
        assert!(!uf.union(0, 2));
        assert_eq!(uf.find(0), uf.find(3));
    }
}
