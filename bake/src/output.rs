//! The output sinks of a bake: the merge ([`crate::tiled`]'s last step) streams its
//! nodes into the `.osplat` writer ([`merge_to_file`]) or into memory
//! ([`merge_to_memory`]), with the file's attributes, up axis and metadata.

use crate::BakeParams;
use crate::io::InputFormat;
use crate::progress::Progress;
use crate::stage::{Baked, BakedNode, NodeOut};
use crate::summary::BakeSummary;
use crate::tiled;
use crate::{BakeError, RunOptions};
use octasplat_format::{
    AttrType, AttributeDesc, NodeId, Splat, SplatWriter, UpAxis, WriterOptions, attr,
};
use std::path::{Path, PathBuf};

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

/// The merge into memory (see [`merge_to_memory`]).
pub(crate) fn merge_memory(work: &Path, progress: &Progress) -> Result<Baked, BakeError> {
    let mut out = Baked::default();
    let merged = {
        let out = &mut out;
        crate::tiled::merge::merge(
            work,
            &mut |n: NodeOut| {
                progress.check_cancel()?;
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

/// The merge into the file `output` (see [`merge_to_file`]).
pub(crate) fn merge_file(
    work: &Path,
    output: &Path,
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
    // From the sources' names: the input files, or the name an in-memory cloud was
    // given (`PointCloud::sources`), so a cloud named `scan.las` is +z up like the file.
    let names: Vec<PathBuf> = m.sources.iter().map(PathBuf::from).collect();
    let up_axis = up_axis_of(&names, m.options.format);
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
    let scanners: Vec<crate::io::ScannerPose> = m.scanners.clone();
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
    let pack = m.options.pack;
    let flush = |writer: &mut SplatWriter, pending: &mut Vec<Pending>| -> Result<(), BakeError> {
        use rayon::prelude::*;
        let encoded: Vec<_> = pending
            .par_iter()
            .map(|p| {
                let e = octasplat_format::encode_node(&p.splats, &p.attrs)?;
                // `--pack`: packed against the node's own geometric error.
                Ok(if pack {
                    octasplat_format::pack_encoded(e, p.err)
                } else {
                    e
                })
            })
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
        &mut |n: NodeOut| {
            progress.check_cancel()?;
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
        .set_metadata(&metadata_json(&summary, up_axis, &crs, &scanners))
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

/// The metadata JSON stored in the file. Deterministic: no timings, no memory figures,
/// no thread count (so `--threads 1` and `--threads 2` give byte-identical files).
/// `scanners` (E57 poses, PCD `VIEWPOINT`s, world coordinates) follow `crs`,
/// and like it are left out when empty, so files of other inputs are unchanged.
fn metadata_json(
    s: &BakeSummary,
    up_axis: UpAxis,
    crs: &[crate::io::CrsRecord],
    scanners: &[crate::io::ScannerPose],
) -> String {
    #[derive(serde::Serialize)]
    struct Meta<'a> {
        tool: &'a str,
        version: &'a str,
        sources: Vec<String>,
        origin: [f64; 3],
        up_axis: &'a str,
        #[serde(skip_serializing_if = "Vec::is_empty")]
        crs: Vec<Crs<'a>>,
        #[serde(skip_serializing_if = "Vec::is_empty")]
        scanners: Vec<Scanner>,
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
    #[derive(serde::Serialize)]
    struct Scanner {
        source: String,
        position: [f64; 3],
        rotation: [f64; 4],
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
    let scanners = scanners
        .iter()
        .map(|p| Scanner {
            source: name(&p.source),
            position: p.position,
            rotation: p.rotation,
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
        scanners,
        params,
        points: &s.points,
        components: s.components,
    })
    .expect("metadata serializes")
}

/// Merge the finished tiles in `work` into the splat file `output` (atomically; a
/// missing tile is named and nothing is written). Shows its progress on stderr unless
/// `run.quiet` ([`crate::progress`]). The summary's total is the merge's wall time,
/// its peak the process's.
pub fn merge_to_file(
    work: &Path,
    output: &Path,
    run: &RunOptions,
) -> Result<BakeSummary, BakeError> {
    let t0 = std::time::Instant::now();
    let mut summary = crate::stage::with_pool(run.threads, || {
        let progress = crate::progress::Progress::new(crate::progress::Scope::Merge, run);
        merge_file(work, output, &progress)
    })?;
    stamp(&mut summary, t0);
    Ok(summary)
}

/// Merge the finished tiles in `work` into memory (progress on stderr unless
/// `run.quiet`). The summary's total is the merge's wall time, its peak the process's.
pub fn merge_to_memory(work: &Path, run: &RunOptions) -> Result<crate::Baked, BakeError> {
    let t0 = std::time::Instant::now();
    let mut baked = crate::stage::with_pool(run.threads, || {
        let progress = crate::progress::Progress::new(crate::progress::Scope::Merge, run);
        merge_memory(work, &progress)
    })?;
    stamp(&mut baked.summary, t0);
    Ok(baked)
}

/// A merge run on its own: the total since `t0` and the process peak (a bake sets
/// both over all its stages).
fn stamp(summary: &mut BakeSummary, t0: std::time::Instant) {
    summary.total_seconds = t0.elapsed().as_secs_f64();
    summary.peak_bytes = crate::progress::peak_rss();
}
