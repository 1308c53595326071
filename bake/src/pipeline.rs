//! The stages glued together: in memory ([`bake_cloud`]) or streamed to a file ([`bake_files`]).

use crate::fit::{FitInfo, FitParams, splat_of};
use crate::io::PointCloud;
use crate::knn::{H_NEIGHBOUR, Neighbours};
use crate::normals::{Frame, Kind};
use crate::progress::{Stages, peak_rss, reset_peak};
use crate::summary::{BakeParams, BakeSummary};
use crate::{BakeError, BakeOptions, Orient};
use octasplat_format::{ColorMode, Splat, SplatWriter, WriterOptions};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Points per fit block: fitted in parallel, then streamed to the writer in order.
/// Bounds the memory of the fit+write stage (16 Ki splats ≈ 3.5 MiB) independently of the cloud.
const FIT_BLOCK: usize = 16 * 1024;

/// Where fitted splats go, in order: the file writer or a vector.
type SplatSink<'a> = dyn FnMut(&Splat, Option<[u8; 4]>) -> Result<(), BakeError> + Send + 'a;

/// An in-memory bake.
#[derive(Clone, Debug, Default)]
pub struct Baked {
    /// Splats in Morton order, local frame.
    pub splats: Vec<Splat>,
    /// One colour per splat, when the cloud had colour.
    pub colors: Option<Vec<[u8; 4]>>,
    /// f64 origin of the local frame (world = origin + local).
    pub origin: [f64; 3],
    /// Statistics.
    pub summary: BakeSummary,
}

/// The state after orientation: everything the fit needs.
struct Ready {
    pos: Vec<[f32; 3]>,
    colors: Option<Vec<[u8; 4]>>,
    nb: Neighbours,
    frames: Vec<Frame>,
    flip: Vec<bool>,
    /// Per-point viewpoints (local frame) when orienting by viewpoint, else `None`.
    viewpoints: Option<Vec<Option<[f64; 3]>>>,
    summary: BakeSummary,
}

