//! `octabake merge`: agree the orientation across tiles, bake the upper levels and
//! write the file.

use super::result::{
    Footer, NodeRec, SplatRow, TileCounts, TileSeconds, TopRow, VoteRow, read_footer, read_rows,
    row_to_splat,
};
use super::tile::{coarse_splat, hand_up, orient_used};
use super::{Manifest, TiledError, WorkDir};
use crate::fit::flipped;
use crate::lod::{self, Cell};
use crate::stage::{NodeOut, NodeSink};
use crate::summary::{BakeSummary, FitCounts, PointCounts};
use crate::union_find::UnionFind;
use crate::{BakeError, BakeParams, Orient};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// What the merge found, for the summary.
pub(crate) struct Merged {
    pub summary: BakeSummary,
}

/// The orientation votes the merge read: all of them, and the most it held at once
/// (the votes about one tile's points, from every tile that has them in its halo).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct VoteStats {
    pub total: u64,
    pub peak: u64,
}

/// Agree and disagree counts of the votes between two pieces (`a < b`, global piece ids).
type Edges = HashMap<(u32, u32), (u64, u64)>;

fn load_footers(wd: &WorkDir, m: &Manifest) -> Result<Vec<Footer>, BakeError> {
    let hash = m.hash();
    let mut footers = Vec::with_capacity(m.tiles.len());
    let mut missing = Vec::new();
    for i in 0..m.tiles.len() {
        let path = wd.tile_result(i);
        match read_footer(&path) {
            Ok(f) if f.manifest == hash && f.index == i => {
                if f.vote_owners
                    .iter()
                    .any(|r| r.owner as usize >= m.tiles.len())
                {
                    return Err(TiledError::BadResult {
                        path,
                        reason: "votes about a tile the plan does not have".into(),
                    }
                    .into());
                }
                footers.push(f)
            }
            // Another plan's result, or one of another layout: `tile` bakes it again.
            Ok(_) | Err(TiledError::OtherLayout { .. }) => missing.push(i),
            Err(TiledError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
                missing.push(i)
            }
            Err(e) => return Err(e.into()),
        }
    }
    if !missing.is_empty() {
        return Err(TiledError::MissingTiles {
            work: wd.root.clone(),
            missing,
            total: m.tiles.len(),
        }
        .into());
    }
    Ok(footers)
}

/// The first global piece id of each tile.
fn piece_base(footers: &[Footer]) -> Vec<u32> {
    footers
        .iter()
        .scan(0u32, |acc, f| {
            let b = *acc;
            *acc += f.seeds.len() as u32;
            Some(b)
        })
        .collect()
}

/// The votes between pieces: for each halo point whose frame a tile computed exactly
/// (a vote), whether its oriented normal there agrees with its owner tile's level-0
/// splat of the same point. Owner by owner: the votes about tile `u`'s points (the
/// ranges of every tile that has some) are read and sorted by id, then `u`'s level-0
/// rows are streamed past them, so at most the votes about one tile are in memory.
fn vote_edges(
    wd: &WorkDir,
    footers: &[Footer],
    base: &[u32],
) -> Result<(Edges, VoteStats), BakeError> {
    // Per owner tile: (voter tile, first row, rows).
    let mut about: Vec<Vec<(usize, u64, u64, u64)>> = vec![Vec::new(); footers.len()];
    for (t, f) in footers.iter().enumerate() {
        for r in &f.vote_owners {
            about[r.owner as usize].push((t, r.start, r.len, r.xxh3));
        }
    }
    let mut edges = Edges::new();
    let mut stats = VoteStats::default();
    // (id, voter's piece, voter's oriented normal), reused owner after owner.
    let mut votes: Vec<(u64, u32, [f32; 3])> = Vec::new();
    for (u, f) in footers.iter().enumerate() {
        if about[u].is_empty() {
            continue;
        }
        votes.clear();
        votes.reserve_exact(about[u].iter().map(|a| a.2).sum::<u64>() as usize);
        for &(t, start, len, sum) in &about[u] {
            let path = wd.tile_result(t);
            let rows: Vec<VoteRow> =
                read_rows(&path, footers[t].votes_at + start * 24, len, Some(sum))?;
            for r in &rows {
                if r.comp as usize >= footers[t].seeds.len() {
                    return Err(bad_row(&path));
                }
                votes.push((r.id, base[t] + r.comp, r.n));
            }
        }
        votes.sort_unstable_by_key(|v| (v.0, v.1));
        stats.total += votes.len() as u64;
        stats.peak = stats.peak.max(votes.len() as u64);
        let path = wd.tile_result(u);
        for node in f.nodes.iter().filter(|n| n.level == 0) {
            for r in &node_rows(&path, f, node)? {
                let first = votes.partition_point(|v| v.0 < r.id);
                let own = base[u] + r.comp;
                let nn = [r.s[9], r.s[10], r.s[11]];
                for &(_, node, v) in votes[first..].iter().take_while(|v| v.0 == r.id) {
                    let agree = v[0] * nn[0] + v[1] * nn[1] + v[2] * nn[2] > 0.0;
                    let key = (own.min(node), own.max(node));
                    let e = edges.entry(key).or_default();
                    if agree {
                        e.0 += 1;
                    } else {
                        e.1 += 1;
                    }
                }
            }
        }
    }
    Ok((edges, stats))
}

