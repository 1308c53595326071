//! Stage 2: k nearest neighbours, the kernel width `h`, isolated outliers.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;
use std::num::NonZeroUsize;

/// Marks an unused slot of a neighbour list (after outliers were removed from it).
pub const NONE: u32 = u32::MAX;

/// Default outlier ratio: a point whose `h` exceeds 4× the median `h` of its own
/// neighbours is isolated. Measured: on the clean and density-varying synthetic
/// surfaces (tenfold density gradient) the largest ratio seen is below 2, on the raw
/// bunny scans the scan borders reach about 2.5; a point 10 spacings off a
/// surface has a ratio above 6. 4 keeps every surface point and drops those.
pub const DEFAULT_OUTLIER_RATIO: f32 = 4.0;

/// Which neighbour gives the kernel width: the 7th (index 6), as the paper says.
pub const H_NEIGHBOUR: usize = 6;

/// The neighbour lists of every point.
#[derive(Clone, Debug, Default)]
pub struct Neighbours {
    /// Slots per point.
    pub k: usize,
    /// `k` neighbour indices per point, nearest first; unused slots hold [`NONE`] at the end.
    pub idx: Vec<u32>,
    /// Euclidean distances, same layout.
    pub dist: Vec<f32>,
    /// Kernel width per point: the distance to the 7th valid neighbour
    /// (the farthest valid one if fewer remain).
    pub h: Vec<f32>,
    /// Points flagged as isolated outliers (not baked).
    pub outlier: Vec<bool>,
    /// Number of outliers.
    pub outliers: u64,
}

impl Neighbours {
    /// The valid neighbours of point `i` (indices and distances), nearest first.
    pub fn of(&self, i: usize) -> impl Iterator<Item = (usize, f32)> + '_ {
        let s = i * self.k;
        self.idx[s..s + self.k]
            .iter()
            .zip(&self.dist[s..s + self.k])
            .take_while(|(j, _)| **j != NONE)
            .map(|(&j, &d)| (j as usize, d))
    }
}

fn kernel_width(idx: &[u32], dist: &[f32]) -> f32 {
    let valid = idx.iter().take_while(|&&j| j != NONE).count();
    if valid == 0 {
        0.0
    } else {
        dist[H_NEIGHBOUR.min(valid - 1)]
    }
}

/// k-NN of every point (self excluded), then outlier removal ([`remove_outliers`]).
/// `progress(done)` is called now and then with the number of points done.
pub fn neighbours(
    pos: &[[f32; 3]],
    k: usize,
    outlier_ratio: f32,
    progress: &(dyn Fn(u64) + Sync),
) -> Neighbours {
    let mut nb = neighbours_raw(pos, k, progress);
    remove_outliers(&mut nb, outlier_ratio);
    nb
}

/// k-NN of every point (self excluded), no outlier removal: every list full (up to
/// `k`, or every other point when there are fewer), nearest first.
pub fn neighbours_raw(pos: &[[f32; 3]], k: usize, progress: &(dyn Fn(u64) + Sync)) -> Neighbours {
    let n = pos.len();
    let k = k.min(n.saturating_sub(1)).max(1);
    if n == 0 {
        return Neighbours {
            k,
            ..Default::default()
        };
    }
    // Built sequentially: a parallel build might lay the tree out differently and
    // break ties between equidistant neighbours differently for other thread counts.
    let tree: ImmutableKdTree<f32, 3> =
        ImmutableKdTree::new_from_slice(pos).expect("the k-d tree accepts any finite points");
    let mut idx = vec![NONE; n * k];
    let mut dist = vec![0f32; n * k];
    fill(&tree, pos, k, &mut idx, &mut dist, &|_| true, progress);
    finish(k, idx, dist)
}