/// Whether the splat's centre normal points away from `v` (local frame).
fn faces_away(s: &Splat, v: [f64; 3]) -> bool {
    let (p, n) = (s.positions[0], s.normals[0]);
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
    if opts.chunk_size == 0 {
        return Err(BakeError::InvalidOption(
            "chunk size must be at least 1".into(),
        ));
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
        chunk_size: opts.chunk_size,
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

impl Ready {
    /// Fit every splat block by block and hand them, in order, to `emit`.
    ///
    /// The fit of block `b + 1` (rayon, all threads) overlaps the sequential hand-over
    /// of block `b` (one writer thread, fed through a bounded channel of 2 blocks): the
    /// format crate's writer quantizes and checksums on one core, so without the overlap
    /// the other cores would idle for the whole write.
    fn emit(
        &mut self,
        opts: &BakeOptions,
        stages: &mut Stages,
        emit: &mut SplatSink<'_>,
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
        let n = self.pos.len();
        let used = self.nb.outlier.iter().filter(|&&o| !o).count() as u64;
        let fit_bar = stages.bar("fit", used, "splats");
        let write_bar = stages.bar("write", used, "splats");
        let reset = reset_peak();
        let t_all = Instant::now();
        let mut t_fit = 0f64;
        let (pos, nb, frames, flip) = (&self.pos, &self.nb, &self.frames, &self.flip);
        let vps = self.viewpoints.as_deref();
        let colors = self.colors.as_deref();
        let summary = &mut self.summary;
        type Block = (usize, Vec<Option<(Splat, FitInfo)>>);
        let result: Result<f64, BakeError> = std::thread::scope(|scope| {
            let (tx, rx) = std::sync::mpsc::sync_channel::<Block>(2);
            let write_bar = &write_bar;
            let writer = scope.spawn(move || -> Result<f64, BakeError> {
                let mut busy = 0f64;
                let f = &mut summary.fit;
                let pc = &mut summary.points;
                for (start, block) in rx {
                    let t = Instant::now();
                    let mut got = 0;
                    for (off, item) in block.iter().enumerate() {
                        let Some((s, info)) = item else { continue };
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
                        got += 1;
                        emit(s, colors.map(|c| c[start + off]))?;
                    }
                    write_bar.inc(got);
                    busy += t.elapsed().as_secs_f64();
                }
                Ok(busy)
            });
            let mut start = 0;
            while start < n {
                let end = (start + FIT_BLOCK).min(n);
                let t = Instant::now();
                let block: Vec<Option<(Splat, FitInfo)>> = (start..end)
                    .into_par_iter()
                    .map(|i| {
                        (!nb.outlier[i]).then(|| {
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
                    })
                    .collect();
                t_fit += t.elapsed().as_secs_f64();
                fit_bar.inc(block.iter().flatten().count() as u64);
                if tx.send((start, block)).is_err() {
                    break; // the writer stopped on an error: it reports it below
                }
                start = end;
            }
            drop(tx);
            writer.join().expect("the writer thread does not panic")
        });
        let t_write = result?;
        fit_bar.finish();
        write_bar.finish();
        let peak = peak_rss();
        // Wall time of the overlapped stage: fit is the parallel compute time, write the
        // writer thread's busy time (they overlap, so they may add up to more than the wall).
        let _ = t_all;
        stages.record("fit", t_fit, self.summary.points.used, peak, reset);
        stages.record("write", t_write, self.summary.points.used, peak, reset);
        Ok(())
    }
}

/// Bake a cloud in memory (no file): the splats, their colours and the statistics.
pub fn bake_cloud(cloud: &PointCloud, opts: &BakeOptions) -> Result<Baked, BakeError> {
    validate(opts)?;
    let t0 = Instant::now();
    with_pool(opts.threads, || {
        let mut stages = Stages::new(opts.quiet);
        let mut ready = prepare_all(cloud, opts, &mut stages)?;
        let mut splats = Vec::with_capacity(ready.pos.len());
        let mut colors = ready
            .colors
            .as_ref()
            .map(|_| Vec::with_capacity(ready.pos.len()));
        ready.emit(opts, &mut stages, &mut |s, c| {
            splats.push(*s);
            if let (Some(v), Some(c)) = (colors.as_mut(), c) {
                v.push(c);
            }
            Ok(())
        })?;
        let mut summary = ready.summary;
        summary.stages = stages.stats;
        summary.total_seconds = t0.elapsed().as_secs_f64();
        summary.peak_bytes = overall_peak(&summary.stages);
        Ok(Baked {
            splats,
            colors,
            origin: summary.origin,
            summary,
        })
    })
}

/// Read `inputs` (merged into one cloud), bake, and stream the splats to `output`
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

/// Bake an in-memory cloud and stream the splats to `output` (atomically, as [`bake_files`]).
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

fn to_file(
    cloud: std::borrow::Cow<'_, PointCloud>,
    output: &Path,
    opts: &BakeOptions,
    mut stages: Stages,
    t0: Instant,
) -> Result<BakeSummary, BakeError> {
    let mut ready = prepare_all(&cloud, opts, &mut stages)?;
    // The reader's cloud is no longer needed: free it before the fit (peak memory).
    drop(cloud);
    let wopts = WriterOptions {
        chunk_size: opts.chunk_size,
        origin: ready.summary.origin,
        color_mode: if ready.colors.is_some() {
            ColorMode::PerSplat
        } else {
            ColorMode::None
        },
    };
    let out_err = |source| BakeError::Output {
        path: output.to_path_buf(),
        source,
    };
    let mut writer = SplatWriter::create(output, wopts).map_err(out_err)?;
    let mut written = 0usize;
    ready.emit(opts, &mut stages, &mut |s, c| {
        written += 1;
        let cs: &[[u8; 4]] = match &c {
            Some(c) => std::slice::from_ref(c),
            None => &[],
        };
        writer.push(s, cs).map_err(out_err)
    })?;
    let Ready { summary, .. } = ready;
    if written == 0 {
        // Dropping the writer removes its temporary file: no empty output is left.
        return Err(BakeError::NoSplats {
            sources: summary.inputs.join(", "),
            points: summary.points.read,
            outliers: summary.points.outliers_removed,
        });
    }
    let mut summary = summary;
    summary.stages = stages.stats;
    let meta = metadata_json(&summary);
    let t = Instant::now();
    let ws = writer.finish(&meta).map_err(out_err)?;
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
    summary.output_bytes = Some(ws.file_bytes);
    summary.chunks = Some(ws.chunk_count);
    summary.bytes_per_splat =
        (ws.splat_count > 0).then(|| ws.file_bytes as f64 / ws.splat_count as f64);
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
fn metadata_json(s: &BakeSummary) -> String {
    #[derive(serde::Serialize)]
    struct Meta<'a> {
        tool: &'a str,
        version: &'a str,
        sources: Vec<String>,
        origin: [f64; 3],
        params: BakeParams,
        points: &'a crate::summary::PointCounts,
        components: u64,
        fit: &'a crate::summary::FitCounts,
    }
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
        params,
        points: &s.points,
        components: s.components,
        fit: &s.fit,
    })
    .expect("metadata serializes")
}
