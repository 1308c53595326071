//! `octabake merge`: agree the orientation across tiles, bake the upper levels and
//! write the file.

use super::tile::{
    Footer, SplatRow, TopRow, VoteRow, coarse_splat, fit_params, hand_up, orient_used, read_footer,
    read_rows, row_to_splat,
};
use super::{Manifest, TiledError, WorkDir};
use crate::fit::flipped;
use crate::lod::{self, Cell};
use crate::pipeline::{NodeOut, NodeSink};
use crate::summary::{BakeParams, BakeSummary, FitCounts, PointCounts};
use crate::{BakeError, BakeOptions, Orient};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// What the merge found, for the summary.
pub(crate) struct Merged {
    pub summary: BakeSummary,
}

/// Union-find with the parity of each node relative to its root.
struct ParityDsu {
    parent: Vec<u32>,
    parity: Vec<bool>,
}

impl ParityDsu {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
            parity: vec![false; n],
        }
    }
    fn find(&mut self, x: u32) -> (u32, bool) {
        let mut path = Vec::new();
        let mut r = x;
        while self.parent[r as usize] != r {
            path.push(r);
            r = self.parent[r as usize];
        }
        // Compress: parities to the root, from the top of the path down.
        let mut acc = false;
        for &p in path.iter().rev() {
            acc ^= self.parity[p as usize];
            self.parity[p as usize] = acc;
            self.parent[p as usize] = r;
        }
        (
            r,
            if path.is_empty() {
                false
            } else {
                self.parity[x as usize]
            },
        )
    }
    /// Join with `a ⊕ b = rel`; false when already joined.
    fn union(&mut self, a: u32, b: u32, rel: bool) -> bool {
        let (ra, pa) = self.find(a);
        let (rb, pb) = self.find(b);
        if ra == rb {
            return false;
        }
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        self.parent[hi as usize] = lo;
        self.parity[hi as usize] = pa ^ pb ^ rel;
        true
    }
}

