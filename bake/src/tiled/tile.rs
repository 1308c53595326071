//! `octabake tile`: bake one tile with its halo into a tile result.

use super::fs::io_at;
use super::result::{
    Footer, Link, NodeRec, Seed, SplatRow, TILE_KIND, TILE_LAYOUT, TileCounts, TileSeconds,
    TopNode, TopRow, VoteRange, VoteRow, hash_rows, read_footer, row_to_splat, splat_to_row,
    verify_result, write_footer,
};
use super::spool::{NO_VIEWPOINT, PointRec, for_each_chunk, read_all};
use super::{Manifest, TiledError, WorkDir, point_level};
use crate::fit::{FitInfo, FitParams, flipped, splat_of};
use crate::knn::{self, Neighbours};
use crate::lod::{self, Cell};
use crate::normals::{Frame, Kind};
use crate::summary::FitCounts;
use crate::union_find::UnionFind;
use crate::{BakeError, Orient, Recipe, RunOptions};
use bytemuck::Zeroable;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use octasplat_format::Splat;
use octasplat_format::atomic::AtomicFile;
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::Write;
use std::ops::Range;
use std::path::Path;
use std::time::Instant;

/// The level-0 halo starts at the first width of its doubling at least this many
/// times the tile's median k-th-neighbour distance (see `bake_tile_inner`).
const HALO_START: f64 = 2.5;
/// Own points whose k-th-neighbour distance is measured for that median.
const HALO_SAMPLE: usize = 1000;

/// Largest angle between the normals of an edge inside a piece.
const PIECE_ANGLE_DEG: f32 = 20.0;

/// The MST's edge cost.
fn edge_cost(a: &Frame, b: &Frame) -> f32 {
    if a.kind != Kind::Surface || b.kind != Kind::Surface {
        return 1.0;
    }
    (1.0 - dot(a.n, b.n).abs()).clamp(0.0, 1.0)
}

/// Pieces of confident orientation: components of the k-NN graph over the
/// non-outlier points with exact frames, joined by edges whose normals agree
/// within [`PIECE_ANGLE_DEG`]. Label: one point of the piece (the caller numbers
/// pieces by first appearance, so which one does not matter); `NONE` elsewhere.
fn pieces(nb: &Neighbours, frames: &[Frame], exact: &[bool]) -> Vec<u32> {
    let n = frames.len();
    let usable = |i: usize| !nb.outlier[i] && exact[i];
    let limit = 1.0 - PIECE_ANGLE_DEG.to_radians().cos();
    let mut sets = UnionFind::<()>::new(n);
    for i in 0..n {
        if !usable(i) {
            continue;
        }
        for (j, _) in nb.of(i) {
            if usable(j) && edge_cost(&frames[i], &frames[j]) < limit {
                sets.union(i as u32, j as u32);
            }
        }
    }
    (0..n)
        .map(|i| {
            if usable(i) {
                sets.find(i as u32)
            } else {
                knn::NONE
            }
        })
        .collect()
}

/// What `bake_tile` did.
#[derive(Clone, Debug, PartialEq)]
pub enum TileOutcome {
    /// The tile was baked now.
    Baked {
        /// Its points.
        points: u64,
        /// Its halo points at level 0.
        halo: u64,
        /// Level-0 halo width as a fraction of the tile's size.
        halo_width: f64,
        /// Wall time.
        seconds: f64,
    },
    /// A finished result of this plan was already there.
    Skipped,
}

/// The points a tile bakes at one level: its own and its halo, Morton-sorted, deduplicated.
struct PointSet {
    pos: Vec<[f32; 3]>,
    id: Vec<u64>,
    /// The tile whose point file each point came from (this tile for its own points).
    owner: Vec<u32>,
    /// The own points: a contiguous range (the tile is a Morton range).
    own: Range<usize>,
    /// Per own point (in `own` order), its index into the caller's own list.
    own_src: Vec<u32>,
    /// The halo box (local) and whether it covers the whole cloud.
    lo: [f64; 3],
    hi: [f64; 3],
    covered: bool,
    duplicates_own: u64,
    /// Spot balls: per point id, the radius around that point within which every
    /// point of the cloud (of the set's level) is in the set.
    spots: HashMap<u64, f64>,
}

impl PointSet {
    fn halo(&self) -> usize {
        self.pos.len() - self.own.len()
    }
}

/// One entry of a set being assembled: Morton key, position, id, own index (or
/// `u32::MAX` for a halo point) and the tile whose point file it came from.
type Entry = (u64, [f32; 3], u64, u32, u32);

/// Gather the set: `own` (local position, id; already Morton-ordered when `sorted`)
/// plus every point of the other tiles of level ≥ `level` inside the tile's box
/// grown by `w`.
fn gather(
    wd: &WorkDir,
    m: &Manifest,
    index: usize,
    own: &[([f32; 3], u64)],
    w: f64,
    level: u8,
) -> Result<PointSet, BakeError> {
    let t = &m.tiles[index];
    let lo = [0, 1, 2].map(|a| t.lo[a] - w);
    let hi = [0, 1, 2].map(|a| t.hi[a] + w);
    let covered = (0..3).all(|a| lo[a] <= f64::from(m.lmin[a]) && hi[a] >= f64::from(m.lmax[a]));
    let key = |p: [f32; 3]| octasplat_format::morton::key(p, m.lmin, m.lmax);
    let mut all: Vec<Entry> = own
        .iter()
        .enumerate()
        .map(|(i, &(p, id))| (key(p), p, id, i as u32, index as u32))
        .collect();
    let inside = |p: [f32; 3]| in_box(&lo, &hi, p);
    for (j, o) in m.tiles.iter().enumerate() {
        if j == index || (0..3).any(|a| o.hi[a] < lo[a] || o.lo[a] > hi[a]) {
            continue;
        }
        let path = wd.tile_points(j);
        // Checked against the plan's count and checksum; a halo point outside its
        // own cell could only be a point of the halo or not (`inside`), so only the
        // tile's own points are checked cell by cell (`in_cell`).
        for_each_chunk(&path, Some(m.tile_expect(j)), |c| {
            for r in c {
                let p = local(m, r.pos);
                if inside(p) && (level == 0 || point_level(p) >= level) {
                    all.push((key(p), p, r.id, u32::MAX, j as u32));
                }
            }
            Ok(())
        })?;
    }
    let set = PointSet {
        pos: Vec::new(),
        id: Vec::new(),
        owner: Vec::new(),
        own: 0..0,
        own_src: Vec::new(),
        lo,
        hi,
        covered,
        duplicates_own: 0,
        spots: HashMap::new(),
    };
    Ok(assemble(all, set))
}

/// The point `p` lies in the box `lo..=hi`.
fn in_box(lo: &[f64; 3], hi: &[f64; 3], p: [f32; 3]) -> bool {
    (0..3).all(|a| f64::from(p[a]) >= lo[a] && f64::from(p[a]) <= hi[a])
}

/// The order of a set's entries: Morton key, then position, then id.
fn entry_order(a: &Entry, b: &Entry) -> std::cmp::Ordering {
    a.0.cmp(&b.0)
        .then_with(|| a.1[0].total_cmp(&b.1[0]))
        .then_with(|| a.1[1].total_cmp(&b.1[1]))
        .then_with(|| a.1[2].total_cmp(&b.1[2]))
        .then_with(|| a.2.cmp(&b.2))
}

/// The set of the entries `all` (Morton-sorted, equal positions merged: the first of
/// the sort, the lowest id, is kept), with `base`'s box, cover and spot balls.
fn assemble(mut all: Vec<Entry>, base: PointSet) -> PointSet {
    all.par_sort_unstable_by(entry_order);
    assemble_sorted(all, base)
}

