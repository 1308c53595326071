//! The stages glued together: in memory ([`bake_cloud`]) or streamed to a file ([`bake_files`]).

use crate::fit::{FitInfo, FitParams, splat_of};
use crate::io::{InputFormat, PointCloud};
use crate::knn::{H_NEIGHBOUR, Neighbours};
use crate::lod::{self, Cell};
use crate::normals::{Frame, Kind};
use crate::progress::{Stages, peak_rss, reset_peak};
use crate::summary::{BakeParams, BakeSummary};
use crate::{BakeError, BakeOptions, Orient};
use octasplat_format::{
    AttrType, AttributeDesc, NodeId, Splat, SplatWriter, UpAxis, WriterOptions, attr,
};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Smallest `--node-splats`.
pub const MIN_NODE_SPLATS: u32 = 256;
/// Largest `--node-splats` (the format's limit).
pub const MAX_NODE_SPLATS: u32 = octasplat_format::spec::MAX_NODE_SPLATS;

/// One node of the hierarchy as the bake produces it.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedNode {
    /// Level: 0 finest.
    pub level: u8,
    /// The spacing its splats are sized for: the median kernel width `h` of its
    /// points among that level's points (local units).
    pub geometric_error: f32,
    /// Its splats: a range of [`Baked::splats`] (level 0) or [`Baked::coarse`].
    pub splats: std::ops::Range<usize>,
    /// Its children, as indices into [`Baked::nodes`] (added before it).
    pub children: Vec<usize>,
}

/// An in-memory bake.
#[derive(Clone, Debug, Default)]
pub struct Baked {
    /// Level-0 splats (one per used point), in Morton order, local frame.
    pub splats: Vec<Splat>,
    /// One colour per level-0 splat, when the cloud had colour.
    pub colors: Option<Vec<[u8; 4]>>,
    /// The splats of the coarser levels, node by node in [`Baked::nodes`] order.
    pub coarse: Vec<Splat>,
    /// One colour per coarse splat (the colour of the point it was made from).
    pub coarse_colors: Option<Vec<[u8; 4]>>,
    /// The hierarchy, in the order the nodes were made (and handed to the file
    /// writer): every leaf first, then level by level; the last node is the root.
    pub nodes: Vec<BakedNode>,
    /// f64 origin of the local frame (world = origin + local).
    pub origin: [f64; 3],
    /// Statistics.
    pub summary: BakeSummary,
}

impl Baked {
    /// The splats of node `i` (an index into [`Baked::nodes`]).
    pub fn node_splats(&self, i: usize) -> &[Splat] {
        let n = &self.nodes[i];
        if n.level == 0 {
            &self.splats[n.splats.clone()]
        } else {
            &self.coarse[n.splats.clone()]
        }
    }

    /// The colours of node `i`'s splats, when the cloud had colour.
    pub fn node_colors(&self, i: usize) -> Option<&[[u8; 4]]> {
        let n = &self.nodes[i];
        if n.level == 0 {
            self.colors.as_deref().map(|c| &c[n.splats.clone()])
        } else {
            self.coarse_colors.as_deref().map(|c| &c[n.splats.clone()])
        }
    }

    /// The nodes in the order a `.osplat` file stores them (root first, breadth
    /// first, children in the order they were given): entry `k` is the index into
    /// [`Baked::nodes`] of the file's node `k`.
    pub fn file_order(&self) -> Vec<usize> {
        let Some(root) = self.nodes.len().checked_sub(1) else {
            return Vec::new();
        };
        let mut order = vec![root];
        let mut i = 0;
        while i < order.len() {
            order.extend_from_slice(&self.nodes[order[i]].children);
            i += 1;
        }
        order
    }
}

/// One finished node, handed to the sink.
struct NodeOut {
    level: u8,
    geometric_error: f32,
    splats: Vec<Splat>,
    colors: Option<Vec<[u8; 4]>>,
    /// Intensity, classification and return number per splat, when the cloud has them.
    lidar: Option<Vec<(u16, u8, u8)>>,
    /// Sink ids (the order nodes were handed over) of the children.
    children: Vec<u32>,
}