fn load_footers(wd: &WorkDir, m: &Manifest) -> Result<Vec<Footer>, BakeError> {
    let hash = m.hash();
    let mut footers = Vec::with_capacity(m.tiles.len());
    let mut missing = Vec::new();
    for i in 0..m.tiles.len() {
        match read_footer(&wd.tile_result(i)) {
            Ok(f) if f.manifest == hash && f.index == i => footers.push(f),
            Ok(_) => missing.push(i),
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

/// Per (tile, component) node: whether to flip it, and the number of surfaces.
fn resolve(
    wd: &WorkDir,
    footers: &[Footer],
    orient: Orient,
) -> Result<(Vec<Vec<bool>>, u64), BakeError> {
    let base: Vec<u32> = footers
        .iter()
        .scan(0u32, |acc, f| {
            let b = *acc;
            *acc += f.seeds.len() as u32;
            Some(b)
        })
        .collect();
    let total = footers.iter().map(|f| f.seeds.len()).sum::<usize>();
    // Votes: id -> the (node, normal) of every tile that has the point in its halo.
    let mut halo: HashMap<u64, Vec<(u32, [f32; 3])>> = HashMap::new();
    for (t, f) in footers.iter().enumerate() {
        let rows: Vec<VoteRow> = read_rows(&wd.tile_result(t), f.votes_at, f.votes)?;
        for r in rows {
            halo.entry(r.id).or_default().push((base[t] + r.comp, r.n));
        }
    }
    let mut edges: HashMap<(u32, u32), (u64, u64)> = HashMap::new();
    for (u, f) in footers.iter().enumerate() {
        if halo.is_empty() {
            break;
        }
        let level0: u64 = f.nodes.iter().filter(|n| n.level == 0).map(|n| n.len).sum();
        let path = wd.tile_result(u);
        let mut at = 0u64;
        while at < level0 {
            let n = (level0 - at).min(1 << 16);
            let rows: Vec<SplatRow> = read_rows(&path, f.splats_at + at * 224, n)?;
            for r in &rows {
                let Some(list) = halo.get(&r.id) else {
                    continue;
                };
                let own = base[u] + r.comp;
                let nn = [r.s[9], r.s[10], r.s[11]];
                for &(node, v) in list {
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
            at += n;
        }
    }
    drop(halo);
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
    let mut dsu = ParityDsu::new(total);
    for (_, _, a, b, flip) in list {
        if a != b {
            dsu.union(a, b, flip);
        }
    }
    // Each surface's seed: its highest point (ties: the lowest id), as the in-core MST.
    let mut best: HashMap<u32, (f32, u64, bool)> = HashMap::new();
    for (t, f) in footers.iter().enumerate() {
        for (c, s) in f.seeds.iter().enumerate() {
            let Some(s) = s else { continue };
            let (root, par) = dsu.find(base[t] + c as u32);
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
            let (root, par) = dsu.find(base[t] + c as u32);
            let group = best.get(&root).is_some_and(|b| b.2);
            v.push(orient == Orient::Mst && (par ^ group));
        }
        flips.push(v);
    }
    Ok((flips, surfaces))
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

/// The merge, nodes to `sink` (children first, the root last). `progress(done, total)`
/// counts the tiles' splats (every level the tiles baked) handed to the sink.
pub(crate) fn merge(
    work: &Path,
    base: &BakeOptions,
    sink: &mut NodeSink<'_>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Merged, BakeError> {
    let wd = WorkDir::new(work);
    let m = wd.load()?;
    let opts = m.options.to_options(base);
    let footers = load_footers(&wd, &m)?;
    let orient = orient_used(&m);
    let (flips, surfaces) = resolve(&wd, &footers, orient)?;
    let mut next_id = 0u32;
    // Top points, their cells and the sink ids of the nodes that hand them up.
    let mut top: Vec<TopRow> = Vec::new();
    let mut cells: Vec<Cell> = Vec::new();
    let mut ids: Vec<u32> = Vec::new();
    let mut fit = FitCounts::default();
    let mut counts = super::tile::TileCounts::default();
    let mut secs = [0f64; 6];
    let mut halo_pts = 0u64;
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
            let rows: Vec<SplatRow> = read_rows(&path, f.splats_at + node.start * 224, node.len)?;
            let children = node
                .children
                .iter()
                .map(|&c| sink_ids[c as usize])
                .collect();
            let out = node_out(
                &m,
                node.level,
                node.geometric_error,
                &rows,
                &flips[t],
                children,
            );
            sink(out)?;
            handed += rows.len() as u64;
            progress(handed, tile_splats);
            sink_ids.push(next_id);
            next_id += 1;
        }
        let rows: Vec<TopRow> = read_rows(&path, f.top_at, f.top)?;
        let offset = top.len();
        for tn in &f.top_nodes {
            cells.push(Cell {
                prefix: tn.prefix,
                depth: tn.depth,
                points: offset + tn.start as usize..offset + (tn.start + tn.len) as usize,
            });
            ids.push(sink_ids[tn.node as usize]);
        }
        for mut r in rows {
            if flips[t].get(r.comp as usize).copied().unwrap_or(false) {
                r.refn = r.refn.map(|c| -c);
            }
            top.push(r);
        }
        let c = &f.counts;
        counts.points += c.points;
        counts.duplicates_merged += c.duplicates_merged;
        counts.outliers += c.outliers;
        counts.degenerate_collinear += c.degenerate_collinear;
        counts.degenerate_coincident += c.degenerate_coincident;
        counts.nonfinite_repaired += c.nonfinite_repaired;
        counts.used += c.used;
        counts.coarse_splats += c.coarse_splats;
        add_fit(&mut fit, &f.fit);
        for (a, b) in secs.iter_mut().zip(&f.seconds) {
            *a += b;
        }
        halo_pts += f.halo.first().copied().unwrap_or(0);
    }
    // The upper levels, in memory: the top points are at most about one tile.
    let params = fit_params(&opts);
    let max = opts.node_splats as usize;
    let mut level = m.merge_level;
    let mut list: Vec<u32> = (0..top.len() as u32).collect();
    let pos: Vec<[f32; 3]> = top.iter().map(|r| r.pos).collect();
    let mut first = true;
    while cells.len() > 1 {
        let (pts, per_node) = if first {
            (list.clone(), cells.iter().map(|c| c.points.len()).collect())
        } else {
            hand_up(&cells, &list, |i| pos[i as usize], level)
        };
        first = false;
        let groups = lod::parents_counted(&cells, &per_node, max);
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
            let err = crate::pipeline::geometric_error(range.clone().map(|j| nb.h[j]), &splats);
            counts.coarse_splats += splats.len() as u64;
            let rows: Vec<&TopRow> = range.clone().map(|j| &top[pts[j] as usize]).collect();
            let out = NodeOut {
                level,
                geometric_error: err,
                splats,
                colors: m.has_color.then(|| rows.iter().map(|r| r.rgba).collect()),
                lidar: m
                    .has_lidar
                    .then(|| rows.iter().map(|r| (r.intensity, r.class, r.ret)).collect()),
                children: ids[children.clone()].to_vec(),
            };
            sink(out)?;
            nids.push(next_id);
            next_id += 1;
        }
        ids = nids;
        cells = groups.into_iter().map(|(c, _)| c).collect();
        list = pts;
        level += 1;
    }
    let summary = BakeSummary {
        tool: "octabake".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        inputs: m.sources.clone(),
        origin: m.origin,
        params: params_of(&opts, orient),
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
            no_viewpoint: if opts.viewpoint.is_some() || m.viewpoints.is_empty() {
                0
            } else {
                m.no_viewpoint
            },
            used: counts.used,
        },
        components: surfaces,
        fit,
        nodes: Some(u64::from(next_id)),
        tiles: Some(m.tiles.len() as u64),
        stages: [
            "tile read",
            "neighbours",
            "normals",
            "orientation",
            "fit",
            "coarse",
        ]
        .iter()
        .zip(secs)
        .map(|(name, seconds)| {
            let items = if *name == "tile read" {
                counts.points + halo_pts
            } else if *name == "coarse" {
                counts.coarse_splats
            } else {
                counts.points
            };
            crate::summary::StageStat {
                name: format!("  {name}"),
                seconds,
                items,
                items_per_second: if seconds > 0.0 {
                    items as f64 / seconds
                } else {
                    0.0
                },
                peak_bytes: None,
                peak_is_per_stage: false,
            }
        })
        .collect(),
        ..Default::default()
    };
    Ok(Merged { summary })
}

fn add_fit(a: &mut FitCounts, b: &FitCounts) {
    a.cubic += b.cubic;
    a.quadratic += b.quadratic;
    a.linear += b.linear;
    a.flat += b.flat;
    a.ill_conditioned += b.ill_conditioned;
    a.lift_rejected += b.lift_rejected;
    a.empty_sectors += b.empty_sectors;
    a.omega_clamped_min += b.omega_clamped_min;
    a.omega_clamped_max += b.omega_clamped_max;
    a.viewpoint_flipped += b.viewpoint_flipped;
}

pub(crate) fn params_of(opts: &BakeOptions, orient: Orient) -> BakeParams {
    BakeParams {
        k: opts.k,
        orient: format!("{:?}", opts.orient).to_lowercase(),
        orient_used: format!("{orient:?}").to_lowercase(),
        viewpoint: opts.viewpoint,
        threads: rayon::current_num_threads(),
        flat: opts.flat,
        node_splats: opts.node_splats,
        centroid: opts.centroid,
        fit_includes_center: opts.fit_includes_center,
        project_center: opts.project_center,
        select_degree: opts.select_degree,
        axes: opts.axes,
        omega_min: opts.omega_min,
        omega_max: opts.omega_max,
        outlier_ratio: opts.outlier_ratio,
        h_neighbour: crate::knn::H_NEIGHBOUR + 1,
    }
}

/// Merge the finished tiles in `work` into the splat file `output` (atomically; a
/// missing tile is named and nothing is written). Shows its progress on stderr unless
/// `base.quiet` ([`crate::progress`]).
pub fn merge_to_file(
    work: &Path,
    output: &Path,
    base: &BakeOptions,
) -> Result<BakeSummary, BakeError> {
    crate::pipeline::with_pool(base.threads, || {
        let progress = crate::progress::Progress::new(crate::progress::Scope::Merge, base);
        crate::pipeline::merge_file(work, output, base, &progress)
    })
}

/// Merge the finished tiles in `work` into memory (progress on stderr unless `base.quiet`).
pub fn merge_to_memory(work: &Path, base: &BakeOptions) -> Result<crate::Baked, BakeError> {
    crate::pipeline::with_pool(base.threads, || {
        let progress = crate::progress::Progress::new(crate::progress::Scope::Merge, base);
        crate::pipeline::merge_memory(work, base, &progress)
    })
}
