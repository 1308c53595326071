//! The counting pass: spool the inputs, choose the local frame, cut the cloud into
//! tiles of bounded point count, and write the manifest.

use super::spool::{NO_VIEWPOINT, PointRec, RecWriter, for_each_chunk, temp_name};
use super::{Manifest, ManifestInput, TileDesc, TiledError, WorkDir};
use crate::io::{InputFormat, LidarAttributes, PointCloud};
use crate::{BakeError, BakeOptions};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Depth of the plan's histogram (cells of the 21-bit Morton grid): a tile is never
/// smaller than one such cell (2^-9 of the box per axis).
pub const HIST_DEPTH: u8 = 9;

/// Most points kept for the far-outlier quantiles (an evenly strided sample).
const SAMPLE: usize = 1 << 20;

/// What to plan: files, or a cloud already in memory.
#[derive(Clone, Copy)]
pub enum Source<'a> {
    /// Input files (and an optional format override).
    Files(&'a [PathBuf], Option<InputFormat>),
    /// A cloud in memory.
    Memory(&'a PointCloud),
}

/// One block of input points, with per-point or per-block viewpoints.
struct Block<'a> {
    positions: &'a [[f64; 3]],
    colors: Option<&'a [[u8; 4]]>,
    lidar: Option<&'a LidarAttributes>,
    /// Per-point index into this block's viewpoint list, or one for all.
    vp_index: Option<&'a [u32]>,
    viewpoints: &'a [[f64; 3]],
}

/// The strided sample: every `step`-th finite point, the step doubling when full.
#[derive(Default)]
struct Sample {
    step: u64,
    v: Vec<[f64; 3]>,
}

impl Sample {
    fn push(&mut self, id: u64, p: [f64; 3]) {
        if self.step == 0 {
            self.step = 1;
        }
        if !id.is_multiple_of(self.step) {
            return;
        }
        self.v.push(p);
        if self.v.len() >= 2 * SAMPLE {
            // Keep the multiples of 2·step: entries 0, 2, 4, ...
            let kept: Vec<[f64; 3]> = self.v.iter().step_by(2).copied().collect();
            self.v = kept;
            self.step *= 2;
        }
    }

    /// See [`crate::prepare::far_outlier_limit`].
    fn far_limit(&self) -> Option<([f64; 3], f64)> {
        crate::prepare::far_outlier_limit(&self.v)
    }
}

/// Size, modification time and xxh3-64 of a file.
pub(crate) fn fingerprint(path: &Path) -> Result<ManifestInput, TiledError> {
    use std::io::Read;
    let io = |e: std::io::Error| TiledError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    let mtime_ns = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos() as u64);
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f.read(&mut buf).map_err(io)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(ManifestInput {
        path: path.to_path_buf(),
        size: meta.len(),
        mtime_ns,
        xxh3: format!("{:016x}", h.digest()),
    })
}