/// Where finished nodes go, in order: the file writer or memory.
type NodeSink<'a> = dyn FnMut(NodeOut) -> Result<(), BakeError> + Send + 'a;

/// The state after orientation: everything the fit needs.
struct Ready {
    pos: Vec<[f32; 3]>,
    colors: Option<Vec<[u8; 4]>>,
    lidar: Option<crate::io::LidarAttributes>,
    nb: Neighbours,
    frames: Vec<Frame>,
    flip: Vec<bool>,
    /// Per-point viewpoints (local frame) when orienting by viewpoint, else `None`.
    viewpoints: Option<Vec<Option<[f64; 3]>>>,
    summary: BakeSummary,
}

/// Whether the splat's centre normal points away from `v` (local frame).
fn faces_away(s: &Splat, v: [f64; 3]) -> bool {
    let (p, n) = (s.centre, s.normals[0]);
    (0..3)
        .map(|a| (v[a] - f64::from(p[a])) * f64::from(n[a]))
        .sum::<f64>()
        < 0.0
}

fn validate(opts: &BakeOptions) -> Result<(), BakeError> {
    if !(10..=64).contains(&opts.k) {
        return Err(BakeError::InvalidOption(format!(
            "--k {}: must be between 10 (a cubic has 10 coefficients) and 64",
            opts.k
        )));
    }
    if !(MIN_NODE_SPLATS..=MAX_NODE_SPLATS).contains(&opts.node_splats) {
        return Err(BakeError::InvalidOption(format!(
            "--node-splats {}: must be between {MIN_NODE_SPLATS} and {MAX_NODE_SPLATS}",
            opts.node_splats
        )));
    }
    if !(opts.omega_min > 0.0 && opts.omega_max >= opts.omega_min) {
        return Err(BakeError::InvalidOption(format!(
            "omega bounds {}..{} (units of h): need 0 < min <= max",
            opts.omega_min, opts.omega_max
        )));
    }
    if !(opts.outlier_ratio > 1.0) {
        return Err(BakeError::InvalidOption(
            "outlier ratio must exceed 1".into(),
        ));
    }
    if let Some(v) = opts.viewpoint
        && !v.iter().all(|c| c.is_finite())
    {
        return Err(BakeError::InvalidOption(format!(
            "--viewpoint {v:?} is not finite"
        )));
    }
    if opts.threads == Some(0) {
        return Err(BakeError::InvalidOption(
            "--threads must be at least 1".into(),
        ));
    }
    Ok(())
}

fn with_pool<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> Result<T, BakeError> + Send,
) -> Result<T, BakeError> {
    match threads {
        None => f(),
        Some(t) => rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|e| BakeError::Threads {
                threads: t,
                message: e.to_string(),
            })?
            .install(f),
    }
}

fn counter<'a>(bar: &'a indicatif::ProgressBar) -> impl Fn(u64) + Sync + 'a {
    move |d| bar.inc(d)
}

fn source_names(cloud: &PointCloud) -> Vec<String> {
    if cloud.sources.is_empty() {
        vec!["<memory>".into()]
    } else {
        cloud
            .sources
            .iter()
            .map(|p| p.display().to_string())
            .collect()
    }
}

