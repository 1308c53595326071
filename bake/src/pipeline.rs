//! The bake as one process: plan, every tile, merge ([`crate::tiled`]), to a file
//! ([`bake_files`]) or to memory ([`bake_cloud`]).

use crate::io::{InputFormat, PointCloud};
use crate::progress::{Progress, Scope, Stages, peak_rss};
use crate::summary::{BakeParams, BakeSummary};
use crate::tiled::{self, Source, TileOutcome};
use crate::{BakeError, BakeOptions, Orient};
use octasplat_format::{
    AttrType, AttributeDesc, NodeId, Splat, SplatWriter, UpAxis, WriterOptions, attr,
};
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
pub(crate) struct NodeOut {
    pub level: u8,
    pub geometric_error: f32,
    pub splats: Vec<Splat>,
    pub colors: Option<Vec<[u8; 4]>>,
    /// Intensity, classification and return number per splat, when the cloud has them.
    pub lidar: Option<Vec<(u16, u8, u8)>>,
    /// Sink ids (the order nodes were handed over) of the children.
    pub children: Vec<u32>,
}

/// Where finished nodes go, in order: the file writer or memory.
pub(crate) type NodeSink<'a> = dyn FnMut(NodeOut) -> Result<(), BakeError> + Send + 'a;

/// Whether the splat's centre normal points away from `v` (local frame).
pub(crate) fn faces_away(s: &Splat, v: [f64; 3]) -> bool {
    let (p, n) = (s.centre, s.normals[0]);
    (0..3)
        .map(|a| (v[a] - f64::from(p[a])) * f64::from(n[a]))
        .sum::<f64>()
        < 0.0
}