/// [`assemble`] of entries already in [`entry_order`].
fn assemble_sorted(all: Vec<Entry>, base: PointSet) -> PointSet {
    debug_assert!(all.is_sorted_by(|a, b| entry_order(a, b).is_le()));
    let mut set = PointSet {
        pos: Vec::with_capacity(all.len()),
        id: Vec::with_capacity(all.len()),
        owner: Vec::with_capacity(all.len()),
        own: 0..0,
        own_src: Vec::new(),
        ..base
    };
    let (mut first, mut last) = (usize::MAX, 0);
    for e in &all {
        if set.pos.last() == Some(&e.1) {
            // The same point gathered twice (by two spot balls) is no duplicate.
            if e.3 != u32::MAX && set.id.last() != Some(&e.2) {
                set.duplicates_own += 1;
            }
            continue;
        }
        if e.3 != u32::MAX {
            first = first.min(set.pos.len());
            last = set.pos.len() + 1;
            set.own_src.push(e.3);
        }
        set.pos.push(e.1);
        set.id.push(e.2);
        set.owner.push(e.4);
    }
    set.own = if first == usize::MAX {
        0..0
    } else {
        first..last
    };
    debug_assert_eq!(
        set.own.len(),
        set.own_src.len(),
        "own points are contiguous"
    );
    set
}

/// A position as bits, `-0.0` as `0.0` (the set merges positions that compare equal).
fn position_bits(p: [f32; 3]) -> [u32; 3] {
    p.map(|c| (c + 0.0).to_bits())
}

/// A spot gather's candidates from one other tile: its points of the level outside
/// the set's box and not in the set yet, equal positions merged (the lowest id, as
/// the set has them), and a k-d tree over them.
struct Candidates {
    tile: u32,
    pos: Vec<[f32; 3]>,
    id: Vec<u64>,
    tree: ImmutableKdTree<f32, 3>,
}