/// A row whose fields the checksum vouched for but that names a piece the tile does
/// not have: written by another program.
fn bad_row(path: &Path) -> BakeError {
    TiledError::BadResult {
        path: path.to_path_buf(),
        reason: "a row names a piece the tile does not have".into(),
    }
    .into()
}

/// The rows of `node` of the tile result `path` (footer `f`), checked: their
/// checksum, finite splats, pieces the tile has.
fn node_rows(path: &Path, f: &Footer, node: &NodeRec) -> Result<Vec<SplatRow>, BakeError> {
    let rows: Vec<SplatRow> = read_rows(
        path,
        f.splats_at + node.start * 224,
        node.len,
        Some(node.xxh3),
    )?;
    if rows.iter().any(|r| !r.s.iter().all(|c| c.is_finite())) {
        return Err(TiledError::BadResult {
            path: path.to_path_buf(),
            reason: "a splat that is not finite".into(),
        }
        .into());
    }
    if rows.iter().any(|r| r.comp as usize >= f.seeds.len()) {
        return Err(bad_row(path));
    }
    Ok(rows)
}

/// Per (tile, component) node: whether to flip it; the number of surfaces; the votes read.
fn resolve(
    wd: &WorkDir,
    footers: &[Footer],
    orient: Orient,
) -> Result<(Vec<Vec<bool>>, u64, VoteStats), BakeError> {
    let base = piece_base(footers);
    let total = footers.iter().map(|f| f.seeds.len()).sum::<usize>();
    let (edges, stats) = vote_edges(wd, footers, &base)?;
    // Kruskal over pieces: first the votes (the same point seen by two tiles: exact),
    // strongest first; then each tile's links between its pieces, cheapest first, as
    // the in-core MST takes edges. Ties in a fixed order.
    let mut list: Vec<(f32, u64, u32, u32, bool)> = edges
        .into_iter()
        .map(|((a, b), (agree, disagree))| {
            (
                -1.0,
                u64::MAX - agree.abs_diff(disagree),
                a,
                b,
                disagree > agree,
            )
        })
        .collect();
    for (t, f) in footers.iter().enumerate() {
        for l in &f.links {
            list.push((l.cost, 0, base[t] + l.a, base[t] + l.b, !l.agree));
        }
    }
    list.sort_unstable_by(|x, y| {
        x.0.total_cmp(&y.0)
            .then(x.1.cmp(&y.1))
            .then(x.2.cmp(&y.2))
            .then(x.3.cmp(&y.3))
    });
    let mut dsu = UnionFind::<bool>::new(total);
    for (_, _, a, b, flip) in list {
        if a != b {
            dsu.union_rel(a, b, flip);
        }
    }
    // Each surface's seed: its highest point (ties: the lowest id), as the in-core MST.
    let mut best: HashMap<u32, (f32, u64, bool)> = HashMap::new();
    for (t, f) in footers.iter().enumerate() {
        for (c, s) in f.seeds.iter().enumerate() {
            let Some(s) = s else { continue };
            let (root, par) = dsu.find_rel(base[t] + c as u32);
            let nz = if par { -s.nz } else { s.nz };
            let e = best.entry(root).or_insert((s.z, s.id, nz < 0.0));
            if s.z > e.0 || (s.z == e.0 && s.id < e.1) {
                *e = (s.z, s.id, nz < 0.0);
            }
        }
    }
    let surfaces = best.len() as u64;
    let mut flips = Vec::with_capacity(footers.len());
    for (t, f) in footers.iter().enumerate() {
        let mut v = Vec::with_capacity(f.seeds.len());
        for c in 0..f.seeds.len() {
            let (root, par) = dsu.find_rel(base[t] + c as u32);
            let group = best.get(&root).is_some_and(|b| b.2);
            v.push(orient == Orient::Mst && (par ^ group));
        }
        flips.push(v);
    }
    Ok((flips, surfaces, stats))
}