fn prepare_all(
    cloud: &PointCloud,
    opts: &BakeOptions,
    stages: &mut Stages,
) -> Result<Ready, BakeError> {
    let mut summary = BakeSummary {
        tool: "octabake".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        inputs: source_names(cloud),
        ..Default::default()
    };
    let sources = summary.inputs.join(", ");
    summary.params = BakeParams {
        k: opts.k,
        orient: format!("{:?}", opts.orient).to_lowercase(),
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
        h_neighbour: H_NEIGHBOUR + 1,
        ..Default::default()
    };
    let pts = &mut summary.points;
    pts.read = cloud.positions.len() as u64 + cloud.skipped_invalid;

    stages.begin("prepare");
    let prep = crate::prepare::prepare(cloud, opts.viewpoint);
    stages.end(cloud.positions.len() as u64);
    pts.skipped_invalid = cloud.skipped_invalid + prep.skipped_nonfinite;
    pts.duplicates_merged = prep.duplicates_merged;
    summary.origin = prep.origin;
    let far_outliers = prep.far_outliers;
    let n = prep.positions.len();
    let far = prep
        .positions
        .iter()
        .filter(|p| !p.iter().all(|c| c.is_finite()))
        .count();
    if far > 0 {
        return Err(BakeError::OutOfRange {
            sources,
            count: far,
            origin: prep.origin,
        });
    }
    let needed = H_NEIGHBOUR + 2;
    if n < needed {
        return Err(BakeError::TooFewPoints {
            sources,
            found: n,
            needed,
        });
    }
    if (n as u64) * (opts.k as u64) >= u32::MAX as u64 {
        return Err(BakeError::InvalidOption(format!(
            "{n} points × k {} exceeds the 2^32 edge limit of the orientation stage; lower --k",
            opts.k
        )));
    }
    // Orientation: resolve Auto, check viewpoints.
    let missing = match &prep.viewpoints {
        Some(v) => v.iter().filter(|v| v.is_none()).count(),
        None => n,
    };
    let orient = match opts.orient {
        Orient::Auto if missing == 0 => Orient::Viewpoint,
        Orient::Auto => Orient::Mst,
        Orient::Viewpoint if missing > 0 => {
            return Err(BakeError::NoViewpoint { sources, missing });
        }
        o => o,
    };
    summary.params.orient_used = format!("{orient:?}").to_lowercase();
    if prep.viewpoints.is_some() {
        // Scanner positions known for some points only: auto falls back to MST for all.
        summary.points.no_viewpoint = missing as u64;
    }

    stages.begin("neighbours");
    let bar = stages.bar("neighbours", n as u64, "points");
    let nb = crate::knn::neighbours(&prep.positions, opts.k, opts.outlier_ratio, &counter(&bar));
    bar.finish();
    stages.end(n as u64);
    let mut nb = nb;
    // A point left without neighbours (all of them outliers) is isolated too.
    for i in 0..n {
        if !nb.outlier[i] && !(nb.h[i] > 0.0) {
            nb.outlier[i] = true;
            nb.outliers += 1;
        }
    }
    // The far outliers `prepare` removed before choosing the local frame count too.
    summary.points.outliers_removed = nb.outliers + far_outliers;

    stages.begin("normals");
    let bar = stages.bar("normals", n as u64, "points");
    let frames = crate::normals::frames(&prep.positions, &nb, opts.centroid, &counter(&bar));
    bar.finish();
    stages.end(n as u64);
    for (f, &o) in frames.iter().zip(&nb.outlier) {
        if o {
            continue;
        }
        match f.kind {
            Kind::Collinear => summary.points.degenerate_collinear += 1,
            Kind::Coincident => summary.points.degenerate_coincident += 1,
            Kind::Surface => {}
        }
    }

    stages.begin("orientation");
    let edges = (n * nb.k) as u64;
    let bar = stages.bar("orientation", edges, "edges");
    let flip = match orient {
        Orient::Mst => {
            let o = crate::orient::mst(&prep.positions, &nb, &frames, &counter(&bar));
            summary.components = o.components;
            o.flip
        }
        Orient::Viewpoint => {
            summary.components = crate::orient::components(&nb);
            let vps = prep.viewpoints.as_deref().unwrap_or(&[]);
            crate::orient::towards(&prep.positions, &frames, vps)
        }
        Orient::None | Orient::Auto => {
            summary.components = crate::orient::components(&nb);
            vec![false; n]
        }
    };
    bar.finish();
    stages.end(edges);
    Ok(Ready {
        pos: prep.positions,
        colors: prep.colors,
        lidar: prep.lidar,
        nb,
        frames,
        flip,
        viewpoints: if orient == Orient::Viewpoint {
            prep.viewpoints
        } else {
            None
        },
        summary,
    })
}