pub(crate) fn validate(opts: &BakeOptions) -> Result<(), BakeError> {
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

pub(crate) fn with_pool<T: Send>(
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
pub(crate) fn geometric_error(h: impl Iterator<Item = f32>, splats: &[Splat]) -> f32 {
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

/// A private work directory for an in-memory bake: a new directory under a random
/// name in the temporary directory (created here, so nothing planted there is used).
fn temp_work() -> Result<PathBuf, BakeError> {
    tempfile::Builder::new()
        .prefix("octabake-")
        .suffix(".work")
        .tempdir()
        .map(tempfile::TempDir::keep)
        .map_err(|source| {
            tiled::TiledError::Io {
                path: std::env::temp_dir(),
                source,
            }
            .into()
        })
}

/// The default work directory of a bake to `output`: `.NAME.work` beside it, so the
/// same command finds it again after a crash and resumes.
pub fn default_work(output: &Path) -> PathBuf {
    let name = output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out.osplat".into());
    output.with_file_name(format!(".{}.work", tiled::fs::short_name(&name, 6)))
}

/// Plan (or resume the plan) in `work` and bake every tile that is not finished.
fn plan_and_tiles(
    source: Source<'_>,
    work: &Path,
    own_work: bool,
    opts: &BakeOptions,
    stages: &mut Stages,
    progress: &Progress,
) -> Result<tiled::Manifest, BakeError> {
    let memory = opts.memory.unwrap_or_else(tiled::default_memory);
    stages.begin("plan");
    let plan_progress = |d: u64, t: u64| progress.plan(d, t);
    let (m, reused) = match tiled::plan(source, work, opts, memory, &plan_progress) {
        // Our own work directory left by a crash of another command: nothing in it
        // can be resumed, so start afresh.
        Err(BakeError::Tiled(tiled::TiledError::Manifest { .. })) if own_work => {
            tiled::clear(work)?;
            tiled::plan(source, work, opts, memory, &plan_progress)?
        }
        r => r?,
    };
    stages.end(m.points);
    let needed = crate::knn::H_NEIGHBOUR + 2;
    if m.points < needed as u64 {
        return Err(BakeError::TooFewPoints {
            sources: m.sources.join(", "),
            found: m.points as usize,
            needed,
        });
    }
    if m.options.orient == Orient::Viewpoint && m.options.viewpoint.is_none() && m.no_viewpoint > 0
    {
        return Err(BakeError::NoViewpoint {
            sources: m.sources.join(", "),
            missing: m.no_viewpoint as usize,
        });
    }
    if reused {
        progress.note(&format!(
            "octabake: resuming the bake in {} ({} tiles)",
            work.display(),
            m.tiles.len()
        ));
    }
    if let Some(note) = m.over_capacity_note() {
        progress.note(&note);
    }
    progress.planned(m.tiles.len(), m.points);
    stages.begin("tiles");
    let n = m.tiles.len();
    let (mut skipped, mut halo, mut own) = (0usize, 0u64, 0u64);
    for (i, tile) in m.tiles.iter().enumerate() {
        progress.tile_begin(i, tile.points);
        match tiled::bake_tile(work, i, opts, &|d| progress.tile_fitted(d))? {
            TileOutcome::Skipped => {
                skipped += 1;
                progress.tile_end(true);
            }
            TileOutcome::Baked {
                points, halo: h, ..
            } => {
                own += points;
                halo += h;
                progress.tile_end(false);
            }
        }
    }
    stages.end(m.points);
    if n > 1 {
        progress.note(&format!(
            "octabake: {n} tiles ({skipped} already baked), halo {:.1} % of the points baked now",
            if own > 0 {
                100.0 * halo as f64 / own as f64
            } else {
                0.0
            }
        ));
    }
    Ok(m)
}

/// Bake a cloud in memory (no file): the splats of every level, their colours,
/// the hierarchy and the statistics (the same as [`bake_cloud_to_file`] writes).
/// It runs the tiled bake in a private temporary work directory.
pub fn bake_cloud(cloud: &PointCloud, opts: &BakeOptions) -> Result<Baked, BakeError> {
    validate(opts)?;
    let t0 = Instant::now();
    let own = opts.work.is_none();
    let work = match &opts.work {
        Some(w) => w.clone(),
        None => temp_work()?,
    };
    let r = with_pool(opts.threads, || {
        tiled::fs::ensure_dir(&work)?;
        let _lock = tiled::WorkDir::new(&work).lock(tiled::fs::LockMode::Exclusive)?;
        let mut stages = Stages::new();
        let progress = Progress::new(Scope::Bake, opts);
        plan_and_tiles(
            Source::Memory(cloud),
            &work,
            own,
            opts,
            &mut stages,
            &progress,
        )?;
        let t = Instant::now();
        progress.merge_begin();
        let mut baked = merge_memory(&work, opts, &progress)?;
        progress.finish();
        stages.record("merge", t.elapsed().as_secs_f64(), 0, peak_rss(), false);
        let inner = std::mem::take(&mut baked.summary.stages);
        baked.summary.stages = stages.stats;
        baked.summary.stages.extend(inner);
        baked.summary.total_seconds = t0.elapsed().as_secs_f64();
        baked.summary.peak_bytes = overall_peak(&baked.summary.stages);
        Ok(baked)
    });
    if own {
        let _ = std::fs::remove_dir_all(&work);
    }
    r
}

/// Read `inputs` (merged into one cloud), bake, and stream the nodes to `output`
/// (written atomically: on any error no output file is left behind). An `output` that
/// is one of the `inputs` (same file through any path) or not a regular file is refused.
///
/// The work directory is `opts.work`, kept afterwards, or [`default_work`], removed
/// when the bake ends (a crash leaves it, and the same command resumes from it).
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
    let own = opts.work.is_none();
    let work = opts.work.clone().unwrap_or_else(|| default_work(output));
    tiled::refuse_output_in(output, &work)?;
    tiled::fs::ensure_dir(&work)?;
    let lock = tiled::WorkDir::new(&work).lock(tiled::fs::LockMode::Exclusive)?;
    if own {
        tiled::remove_on_signal(&work, true);
    }
    let r = with_pool(opts.threads, || {
        to_file(
            Source::Files(inputs, opts.format),
            &work,
            own,
            output,
            opts,
            t0,
        )
    });
    if own {
        let _ = std::fs::remove_dir_all(&work);
        tiled::keep_on_signal(&work);
    }
    drop(lock);
    if !own && r.is_err() && !opts.quiet && work.join("manifest.json").exists() {
        eprintln!(
            "octabake: the work directory {} is kept: run the same command again to resume",
            work.display()
        );
    }
    r
}

/// Bake an in-memory cloud and stream the nodes to `output` (atomically, as [`bake_files`]).
pub fn bake_cloud_to_file(
    cloud: &PointCloud,
    output: &Path,
    opts: &BakeOptions,
) -> Result<BakeSummary, BakeError> {
    validate(opts)?;
    let t0 = Instant::now();
    let own = opts.work.is_none();
    let work = match &opts.work {
        Some(w) => w.clone(),
        None => temp_work()?,
    };
    tiled::refuse_output_in(output, &work)?;
    let r = with_pool(opts.threads, || {
        tiled::fs::ensure_dir(&work)?;
        let _lock = tiled::WorkDir::new(&work).lock(tiled::fs::LockMode::Exclusive)?;
        to_file(Source::Memory(cloud), &work, own, output, opts, t0)
    });
    if own {
        let _ = std::fs::remove_dir_all(&work);
    }
    r
}

/// Plan, bake the tiles and merge into `output`; the summary lists the tile stages
/// (summed over the tiles) after the `tiles` line.
fn to_file(
    source: Source<'_>,
    work: &Path,
    own: bool,
    output: &Path,
    opts: &BakeOptions,
    t0: Instant,
) -> Result<BakeSummary, BakeError> {
    let mut stages = Stages::new();
    let progress = Progress::new(Scope::Bake, opts);
    plan_and_tiles(source, work, own, opts, &mut stages, &progress)?;
    stages.begin("merge");
    progress.merge_begin();
    let mut summary = merge_file(work, output, opts, &progress)?;
    progress.finish();
    stages.end(summary.splats_written.unwrap_or(0));
    let inner = std::mem::take(&mut summary.stages);
    summary.stages = stages.stats;
    let at = summary
        .stages
        .iter()
        .position(|s| s.name == "tiles")
        .map_or(0, |i| i + 1);
    summary.stages.splice(at..at, inner);
    summary.total_seconds = t0.elapsed().as_secs_f64();
    summary.peak_bytes = overall_peak(&summary.stages);
    Ok(summary)
}

/// The merge into memory (see [`tiled::merge_to_memory`]).
pub(crate) fn merge_memory(
    work: &Path,
    opts: &BakeOptions,
    progress: &Progress,
) -> Result<Baked, BakeError> {
    let mut out = Baked::default();
    let merged = {
        let out = &mut out;
        crate::tiled::merge::merge(
            work,
            opts,
            &mut |n: NodeOut| {
                let (list, cols) = if n.level == 0 {
                    (&mut out.splats, &mut out.colors)
                } else {
                    (&mut out.coarse, &mut out.coarse_colors)
                };
                let start = list.len();
                list.extend_from_slice(&n.splats);
                if let Some(c) = n.colors {
                    cols.get_or_insert_with(Vec::new).extend_from_slice(&c);
                }
                out.nodes.push(BakedNode {
                    level: n.level,
                    geometric_error: n.geometric_error,
                    splats: start..list.len(),
                    children: n.children.iter().map(|&c| c as usize).collect(),
                });
                Ok(())
            },
            &|d, t| progress.merge_progress(d, t),
        )?
    };
    let mut summary = merged.summary;
    summary.levels = out.nodes.last().map(|n| u32::from(n.level) + 1);
    out.origin = summary.origin;
    if out.splats.is_empty() {
        return Err(BakeError::NoSplats {
            sources: summary.inputs.join(", "),
            points: summary.points.read,
            outliers: summary.points.outliers_removed,
        });
    }
    out.summary = summary;
    Ok(out)
}

/// The merge into the file `output` (see [`tiled::merge_to_file`]).
pub(crate) fn merge_file(
    work: &Path,
    output: &Path,
    opts: &BakeOptions,
    progress: &Progress,
) -> Result<BakeSummary, BakeError> {
    let wd = tiled::WorkDir::new(work);
    let _lock = wd.lock(tiled::fs::LockMode::Shared)?;
    let m = wd.load()?;
    let paths: Vec<PathBuf> = m.inputs.iter().map(|i| i.path.clone()).collect();
    let ins: Vec<&Path> = paths.iter().map(PathBuf::as_path).collect();
    let out_err = |source| BakeError::Output {
        path: output.to_path_buf(),
        source,
    };
    tiled::refuse_output_in(output, work)?;
    tiled::refuse_input_output(output, &m)?;
    octasplat_format::atomic::refuse_overwrite(output, &ins).map_err(out_err)?;
    let format = m.options.format.as_deref().and_then(|f| f.parse().ok());
    let up_axis = up_axis_of(&paths, format);
    let desc = |name: &str, ty, count| AttributeDesc {
        name: name.into(),
        ty,
        count,
    };
    let mut attributes = Vec::new();
    if m.has_color {
        attributes.push(desc(attr::RGBA8, AttrType::U8, 4));
    }
    if m.has_lidar {
        attributes.push(desc(attr::INTENSITY, AttrType::U16, 1));
        attributes.push(desc(attr::CLASSIFICATION, AttrType::U8, 1));
        attributes.push(desc(attr::RETURN_NUMBER, AttrType::U8, 1));
    }
    let crs: Vec<crate::io::CrsRecord> = m.crs.clone();
    let wopts = WriterOptions {
        origin: m.origin,
        up_axis,
        attributes,
        metadata: String::new(),
    };
    // Every tile must be there before anything is created.
    let mut writer = SplatWriter::create(output, wopts).map_err(out_err)?;
    let stride = writer.attribute_stride();
    let offset = |name: &str| writer.attribute_offset(name).unwrap_or(0);
    let (o_rgba, o_int, o_class, o_ret) = (
        offset(attr::RGBA8),
        offset(attr::INTENSITY),
        offset(attr::CLASSIFICATION),
        offset(attr::RETURN_NUMBER),
    );
    // Nodes are encoded in batches on every core (the format crate runs on one
    // thread), then added in order.
    struct Pending {
        level: u8,
        err: f32,
        splats: Vec<Splat>,
        attrs: Vec<u8>,
        children: Vec<NodeId>,
    }
    let mut pending: Vec<Pending> = Vec::new();
    let mut pending_splats = 0usize;
    let flush = |writer: &mut SplatWriter, pending: &mut Vec<Pending>| -> Result<(), BakeError> {
        use rayon::prelude::*;
        let encoded: Vec<_> = pending
            .par_iter()
            .map(|p| octasplat_format::encode_node(&p.splats, &p.attrs))
            .collect();
        for (p, e) in pending.drain(..).zip(encoded) {
            writer
                .add_encoded(p.level, p.err, e.map_err(out_err)?, &p.children)
                .map_err(out_err)?;
        }
        Ok(())
    };
    let merged = crate::tiled::merge::merge(
        work,
        opts,
        &mut |n: NodeOut| {
            let mut attrs = vec![0u8; stride * n.splats.len()];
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
            pending_splats += n.splats.len();
            pending.push(Pending {
                level: n.level,
                err: n.geometric_error,
                children: n.children.iter().map(|&c| NodeId(c)).collect(),
                splats: n.splats,
                attrs,
            });
            if pending_splats >= 1 << 18 || pending.len() >= 256 {
                pending_splats = 0;
                flush(&mut writer, &mut pending)?;
            }
            Ok(())
        },
        &|d, t| progress.merge_progress(d, t),
    )?;
    flush(&mut writer, &mut pending)?;
    let mut summary = merged.summary;
    if writer.node_count() == 0 || summary.points.used == 0 {
        // Dropping the writer removes its temporary file: no empty output is left.
        return Err(BakeError::NoSplats {
            sources: summary.inputs.join(", "),
            points: summary.points.read,
            outliers: summary.points.outliers_removed,
        });
    }
    writer
        .set_metadata(&metadata_json(&summary, up_axis, &crs))
        .map_err(out_err)?;
    let ws = writer.finish().map_err(out_err)?;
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