fn node_out(
    m: &Manifest,
    level: u8,
    geometric_error: f32,
    rows: &[SplatRow],
    flips: &[bool],
    children: Vec<u32>,
) -> NodeOut {
    let splats = rows
        .par_iter()
        .map(|r| {
            let s = row_to_splat(&r.s);
            if flips.get(r.comp as usize).copied().unwrap_or(false) {
                flipped(&s)
            } else {
                s
            }
        })
        .collect();
    NodeOut {
        level,
        geometric_error,
        splats,
        colors: m.has_color.then(|| rows.iter().map(|r| r.rgba).collect()),
        lidar: m
            .has_lidar
            .then(|| rows.iter().map(|r| (r.intensity, r.class, r.ret)).collect()),
        children,
    }
}

/// What the tiles handed up, after their nodes went to the sink: the top points
/// (signs agreed), the cells holding them and their nodes' sink ids, and the tiles'
/// counts and timings summed.
struct Handed {
    top: Vec<TopRow>,
    cells: Vec<Cell>,
    ids: Vec<u32>,
    /// The next sink id.
    next_id: u32,
    fit: FitCounts,
    counts: TileCounts,
    secs: TileSeconds,
    /// Level-0 halo points over all tiles.
    halo_pts: u64,
}

/// Every tile's nodes to `sink`, their rows' signs agreed (`flips`), tile by tile
/// (children first); the points they hand to the merge's levels collected.
fn tile_nodes(
    wd: &WorkDir,
    m: &Manifest,
    footers: &[Footer],
    flips: &[Vec<bool>],
    sink: &mut NodeSink<'_>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Handed, BakeError> {
    let mut h = Handed {
        top: Vec::new(),
        cells: Vec::new(),
        ids: Vec::new(),
        next_id: 0,
        fit: FitCounts::default(),
        counts: TileCounts::default(),
        secs: TileSeconds::default(),
        halo_pts: 0,
    };
    let tile_splats: u64 = footers
        .iter()
        .flat_map(|f| f.nodes.iter().map(|n| n.len))
        .sum();
    let mut handed = 0u64;
    progress(0, tile_splats);
    for (t, f) in footers.iter().enumerate() {
        let path = wd.tile_result(t);
        let mut sink_ids = Vec::with_capacity(f.nodes.len());
        for node in &f.nodes {
            let rows = node_rows(&path, f, node)?;
            let children = node
                .children
                .iter()
                .map(|&c| sink_ids[c as usize])
                .collect();
            let out = node_out(
                m,
                node.level,
                node.geometric_error,
                &rows,
                &flips[t],
                children,
            );
            sink(out)?;
            handed += rows.len() as u64;
            progress(handed, tile_splats);
            sink_ids.push(h.next_id);
            h.next_id += 1;
        }
        let rows: Vec<TopRow> = read_rows(&path, f.top_at, f.top, Some(f.top_xxh3))?;
        let offset = h.top.len();
        for tn in &f.top_nodes {
            h.cells.push(Cell {
                prefix: tn.prefix,
                depth: tn.depth,
                points: offset + tn.start as usize..offset + (tn.start + tn.len) as usize,
            });
            h.ids.push(sink_ids[tn.node as usize]);
        }
        if rows
            .iter()
            .any(|r| !r.pos.iter().chain(&r.refn).all(|c| c.is_finite()))
        {
            return Err(TiledError::BadResult {
                path,
                reason: "a point handed up that is not finite".into(),
            }
            .into());
        }
        for mut r in rows {
            if flips[t].get(r.comp as usize).copied().unwrap_or(false) {
                r.refn = r.refn.map(|c| -c);
            }
            h.top.push(r);
        }
        h.counts.add(&f.counts);
        h.fit.add(&f.fit);
        h.secs.add(&f.seconds);
        h.halo_pts += f.halo.first().copied().unwrap_or(0);
    }
    Ok(h)
}