/// For each other tile that a ball of `balls` reaches, its [`Candidates`] and the
/// balls (indices) that reach it, one tile at a time (at most one tile's capacity held).
fn for_candidates(
    job: &TileJob<'_>,
    set: &PointSet,
    have: &std::collections::HashSet<[u32; 3]>,
    balls: &[([f32; 3], f64)],
    level: u8,
    mut each: impl FnMut(&Candidates, &[usize]),
) -> Result<(), BakeError> {
    let m = job.m;
    let key = |p: [f32; 3]| octasplat_format::morton::key(p, m.lmin, m.lmax);
    for (j, o) in m.tiles.iter().enumerate() {
        if j == job.index {
            continue;
        }
        let near: Vec<usize> = (0..balls.len())
            .filter(|&b| {
                let (c, r) = balls[b];
                let r = r + job.tol;
                (0..3).all(|a| f64::from(c[a]) + r >= o.lo[a] && f64::from(c[a]) - r <= o.hi[a])
            })
            .collect();
        if near.is_empty() {
            continue;
        }
        // Only the points in the bounding box of the balls that reach the tile.
        let (mut blo, mut bhi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &b in &near {
            let (c, r) = balls[b];
            for a in 0..3 {
                blo[a] = blo[a].min(f64::from(c[a]) - r * (1.0 + 1e-5));
                bhi[a] = bhi[a].max(f64::from(c[a]) + r * (1.0 + 1e-5));
            }
        }
        let mut cand: Vec<(u64, [f32; 3], u64)> = Vec::new();
        for_each_chunk(&job.wd.tile_points(j), Some(m.tile_expect(j)), |c| {
            for r in c {
                let p = local(m, r.pos);
                if in_box(&blo, &bhi, p)
                    && !in_box(&set.lo, &set.hi, p)
                    && (level == 0 || point_level(p) >= level)
                    && !have.contains(&position_bits(p))
                {
                    cand.push((key(p), p, r.id));
                }
            }
            Ok(())
        })?;
        if cand.is_empty() {
            continue;
        }
        cand.sort_unstable_by(|a, b| {
            a.0.cmp(&b.0)
                .then_with(|| a.1[0].total_cmp(&b.1[0]))
                .then_with(|| a.1[1].total_cmp(&b.1[1]))
                .then_with(|| a.1[2].total_cmp(&b.1[2]))
                .then_with(|| a.2.cmp(&b.2))
        });
        cand.dedup_by(|b, a| a.1 == b.1);
        let pos: Vec<[f32; 3]> = cand.iter().map(|c| c.1).collect();
        let id: Vec<u64> = cand.iter().map(|c| c.2).collect();
        let tree =
            ImmutableKdTree::new_from_slice(&pos).expect("the k-d tree accepts any finite points");
        each(
            &Candidates {
                tile: j as u32,
                pos,
                id,
                tree,
            },
            &near,
        );
    }
    Ok(())
}

/// Spot gathers for the set points `wanted` (set index, the radius its k-NN in the
/// set reach, and a factor): first each one's true k-th neighbour distance (its k
/// nearest in the set and in the other tiles' points within that radius), then every
/// point within the factor times that distance (so its neighbours' neighbourhoods are
/// mostly inside too). Returns the set with them and each ball's radius: every point
/// of the cloud at the level within it of its centre is in the set.
fn spot_gather(
    job: &TileJob<'_>,
    set: PointSet,
    nb: &Neighbours,
    wanted: &[(usize, f64, f64)],
    level: u8,
) -> Result<(PointSet, Vec<f64>), BakeError> {
    let (m, k, tol) = (job.m, job.opts.k, job.tol);
    let key = |p: [f32; 3]| octasplat_format::morton::key(p, m.lmin, m.lmax);
    // The positions of the set beyond its box (earlier spot gathers): their points,
    // and every copy of them (merged into one), are in the set already.
    let have: std::collections::HashSet<[u32; 3]> = (0..set.pos.len())
        .filter(|&i| !set.own.contains(&i) && !in_box(&set.lo, &set.hi, set.pos[i]))
        .map(|i| position_bits(set.pos[i]))
        .collect();
    let q = std::num::NonZeroUsize::new(k).expect("k > 0");
    // Pass 1: the true k-th distance of each (at most the radius its set lists reach).
    let reach: Vec<([f32; 3], f64)> = wanted.iter().map(|&(i, r, _)| (set.pos[i], r)).collect();
    let mut best: Vec<Vec<f32>> = wanted
        .iter()
        .map(|&(i, _, _)| nb.dist[i * nb.k..(i + 1) * nb.k].to_vec())
        .collect();
    for_candidates(job, &set, &have, &reach, level, |c, near| {
        for &b in near {
            let (centre, r) = reach[b];
            // Bounded by the radius (widened for the f32 distances): the distances within
            // `r` are those of the unbounded k nearest, and the search stays near the
            // ball instead of finding k points anywhere in the other tile.
            let r2 = (r * (1.0 + 1e-5)) as f32;
            for nn in c
                .tree
                .query(&centre)
                .nearest_n::<SquaredEuclidean<f32>>(q)
                .within(r2 * r2)
                .execute()
            {
                let d = nn.distance.sqrt();
                if f64::from(d) <= r {
                    best[b].push(d);
                }
            }
        }
    })?;
    let balls: Vec<([f32; 3], f64)> = wanted
        .iter()
        .zip(&mut best)
        .map(|(&(i, _, factor), d)| {
            let (_, kth, _) = d.select_nth_unstable_by(k - 1, f32::total_cmp);
            let r = f64::from(*kth) * (1.0 + 1e-5) + 2.0 * tol;
            (set.pos[i], r * factor + 2.0 * tol)
        })
        .collect();
    drop(best);
    // Pass 2: every point within each ball.
    let mut add: Vec<Entry> = Vec::new();
    for_candidates(job, &set, &have, &balls, level, |c, near| {
        let mut hit = vec![false; c.pos.len()];
        for &b in near {
            let (centre, r) = balls[b];
            // Squared f32 distances: the radius is widened by a rounding margin (a
            // point gathered beyond the ball is harmless, one missed is not).
            let r2 = (r * (1.0 + 1e-5)) as f32;
            for nn in c
                .tree
                .query(&centre)
                .within::<SquaredEuclidean<f32>>(r2 * r2)
                .unsorted()
                .execute()
            {
                hit[nn.item as usize] = true;
            }
        }
        for (t, _) in hit.iter().enumerate().filter(|(_, h)| **h) {
            add.push((key(c.pos[t]), c.pos[t], c.id[t], u32::MAX, c.tile));
        }
    })?;
    let radii = balls.iter().map(|b| b.1).collect();
    if add.is_empty() {
        return Ok((set, radii));
    }
    // The set is in entry order already: the added entries are sorted and merged in
    // (the same order as sorting the whole, in one pass).
    add.par_sort_unstable_by(entry_order);
    let mut all: Vec<Entry> = Vec::with_capacity(set.pos.len() + add.len());
    let mut add = add.into_iter().peekable();
    for i in 0..set.pos.len() {
        let own = if set.own.contains(&i) {
            set.own_src[i - set.own.start]
        } else {
            u32::MAX
        };
        let e = (key(set.pos[i]), set.pos[i], set.id[i], own, set.owner[i]);
        while let Some(a) = add.next_if(|a| entry_order(a, &e).is_lt()) {
            all.push(a);
        }
        all.push(e);
    }
    all.extend(add);
    let base = PointSet {
        pos: Vec::new(),
        id: Vec::new(),
        owner: Vec::new(),
        own_src: Vec::new(),
        ..set
    };
    Ok((assemble_sorted(all, base), radii))
}

/// Every record of tile `t`'s point file `path` is a finite point inside the tile's
/// cell with an id below the plan's point count, as the plan wrote it.
fn in_cell(m: &Manifest, t: usize, path: &Path, recs: &[PointRec]) -> Result<(), TiledError> {
    let tile = &m.tiles[t];
    let (start, end) = (tile.key_start(), tile.key_end());
    let ids = m.points + m.far_outliers;
    for r in recs {
        let p = local(m, r.pos);
        let k = octasplat_format::morton::key(p, m.lmin, m.lmax);
        if !p.iter().all(|c| c.is_finite()) || k < start || k >= end || r.id >= ids {
            return Err(TiledError::BadPoints {
                path: path.to_path_buf(),
                reason: format!("point {} lies outside tile {t}'s cell", r.id),
            });
        }
    }
    Ok(())
}

fn local(m: &Manifest, p: [f64; 3]) -> [f32; 3] {
    [0, 1, 2].map(|a| (p[a] - m.origin[a]) as f32)
}

/// Per point: its k-NN within the set is the k-NN within the whole cloud (its k-th
/// neighbour ball lies inside the halo box or inside a spot ball around it or around
/// one of its neighbours, or the box covers the cloud).
fn exact_knn(set: &PointSet, nb: &Neighbours, k: usize, tol: f64) -> Vec<bool> {
    if set.covered {
        return vec![true; set.pos.len()];
    }
    let spot: Vec<f64> = if set.spots.is_empty() {
        Vec::new()
    } else {
        set.id
            .par_iter()
            .map(|id| set.spots.get(id).copied().unwrap_or(0.0))
            .collect()
    };
    (0..set.pos.len())
        .into_par_iter()
        .map(|i| {
            let Some(r) = kth_reach(nb, k, tol, i) else {
                return false;
            };
            let p = set.pos[i];
            if (0..3).all(|a| f64::from(p[a]) - set.lo[a] >= r && set.hi[a] - f64::from(p[a]) >= r)
            {
                return true;
            }
            !spot.is_empty()
                && std::iter::once(i)
                    .chain(nb.idx[i * nb.k..(i + 1) * nb.k].iter().map(|&j| j as usize))
                    .filter(|&j| j != knn::NONE as usize && spot[j] > 0.0)
                    .any(|j| distance(p, set.pos[j]) + r <= spot[j])
        })
        .collect()
}

/// The radius point `i`'s k-NN depends on: its k-th neighbour's distance, widened by
/// rounding; `None` when its list is not full (fewer points than `k + 1`).
fn kth_reach(nb: &Neighbours, k: usize, tol: f64, i: usize) -> Option<f64> {
    if nb.k < k {
        return None;
    }
    let s = i * nb.k;
    if nb.idx[s + nb.k - 1] == knn::NONE {
        return None;
    }
    Some(f64::from(nb.dist[s + nb.k - 1]) * (1.0 + 1e-6) + tol)
}

fn distance(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3)
        .map(|t| (f64::from(a[t]) - f64::from(b[t])).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The box halo holds at most this share of the tile's own points; the spot gathers
/// add what the neighbourhoods beyond it need.
const HALO_BOX_SHARE: f64 = 0.25;

/// Spot-gather rounds of one halo before it falls back to doubling the box.
const MAX_SPOT_ROUNDS: u32 = 6;

/// How far outside tile `job`'s cell a set point lies (0 inside), the largest over
/// the axes.
fn outside(job: &TileJob<'_>, p: [f32; 3]) -> f64 {
    let t = &job.m.tiles[job.index];
    (0..3)
        .map(|a| (t.lo[a] - f64::from(p[a])).max(f64::from(p[a]) - t.hi[a]))
        .fold(0.0, f64::max)
}

/// The widest box width up to `w` whose halo holds at most [`HALO_BOX_SHARE`] of the
/// own points of `set` (gathered at `w`): where the cells around the tile are far
/// denser than the tile (a sparse corner of a survey beside its ground), the box
/// would otherwise gather many times the tile's own points.
fn box_width(job: &TileJob<'_>, set: &PointSet, w: f64) -> f64 {
    // A small tile keeps a box of at least a few neighbour lists' worth of points.
    let cap = ((HALO_BOX_SHARE * set.own.len() as f64) as usize).max(8 * job.opts.k);
    if set.halo() <= cap {
        return w;
    }
    let mut d: Vec<f64> = (0..set.pos.len())
        .filter(|i| !set.own.contains(i))
        .map(|i| outside(job, set.pos[i]))
        .collect();
    d.sort_unstable_by(f64::total_cmp);
    // The `cap`-th distance itself would admit more than `cap` on a tie: just below it.
    let x = d[cap];
    let below = d[..cap]
        .iter()
        .rev()
        .find(|&&v| v < x)
        .copied()
        .unwrap_or(0.0);
    // Never zero: the box doubles from it when a set is too small for full lists.
    below.min(w).max(job.tol)
}

/// `set` (gathered at a wider box) cut to the box of width `w`.
fn narrow_box(job: &TileJob<'_>, set: PointSet, w: f64) -> PointSet {
    let (m, t) = (job.m, &job.m.tiles[job.index]);
    let key = |p: [f32; 3]| octasplat_format::morton::key(p, m.lmin, m.lmax);
    let lo = [0, 1, 2].map(|a| t.lo[a] - w);
    let hi = [0, 1, 2].map(|a| t.hi[a] + w);
    let covered = (0..3).all(|a| lo[a] <= f64::from(m.lmin[a]) && hi[a] >= f64::from(m.lmax[a]));
    let all: Vec<Entry> = (0..set.pos.len())
        .filter_map(|i| {
            let p = set.pos[i];
            if set.own.contains(&i) {
                let o = set.own_src[i - set.own.start];
                Some((key(p), p, set.id[i], o, set.owner[i]))
            } else if in_box(&lo, &hi, p) {
                Some((key(p), p, set.id[i], u32::MAX, set.owner[i]))
            } else {
                None
            }
        })
        .collect();
    let base = PointSet {
        pos: Vec::new(),
        id: Vec::new(),
        owner: Vec::new(),
        own_src: Vec::new(),
        lo,
        hi,
        covered,
        ..set
    };
    // A part of a set, in the set's order.
    assemble_sorted(all, base)
}

/// The point set of own points `own` at `level` whose k-NN are exact up to `hops`
/// neighbour hops from an own point, with its raw neighbours and, per point, whether
/// its own k-NN is exact. The box halo of width `w` comes first; the points it leaves
/// inexact (isolated returns, sparse vegetation, a border of the tile's sheet) then
/// get spot gathers, each a ball around the point as wide as its k-th neighbour
/// (wider for fewer hops out, so their neighbours' balls are mostly inside it),
/// repeated until every point needed is exact: each point is asked for at most once
/// (its own ball then holds its k-NN), so the halo is what the neighbourhoods need,
/// not the widest of them across the whole tile. A set too small for full k-NN lists
/// doubles the box instead. Seconds go to `laps` (read, neighbours).
fn complete(
    job: &TileJob<'_>,
    own: &[([f32; 3], u64)],
    mut w: f64,
    level: u8,
    hops: u8,
    laps: &mut Laps,
) -> Result<(PointSet, Neighbours, Vec<bool>, f64), BakeError> {
    let k = job.opts.k;
    let mut set = gather(job.wd, job.m, job.index, own, w, level)?;
    let narrow = box_width(job, &set, w);
    if narrow < w {
        w = narrow;
        set = narrow_box(job, set, w);
    }
    laps.lap(|s| &mut s.read);
    // After a spot gather: the lists before it and each point's index then.
    let mut before: Option<(Neighbours, Vec<u32>)> = None;
    let mut rounds = 0;
    loop {
        let nb = match before.take() {
            Some((prev, old)) => {
                // Spot gathers add points outside the box only (`for_candidates`): a
                // list whose ball lies inside the box, with a margin for the f32
                // distances, cannot take any of them.
                let (pos, lo, hi, tol) = (&set.pos, set.lo, set.hi, job.tol);
                let unreached = move |t: usize, r: f64| {
                    let p = pos[t];
                    let r = r * (1.0 + 1e-4) + 2.0 * tol;
                    (0..3).all(|a| f64::from(p[a]) - lo[a] > r && hi[a] - f64::from(p[a]) > r)
                };
                knn::neighbours_grown(&set.pos, k, &prev, &old, &unreached)
            }
            None => knn::neighbours_raw(&set.pos, k, &|_| {}),
        };
        let exact = exact_knn(&set, &nb, k, job.tol);
        laps.lap(|s| &mut s.neighbours);
        // How many hops each point is from an own point (`u8::MAX`: more than `hops`).
        let mut hop = vec![u8::MAX; set.pos.len()];
        for i in set.own.clone() {
            hop[i] = 0;
        }
        let mut front: Vec<usize> = set.own.clone().collect();
        for h in 1..=hops {
            let mut next = Vec::new();
            for &i in &front {
                for (j, _) in nb.of(i) {
                    if hop[j] == u8::MAX {
                        hop[j] = h;
                        next.push(j);
                    }
                }
            }
            front = next;
        }
        let wanted: Vec<usize> = (0..set.pos.len())
            .filter(|&i| hop[i] != u8::MAX && !exact[i])
            .collect();
        if wanted.is_empty() {
            return Ok((set, nb, exact, w));
        }
        rounds += 1;
        // A set too small for full lists, or spot gathers that do not settle within
        // [`MAX_SPOT_ROUNDS`] (a volumetric cloud: each round's points need their
        // own): the box is doubled from then on, as before spot gathers.
        if rounds > MAX_SPOT_ROUNDS
            || wanted
                .iter()
                .any(|&i| kth_reach(&nb, k, job.tol, i).is_none())
        {
            rounds = MAX_SPOT_ROUNDS + 1;
            w *= 2.0;
            set = gather(job.wd, job.m, job.index, own, w, level)?;
            laps.lap(|s| &mut s.read);
            continue;
        }
        let ask: Vec<(usize, f64, f64)> = wanted
            .iter()
            .map(|&i| {
                let r = kth_reach(&nb, k, job.tol, i).expect("full lists");
                (i, r, 1.0 + 0.25 * f64::from(hops - hop[i]))
            })
            .collect();
        drop(exact);
        let ids: Vec<u64> = ask.iter().map(|a| set.id[a.0]).collect();
        let prev_ids = set.id.clone();
        let (next, radii) = spot_gather(job, set, &nb, &ask, level)?;
        set = next;
        // The earlier points keep their order (a subsequence of the new set).
        let mut old = vec![knn::NONE; set.pos.len()];
        let mut p = 0;
        for (t, id) in set.id.iter().enumerate() {
            if p < prev_ids.len() && prev_ids[p] == *id {
                old[t] = p as u32;
                p += 1;
            }
        }
        // (Every earlier point is kept; were one merged away, all lists are queried.)
        if p == prev_ids.len() {
            before = Some((nb, old));
        }
        for (id, r) in ids.into_iter().zip(radii) {
            let e = set.spots.entry(id).or_insert(0.0);
            *e = e.max(r);
        }
        laps.lap(|s| &mut s.read);
    }
}

/// `e[i]` and every raw neighbour of `i` satisfies `e`.
fn spread(e: &[bool], nb: &Neighbours) -> Vec<bool> {
    (0..e.len())
        .into_par_iter()
        .map(|i| {
            e[i] && nb.idx[i * nb.k..(i + 1) * nb.k]
                .iter()
                .all(|&j| j == knn::NONE || e[j as usize])
        })
        .collect()
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The orientation the manifest asks for, `Auto` resolved.
pub(crate) fn orient_used(m: &Manifest) -> Orient {
    let missing = if m.options.viewpoint.is_some() {
        0
    } else {
        m.no_viewpoint
    };
    match m.options.orient {
        Orient::Auto if missing == 0 && m.points > 0 => Orient::Viewpoint,
        Orient::Auto => Orient::Mst,
        o => o,
    }
}

pub(crate) fn tally(f: &mut FitCounts, info: &FitInfo) {
    match info.degree {
        3 => f.cubic += 1,
        2 => f.quadratic += 1,
        1 => f.linear += 1,
        _ => f.flat += 1,
    }
    f.ill_conditioned += info.ill_conditioned as u64;
    f.lift_rejected += info.lift_rejected as u64;
    f.empty_sectors += info.empty_sectors as u64;
    f.omega_clamped_min += info.clamped_min as u64;
    f.omega_clamped_max += info.clamped_max as u64;
    f.viewpoint_flipped += info.viewpoint_flipped as u64;
}

/// What the level-0 fit of a tile produced.
struct Level0 {
    nodes: Vec<NodeRec>,
    /// Per used own point (index into `used`): its level-0 splat's centre normal.
    refn: Vec<[f32; 3]>,
    fit: FitCounts,
    repaired: u64,
    /// Rows written.
    rows: u64,
}

/// Turn over, in place, the rows `i` of the (flushed) result `file` with `flip[i]`:
/// chunks read, flipped and written back on every core.
fn flip_rows(file: &std::fs::File, flip: &[bool]) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    const CHUNK: usize = 1 << 14;
    const ROW: usize = std::mem::size_of::<SplatRow>();
    flip.par_chunks(CHUNK).enumerate().try_for_each(|(c, f)| {
        if !f.iter().any(|&x| x) {
            return Ok(());
        }
        let at = (c * CHUNK * ROW) as u64;
        let mut rows = vec![SplatRow::zeroed(); f.len()];
        file.read_exact_at(bytemuck::cast_slice_mut(&mut rows), at)?;
        for (r, &x) in rows.iter_mut().zip(f) {
            if x {
                r.s = splat_to_row(&flipped(&row_to_splat(&r.s)));
            }
        }
        file.write_all_at(bytemuck::cast_slice(&rows), at)
    })
}

/// Width of a coarse fit's Gaussian weight as a multiple of its `h` (level 0's is 1).
/// A coarse point's 24 neighbours lie twice as far apart per level, so the full width
/// smooths the polynomial over a wider patch than the splat covers; measured on the
/// bunny and Igea (QUALITY.md, "Every level alone"; 0.4–1.0 tried), 0.7 brings 3 of
/// their 5 coarse levels closer to the QEM mesh at the 1-px distance (bunny L1 / L2
/// +0.5 / +0.7 dB, Igea L3 +1.3 dB; Igea L1 / L2 −0.2 / −0.3 dB), every fixed-size
/// score up or equal and every level's ring normals closer to the mesh's.
pub(crate) const COARSE_WEIGHT_WIDTH: f32 = 0.7;

/// A coarse splat of point `j` of `p`, centred on the point, with `r` (the level-0
/// splat's centre normal of the same point) as its normal and centre vertex normal.
/// Its polynomial is fitted with the narrower weight [`COARSE_WEIGHT_WIDTH`].
pub(crate) fn coarse_splat(
    p: &[[f32; 3]],
    nb: &Neighbours,
    frame: &Frame,
    j: usize,
    r: [f32; 3],
    params: &FitParams,
) -> Splat {
    // The splat's normal is the level-0 normal of its point (fine-scale and
    // already oriented); the coarse neighbours give its axes, extents and lift.
    let fine = Frame {
        n: r,
        k1: frame.k1,
        kind: frame.kind,
    };
    let use_fine = r.iter().all(|c| c.is_finite()) && dot(r, r) > 0.5;
    let frame = if use_fine { &fine } else { frame };
    let fl = dot(frame.n, r) < 0.0;
    // The centre stays on the point, where `r` was measured: projected onto the coarse
    // MLS surface it would move up to a coarse extent away from it (onto the other
    // side of a thin part, even), and `r` would no longer be the normal there.
    let params = FitParams {
        project_center: false,
        weight_width: COARSE_WEIGHT_WIDTH,
        ..*params
    };
    let (mut s, _) = splat_of(p, nb, frame, fl, j, &params);
    if use_fine {
        // The centre is shaded with the level-0 normal too: the coarse polynomial's
        // gradient there is a smoothed estimate of it (measured 4.4° / 9.8° from the
        // bunny's mesh at levels 1 / 2 against 1.9° for level 0's; QUALITY.md).
        s.normals[0] = r;
    }
    if dot(s.normals[0], r) < 0.0 {
        let t = flipped(&s);
        if dot(t.normals[0], r) > dot(s.normals[0], r) {
            return t;
        }
    }
    s
}

/// For each node (`cells`, ranges into `list`), the points it hands to the next
/// level: those of `list` whose level is at least `level`, or its first point when
/// none is (so every node is covered by its parent).
pub(crate) fn hand_up(
    cells: &[Cell],
    list: &[u32],
    pos_of: impl Fn(u32) -> [f32; 3],
    level: u8,
) -> (Vec<u32>, Vec<usize>) {
    let mut out = Vec::new();
    let mut counts = Vec::with_capacity(cells.len());
    for c in cells {
        let before = out.len();
        out.extend(
            list[c.points.clone()]
                .iter()
                .copied()
                .filter(|&i| point_level(pos_of(i)) >= level),
        );
        if out.len() == before && !c.points.is_empty() {
            out.push(list[c.points.start]);
        }
        counts.push(out.len() - before);
    }
    (out, counts)
}

/// Bake tile `index` of the plan in `work` into its result (atomically). A finished
/// result of the same plan is kept as is (`Skipped`); running two copies at once
/// gives the same bytes. `progress(points)` reports level-0 points fitted (then, at
/// once, those merged as duplicates or removed as outliers): they add up to the tile's
/// points.
pub fn bake_tile(
    work: &Path,
    index: usize,
    run: &RunOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<TileOutcome, BakeError> {
    let wd = WorkDir::new(work);
    let _lock = wd.lock(super::fs::LockMode::Shared)?;
    let m = wd.load()?;
    for input in &m.inputs {
        super::plan::unchanged(input)?;
    }
    if index >= m.tiles.len() {
        return Err(BakeError::InvalidOption(format!(
            "--index {index}: the plan in {} has {} tiles (0..{})",
            work.display(),
            m.tiles.len(),
            m.tiles.len().saturating_sub(1)
        )));
    }
    let res = wd.tile_result(index);
    let hash = m.hash();
    // A finished result is kept only when every row it holds is as its tile wrote it:
    // anything else (damaged, another plan's, another layout) is baked again.
    if let Ok(f) = read_footer(&res)
        && f.manifest == hash
        && f.index == index
        && verify_result(&res, &f).is_ok()
    {
        return Ok(TileOutcome::Skipped);
    }
    crate::stage::with_pool(run.threads, || {
        bake_tile_inner(&wd, &m, hash, index, &res, progress)
    })
}

/// What a tile bakes from, fixed for the whole tile.
struct TileJob<'a> {
    wd: &'a WorkDir,
    m: &'a Manifest,
    index: usize,
    /// The manifest's hash: the result carries it.
    hash: u64,
    /// What the tile makes: the manifest's recipe.
    opts: &'a Recipe,
    params: FitParams,
    /// The orientation used (`Auto` resolved).
    orient: Orient,
    /// Distances below this are rounding: 1e-7 of the cloud's extent.
    tol: f64,
    /// The tile cell's largest side.
    side: f64,
}

impl TileJob<'_> {
    /// The viewpoint (local) of an own point: its scanner's, else `--viewpoint`'s.
    fn viewpoint(&self, r: &PointRec) -> Option<[f64; 3]> {
        let m = self.m;
        let user = self
            .opts
            .viewpoint
            .map(|v| [0, 1, 2].map(|a| v[a] - m.origin[a]));
        if r.vp == NO_VIEWPOINT {
            user
        } else {
            m.viewpoints
                .get(r.vp as usize)
                .map(|v| [0, 1, 2].map(|a| v[a] - m.origin[a]))
                .or(user)
        }
    }
}

/// Wall-clock laps into a tile's [`TileSeconds`].
struct Laps {
    clock: Instant,
    secs: TileSeconds,
}

impl Laps {
    fn new() -> Self {
        Self {
            clock: Instant::now(),
            secs: TileSeconds::default(),
        }
    }

    /// The time since the last lap, added to the stage `stage` picks.
    fn lap(&mut self, stage: impl FnOnce(&mut TileSeconds) -> &mut f64) {
        *stage(&mut self.secs) += self.clock.elapsed().as_secs_f64();
        self.clock = Instant::now();
    }
}

/// The tile's own points: its point file's records and their local positions and ids.
struct OwnPoints {
    recs: Vec<PointRec>,
    local: Vec<([f32; 3], u64)>,
}

fn read_own(job: &TileJob<'_>) -> Result<OwnPoints, BakeError> {
    let (m, index) = (job.m, job.index);
    let path = job.wd.tile_points(index);
    let recs: Vec<PointRec> = read_all(&path, Some(m.tile_expect(index)))?;
    in_cell(m, index, &path, &recs)?;
    let local = recs.iter().map(|r| (local(m, r.pos), r.id)).collect();
    Ok(OwnPoints { recs, local })
}

/// Level 0's point set (own and halo), its neighbours (outliers marked) and which
/// points' frames are those of the whole cloud; the halo width that gave them.
struct Halo0 {
    set: PointSet,
    nb: Neighbours,
    /// Per set point: its k-NN, and those of its neighbours' neighbours, are exact.
    exact: Vec<bool>,
    width: f64,
}

/// The level-0 halo: every own point's splat inputs complete (the k-NN of every point
/// within two neighbour hops of an own point exact, [`complete`]). The box comes
/// first, at the first width of the doubling at least [`HALO_START`] times the own
/// points' median k-th-neighbour distance (two hops of k-NN reach about 3 of them
/// beyond a point: the widths that sufficed were 2.8–4.5 times that median on the
/// torus, bunny, Igea and Autzen) or narrower when that box would hold more than
/// [`HALO_BOX_SHARE`] of the own points; spot gathers complete the rest. Growing the
/// box for the whole tile until its worst point was exact gave real lidar (isolated
/// returns far from the ground, sparse vegetation) halos of 3 times the tile.
fn grow_halo(job: &TileJob<'_>, own: &OwnPoints, laps: &mut Laps) -> Result<Halo0, BakeError> {
    let k = job.opts.k;
    let mut w = (6.0 * job.side / (own.recs.len().max(1) as f64).sqrt()).max(job.tol);
    let own_pos: Vec<[f32; 3]> = own.local.iter().map(|o| o.0).collect();
    let start = HALO_START * f64::from(knn::median_kth_distance(&own_pos, k, HALO_SAMPLE));
    drop(own_pos);
    while w < start {
        w *= 2.0;
    }
    let (set, nb, exact, w) = complete(job, &own.local, w, 0, 3, laps)?;
    let exact = spread(&spread(&exact, &nb), &nb);
    debug_assert!(set.own.clone().all(|i| exact[i]));
    let mut h = Halo0 {
        set,
        nb,
        exact,
        width: w,
    };
    knn::remove_outliers(&mut h.nb, job.opts.outlier_ratio);
    laps.lap(|s| &mut s.neighbours);
    Ok(h)
}

/// Per set point, its dense piece id (in order of first appearance; `u32::MAX` for
/// none), and the number of pieces.
///
/// With MST orientation the merge decides how pieces join, not the tile: a tile's MST
/// only sees part of the surface, so where the global tree would route around an
/// ambiguous band (overlapping scans, thin parts) it may have to cross it. So the tile
/// keeps only its confident orientation (pieces joined by edges whose normals agree
/// within [`PIECE_ANGLE_DEG`]) and hands the merge, per pair of touching pieces, the
/// cheapest edge between them ([`links`]): the merge runs Kruskal over pieces, votes
/// and these links together, as the in-core MST runs over edges. Otherwise a piece is
/// a connected component of the k-NN graph.
struct Pieces {
    comp: Vec<u32>,
    count: usize,
}

fn orient_pieces(job: &TileJob<'_>, h: &Halo0, frames: &[Frame]) -> Pieces {
    let label = if job.orient == Orient::Mst {
        pieces(&h.nb, frames, &h.exact)
    } else {
        crate::orient::labels(&h.nb)
    };
    let mut dense: HashMap<u32, u32> = HashMap::new();
    let mut comp = vec![u32::MAX; label.len()];
    for (c, &l) in comp.iter_mut().zip(&label) {
        if l != knn::NONE {
            let d = dense.len() as u32;
            *c = *dense.entry(l).or_insert(d);
        }
    }
    Pieces {
        comp,
        count: dense.len(),
    }
}

/// The own points that get a splat (indices into the set, Morton order) and the
/// level-0 leaves over them.
struct Used {
    used: Vec<u32>,
    leaves: Vec<Cell>,
}

fn used_points(job: &TileJob<'_>, h: &Halo0) -> Used {
    let used: Vec<u32> = h
        .set
        .own
        .clone()
        .filter(|&i| !h.nb.outlier[i])
        .map(|i| i as u32)
        .collect();
    let (lmin, lmax) = (job.m.lmin, job.m.lmax);
    let keys: Vec<u64> = used
        .iter()
        .map(|&i| octasplat_format::morton::key(h.set.pos[i as usize], lmin, lmax))
        .collect();
    let leaves = lod::leaves(&keys, job.opts.node_splats as usize);
    Used { used, leaves }
}

/// The stored rows of the tile's own points: their records and pieces.
struct Rows<'a> {
    own: &'a OwnPoints,
    set: &'a PointSet,
    comp: &'a [u32],
}