/// The median of `v` (the upper one for an even count); `None` when empty.
fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    let m = v.len() / 2;
    Some(*v.select_nth_unstable_by(m, f32::total_cmp).1)
}

/// A node's geometric error: the median `h` of its points, or (if that is not a
/// positive finite number) the median largest ω of its splats, or 1e-6.
fn geometric_error(h: impl Iterator<Item = f32>, splats: &[Splat]) -> f32 {
    let ok = |x: &f32| x.is_finite() && *x > 0.0;
    median(h.collect())
        .filter(ok)
        .or_else(|| {
            median(
                splats
                    .iter()
                    .map(|s| s.omega.iter().fold(0f32, |a, &b| a.max(b)))
                    .collect(),
            )
            .filter(ok)
        })
        .unwrap_or(1e-6)
}

impl Ready {
    /// Fit the level-0 splats leaf by leaf, then every coarser level, and hand the
    /// nodes in order (leaves first, the root last) to `sink`.
    ///
    /// The fit of node `b + 1` (rayon, all threads) overlaps the sequential hand-over
    /// of node `b` (one writer thread, fed through a bounded channel of 2 nodes): the
    /// format crate's writer encodes and checksums on one core, so without the overlap
    /// the other cores would idle for the whole write.
    ///
    /// Coarse levels (see [`crate::lod`]): a parent's points are every 4th point of
    /// its children's (Morton order); the per-point pipeline (k-NN among that level's
    /// points, covariance frame, fit, ω from that level's neighbours) runs again on
    /// them, each frame oriented to agree with the level-0 splat of the same point.
    fn emit(
        &mut self,
        opts: &BakeOptions,
        stages: &mut Stages,
        sink: &mut NodeSink<'_>,
    ) -> Result<(), BakeError> {
        let params = FitParams {
            flat: opts.flat,
            include_center: opts.fit_includes_center,
            project_center: opts.project_center,
            omega_min: opts.omega_min,
            omega_max: opts.omega_max,
            select_degree: opts.select_degree,
            curvature_axes: opts.axes == crate::Axes::Curvature,
        };
        let max = opts.node_splats as usize;
        // The used points (non-outliers), in Morton order, and their keys.
        let used: Vec<u32> = (0..self.pos.len() as u32)
            .filter(|&i| !self.nb.outlier[i as usize])
            .collect();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in &self.pos {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let keys: Vec<u64> = used
            .par_iter()
            .map(|&i| octasplat_format::morton::key(self.pos[i as usize], lo, hi))
            .collect();
        debug_assert!(keys.windows(2).all(|w| w[0] <= w[1]));
        let leaves = lod::leaves(&keys, max);
        drop(keys);
        let fit_bar = stages.bar("fit", used.len() as u64, "splats");
        let write_bar = stages.bar("write", used.len() as u64, "splats");
        let reset = reset_peak();
        let mut t_fit = 0f64;
        let mut t_coarse = 0f64;
        let mut coarse_splats = 0u64;
        let (pos, frames, flip) = (&self.pos, &self.frames, &self.flip);
        let nb = &mut self.nb;
        let vps = self.viewpoints.as_deref();
        let colors = self.colors.as_deref();
        let lidar = self.lidar.as_ref();
        let summary = &mut self.summary;
        let k = opts.k;
        let (outlier_ratio, centroid) = (opts.outlier_ratio, opts.centroid);
        let result: Result<f64, BakeError> = std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<(NodeOut, Vec<FitInfo>)>(2);
            let write_bar = &write_bar;
            let writer = scope.spawn(move || -> Result<f64, BakeError> {
                let mut busy = 0f64;
                let f = &mut summary.fit;
                let pc = &mut summary.points;
                for (node, infos) in rx {
                    let t = Instant::now();
                    let got = infos.len() as u64;
                    for info in &infos {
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
                        pc.nonfinite_repaired += info.repaired as u64;
                        pc.used += 1;
                    }
                    sink(node)?;
                    write_bar.inc(got);
                    busy += t.elapsed().as_secs_f64();
                }
                Ok(busy)
            });
            let mut next_id = 0u32;
            // Level 0: one leaf at a time. `refn`: each used point's level-0 normal.
            let mut refn: Vec<[f32; 3]> = vec![[0.0; 3]; used.len()];
            let mut ids: Vec<u32> = Vec::with_capacity(leaves.len());
            let mut stopped = false;
            for leaf in &leaves {
                let t = Instant::now();
                let pts = &used[leaf.points.clone()];
                let fitted: Vec<(Splat, FitInfo)> = pts
                    .par_iter()
                    .map(|&i| {
                        let i = i as usize;
                        let fitted = splat_of(pos, nb, &frames[i], flip[i], i, &params);
                        // The frame normal faces the viewpoint, but the MLS gradient can tilt
                        // the splat's own normal past 90° where the view grazes the surface:
                        // then the flipped frame is the one whose splat faces the viewpoint.
                        match vps.and_then(|v| v[i]) {
                            Some(v) if faces_away(&fitted.0, v) => {
                                let (s, mut info) =
                                    splat_of(pos, nb, &frames[i], !flip[i], i, &params);
                                info.viewpoint_flipped = true;
                                (s, info)
                            }
                            _ => fitted,
                        }
                    })
                    .collect();
                let (splats, infos): (Vec<Splat>, Vec<FitInfo>) = fitted.into_iter().unzip();
                for (r, s) in refn[leaf.points.clone()].iter_mut().zip(&splats) {
                    *r = s.frame[2];
                }
                let err = geometric_error(pts.iter().map(|&i| nb.h[i as usize]), &splats);
                let node = NodeOut {
                    level: 0,
                    geometric_error: err,
                    colors: colors.map(|c| pts.iter().map(|&i| c[i as usize]).collect()),
                    lidar: lidar.map(|l| pts.iter().map(|&i| l.get(i as usize)).collect()),
                    splats,
                    children: Vec::new(),
                };
                t_fit += t.elapsed().as_secs_f64();
                fit_bar.inc(pts.len() as u64);
                if tx.send((node, infos)).is_err() {
                    stopped = true; // the writer stopped on an error: it reports it below
                    break;
                }
                ids.push(next_id);
                next_id += 1;
            }
            // The level-0 neighbours are no longer needed: free them (peak memory).
            *nb = Neighbours::default();
            // Coarser levels, until one node (the root) remains.
            let mut cells: Vec<Cell> = leaves;
            let mut pts: Vec<u32> = used;
            let mut level = 0u8;
            while !stopped && cells.len() > 1 {
                let t = Instant::now();
                level += 1;
                let groups = lod::parents(&cells, max);
                let (mut npts, mut nref) = (Vec::new(), Vec::new());
                for c in &cells {
                    for j in lod::subsample(c.points.clone()) {
                        npts.push(pts[j]);
                        nref.push(refn[j]);
                    }
                }
                let p: Vec<[f32; 3]> = npts.iter().map(|&i| pos[i as usize]).collect();
                let mut cnb = crate::knn::neighbours(&p, k, outlier_ratio, &|_| {});
                // Every coarse point gets a splat: a parent covers all its children.
                cnb.outlier.iter_mut().for_each(|o| *o = false);
                cnb.outliers = 0;
                let cframes = crate::normals::frames(&p, &cnb, centroid, &|_| {});
                let mut nids = Vec::with_capacity(groups.len());
                for (cell, children) in &groups {
                    let range = cell.points.clone();
                    let splats: Vec<Splat> = range
                        .clone()
                        .into_par_iter()
                        .map(|j| {
                            let r = nref[j];
                            let agree = |v: [f32; 3]| v[0] * r[0] + v[1] * r[1] + v[2] * r[2];
                            let fl = agree(cframes[j].n) < 0.0;
                            let (s, _) = splat_of(&p, &cnb, &cframes[j], fl, j, &params);
                            if agree(s.normals[0]) < 0.0 {
                                let (t, _) = splat_of(&p, &cnb, &cframes[j], !fl, j, &params);
                                if agree(t.normals[0]) > agree(s.normals[0]) {
                                    return t;
                                }
                            }
                            s
                        })
                        .collect();
                    let err = geometric_error(range.clone().map(|j| cnb.h[j]), &splats);
                    coarse_splats += splats.len() as u64;
                    let node = NodeOut {
                        level,
                        geometric_error: err,
                        colors: colors
                            .map(|c| range.clone().map(|j| c[npts[j] as usize]).collect()),
                        lidar: lidar
                            .map(|l| range.clone().map(|j| l.get(npts[j] as usize)).collect()),
                        splats,
                        children: ids[children.clone()].to_vec(),
                    };
                    if tx.send((node, Vec::new())).is_err() {
                        stopped = true;
                        break;
                    }
                    nids.push(next_id);
                    next_id += 1;
                }
                ids = nids;
                cells = groups.into_iter().map(|(c, _)| c).collect();
                pts = npts;
                refn = nref;
                t_coarse += t.elapsed().as_secs_f64();
            }
            drop(tx);
            writer.join().expect("the writer thread does not panic")
        });
        let t_write = result?;
        fit_bar.finish();
        write_bar.finish();
        let peak = peak_rss();
        // Fit is the parallel compute time, write the writer thread's busy time (they
        // overlap, so they may add up to more than the wall time).
        let used = self.summary.points.used;
        stages.record("fit", t_fit, used, peak, reset);
        stages.record("coarse", t_coarse, coarse_splats, peak, false);
        stages.record("write", t_write, used + coarse_splats, peak, reset);
        Ok(())
    }
}

