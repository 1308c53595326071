//! Stage 4: consistent normal orientation.
//!
//! MST (Hoppe et al. 1992): Kruskal over the symmetric k-NN graph with edge cost
//! `1 − |n_i·n_j|`. Edges are sorted by the key `(cost as f32 bits, edge index)`:
//! non-negative f32 bit patterns order like the values, so the sort is exact, total
//! and deterministic (a parallel sort of u64 keys: no comparator, no ties). The
//! forest is then walked breadth-first from each component's highest point.

use crate::knn::{NONE, Neighbours};
use crate::normals::{Frame, Kind};
use crate::union_find::UnionFind;
use rayon::prelude::*;

/// Result of orientation.
#[derive(Clone, Debug, Default)]
pub struct Orientation {
    /// Whether each point's normal (and κ2) must be flipped.
    pub flip: Vec<bool>,
    /// Connected components of the k-NN graph among the baked points.
    pub components: u64,
    /// Per point, its component's label (the index of the component's seed, its
    /// highest point); [`NONE`] for outliers.
    pub component: Vec<u32>,
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The sets of the symmetric k-NN graph's connected components (outliers alone).
fn graph_sets(nb: &Neighbours) -> UnionFind {
    let n = nb.h.len();
    let mut dsu = UnionFind::new(n);
    for i in 0..n {
        if nb.outlier[i] {
            continue;
        }
        for (j, _) in nb.of(i) {
            dsu.union(i as u32, j as u32);
        }
    }
    dsu
}

/// Connected components of the symmetric k-NN graph (outliers excluded).
pub fn components(nb: &Neighbours) -> u64 {
    let n = nb.h.len();
    let mut dsu = graph_sets(nb);
    (0..n)
        .filter(|&i| !nb.outlier[i] && dsu.find(i as u32) == i as u32)
        .count() as u64
}

/// Per point, a label of its connected component of the symmetric k-NN graph (the
/// component's lowest point index); [`NONE`] for outliers.
pub fn labels(nb: &Neighbours) -> Vec<u32> {
    let n = nb.h.len();
    let mut dsu = graph_sets(nb);
    let mut low = vec![NONE; n];
    let mut out = vec![NONE; n];
    for i in 0..n {
        if nb.outlier[i] {
            continue;
        }
        let r = dsu.find(i as u32) as usize;
        if low[r] == NONE {
            low[r] = i as u32;
        }
        out[i] = low[r];
    }
    out
}

/// MST orientation. `progress(done)` reports edges processed.
pub fn mst(
    pos: &[[f32; 3]],
    nb: &Neighbours,
    frames: &[Frame],
    progress: &(dyn Fn(u64) + Sync),
) -> Orientation {
    let n = pos.len();
    let k = nb.k;
    // Degenerate normals are arbitrary: edges touching them go to the last bucket, after
    // every real edge, so they become leaves and never steer their neighbours.
    // Each undirected edge once: i→j is skipped when j < i and j lists i (j→i covers it).
    const BUCKETS: usize = 1 << 16;
    let bucket: Vec<u32> = nb
        .idx
        .par_iter()
        .enumerate()
        .map(|(e, &j)| {
            let i = e / k;
            if j == NONE || nb.outlier[i] {
                return u32::MAX;
            }
            let ju = j as usize;
            if ju < i && nb.idx[ju * k..(ju + 1) * k].contains(&(i as u32)) {
                return u32::MAX;
            }
            let (fi, fj) = (&frames[i], &frames[ju]);
            if fi.kind != Kind::Surface || fj.kind != Kind::Surface {
                return BUCKETS as u32;
            }
            // Cost 1 − |n_i·n_j| ≈ θ²/2: bucket by √cost (≈ angle), 2^16 levels over [0, 1],
            // i.e. about 2e-5 rad resolution; ties inside a bucket keep edge order.
            let cost = (1.0 - dot(fi.n, fj.n).abs()).clamp(0.0, 1.0);
            ((cost.sqrt() * (BUCKETS - 1) as f32) as u32).min(BUCKETS as u32 - 1)
        })
        .collect();
    // Counting sort (stable, sequential, deterministic): the edge order by bucket.
    let mut start_of = vec![0u32; BUCKETS + 2];
    for &b in &bucket {
        if b != u32::MAX {
            start_of[b as usize + 1] += 1;
        }
    }
    for t in 0..=BUCKETS {
        start_of[t + 1] += start_of[t];
    }
    let total = start_of[BUCKETS + 1] as usize;
    let mut order = vec![0u32; total];
    for (e, &b) in bucket.iter().enumerate() {
        if b != u32::MAX {
            let slot = &mut start_of[b as usize];
            order[*slot as usize] = e as u32;
            *slot += 1;
        }
    }
    drop(bucket);
    progress(total as u64 / 2);
    let mut dsu = UnionFind::<()>::new(n);
    // Kruskal over every edge (a spanning forest of every component; a separate
    // components pass to stop early would cost as much as the rest of the edges).
    let mut tree: Vec<(u32, u32)> = Vec::with_capacity(n);
    for &e in &order {
        let e = e as usize;
        let (i, j) = ((e / k) as u32, nb.idx[e]);
        if dsu.union(i, j) {
            tree.push((i, j));
        }
    }
    progress(total as u64 - total as u64 / 2);
    drop(order);
    let mut deg = vec![0u32; n + 1];
    for &(a, b) in &tree {
        deg[a as usize + 1] += 1;
        deg[b as usize + 1] += 1;
    }
    for i in 0..n {
        deg[i + 1] += deg[i];
    }
    let start = deg;
    let mut fill = start.clone();
    let mut adj = vec![0u32; 2 * tree.len()];
    for &(a, b) in &tree {
        adj[fill[a as usize] as usize] = b;
        fill[a as usize] += 1;
        adj[fill[b as usize] as usize] = a;
        fill[b as usize] += 1;
    }
    drop(tree);
    // Seeds: the highest point of each component (ties: lowest index).
    let mut seed: Vec<u32> = vec![NONE; n];
    for i in 0..n {
        if nb.outlier[i] {
            continue;
        }
        let root = dsu.find(i as u32) as usize;
        let s = seed[root];
        if s == NONE || pos[i][2] > pos[s as usize][2] {
            seed[root] = i as u32;
        }
    }
    let mut flip = vec![false; n];
    let mut visited = vec![false; n];
    let mut queue: std::collections::VecDeque<u32> = std::collections::VecDeque::new();
    let mut comps = 0u64;
    // Effective normal of a visited point: frames[i].n, negated when flipped.
    let eff = |flip: &[bool], i: usize| {
        let m = frames[i].n;
        if flip[i] { [-m[0], -m[1], -m[2]] } else { m }
    };
    for root in 0..n {
        let s = seed[root];
        if s == NONE {
            continue;
        }
        comps += 1;
        let s = s as usize;
        flip[s] = frames[s].n[2] < 0.0;
        visited[s] = true;
        queue.push_back(s as u32);
        while let Some(p) = queue.pop_front() {
            let p = p as usize;
            let np = eff(&flip, p);
            for &c in &adj[start[p] as usize..start[p + 1] as usize] {
                let c = c as usize;
                if visited[c] {
                    continue;
                }
                visited[c] = true;
                flip[c] = dot(np, frames[c].n) < 0.0;
                queue.push_back(c as u32);
            }
        }
    }
    let component = (0..n)
        .map(|i| {
            if nb.outlier[i] {
                NONE
            } else {
                seed[dsu.find(i as u32) as usize]
            }
        })
        .collect();
    Orientation {
        flip,
        components: comps,
        component,
    }
}

/// Orientation towards each point's viewpoint (local frame).
pub fn towards(pos: &[[f32; 3]], frames: &[Frame], viewpoints: &[Option<[f64; 3]>]) -> Vec<bool> {
    pos.par_iter()
        .zip(frames.par_iter())
        .zip(viewpoints.par_iter())
        .map(|((p, f), v)| match v {
            Some(v) => {
                let d = [v[0] - p[0] as f64, v[1] - p[1] as f64, v[2] - p[2] as f64];
                (d[0] * f.n[0] as f64 + d[1] * f.n[1] as f64 + d[2] * f.n[2] as f64) < 0.0
            }
            None => false,
        })
        .collect()
}