impl Rows<'_> {
    /// The record of own point `i` (a set index).
    fn rec(&self, i: u32) -> &PointRec {
        &self.own.recs[self.set.own_src[i as usize - self.set.own.start] as usize]
    }

    /// The stored row of own point `i`'s splat `s` (any level).
    fn splat(&self, i: u32, s: &Splat) -> SplatRow {
        let rec = self.rec(i);
        SplatRow {
            s: splat_to_row(s),
            comp: self.comp[i as usize],
            rgba: rec.rgba,
            intensity: rec.intensity,
            class: rec.class,
            ret: rec.ret,
            id: self.set.id[i as usize],
        }
    }
}

/// The result file being written and the rows in it so far.
struct Out<'a> {
    file: AtomicFile,
    path: &'a Path,
    rows: u64,
}

impl Out<'_> {
    /// Append `rows`: a node's splats.
    fn splats(&mut self, rows: &[SplatRow]) -> Result<(), TiledError> {
        self.rows += rows.len() as u64;
        self.file
            .write_all(bytemuck::cast_slice(rows))
            .map_err(io_at(self.path))
    }
}

/// What the level-0 fit reads: the tile, its level-0 set with neighbours and frames,
/// the rows' sources and the used points with their leaves.
struct FitInput<'a> {
    job: &'a TileJob<'a>,
    h: &'a Halo0,
    frames: &'a [Frame],
    rows: &'a Rows<'a>,
    u: &'a Used,
}