/// Bake a cloud in memory (no file): the splats of every level, their colours,
/// the hierarchy and the statistics (the same as [`bake_cloud_to_file`] writes).
pub fn bake_cloud(cloud: &PointCloud, opts: &BakeOptions) -> Result<Baked, BakeError> {
    validate(opts)?;
    let t0 = Instant::now();
    with_pool(opts.threads, || {
        let mut stages = Stages::new(opts.quiet);
        let mut ready = prepare_all(cloud, opts, &mut stages)?;
        let has_color = ready.colors.is_some();
        let mut out = Baked {
            splats: Vec::with_capacity(ready.pos.len()),
            colors: has_color.then(|| Vec::with_capacity(ready.pos.len())),
            coarse_colors: has_color.then(Vec::new),
            ..Baked::default()
        };
        ready.emit(opts, &mut stages, &mut |n| {
            let (list, cols) = if n.level == 0 {
                (&mut out.splats, &mut out.colors)
            } else {
                (&mut out.coarse, &mut out.coarse_colors)
            };
            let start = list.len();
            list.extend_from_slice(&n.splats);
            if let (Some(v), Some(c)) = (cols.as_mut(), n.colors) {
                v.extend_from_slice(&c);
            }
            out.nodes.push(BakedNode {
                level: n.level,
                geometric_error: n.geometric_error,
                splats: start..list.len(),
                children: n.children.iter().map(|&c| c as usize).collect(),
            });
            Ok(())
        })?;
        let mut summary = ready.summary;
        summary.stages = stages.stats;
        summary.total_seconds = t0.elapsed().as_secs_f64();
        summary.peak_bytes = overall_peak(&summary.stages);
        summary.nodes = Some(out.nodes.len() as u64);
        summary.levels = out.nodes.last().map(|n| u32::from(n.level) + 1);
        out.origin = summary.origin;
        out.summary = summary;
        Ok(out)
    })
}

