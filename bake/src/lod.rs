//! The level-of-detail hierarchy's layout: which points form which node.
//!
//! Points arrive sorted by their 63-bit Morton key (21 bits per axis, see
//! [`octasplat_format::morton::key`]), so every octree cell is a contiguous run.
//!
//! - **Leaves** (level 0): the octree is split cell by cell until a cell holds at
//!   most `max` points ([`leaves`]); each such cell is one leaf, so leaves are
//!   spatially compact and in Morton order.
//! - **Coarser levels**: every node of level `L` keeps every 4th of its points (in
//!   Morton order, at least one: about twice the spacing on a surface) for its
//!   parent ([`subsample`]); consecutive nodes whose cells share an octree cell are
//!   grouped under one parent while the kept points fit in `max` ([`parents`]).
//!   Levels stop when one node (the root) remains.

use std::ops::Range;

/// Bits per axis of a Morton key, and so the octree's depth.
pub const DEPTH: u8 = 21;

/// Points kept per point of the level below (every `SUBSAMPLE`-th in Morton order).
pub const SUBSAMPLE: usize = 4;

/// One node of a level: its octree cell and its points (a range of that level's
/// point list, in Morton order).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cell {
    /// The cell's key prefix: the top `3 · depth` bits of its points' keys.
    pub prefix: u64,
    /// Octree depth (0: the whole box, [`DEPTH`]: a finest cell).
    pub depth: u8,
    /// The points, as indices into the level's point list.
    pub points: Range<usize>,
}

/// The octant (0..8) of `key`'s cell at depth `d` (1..=DEPTH) within its parent.
fn digit(prefix: u64, depth: u8, d: u8) -> u64 {
    (prefix >> (3 * u32::from(depth - d))) & 7
}

/// Split Morton-sorted `keys` into leaves of at most `max` points (`max ≥ 1`),
/// each an octree cell (a finest cell with more points is cut into runs of `max`).
pub fn leaves(keys: &[u64], max: usize) -> Vec<Cell> {
    let mut out = Vec::new();
    if !keys.is_empty() {
        split(keys, 0..keys.len(), 0, 0, max.max(1), &mut out);
    }
    out
}

fn split(keys: &[u64], r: Range<usize>, prefix: u64, depth: u8, max: usize, out: &mut Vec<Cell>) {
    if r.len() <= max {
        out.push(Cell {
            prefix,
            depth,
            points: r,
        });
        return;
    }
    if depth == DEPTH {
        let mut a = r.start;
        while a < r.end {
            let b = (a + max).min(r.end);
            out.push(Cell {
                prefix,
                depth,
                points: a..b,
            });
            a = b;
        }
        return;
    }
    let shift = 3 * u32::from(DEPTH - depth - 1);
    let mut a = r.start;
    while a < r.end {
        let child = keys[a] >> shift;
        // The run of keys with this child prefix (sorted, so contiguous).
        let len = keys[a..r.end].partition_point(|&k| k >> shift == child);
        split(keys, a..a + len, child, depth + 1, max, out);
        a += len;
    }
}

/// The points of node range `r` kept for the parent: every [`SUBSAMPLE`]-th.
pub fn subsample(r: Range<usize>) -> impl Iterator<Item = usize> {
    r.step_by(SUBSAMPLE)
}

/// Points [`subsample`] keeps of a node with `n` points.
pub fn kept(n: usize) -> usize {
    n.div_ceil(SUBSAMPLE)
}

/// Group the nodes of one level (`cells`, in Morton order, disjoint cells) under
/// parents whose kept points number at most `max`, each node keeping [`kept`] of its
/// points (see [`parents_counted`]).
pub fn parents(cells: &[Cell], max: usize) -> Vec<(Cell, Range<usize>)> {
    let counts: Vec<usize> = cells.iter().map(|c| kept(c.points.len())).collect();
    parents_counted(cells, &counts, max)
}