/// The level-0 fit of every leaf, each splat fitted with its point's sign (`sign`)
/// when that is known, else as its covariance frame has it (the MST's signs are
/// applied afterwards, [`fit_oriented`]).
fn fit_level0(
    fi: &FitInput<'_>,
    sign: Option<&[bool]>,
    out: &mut Out<'_>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Level0, TiledError> {
    let FitInput {
        job,
        h,
        frames,
        rows,
        u,
    } = *fi;
    let (set, nb) = (&h.set, &h.nb);
    let mut l = Level0 {
        nodes: Vec::new(),
        refn: vec![[0.0; 3]; u.used.len()],
        fit: FitCounts::default(),
        repaired: 0,
        rows: 0,
    };
    for leaf in &u.leaves {
        let pts = &u.used[leaf.points.clone()];
        let fitted: Vec<(Splat, FitInfo)> = pts
            .par_iter()
            .map(|&i| {
                let f = sign.is_some_and(|f| f[i as usize]);
                let (s, mut info) = splat_of(
                    &set.pos,
                    nb,
                    &frames[i as usize],
                    f,
                    i as usize,
                    &job.params,
                );
                if job.orient == Orient::Viewpoint
                    && let Some(v) = job.viewpoint(rows.rec(i))
                    && crate::stage::faces_away(&s, v)
                {
                    info.viewpoint_flipped = true;
                    return (flipped(&s), info);
                }
                (s, info)
            })
            .collect();
        let mut node_rows = Vec::with_capacity(pts.len());
        for ((s, info), (&i, r)) in fitted
            .iter()
            .zip(pts.iter().zip(&mut l.refn[leaf.points.clone()]))
        {
            tally(&mut l.fit, info);
            l.repaired += info.repaired as u64;
            *r = s.normals[0];
            node_rows.push(rows.splat(i, s));
        }
        let err = crate::stage::geometric_error(
            pts.iter().map(|&i| nb.h[i as usize]),
            &fitted.iter().map(|f| f.0).collect::<Vec<_>>(),
        );
        l.nodes.push(NodeRec {
            level: 0,
            geometric_error: err,
            start: l.rows,
            len: node_rows.len() as u64,
            children: Vec::new(),
            xxh3: 0,
        });
        l.rows += node_rows.len() as u64;
        out.splats(&node_rows)?;
        progress(pts.len() as u64);
    }
    Ok(l)
}