/// Read `inputs` (merged into one cloud), bake, and stream the nodes to `output`
/// (written atomically: on any error no output file is left behind). An `output` that
/// is one of the `inputs` (same file through any path) or not a regular file is refused.
pub fn bake_files(
    inputs: &[PathBuf],
    output: &Path,
    opts: &BakeOptions,
) -> Result<BakeSummary, BakeError> {
    validate(opts)?;
    if inputs.is_empty() {
        return Err(BakeError::InvalidOption("no input files".into()));
    }
    let ins: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    octasplat_format::atomic::refuse_overwrite(output, &ins).map_err(|source| {
        BakeError::Output {
            path: output.to_path_buf(),
            source,
        }
    })?;
    let t0 = Instant::now();
    with_pool(opts.threads, || {
        let mut stages = Stages::new(opts.quiet);
        stages.begin("read");
        let bar = stages.bar("read", 0, "bytes");
        let cloud = crate::io::read_all(inputs, opts.format, &|d, t| {
            bar.set_length(t);
            bar.set_position(d);
        })?;
        bar.finish();
        stages.end(cloud.positions.len() as u64);
        to_file(std::borrow::Cow::Owned(cloud), output, opts, stages, t0)
    })
}

/// Bake an in-memory cloud and stream the nodes to `output` (atomically, as [`bake_files`]).
pub fn bake_cloud_to_file(
    cloud: &PointCloud,
    output: &Path,
    opts: &BakeOptions,
) -> Result<BakeSummary, BakeError> {
    validate(opts)?;
    let t0 = Instant::now();
    with_pool(opts.threads, || {
        let stages = Stages::new(opts.quiet);
        to_file(std::borrow::Cow::Borrowed(cloud), output, opts, stages, t0)
    })
}