/// The upper levels, in memory (the top points are at most about one tile): each
/// level's points handed up, their neighbours and frames, coarse splats per group of
/// cells, to `sink` until one node (the root) is left.
fn upper_levels(m: &Manifest, h: &mut Handed, sink: &mut NodeSink<'_>) -> Result<(), BakeError> {
    let opts = &m.options;
    let params = opts.fit_params();
    let max = opts.node_splats as usize;
    let top = &h.top;
    let mut level = m.merge_level;
    let mut list: Vec<u32> = (0..top.len() as u32).collect();
    let pos: Vec<[f32; 3]> = top.iter().map(|r| r.pos).collect();
    let mut first = true;
    while h.cells.len() > 1 {
        let (pts, per_node) = if first {
            (
                list.clone(),
                h.cells.iter().map(|c| c.points.len()).collect(),
            )
        } else {
            hand_up(&h.cells, &list, |i| pos[i as usize], level)
        };
        first = false;
        let groups = lod::parents_counted(&h.cells, &per_node, max);
        let p: Vec<[f32; 3]> = pts.iter().map(|&i| pos[i as usize]).collect();
        let nb = crate::knn::neighbours_raw(&p, opts.k, &|_| {});
        let frames = crate::normals::frames(&p, &nb, opts.centroid, &|_| {});
        let mut nids = Vec::with_capacity(groups.len());
        for (cell, children) in &groups {
            let range = cell.points.clone();
            let splats: Vec<octasplat_format::Splat> = range
                .clone()
                .into_par_iter()
                .map(|j| coarse_splat(&p, &nb, &frames[j], j, top[pts[j] as usize].refn, &params))
                .collect();
            let err = crate::stage::geometric_error(range.clone().map(|j| nb.h[j]), &splats);
            h.counts.coarse_splats += splats.len() as u64;
            let rows: Vec<&TopRow> = range.clone().map(|j| &top[pts[j] as usize]).collect();
            let out = NodeOut {
                level,
                geometric_error: err,
                splats,
                colors: m.has_color.then(|| rows.iter().map(|r| r.rgba).collect()),
                lidar: m
                    .has_lidar
                    .then(|| rows.iter().map(|r| (r.intensity, r.class, r.ret)).collect()),
                children: h.ids[children.clone()].to_vec(),
            };
            sink(out)?;
            nids.push(h.next_id);
            h.next_id += 1;
        }
        h.ids = nids;
        h.cells = groups.into_iter().map(|(c, _)| c).collect();
        list = pts;
        level += 1;
    }
    Ok(())
}

/// The summary of a merge: the manifest's counts and the tiles', the tiles' stage
/// timings summed, then the merge's own vote stage.
fn summary_of(
    m: &Manifest,
    orient: Orient,
    h: Handed,
    surfaces: u64,
    votes: VoteStats,
    votes_stage: crate::summary::StageStat,
) -> BakeSummary {
    let counts = &h.counts;
    BakeSummary {
        tool: "octabake".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        inputs: m.sources.clone(),
        origin: m.origin,
        params: BakeParams::of(&m.options, orient),
        points: PointCounts {
            read: m.points_read,
            skipped_invalid: m.skipped_invalid,
            duplicates_merged: counts.duplicates_merged,
            outliers_removed: counts.outliers + m.far_outliers,
            degenerate_collinear: counts.degenerate_collinear,
            degenerate_coincident: counts.degenerate_coincident,
            nonfinite_repaired: counts.nonfinite_repaired,
            // Points left without a scanner position when some have one (`--viewpoint`
            // fills in every point that has none).
            no_viewpoint: if m.options.viewpoint.is_some() || m.viewpoints.is_empty() {
                0
            } else {
                m.no_viewpoint
            },
            used: counts.used,
        },
        components: surfaces,
        fit: h.fit,
        nodes: Some(u64::from(h.next_id)),
        tiles: Some(m.tiles.len() as u64),
        merge_votes: Some(votes.total),
        merge_votes_peak: Some(votes.peak),
        stages: h
            .secs
            .named()
            .into_iter()
            .map(|(name, seconds)| {
                let items = if name == "tile read" {
                    counts.points + h.halo_pts
                } else if name == "coarse" {
                    counts.coarse_splats
                } else {
                    counts.points
                };
                crate::summary::StageStat::new(format!("  {name}"), seconds, items, None, false)
            })
            .chain(std::iter::once(votes_stage))
            .collect(),
        ..Default::default()
    }
}