/// Each set point's sign and the level-0 fit with it. The MST (one core, most of it
/// sequential) runs beside the level-0 fit, which takes the other cores; the rows
/// whose sign the MST turns over are then rewritten in place (`fit::flipped` is the
/// fit with the other sign).
fn fit_oriented(
    fi: &FitInput<'_>,
    out: &mut Out<'_>,
    laps: &mut Laps,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Vec<bool>, Level0), TiledError> {
    let FitInput {
        job,
        h,
        frames,
        rows,
        u,
    } = *fi;
    let n = h.set.pos.len();
    match job.orient {
        Orient::Mst => {
            let (mst, l0) = rayon::join(
                || {
                    let t = Instant::now();
                    let o = crate::orient::mst(&h.set.pos, &h.nb, frames, &|_| {});
                    (o.flip, t.elapsed().as_secs_f64())
                },
                || fit_level0(fi, None, out, progress),
            );
            let ((flip, mst_seconds), mut l0) = (mst, l0?);
            laps.secs.orientation += mst_seconds;
            let row_flip: Vec<bool> = u
                .leaves
                .iter()
                .flat_map(|leaf| u.used[leaf.points.clone()].iter())
                .map(|&i| flip[i as usize])
                .collect();
            let file = out.file.flushed_file().map_err(io_at(out.path))?;
            flip_rows(file, &row_flip).map_err(io_at(out.path))?;
            for (r, &f) in l0.refn.iter_mut().zip(&row_flip) {
                if f {
                    *r = r.map(|c| -c);
                }
            }
            Ok((flip, l0))
        }
        Orient::Viewpoint => {
            let mut vps: Vec<Option<[f64; 3]>> = vec![None; n];
            for i in h.set.own.clone() {
                vps[i] = job.viewpoint(rows.rec(i as u32));
            }
            let flip = crate::orient::towards(&h.set.pos, frames, &vps);
            let l0 = fit_level0(fi, Some(&flip), out, progress)?;
            Ok((flip, l0))
        }
        Orient::None | Orient::Auto => {
            let flip = vec![false; n];
            let l0 = fit_level0(fi, Some(&flip), out, progress)?;
            Ok((flip, l0))
        }
    }
}