/// The up axis of a cloud read from `sources`: +z when every file is lidar
/// (LAS/LAZ) or E57 (both specify z up), unknown otherwise (PLY, text and PCD say
/// nothing about it; the Stanford scans, for one, are y-up).
pub fn up_axis_of(sources: &[PathBuf], format: Option<InputFormat>) -> UpAxis {
    let z_up = !sources.is_empty()
        && sources.iter().all(|p| {
            matches!(
                format.or_else(|| InputFormat::from_path(p).ok()),
                Some(InputFormat::Las | InputFormat::E57)
            )
        });
    if z_up { UpAxis::PosZ } else { UpAxis::Unknown }
}

fn to_file(
    cloud: std::borrow::Cow<'_, PointCloud>,
    output: &Path,
    opts: &BakeOptions,
    mut stages: Stages,
    t0: Instant,
) -> Result<BakeSummary, BakeError> {
    let mut ready = prepare_all(&cloud, opts, &mut stages)?;
    let up_axis = up_axis_of(&cloud.sources, opts.format);
    let crs = cloud.crs.clone();
    // The reader's cloud is no longer needed: free it before the fit (peak memory).
    drop(cloud);
    let has_color = ready.colors.is_some();
    let has_lidar = ready.lidar.is_some();
    // The writer takes the metadata when it is created, before the fit: it holds what
    // is known then (the fit statistics are in the `--json` summary only).
    let mut pre = ready.summary.clone();
    pre.points.used = ready.nb.outlier.iter().filter(|&&o| !o).count() as u64;
    let desc = |name: &str, ty, count| AttributeDesc {
        name: name.into(),
        ty,
        count,
    };
    let mut attributes = Vec::new();
    if has_color {
        attributes.push(desc(attr::RGBA8, AttrType::U8, 4));
    }
    if has_lidar {
        attributes.push(desc(attr::INTENSITY, AttrType::U16, 1));
        attributes.push(desc(attr::CLASSIFICATION, AttrType::U8, 1));
        attributes.push(desc(attr::RETURN_NUMBER, AttrType::U8, 1));
    }
    let wopts = WriterOptions {
        origin: ready.summary.origin,
        up_axis,
        attributes,
        metadata: metadata_json(&pre, up_axis, &crs),
    };
    let out_err = |source| BakeError::Output {
        path: output.to_path_buf(),
        source,
    };
    let mut writer = SplatWriter::create(output, wopts).map_err(out_err)?;
    let stride = writer.attribute_stride();
    let offset = |name: &str| writer.attribute_offset(name).unwrap_or(0);
    let (o_rgba, o_int, o_class, o_ret) = (
        offset(attr::RGBA8),
        offset(attr::INTENSITY),
        offset(attr::CLASSIFICATION),
        offset(attr::RETURN_NUMBER),
    );
    let mut attrs = Vec::new();
    ready.emit(opts, &mut stages, &mut |n| {
        attrs.clear();
        attrs.resize(stride * n.splats.len(), 0);
        if let Some(c) = &n.colors {
            for (rec, c) in attrs.chunks_exact_mut(stride).zip(c) {
                rec[o_rgba..o_rgba + 4].copy_from_slice(c);
            }
        }
        if let Some(l) = &n.lidar {
            for (rec, &(i, c, r)) in attrs.chunks_exact_mut(stride).zip(l) {
                rec[o_int..o_int + 2].copy_from_slice(&i.to_le_bytes());
                rec[o_class] = c;
                rec[o_ret] = r;
            }
        }
        let children: Vec<NodeId> = n.children.iter().map(|&c| NodeId(c)).collect();
        writer
            .add_node(n.level, n.geometric_error, &n.splats, &attrs, &children)
            .map(|_| ())
            .map_err(out_err)
    })?;
    let Ready { summary, .. } = ready;
    if writer.node_count() == 0 {
        // Dropping the writer removes its temporary file: no empty output is left.
        return Err(BakeError::NoSplats {
            sources: summary.inputs.join(", "),
            points: summary.points.read,
            outliers: summary.points.outliers_removed,
        });
    }
    let mut summary = summary;
    summary.stages = stages.stats;
    let t = Instant::now();
    let ws = writer.finish().map_err(out_err)?;
    if let Some(w) = summary.stages.iter_mut().find(|s| s.name == "write") {
        w.seconds += t.elapsed().as_secs_f64();
        w.items_per_second = if w.seconds > 0.0 {
            w.items as f64 / w.seconds
        } else {
            0.0
        };
    }
    summary.total_seconds = t0.elapsed().as_secs_f64();
    summary.peak_bytes = overall_peak(&summary.stages);
    summary.output = Some(output.display().to_string());
    summary.output_bytes = Some(ws.file_len);
    summary.nodes = Some(u64::from(ws.node_count));
    summary.levels = Some(ws.level_count);
    summary.splats_written = Some(ws.splat_count);
    summary.bytes_per_splat =
        (ws.splat_count > 0).then(|| ws.file_len as f64 / ws.splat_count as f64);
    Ok(summary)
}