/// Group the nodes of one level (`cells`, in Morton order, disjoint cells), node `i`
/// handing `counts[i]` points to its parent, under parents of at most `max` points:
/// each parent is a range of consecutive child nodes inside one octree cell, returned
/// with that cell (its `points` are the range of the parent level's point list,
/// children's points concatenated in order). Every child gets exactly one parent.
pub fn parents_counted(cells: &[Cell], counts: &[usize], max: usize) -> Vec<(Cell, Range<usize>)> {
    let mut starts = Vec::with_capacity(cells.len() + 1);
    let mut acc = 0;
    for &c in counts {
        starts.push(acc);
        acc += c;
    }
    starts.push(acc);
    let mut out = Vec::new();
    if !cells.is_empty() {
        group(cells, &starts, 0..cells.len(), 0, 0, max.max(1), &mut out);
    }
    out
}

fn group(
    cells: &[Cell],
    starts: &[usize],
    r: Range<usize>,
    prefix: u64,
    depth: u8,
    max: usize,
    out: &mut Vec<(Cell, Range<usize>)>,
) {
    let total = starts[r.end] - starts[r.start];
    let push = |out: &mut Vec<_>, r: Range<usize>| {
        out.push((
            Cell {
                prefix,
                depth,
                points: starts[r.start]..starts[r.end],
            },
            r,
        ));
    };
    if total <= max || r.len() == 1 {
        push(out, r);
        return;
    }
    // Every node here lies inside the cell; one that *is* the cell (depth == depth)
    // can only be a run of a split finest cell: group those greedily by count.
    if depth == DEPTH || cells[r.start].depth == depth {
        let mut a = r.start;
        while a < r.end {
            let mut b = a + 1;
            while b < r.end && starts[b + 1] - starts[a] <= max {
                b += 1;
            }
            push(out, a..b);
            a = b;
        }
        return;
    }
    let mut a = r.start;
    while a < r.end {
        let d = digit(cells[a].prefix, cells[a].depth, depth + 1);
        let mut b = a + 1;
        while b < r.end
            && cells[b].depth > depth
            && digit(cells[b].prefix, cells[b].depth, depth + 1) == d
        {
            b += 1;
        }
        let child = (prefix << 3) | d;
        group(cells, starts, a..b, child, depth + 1, max, out);
        a = b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(n: usize, seed: u64) -> Vec<u64> {
        let mut s = seed;
        let mut k: Vec<u64> = (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                s >> 1
            })
            .collect();
        k.sort_unstable();
        k
    }

    #[test]
    fn leaves_cover_every_point_once_in_cells_of_at_most_max() {
        let k = keys(10_000, 7);
        let l = leaves(&k, 300);
        let mut next = 0;
        for c in &l {
            assert_eq!(c.points.start, next);
            assert!(!c.points.is_empty() && c.points.len() <= 300);
            for &key in &k[c.points.clone()] {
                let shift = 3 * u32::from(DEPTH - c.depth);
                assert_eq!(key >> shift, c.prefix, "a point outside its leaf's cell");
            }
            next = c.points.end;
        }
        assert_eq!(next, k.len());
        assert!(l.len() >= 10_000 / 300);
    }

    #[test]
    fn identical_keys_are_cut_into_runs() {
        let k = vec![5u64; 1000];
        let l = leaves(&k, 256);
        assert_eq!(l.len(), 4);
        assert!(l.iter().all(|c| c.depth == DEPTH));
        let p = parents(&l, 256);
        assert_eq!(p.len(), 1, "1000 points keep 250, one parent");
    }

    #[test]
    fn levels_reach_one_root_with_bounded_nodes() {
        let k = keys(200_000, 3);
        let max = 1000;
        let mut cells = leaves(&k, max);
        let mut levels = 1;
        while cells.len() > 1 {
            let p = parents(&cells, max);
            let mut next = 0;
            for (c, children) in &p {
                assert!(c.points.len() <= max);
                assert_eq!(c.points.start, next);
                next = c.points.end;
                let want: usize = cells[children.clone()]
                    .iter()
                    .map(|c| kept(c.points.len()))
                    .sum();
                assert_eq!(c.points.len(), want);
            }
            let covered: usize = p.iter().map(|(_, r)| r.len()).sum();
            assert_eq!(covered, cells.len());
            assert!(p.len() < cells.len() || levels < 3, "no progress");
            cells = p.into_iter().map(|(c, _)| c).collect();
            levels += 1;
            assert!(levels < 20);
        }
        assert!(levels >= 3, "{levels} levels");
    }
}