/// A set point's normal with its sign.
fn oriented(frames: &[Frame], flip: &[bool], i: usize) -> [f32; 3] {
    let f = frames[i].n;
    if flip[i] { [-f[0], -f[1], -f[2]] } else { f }
}

/// Per piece, its highest own point (ties: the lowest id); the own points' outlier
/// and degenerate counts into `counts`.
fn seeds(
    h: &Halo0,
    frames: &[Frame],
    flip: &[bool],
    pieces: &Pieces,
    counts: &mut TileCounts,
) -> Vec<Option<Seed>> {
    let (set, nb) = (&h.set, &h.nb);
    let mut seeds: Vec<Option<Seed>> = vec![None; pieces.count];
    for i in set.own.clone() {
        if nb.outlier[i] {
            counts.outliers += 1;
            continue;
        }
        match frames[i].kind {
            Kind::Collinear => counts.degenerate_collinear += 1,
            Kind::Coincident => counts.degenerate_coincident += 1,
            Kind::Surface => {}
        }
        let c = pieces.comp[i] as usize;
        let z = set.pos[i][2];
        let better = seeds[c].is_none_or(|s| z > s.z || (z == s.z && set.id[i] < s.id));
        if better {
            seeds[c] = Some(Seed {
                z,
                id: set.id[i],
                nz: oriented(frames, flip, i)[2],
            });
        }
    }
    seeds
}

/// Links between touching pieces: the cheapest edge (MST cost) and its sign.
fn links(h: &Halo0, frames: &[Frame], flip: &[bool], pieces: &Pieces) -> Vec<Link> {
    let comp = &pieces.comp;
    let mut best: HashMap<(u32, u32), (f32, bool)> = HashMap::new();
    for i in 0..comp.len() {
        if comp[i] == u32::MAX {
            continue;
        }
        for (j, _) in h.nb.of(i) {
            let (a, b) = (comp[i], comp[j]);
            if b == u32::MAX || a == b {
                continue;
            }
            let cost = edge_cost(&frames[i], &frames[j]);
            let agree = dot(oriented(frames, flip, i), oriented(frames, flip, j)) > 0.0;
            let e = best.entry((a.min(b), a.max(b))).or_insert((cost, agree));
            if cost < e.0 {
                *e = (cost, agree);
            }
        }
    }
    let mut links: Vec<Link> = best
        .into_iter()
        .map(|((a, b), (cost, agree))| Link { a, b, cost, agree })
        .collect();
    links.sort_unstable_by_key(|l| (l.a, l.b));
    links
}

/// Votes: halo points whose frame is exact here, grouped by the tile that owns the
/// point (sorted by owner, then id), so the merge reads the votes about one tile's
/// points at a time; and the range of each owner's votes.
fn votes(
    h: &Halo0,
    frames: &[Frame],
    flip: &[bool],
    pieces: &Pieces,
) -> (Vec<VoteRow>, Vec<VoteRange>) {
    let set = &h.set;
    let mut voters: Vec<(u32, VoteRow)> = (0..set.pos.len())
        .filter(|&i| !set.own.contains(&i) && h.exact[i] && !h.nb.outlier[i])
        .map(|i| {
            let row = VoteRow {
                id: set.id[i],
                n: oriented(frames, flip, i),
                comp: pieces.comp[i],
            };
            (set.owner[i], row)
        })
        .collect();
    voters.sort_unstable_by_key(|(owner, r)| (*owner, r.id));
    let mut owners: Vec<VoteRange> = Vec::new();
    for (i, (owner, _)) in voters.iter().enumerate() {
        match owners.last_mut() {
            Some(r) if r.owner == *owner => r.len += 1,
            _ => owners.push(VoteRange {
                owner: *owner,
                start: i as u64,
                len: 1,
                xxh3: 0,
            }),
        }
    }
    let votes: Vec<VoteRow> = voters.into_iter().map(|(_, r)| r).collect();
    for r in &mut owners {
        let rows = &votes[r.start as usize..(r.start + r.len) as usize];
        r.xxh3 = xxhash_rust::xxh3::xxh3_64(bytemuck::cast_slice(rows));
    }
    (votes, owners)
}

/// What level 0 hands to the coarse levels: the used own points' positions and ids,
/// their level-0 normals, and the leaves with their node ids.
struct Fine<'a> {
    set: &'a PointSet,
    /// The used own points (set indices).
    used: &'a [u32],
    /// Per used point, its level-0 splat's centre normal.
    refn: &'a [[f32; 3]],
}

impl Fine<'_> {
    /// Used point `j`'s position.
    fn pos(&self, j: u32) -> [f32; 3] {
        self.set.pos[self.used[j as usize] as usize]
    }

    /// Used point `j`'s id.
    fn id(&self, j: u32) -> u64 {
        self.set.id[self.used[j as usize] as usize]
    }
}

/// The nodes the coarse levels end with, and the points they hold, for the merge.
struct Coarse {
    /// Cells of the last level baked and their node ids.
    cells: Vec<Cell>,
    ids: Vec<u32>,
    /// That level's points, indices into the used points.
    list: Vec<u32>,
}

/// Coarse levels inside the tile, 1 .. `merge_level`: each level's points (handed up
/// from the level below) with a halo completed as at level 0 (a box from twice the
/// width per level, then spot gathers) until their own k-NN are exact, coarse splats
/// fitted and appended.
#[allow(clippy::too_many_arguments)]
fn coarse_levels(
    job: &TileJob<'_>,
    fine: &Fine<'_>,
    rows: &Rows<'_>,
    leaves: Vec<Cell>,
    nodes: &mut Vec<NodeRec>,
    w0: f64,
    halo: &mut Halo,
    out: &mut Out<'_>,
    counts: &mut TileCounts,
) -> Result<Coarse, BakeError> {
    let max = job.opts.node_splats as usize;
    let mut c = Coarse {
        ids: (0..nodes.len() as u32).collect(),
        list: (0..fine.used.len() as u32).collect(),
        cells: leaves,
    };
    let upos = |j: u32| fine.pos(j);
    for level in 1..job.m.merge_level {
        let (next, per_node) = hand_up(&c.cells, &c.list, upos, level);
        let groups = lod::parents_counted(&c.cells, &per_node, max);
        let own_l: Vec<([f32; 3], u64)> = next.iter().map(|&j| (upos(j), fine.id(j))).collect();
        let mut laps = Laps::new();
        let (cset, cnb, _, wl) = complete(
            job,
            &own_l,
            w0 * f64::from(1u32 << level),
            level,
            0,
            &mut laps,
        )?;
        halo.widths.push(wl);
        halo.points.push(cset.halo() as u64);
        let cframes = crate::normals::frames(&cset.pos, &cnb, job.opts.centroid, &|_| {});
        // Own coarse point t (index into `next`) sits at set index cset.own.start + its
        // rank: `own_src` maps set order back to `own_l` order (both Morton: identity).
        let mut nids = Vec::with_capacity(groups.len());
        for (cell, children) in &groups {
            let range = cell.points.clone();
            let splats: Vec<Splat> = range
                .clone()
                .into_par_iter()
                .map(|t| {
                    let ci = cset.own.start + t;
                    debug_assert_eq!(cset.own_src[t] as usize, t);
                    let r = fine.refn[next[t] as usize];
                    coarse_splat(&cset.pos, &cnb, &cframes[ci], ci, r, &job.params)
                })
                .collect();
            let err = crate::stage::geometric_error(
                range.clone().map(|t| cnb.h[cset.own.start + t]),
                &splats,
            );
            let node_rows: Vec<SplatRow> = range
                .clone()
                .zip(&splats)
                .map(|(t, s)| rows.splat(fine.used[next[t] as usize], s))
                .collect();
            counts.coarse_splats += node_rows.len() as u64;
            nodes.push(NodeRec {
                level,
                geometric_error: err,
                start: out.rows,
                len: node_rows.len() as u64,
                children: c.ids[children.clone()].to_vec(),
                xxh3: 0,
            });
            out.splats(&node_rows)?;
            nids.push((nodes.len() - 1) as u32);
        }
        c.ids = nids;
        c.cells = groups.into_iter().map(|(c, _)| c).collect();
        c.list = next;
    }
    Ok(c)
}