/// Spool every input point, choose the frame and the tiles, write the manifest.
pub(crate) fn plan(
    source: Source<'_>,
    work: &WorkDir,
    opts: &BakeOptions,
    memory: u64,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Manifest, BakeError> {
    let werr = |path: &Path| {
        let path = path.to_path_buf();
        move |e: std::io::Error| BakeError::from(TiledError::Io { path, source: e })
    };
    let spool_path = work.spool();
    let spool_tmp = temp_name(&spool_path);
    let mut spool = RecWriter::create(&spool_tmp).map_err(werr(&spool_tmp))?;
    let mut sample = Sample::default();
    let mut viewpoints: Vec<[f64; 3]> = Vec::new();
    let (mut all_color, mut all_lidar) = (true, true);
    let mut skipped_invalid = 0u64;
    let mut no_viewpoint = 0u64;
    let mut inputs = Vec::new();
    let mut sources: Vec<PathBuf> = Vec::new();
    let mut crs = Vec::new();
    let mut next_id = 0u64;
    let mut reader_skipped = 0u64;
    let mut push_block =
        |b: Block<'_>, vp_base: u32, spool: &mut RecWriter| -> Result<(), BakeError> {
            for (i, &p) in b.positions.iter().enumerate() {
                if !p.iter().all(|c| c.is_finite()) {
                    skipped_invalid += 1;
                    continue;
                }
                let vp = match b.vp_index {
                    Some(idx) => match idx.get(i).copied() {
                        Some(v) if (v as usize) < b.viewpoints.len() => vp_base + v,
                        _ => NO_VIEWPOINT,
                    },
                    None => NO_VIEWPOINT,
                };
                if vp == NO_VIEWPOINT {
                    no_viewpoint += 1;
                }
                let (intensity, class, ret) = b.lidar.map_or((0, 0, 0), |l| l.get(i));
                let rec = PointRec {
                    pos: p,
                    id: next_id,
                    rgba: b.colors.map_or([0; 4], |c| c[i]),
                    intensity,
                    class,
                    ret,
                    vp,
                    pad: 0,
                };
                sample.push(next_id, p);
                next_id += 1;
                spool.push(&rec).map_err(werr(&spool_tmp))?;
            }
            Ok(())
        };
    match source {
        Source::Memory(cloud) => {
            let n = cloud.positions.len();
            all_color = cloud.colors.as_ref().is_some_and(|c| c.len() == n);
            all_lidar = cloud.lidar.as_ref().is_some_and(|l| {
                l.intensity.len() == n && l.classification.len() == n && l.return_number.len() == n
            });
            reader_skipped += cloud.skipped_invalid;
            viewpoints.extend_from_slice(&cloud.viewpoints);
            let block = Block {
                positions: &cloud.positions,
                colors: cloud.colors.as_deref().filter(|_| all_color),
                lidar: cloud.lidar.as_ref().filter(|_| all_lidar),
                vp_index: cloud.viewpoint_index.as_deref().filter(|v| v.len() == n),
                viewpoints: &cloud.viewpoints,
            };
            push_block(block, 0, &mut spool)?;
            sources.extend(cloud.sources.iter().cloned());
            crs.extend(cloud.crs.iter().cloned());
        }
        Source::Files(paths, format) => {
            let sizes: Vec<u64> = paths
                .iter()
                .map(|p| std::fs::metadata(p).map(|m| m.len().max(1)).unwrap_or(1))
                .collect();
            let total: u64 = sizes.iter().sum();
            let mut offset = 0u64;
            for (path, &size) in paths.iter().zip(&sizes) {
                let per_file = move |done: u64, of: u64| {
                    let frac = if of == 0 {
                        1.0
                    } else {
                        (done as f64 / of as f64).min(1.0)
                    };
                    progress(offset + (frac * size as f64) as u64, total);
                };
                let mut fc = true;
                let mut fl = true;
                let summary = crate::io::stream(path, format, &per_file, &mut |b| {
                    fc &= b.colors.is_some();
                    fl &= b.lidar.is_some();
                    let base = viewpoints.len() as u32;
                    let idx;
                    let vps;
                    let (vp_index, vlist): (Option<&[u32]>, &[[f64; 3]]) = match b.viewpoint {
                        Some(v) => {
                            vps = [v];
                            idx = vec![0u32; b.positions.len()];
                            (Some(&idx), &vps)
                        }
                        None => (None, &[]),
                    };
                    let block = Block {
                        positions: &b.positions,
                        colors: b.colors.as_deref(),
                        lidar: b.lidar.as_ref(),
                        vp_index,
                        viewpoints: vlist,
                    };
                    if let Some(v) = b.viewpoint
                        && viewpoints.last() != Some(&v)
                    {
                        viewpoints.push(v);
                    }
                    let base = if b.viewpoint.is_some() {
                        (viewpoints.len() - 1) as u32
                    } else {
                        base
                    };
                    push_block(block, base, &mut spool).map_err(|e| crate::io::InputError::Io {
                        path: path.clone(),
                        source: std::io::Error::other(e.to_string()),
                    })
                })?;
                all_color &= fc && summary.has_color;
                all_lidar &= fl && summary.has_lidar;
                reader_skipped += summary.skipped_invalid;
                offset += size;
                progress(offset, total);
                sources.push(path.clone());
                crs.extend(summary.crs);
                inputs.push(fingerprint(path)?);
            }
        }
    }
    let n_finite = next_id;
    let skipped_invalid = skipped_invalid + reader_skipped;
    // The spool lives only until the tile files are written: no sync.
    spool.finish(false).map_err(werr(&spool_tmp))?;
    std::fs::rename(&spool_tmp, &spool_path).map_err(werr(&spool_path))?;
    let names: Vec<String> = if sources.is_empty() {
        vec!["<memory>".into()]
    } else {
        sources.iter().map(|p| p.display().to_string()).collect()
    };
    let far = sample.far_limit();
    let is_near =
        |p: &[f64; 3]| far.is_none_or(|(m, lim)| (0..3).all(|a| (p[a] - m[a]).abs() <= lim));
    // Pass 2: the bounds of the kept points.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut near = 0u64;
    for_each_chunk(&spool_path, |c| {
        for r in c.iter().filter(|r| is_near(&r.pos)) {
            near += 1;
            for a in 0..3 {
                lo[a] = lo[a].min(r.pos[a]);
                hi[a] = hi[a].max(r.pos[a]);
            }
        }
        Ok(())
    })
    .map_err(werr(&spool_path))?;
    let far_outliers = n_finite - near;
    let origin = if near > 0 {
        [0, 1, 2].map(|a| 0.5 * (lo[a] + hi[a]))
    } else {
        [0.0; 3]
    };
    let local = |p: [f64; 3]| [0, 1, 2].map(|a| (p[a] - origin[a]) as f32);
    let (lmin, lmax) = if near > 0 {
        (local(lo), local(hi))
    } else {
        ([0.0; 3], [0.0; 3])
    };
    if near > 0 && !lmin.iter().chain(&lmax).all(|c| c.is_finite()) {
        // Count the points beyond f32 range for the message.
        let mut count = 0usize;
        for_each_chunk(&spool_path, |c| {
            count += c
                .iter()
                .filter(|r| is_near(&r.pos) && !local(r.pos).iter().all(|c| c.is_finite()))
                .count();
            Ok(())
        })
        .map_err(werr(&spool_path))?;
        return Err(BakeError::OutOfRange {
            sources: names.join(", "),
            count,
            origin,
        });
    }
    // Pass 3: points per histogram cell.
    let shift = 3 * u32::from(crate::lod::DEPTH - HIST_DEPTH);
    let mut hist: HashMap<u64, u64> = HashMap::new();
    for_each_chunk(&spool_path, |c| {
        for r in c.iter().filter(|r| is_near(&r.pos)) {
            let k = octasplat_format::morton::key(local(r.pos), lmin, lmax) >> shift;
            *hist.entry(k).or_insert(0) += 1;
        }
        Ok(())
    })
    .map_err(werr(&spool_path))?;
    let mut cells: Vec<(u64, u64)> = hist.into_iter().collect();
    cells.sort_unstable();
    let capacity = super::tile_capacity(memory);
    let mut tiles = Vec::new();
    split(&cells, 0, 0, capacity, &mut tiles);
    for t in &mut tiles {
        let (blo, bhi) = super::cell_box(t.prefix, t.depth, lmin, lmax);
        t.lo = blo;
        t.hi = bhi;
    }
    // Pass 4: every kept point to its tile's file.
    let tile_dir = work.tiles_dir();
    std::fs::create_dir_all(&tile_dir).map_err(werr(&tile_dir))?;
    let starts: Vec<u64> = tiles.iter().map(|t| t.key_start()).collect();
    let mut tmp: Vec<PathBuf> = Vec::with_capacity(tiles.len());
    let mut writers: Vec<RecWriter> = Vec::with_capacity(tiles.len());
    for i in 0..tiles.len() {
        let p = temp_name(&work.tile_points(i));
        writers.push(RecWriter::create(&p).map_err(werr(&p))?);
        tmp.push(p);
    }
    for_each_chunk(&spool_path, |c| {
        for r in c.iter().filter(|r| is_near(&r.pos)) {
            let k = octasplat_format::morton::key(local(r.pos), lmin, lmax);
            let t = starts.partition_point(|&s| s <= k) - 1;
            writers[t].push(r)?;
        }
        Ok(())
    })
    .map_err(werr(&spool_path))?;
    for (i, w) in writers.into_iter().enumerate() {
        debug_assert_eq!(w.count, tiles[i].points);
        w.finish(true).map_err(werr(&tmp[i]))?;
        let dst = work.tile_points(i);
        std::fs::rename(&tmp[i], &dst).map_err(werr(&dst))?;
    }
    // The spool is no longer needed once every point is in its tile file.
    let _ = std::fs::remove_file(&spool_path);
    let merge_level = super::merge_level(near, capacity);
    Ok(Manifest {
        kind: super::MANIFEST_KIND.into(),
        version: env!("CARGO_PKG_VERSION").into(),
        options: super::OptionsRecord::of(opts),
        memory,
        inputs,
        sources: names,
        crs,
        points_read: n_finite + skipped_invalid,
        skipped_invalid,
        far_outliers,
        no_viewpoint,
        points: near,
        origin,
        lmin,
        lmax,
        has_color: all_color && near > 0,
        has_lidar: all_lidar && near > 0,
        viewpoints,
        tile_capacity: capacity,
        merge_level,
        tiles,
    })
}

/// Cut the histogram (sorted `(cell, count)` at [`HIST_DEPTH`]) into tiles: octree
/// cells of at most `cap` points (a histogram cell with more is one tile).
fn split(cells: &[(u64, u64)], prefix: u64, depth: u8, cap: u64, out: &mut Vec<TileDesc>) {
    if cells.is_empty() {
        return;
    }
    let count: u64 = cells.iter().map(|c| c.1).sum();
    if count <= cap || depth == HIST_DEPTH {
        out.push(TileDesc {
            prefix,
            depth,
            points: count,
            lo: [0.0; 3],
            hi: [0.0; 3],
        });
        return;
    }
    let shift = 3 * u32::from(HIST_DEPTH - depth - 1);
    let mut a = 0;
    while a < cells.len() {
        let child = cells[a].0 >> shift;
        let len = cells[a..].partition_point(|c| c.0 >> shift == child);
        split(&cells[a..a + len], child, depth + 1, cap, out);
        a += len;
    }
}