/// The lists of the points `want` picks, queried in `tree` over `pos` (self excluded).
fn fill(
    tree: &ImmutableKdTree<f32, 3>,
    pos: &[[f32; 3]],
    k: usize,
    idx: &mut [u32],
    dist: &mut [f32],
    want: &(dyn Fn(usize) -> bool + Sync),
    progress: &(dyn Fn(u64) + Sync),
) {
    let q = NonZeroUsize::new(k + 1).expect("k + 1 > 0");
    const BLOCK: usize = 1024;
    idx.par_chunks_mut(BLOCK * k)
        .zip(dist.par_chunks_mut(BLOCK * k))
        .enumerate()
        .for_each(|(b, (ib, db))| {
            let first = b * BLOCK;
            let mut scratch = tree.create_scratch::<SquaredEuclidean<f32>>();
            for (li, (il, dl)) in ib.chunks_mut(k).zip(db.chunks_mut(k)).enumerate() {
                let i = first + li;
                if !want(i) {
                    continue;
                }
                let res = tree
                    .query(&pos[i])
                    .nearest_n::<SquaredEuclidean<f32>>(q)
                    .with_scratch(&mut scratch)
                    .execute();
                il.fill(NONE);
                dl.fill(0.0);
                let mut s = 0;
                for r in res {
                    if r.item as usize == i || s == k {
                        continue;
                    }
                    il[s] = r.item;
                    dl[s] = r.distance.sqrt();
                    s += 1;
                }
            }
            progress((ib.len() / k) as u64);
        });
}

/// The neighbours of the lists `idx`, `dist` (`k` per point): kernel widths, no outliers.
fn finish(k: usize, idx: Vec<u32>, dist: Vec<f32>) -> Neighbours {
    let h: Vec<f32> = idx
        .par_chunks(k)
        .zip(dist.par_chunks(k))
        .map(|(i, d)| kernel_width(i, d))
        .collect();
    let n = h.len();
    Neighbours {
        k,
        idx,
        dist,
        h,
        outlier: vec![false; n],
        outliers: 0,
    }
}

/// The raw k-NN of `pos`, a set grown from the points of `prev` (raw lists, as
/// [`neighbours_raw`] gave them): `old[t]` is point `t`'s index in `prev`'s set, or
/// [`NONE`] for a point added since. Only the lists an added point may enter (it lies
/// within the list's last distance) and the added points' lists are queried; the others
/// are `prev`'s, renumbered. `unreached(t, r)` may say that no added point lies within
/// `r` of point `t` (the caller knows where the points were added: a tile's spot gathers
/// add only points outside its halo box), which spares that point's search for the
/// nearest added point; it must never say so wrongly. Deterministic for any thread count.
pub fn neighbours_grown(
    pos: &[[f32; 3]],
    k: usize,
    prev: &Neighbours,
    old: &[u32],
    unreached: &(dyn Fn(usize, f64) -> bool + Sync),
) -> Neighbours {
    let n = pos.len();
    let kk = k.min(n.saturating_sub(1)).max(1);
    let added: Vec<[f32; 3]> = (0..n).filter(|&t| old[t] == NONE).map(|t| pos[t]).collect();
    if prev.k != kk || n == 0 {
        return neighbours_raw(pos, k, &|_| {});
    }
    let mut new_of = vec![NONE; prev.h.len()];
    for (t, &p) in old.iter().enumerate() {
        if p != NONE {
            new_of[p as usize] = t as u32;
        }
    }
    let near_added: Vec<bool> = if added.is_empty() {
        vec![false; n]
    } else {
        let small: ImmutableKdTree<f32, 3> = ImmutableKdTree::new_from_slice(&added)
            .expect("the k-d tree accepts any finite points");
        (0..n)
            .into_par_iter()
            .map(|t| {
                let p = old[t];
                if p == NONE {
                    return true;
                }
                let s = p as usize * kk;
                if prev.idx[s + kk - 1] == NONE {
                    return true;
                }
                let last = f64::from(prev.dist[s + kk - 1]);
                // Generous: a list queried again though unchanged costs only time.
                let reach = last * (1.0 + 1e-5) + 1e-30;
                if unreached(t, reach) {
                    return false;
                }
                let d = small
                    .query(&pos[t])
                    .nearest_one::<SquaredEuclidean<f32>>()
                    .execute()
                    .distance;
                f64::from(d).sqrt() <= reach
            })
            .collect()
    };
    let mut idx = vec![NONE; n * kk];
    let mut dist = vec![0f32; n * kk];
    idx.par_chunks_mut(kk)
        .zip(dist.par_chunks_mut(kk))
        .enumerate()
        .for_each(|(t, (il, dl))| {
            if near_added[t] {
                return;
            }
            let s = old[t] as usize * kk;
            for j in 0..kk {
                let q = prev.idx[s + j];
                il[j] = if q == NONE { NONE } else { new_of[q as usize] };
                dl[j] = prev.dist[s + j];
            }
        });
    if near_added.iter().any(|&x| x) {
        let tree: ImmutableKdTree<f32, 3> =
            ImmutableKdTree::new_from_slice(pos).expect("the k-d tree accepts any finite points");
        fill(
            &tree,
            pos,
            kk,
            &mut idx,
            &mut dist,
            &|t| near_added[t],
            &|_| {},
        );
    }
    finish(kk, idx, dist)
}