/// The halo width and halo points per level.
#[derive(Default)]
struct Halo {
    widths: Vec<f64>,
    points: Vec<u64>,
}

/// The points handed to the merge: each last-level node's points of level
/// `merge_level` (or its first), with their level-0 normals and attributes.
fn top_points(
    job: &TileJob<'_>,
    fine: &Fine<'_>,
    rows: &Rows<'_>,
    c: &Coarse,
) -> (Vec<TopNode>, Vec<TopRow>) {
    let (top_pts, per_node) = hand_up(&c.cells, &c.list, |j| fine.pos(j), job.m.merge_level);
    let mut top_nodes = Vec::with_capacity(c.cells.len());
    let mut at = 0u64;
    for ((cell, &cnt), &node) in c.cells.iter().zip(&per_node).zip(&c.ids) {
        top_nodes.push(TopNode {
            node,
            prefix: cell.prefix,
            depth: cell.depth,
            start: at,
            len: cnt as u64,
        });
        at += cnt as u64;
    }
    let top = top_pts
        .iter()
        .map(|&j| {
            let i = fine.used[j as usize];
            let rec = rows.rec(i);
            TopRow {
                pos: fine.pos(j),
                refn: fine.refn[j as usize],
                comp: rows.comp[i as usize],
                rgba: rec.rgba,
                intensity: rec.intensity,
                class: rec.class,
                ret: rec.ret,
                pad: 0,
                id: fine.id(j),
            }
        })
        .collect();
    (top_nodes, top)
}

/// What a tile result holds besides its splat rows.
struct Sections {
    nodes: Vec<NodeRec>,
    top_nodes: Vec<TopNode>,
    top: Vec<TopRow>,
    seeds: Vec<Option<Seed>>,
    links: Vec<Link>,
    votes: Vec<VoteRow>,
    vote_owners: Vec<VoteRange>,
    counts: TileCounts,
    fit: FitCounts,
    halo: Halo,
    seconds: TileSeconds,
}

/// Write the result's vote and top sections after its splat rows, each node's
/// checksum over its rows as they are on disk (the MST's flips rewrote some in
/// place), then the footer, and commit the file.
fn write_result(job: &TileJob<'_>, mut out: Out<'_>, s: Sections) -> Result<(), BakeError> {
    let io = io_at(out.path);
    let splats_total = out.rows;
    let votes_at = splats_total * 224;
    out.file
        .write_all(bytemuck::cast_slice(&s.votes))
        .map_err(&io)?;
    let top_at = votes_at + s.votes.len() as u64 * 24;
    out.file
        .write_all(bytemuck::cast_slice(&s.top))
        .map_err(&io)?;
    let top_xxh3 = xxhash_rust::xxh3::xxh3_64(bytemuck::cast_slice(&s.top));
    let file = out.file.flushed_file().map_err(&io)?;
    let mut nodes = s.nodes;
    for n in &mut nodes {
        n.xxh3 = hash_rows(file, n.start * 224, n.len, 224).map_err(&io)?;
    }
    let footer = Footer {
        kind: TILE_KIND.into(),
        layout: TILE_LAYOUT,
        manifest: job.hash,
        index: job.index,
        nodes,
        top_nodes: s.top_nodes,
        seeds: s.seeds,
        links: s.links,
        splats_at: 0,
        splats: splats_total,
        votes_at,
        votes: s.votes.len() as u64,
        vote_owners: s.vote_owners,
        top_at,
        top: s.top.len() as u64,
        top_xxh3,
        counts: s.counts,
        fit: s.fit,
        widths: s.halo.widths,
        halo: s.halo.points,
        seconds: s.seconds,
    };
    write_footer(&mut out.file, &footer).map_err(&io)?;
    out.file.commit().map_err(TiledError::from)?;
    Ok(())
}

/// Bake one tile: the named steps in order (read, grow the halo, level-0 frames,
/// orient pieces, fit, seeds, links and votes, coarse levels, write the result).
fn bake_tile_inner(
    wd: &WorkDir,
    m: &Manifest,
    hash: u64,
    index: usize,
    res: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<TileOutcome, BakeError> {
    let t0 = Instant::now();
    let tile = &m.tiles[index];
    let ext = (0..3)
        .map(|a| f64::from(m.lmax[a]) - f64::from(m.lmin[a]))
        .fold(0.0, f64::max);
    let job = TileJob {
        wd,
        m,
        index,
        hash,
        opts: &m.options,
        params: m.options.fit_params(),
        orient: orient_used(m),
        tol: 1e-7 * ext.max(1e-30),
        side: (0..3).map(|a| tile.hi[a] - tile.lo[a]).fold(0.0, f64::max),
    };
    let own = read_own(&job)?;
    let mut laps = Laps::new();
    let h = grow_halo(&job, &own, &mut laps)?;
    let frames = crate::normals::frames(&h.set.pos, &h.nb, job.opts.centroid, &|_| {});
    laps.lap(|s| &mut s.normals);
    let pieces = orient_pieces(&job, &h, &frames);
    let mut counts = TileCounts {
        points: own.recs.len() as u64,
        duplicates_merged: h.set.duplicates_own,
        ..Default::default()
    };
    // Creating it sweeps the temporaries of this tile's killed writers (their locks
    // are free; a copy running now, on any node, keeps its own).
    // Read and write: the MST orientation turns rows over in place (`flip_rows`).
    let mut out = Out {
        file: AtomicFile::create(res).map_err(TiledError::from)?,
        path: res,
        rows: 0,
    };
    let u = used_points(&job, &h);
    counts.used = u.used.len() as u64;
    let rows = Rows {
        own: &own,
        set: &h.set,
        comp: &pieces.comp,
    };
    laps.lap(|s| &mut s.orientation);
    let fi = FitInput {
        job: &job,
        h: &h,
        frames: &frames,
        rows: &rows,
        u: &u,
    };
    let (flip, l0) = fit_oriented(&fi, &mut out, &mut laps, progress)?;
    counts.nonfinite_repaired += l0.repaired;
    let seeds = seeds(&h, &frames, &flip, &pieces, &mut counts);
    let links = if job.orient == Orient::Mst {
        links(&h, &frames, &flip, &pieces)
    } else {
        Vec::new()
    };
    let (votes, vote_owners) = votes(&h, &frames, &flip, &pieces);
    // The tile's points that get no splat (merged duplicates, outliers) are done too:
    // the reports add up to the tile's points.
    progress((own.recs.len() as u64).saturating_sub(u.used.len() as u64));
    let halo0 = h.set.halo() as u64;
    let mut halo = Halo {
        widths: vec![h.width],
        points: vec![halo0],
    };
    laps.lap(|s| &mut s.fit);
    // The level-0 neighbours are no longer needed.
    drop(h.nb);
    drop(h.exact);
    drop(frames);
    let fine = Fine {
        set: &h.set,
        used: &u.used,
        refn: &l0.refn,
    };
    let mut nodes = l0.nodes;
    let coarse = coarse_levels(
        &job,
        &fine,
        &rows,
        u.leaves,
        &mut nodes,
        h.width,
        &mut halo,
        &mut out,
        &mut counts,
    )?;
    laps.lap(|s| &mut s.coarse);
    let (top_nodes, top) = top_points(&job, &fine, &rows, &coarse);
    let sections = Sections {
        nodes,
        top_nodes,
        top,
        seeds,
        links,
        votes,
        vote_owners,
        counts,
        fit: l0.fit,
        halo,
        seconds: laps.secs,
    };
    write_result(&job, out, sections)?;
    Ok(TileOutcome::Baked {
        points: own.recs.len() as u64,
        halo: halo0,
        halo_width: h.width / job.side.max(1e-30),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