/// The merge, nodes to `sink` (children first, the root last): the orientation
/// agreed across tiles, the tiles' nodes, the upper levels. `progress(done, total)`
/// counts the tiles' splats (every level the tiles baked) handed to the sink.
pub(crate) fn merge(
    work: &Path,
    sink: &mut NodeSink<'_>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Merged, BakeError> {
    let wd = WorkDir::new(work);
    let _lock = wd.lock(super::fs::LockMode::Shared)?;
    let m = wd.load()?;
    let footers = load_footers(&wd, &m)?;
    let orient = orient_used(&m);
    let t_votes = std::time::Instant::now();
    let (flips, surfaces, votes) = resolve(&wd, &footers, orient)?;
    // The process peak so far: the footers and the orientation votes (the merge's
    // own stage; `bake` reset the mark when its merge began).
    let votes_seconds = t_votes.elapsed().as_secs_f64();
    let votes_stage = crate::summary::StageStat {
        name: "  merge votes".into(),
        seconds: votes_seconds,
        items: votes.total,
        items_per_second: votes.total as f64 / votes_seconds.max(1e-9),
        peak_bytes: crate::progress::peak_rss(),
        peak_is_per_stage: false,
    };
    let mut handed = tile_nodes(&wd, &m, &footers, &flips, sink, progress)?;
    upper_levels(&m, &mut handed, sink)?;
    let summary = summary_of(&m, orient, handed, surfaces, votes, votes_stage);
    Ok(Merged { summary })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The votes as the merge counted them before it went owner by owner: every vote
    /// of every tile in one map by point id, then every tile's level-0 rows.
    fn edges_all_at_once(wd: &WorkDir, footers: &[Footer], base: &[u32]) -> (Edges, u64) {
        let mut halo: HashMap<u64, Vec<(u32, [f32; 3])>> = HashMap::new();
        let mut n = 0;
        for (t, f) in footers.iter().enumerate() {
            let rows: Vec<VoteRow> =
                read_rows(&wd.tile_result(t), f.votes_at, f.votes, None).unwrap();
            n += rows.len() as u64;
            for r in rows {
                halo.entry(r.id).or_default().push((base[t] + r.comp, r.n));
            }
        }
        let mut edges = Edges::new();
        for (u, f) in footers.iter().enumerate() {
            let level0: u64 = f.nodes.iter().filter(|n| n.level == 0).map(|n| n.len).sum();
            let rows: Vec<SplatRow> =
                read_rows(&wd.tile_result(u), f.splats_at, level0, None).unwrap();
            for r in &rows {
                let own = base[u] + r.comp;
                let nn = [r.s[9], r.s[10], r.s[11]];
                for &(node, v) in halo.get(&r.id).into_iter().flatten() {
                    let agree = v[0] * nn[0] + v[1] * nn[1] + v[2] * nn[2] > 0.0;
                    let e = edges.entry((own.min(node), own.max(node))).or_default();
                    if agree {
                        e.0 += 1;
                    } else {
                        e.1 += 1;
                    }
                }
            }
        }
        (edges, n)
    }

    /// A noisy torus cut into dozens of tiles: the merge holds the votes about one
    /// tile at a time (at most about one tile's halo, a small share of all votes), and
    /// counts exactly the edges it counted with every vote in memory at once.
    #[test]
    fn the_merge_holds_the_votes_about_one_tile_at_a_time() {
        let cloud = crate::tiled::noisy_torus(60_000, 17);
        let dir = tempfile::tempdir().unwrap();
        let mut opts = crate::BakeOptions::quiet();
        opts.run.memory = crate::MemoryBudget::new(1 << 20).unwrap();
        let (m, _) = crate::tiled::plan(
            crate::tiled::Source::Memory(&cloud),
            dir.path(),
            &opts,
            &|_, _| {},
        )
        .unwrap();
        assert!(m.tiles.len() >= 12, "{} tiles", m.tiles.len());
        for i in 0..m.tiles.len() {
            crate::tiled::bake_tile(dir.path(), i, &opts.run, &|_| {}).unwrap();
        }
        let wd = WorkDir::new(dir.path());
        let m = wd.load().unwrap();
        let footers = load_footers(&wd, &m).unwrap();
        let base = piece_base(&footers);
        let (edges, stats) = vote_edges(&wd, &footers, &base).unwrap();
        let (want, all) = edges_all_at_once(&wd, &footers, &base);
        assert_eq!(edges, want, "the same vote counts per pair of pieces");
        assert!(edges.len() >= m.tiles.len(), "{} vote edges", edges.len());
        assert_eq!(stats.total, all);
        // The votes about a tile come from its neighbours' halos inside it: about the
        // size of its own halo, whatever the number of tiles.
        let halo_max = footers.iter().map(|f| f.halo[0]).max().unwrap();
        let own_max = m.tiles.iter().map(|t| t.points).max().unwrap();
        println!(
            "{} tiles: {} votes, at most {} at once; largest halo {halo_max}, largest tile {own_max}",
            m.tiles.len(),
            stats.total,
            stats.peak
        );
        assert!(stats.peak <= halo_max, "{} > halo {halo_max}", stats.peak);
        assert!(stats.peak <= own_max, "{} > tile {own_max}", stats.peak);
        assert!(
            stats.peak * 6 <= stats.total,
            "{} of {} votes at once",
            stats.peak,
            stats.total
        );
    }
}