/// The median distance to the `k`-th nearest neighbour over an evenly strided
/// sample of at most `count` of `pos` (a cheap estimate of the neighbourhood size;
/// the tree is built over all of `pos`). Zero for fewer than two points.
pub fn median_kth_distance(pos: &[[f32; 3]], k: usize, count: usize) -> f32 {
    if pos.len() < 2 || count == 0 {
        return 0.0;
    }
    let k = k.min(pos.len() - 1).max(1);
    let tree: ImmutableKdTree<f32, 3> =
        ImmutableKdTree::new_from_slice(pos).expect("the k-d tree accepts any finite points");
    let q = NonZeroUsize::new(k + 1).expect("k + 1 > 0");
    let step = pos.len().div_ceil(count).max(1);
    let mut d: Vec<f32> = pos
        .par_iter()
        .step_by(step)
        .map(|p| {
            tree.query(p)
                .nearest_n::<SquaredEuclidean<f32>>(q)
                .execute()
                .into_iter()
                .map(|r| r.distance)
                .fold(0.0f32, f32::max)
                .sqrt()
        })
        .collect();
    d.sort_unstable_by(f32::total_cmp);
    d[d.len() / 2]
}

/// Isolated outliers: a point whose `h` exceeds `outlier_ratio` times the median `h`
/// of its own neighbours, or left without any neighbour. They are flagged, removed
/// from every list (compacted, padded with [`NONE`]) and `h` is recomputed. A ratio
/// of infinity removes none (the coarse levels).
pub fn remove_outliers(nb: &mut Neighbours, outlier_ratio: f32) {
    let (k, n) = (nb.k, nb.h.len());
    if outlier_ratio.is_infinite() {
        return;
    }
    let (idx, h) = (&nb.idx, &nb.h);
    let outlier: Vec<bool> = (0..n)
        .into_par_iter()
        .map_init(Vec::new, |hs: &mut Vec<f32>, i| {
            hs.clear();
            hs.extend(
                idx[i * k..(i + 1) * k]
                    .iter()
                    .take_while(|&&j| j != NONE)
                    .map(|&j| h[j as usize]),
            );
            if hs.is_empty() {
                return true;
            }
            let m = hs.len() / 2;
            let (_, med, _) = hs.select_nth_unstable_by(m, f32::total_cmp);
            h[i] > outlier_ratio * *med
        })
        .collect();
    nb.outlier = outlier;
    nb.outliers = nb.outlier.iter().filter(|&&o| o).count() as u64;
    if nb.outliers > 0 {
        let outlier = &nb.outlier;
        nb.idx
            .par_chunks_mut(k)
            .zip(nb.dist.par_chunks_mut(k))
            .zip(nb.h.par_iter_mut())
            .for_each(|((il, dl), h)| {
                if !il.iter().any(|&j| j != NONE && outlier[j as usize]) {
                    return;
                }
                let mut s = 0;
                for t in 0..il.len() {
                    let j = il[t];
                    if j != NONE && !outlier[j as usize] {
                        il[s] = j;
                        dl[s] = dl[t];
                        s += 1;
                    }
                }
                for t in s..il.len() {
                    il[t] = NONE;
                    dl[t] = 0.0;
                }
                *h = kernel_width(il, dl);
            });
    }
    // A point left without neighbours (all of them outliers) is isolated too.
    for i in 0..n {
        if !nb.outlier[i] && !(nb.h[i] > 0.0) {
            nb.outlier[i] = true;
            nb.outliers += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grown_lists_equal_those_of_the_whole_set_when_the_box_spares_searches() {
        // Points in the unit cube; the first set is the box [0.2, 0.8]³, then every
        // point outside it is added (as spot gathers add points outside a tile's box).
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let all: Vec<[f32; 3]> = (0..6000).map(|_| [next(), next(), next()]).collect();
        let inside = |p: [f32; 3]| p.iter().all(|&c| (0.2..=0.8).contains(&c));
        let first: Vec<[f32; 3]> = all.iter().copied().filter(|&p| inside(p)).collect();
        let k = 12;
        let prev = neighbours_raw(&first, k, &|_| {});
        // The grown set: the first set's points in their order, the added ones after.
        let mut pos = first.clone();
        pos.extend(all.iter().copied().filter(|&p| !inside(p)));
        let old: Vec<u32> = (0..pos.len())
            .map(|t| if t < first.len() { t as u32 } else { NONE })
            .collect();
        let spared = std::sync::atomic::AtomicUsize::new(0);
        let unreached = |t: usize, r: f64| {
            let p = pos[t];
            let far = p
                .iter()
                .all(|&c| f64::from(c) - 0.2 > r && 0.8 - f64::from(c) > r);
            if far {
                spared.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            far
        };
        let grown = neighbours_grown(&pos, k, &prev, &old, &unreached);
        let whole = neighbours_raw(&pos, k, &|_| {});
        assert_eq!(grown.idx, whole.idx);
        assert_eq!(grown.dist, whole.dist);
        // The box did spare searches, and lists near its faces did take added points.
        let spared = spared.into_inner();
        assert!(
            spared > first.len() / 4,
            "{spared} of {} spared",
            first.len()
        );
        let changed = (0..first.len())
            .filter(|&t| {
                whole.idx[t * k..(t + 1) * k]
                    .iter()
                    .any(|&j| j as usize >= first.len())
            })
            .count();
        assert!(changed > 100, "{changed} lists took added points");
        // Spared wrongly (every list), the lists near the faces would miss them.
        let wrong = neighbours_grown(&pos, k, &prev, &old, &|_, _| true);
        assert_ne!(wrong.idx, whole.idx);
    }

    #[test]
    fn the_median_kth_distance_of_a_grid_is_its_spacing_ring() {
        // A 100 × 100 grid of spacing 0.5 in a plane: the 4 nearest neighbours of an
        // inner point are at 0.5, the 8 nearest within 0.5·√2, the 12 nearest at 1.0.
        let pos: Vec<[f32; 3]> = (0..100 * 100)
            .map(|i| [(i % 100) as f32 * 0.5, (i / 100) as f32 * 0.5, 2.0])
            .collect();
        for (k, want) in [(4, 0.5f32), (8, 0.5 * 2f32.sqrt()), (12, 1.0)] {
            let d = median_kth_distance(&pos, k, 1000);
            assert!((d - want).abs() < 1e-5, "k {k}: {d} against {want}");
        }
        assert_eq!(median_kth_distance(&pos[..1], 4, 10), 0.0);
        assert_eq!(median_kth_distance(&pos, 4, 0), 0.0);
    }
}