/// The process peak over the whole bake: the largest per-stage peak (each stage resets
/// the mark where the OS permits), or the current mark.
fn overall_peak(stages: &[crate::summary::StageStat]) -> Option<u64> {
    stages
        .iter()
        .filter_map(|s| s.peak_bytes)
        .chain(peak_rss())
        .max()
}

/// The metadata JSON stored in the file. Deterministic: no timings, no memory figures,
/// no thread count (so `--threads 1` and `--threads 2` give byte-identical files).
fn metadata_json(s: &BakeSummary, up_axis: UpAxis, crs: &[crate::io::CrsRecord]) -> String {
    #[derive(serde::Serialize)]
    struct Meta<'a> {
        tool: &'a str,
        version: &'a str,
        sources: Vec<String>,
        origin: [f64; 3],
        up_axis: &'a str,
        #[serde(skip_serializing_if = "Vec::is_empty")]
        crs: Vec<Crs<'a>>,
        params: BakeParams,
        points: &'a crate::summary::PointCounts,
        components: u64,
    }
    #[derive(serde::Serialize)]
    struct Crs<'a> {
        source: String,
        kind: &'a str,
        value: &'a str,
    }
    let name = |p: &Path| {
        p.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_else(|| p.display().to_string())
    };
    let crs = crs
        .iter()
        .map(|c| Crs {
            source: name(&c.source),
            kind: &c.kind,
            value: &c.value,
        })
        .collect();
    let mut params = s.params.clone();
    params.threads = 0;
    let sources = s
        .inputs
        .iter()
        .map(|p| {
            Path::new(p)
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_else(|| p.clone())
        })
        .collect();
    serde_json::to_string(&Meta {
        tool: &s.tool,
        version: &s.version,
        sources,
        origin: s.origin,
        up_axis: up_axis.name(),
        crs,
        params,
        points: &s.points,
        components: s.components,
    })
    .expect("metadata serializes")
}
