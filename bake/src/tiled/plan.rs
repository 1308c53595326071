//! The counting pass: spool the inputs, choose the local frame, cut the cloud into
//! tiles of bounded point count, write every point to its tile's file and return the
//! manifest. Its memory does not grow with the input: the far-outlier sample is
//! bounded by a share of `--memory` ([`sample_points`]), the histogram by
//! [`MemoryBudget::histogram_bytes`], and the last pass keeps at most [`GROUP`] files open
//! (distributing the points through buckets when there are more tiles).

use super::spool::{Expect, NO_VIEWPOINT, PointRec, RecWriter, for_each_chunk};
use super::{Manifest, ManifestInput, TileDesc, TiledError, WorkDir};
use crate::io::{InputFormat, LidarAttributes, PointCloud};
use crate::{BakeError, BakeOptions, MemoryBudget};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The finest octree depth of a tile: one key of the 21-bit Morton grid (2^-21 of the
/// box per axis). Only a cell at this depth may hold more than the tile capacity.
pub const FINEST_DEPTH: u8 = crate::lod::DEPTH;

/// Most points kept for the far-outlier quantiles (an evenly strided sample) at a
/// `--memory` of 1.5 GiB or more; see [`sample_points`].
const SAMPLE: usize = 1 << 20;

/// Fewest points kept for the far-outlier quantiles, whatever `--memory` says.
const MIN_SAMPLE: usize = 1 << 18;

/// Most tile (or bucket) files the plan writes at once: 64 KiB of buffer each, so
/// 16 MiB in all, and 256 open files, well under the usual limit of 1 024. With more
/// tiles than that the last pass distributes the points through buckets, in levels
/// (see [`crate::tiled`], "Tile files"), whatever the input's size.
pub const GROUP: usize = 256;

/// The far-outlier sample's size at `memory`: the sample holds up to twice this many
/// points of 24 B, which are at most a thirty-second of `memory`, but never fewer
/// than 2^18 points nor more than 2^20 (2^20, 48 MiB of sample, from a `--memory` of
/// 1.5 GiB; 2^18, 12 MiB, at 384 MiB and below). The floor keeps the quantiles of
/// clouds of fewer than 2^19 points exact (the sample holds them all) at any `--memory`.
fn sample_points(memory: MemoryBudget) -> usize {
    let per_point = 2 * std::mem::size_of::<[f64; 3]>() as u64;
    memory.sample_points(per_point, MIN_SAMPLE, SAMPLE)
}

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

/// The strided sample: every `step`-th finite point, the step doubling when it
/// reaches twice `points`.
struct Sample {
    points: usize,
    step: u64,
    v: Vec<[f64; 3]>,
}

impl Sample {
    /// An empty sample of `points` (see [`sample_points`]).
    fn new(points: usize) -> Self {
        Self {
            points,
            step: 1,
            v: Vec::new(),
        }
    }

    fn push(&mut self, id: u64, p: [f64; 3]) {
        if !id.is_multiple_of(self.step) {
            return;
        }
        self.v.push(p);
        if self.v.len() >= 2 * self.points {
            // Keep the multiples of 2·step: entries 0, 2, 4, ... (in place: no
            // second array beside the full one).
            let mut i = 0usize;
            self.v.retain(|_| {
                i += 1;
                i % 2 == 1
            });
            self.step *= 2;
        }
    }

    /// See [`crate::prepare::far_outlier_limit`].
    fn far_limit(&self) -> Option<([f64; 3], f64)> {
        crate::prepare::far_outlier_limit(&self.v)
    }
}

/// What identifies an input file's contents on disk.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Stat {
    dev: u64,
    ino: u64,
    size: u64,
    mtime_ns: u64,
    ctime_ns: u64,
}

impl Stat {
    fn of(m: &std::fs::Metadata) -> Self {
        use std::os::unix::fs::MetadataExt;
        let ns = |s: i64, n: i64| (s as i128 * 1_000_000_000 + n as i128).max(0) as u64;
        Self {
            dev: m.dev(),
            ino: m.ino(),
            size: m.len(),
            mtime_ns: ns(m.mtime(), m.mtime_nsec()),
            ctime_ns: ns(m.ctime(), m.ctime_nsec()),
        }
    }
}

/// An input held open from before its reader starts until its fingerprint is taken,
/// so the fingerprint is that of the bytes the reader read: the path must still name
/// the same file (device and inode) afterwards, and the open file's size, modification
/// and change times must not move from before the read until the hash is done (any
/// write, truncation or replacement moves one of them).
pub(crate) struct Watched {
    path: PathBuf,
    file: std::fs::File,
    before: Stat,
}

/// Start watching the input `path` (before reading it).
pub(crate) fn watch(path: &Path) -> Result<Watched, TiledError> {
    let file = std::fs::File::open(path).map_err(super::fs::io_at(path))?;
    let before = Stat::of(&file.metadata().map_err(super::fs::io_at(path))?);
    Ok(Watched {
        path: path.to_path_buf(),
        file,
        before,
    })
}

impl Watched {
    fn changed(&self, what: &str) -> TiledError {
        TiledError::InputChanged {
            path: self.path.clone(),
            what: what.into(),
        }
    }

    fn check(&self) -> Result<(), TiledError> {
        let now = Stat::of(&self.file.metadata().map_err(super::fs::io_at(&self.path))?);
        if now.size != self.before.size {
            return Err(self.changed(&format!(
                "its size went from {} to {} bytes while it was read",
                self.before.size, now.size
            )));
        }
        if now != self.before {
            return Err(self.changed("it was written to while it was read"));
        }
        let named = std::fs::metadata(&self.path).map(|m| Stat::of(&m));
        if !named.is_ok_and(|n| (n.dev, n.ino) == (now.dev, now.ino)) {
            return Err(self.changed("it was replaced by another file while it was read"));
        }
        Ok(())
    }

    /// After the read: check that nothing changed, hash the open file and check again.
    pub(crate) fn fingerprint(mut self) -> Result<ManifestInput, TiledError> {
        use std::io::{Read, Seek};
        self.check()?;
        let io = super::fs::io_at(&self.path);
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        self.file.rewind().map_err(&io)?;
        let mut buf = vec![0u8; 1 << 20];
        let mut total = 0u64;
        loop {
            let n = self.file.read(&mut buf).map_err(&io)?;
            if n == 0 {
                break;
            }
            total += n as u64;
            h.update(&buf[..n]);
        }
        self.check()?;
        if total != self.before.size {
            return Err(self.changed("it changed while it was read"));
        }
        let path = std::fs::canonicalize(&self.path).map_err(&io)?;
        Ok(ManifestInput {
            path,
            size: self.before.size,
            mtime_ns: self.before.mtime_ns,
            xxh3: format!("{:016x}", h.digest()),
            dev: self.before.dev,
            ino: self.before.ino,
        })
    }
}

/// Size, modification time and xxh3-64 of a file as it is now, with its canonical path.
pub(crate) fn fingerprint(path: &Path) -> Result<ManifestInput, TiledError> {
    watch(path)?.fingerprint()
}

/// Whether `input` still has the size and modification time the plan recorded: a
/// cheap check before each tile (which reads the tile files, not the inputs). A
/// missing input is not a change (the tile files hold its points).
pub(crate) fn unchanged(input: &ManifestInput) -> Result<(), TiledError> {
    let Ok(m) = std::fs::metadata(&input.path) else {
        return Ok(());
    };
    let now = Stat::of(&m);
    if now.size != input.size || now.mtime_ns != input.mtime_ns {
        return Err(TiledError::InputChanged {
            path: input.path.clone(),
            what: format!(
                "it changed since the plan ({} bytes then, {} now): the tiles hold the old \
                 contents; remove the work directory and plan again",
                input.size, now.size
            ),
        });
    }
    Ok(())
}

/// What pass 1 (spooling every input point) found.
struct Spooled {
    /// The spool's record count and checksum.
    expect: Expect,
    sample: Sample,
    viewpoints: Vec<[f64; 3]>,
    all_color: bool,
    all_lidar: bool,
    /// Invalid points skipped (by the readers and here).
    skipped_invalid: u64,
    no_viewpoint: u64,
    inputs: Vec<ManifestInput>,
    sources: Vec<PathBuf>,
    crs: Vec<crate::io::CrsRecord>,
    scanners: Vec<crate::io::ScannerPose>,
    /// Finite points spooled (their ids are `0..n_finite`).
    n_finite: u64,
}

/// Pass 1: every input point (finite) to the spool at `spool_path`, with its id,
/// attributes and viewpoint, and into the far-outlier sample.
fn spool_inputs(
    source: Source<'_>,
    spool_path: &Path,
    memory: MemoryBudget,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Spooled, BakeError> {
    let spool_path = spool_path.to_path_buf();
    let mut spool = RecWriter::create(&spool_path)?;
    let mut sample = Sample::new(sample_points(memory));
    let mut viewpoints: Vec<[f64; 3]> = Vec::new();
    let (mut all_color, mut all_lidar) = (true, true);
    let mut skipped_invalid = 0u64;
    let mut no_viewpoint = 0u64;
    let mut inputs = Vec::new();
    let mut sources: Vec<PathBuf> = Vec::new();
    let mut crs = Vec::new();
    let mut scanners = Vec::new();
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
                spool.push(&rec).map_err(werr(&spool_path))?;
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
            scanners.extend(cloud.scanners.iter().cloned());
        }
        Source::Files(paths, format) => {
            let sizes: Vec<u64> = paths
                .iter()
                .map(|p| std::fs::metadata(p).map(|m| m.len().max(1)).unwrap_or(1))
                .collect();
            let total: u64 = sizes.iter().sum();
            let mut offset = 0u64;
            for (path, &size) in paths.iter().zip(&sizes) {
                let per_file = crate::io::file_progress(progress, offset, size, total);
                let watched = watch(path)?;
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
                scanners.extend(summary.scanners);
                inputs.push(watched.fingerprint()?);
            }
        }
    }
    // The spool lives only until the tile files are written: no sync.
    let expect = spool.finish(false)?;
    Ok(Spooled {
        expect,
        sample,
        viewpoints,
        all_color,
        all_lidar,
        skipped_invalid: skipped_invalid + reader_skipped,
        no_viewpoint,
        inputs,
        sources,
        crs,
        scanners,
        n_finite: next_id,
    })
}

/// Pass 2's frame: the kept (near) points, their box and the local origin.
struct Bounds {
    near: u64,
    origin: [f64; 3],
    lmin: [f32; 3],
    lmax: [f32; 3],
}

/// Pass 2: the bounds of the kept points (`is_near`) in the spool and the local
/// frame; a cloud beyond f32 range or [`crate::MAX_EXTENT`] is refused.
fn bounds(
    spool_path: &Path,
    spool_expect: Option<Expect>,
    is_near: &dyn Fn(&[f64; 3]) -> bool,
    names: &[String],
) -> Result<Bounds, BakeError> {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut near = 0u64;
    for_each_chunk(spool_path, spool_expect, |c| {
        for r in c.iter().filter(|r| is_near(&r.pos)) {
            near += 1;
            for a in 0..3 {
                lo[a] = lo[a].min(r.pos[a]);
                hi[a] = hi[a].max(r.pos[a]);
            }
        }
        Ok(())
    })?;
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
        for_each_chunk(spool_path, spool_expect, |c| {
            count += c
                .iter()
                .filter(|r| is_near(&r.pos) && !local(r.pos).iter().all(|c| c.is_finite()))
                .count();
            Ok(())
        })?;
        return Err(BakeError::OutOfRange {
            sources: names.join(", "),
            count,
            origin,
        });
    }
    // The fit works in f32 on squared (and higher) powers of local offsets: past
    // MAX_EXTENT they overflow to infinity and the splats would be NaN.
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    if near > 0 && extent > crate::MAX_EXTENT {
        return Err(BakeError::ScaleOutOfRange {
            sources: names.join(", "),
            extent,
        });
    }
    Ok(Bounds {
        near,
        origin,
        lmin,
        lmax,
    })
}

/// Spool every input point, choose the frame and the tiles, write the tile files
/// (at most `group` open at once: [`GROUP`] but in tests) and return the manifest.
pub(crate) fn plan(
    source: Source<'_>,
    work: &WorkDir,
    opts: &BakeOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
    group: usize,
) -> Result<Manifest, BakeError> {
    let memory = opts.run.memory;
    let spool_path = work.spool();
    let sp = spool_inputs(source, &spool_path, memory, progress)?;
    let spool_expect = Some(sp.expect);
    let Spooled {
        viewpoints,
        all_color,
        all_lidar,
        skipped_invalid,
        no_viewpoint,
        inputs,
        sources,
        crs,
        scanners,
        n_finite,
        ..
    } = sp;
    // Until the tile files hold its points, a signal removes it with the temporaries.
    super::remove_on_signal(&spool_path, false);
    let _forget_spool = Forget(&spool_path);
    let names: Vec<String> = if sources.is_empty() {
        vec!["<memory>".into()]
    } else {
        sources.iter().map(|p| p.display().to_string()).collect()
    };
    let far = sp.sample.far_limit();
    let is_near =
        |p: &[f64; 3]| far.is_none_or(|(m, lim)| (0..3).all(|a| (p[a] - m[a]).abs() <= lim));
    let Bounds {
        near,
        origin,
        lmin,
        lmax,
    } = bounds(&spool_path, spool_expect, &is_near, &names)?;
    let far_outliers = n_finite - near;
    let local = |p: [f64; 3]| [0, 1, 2].map(|a| (p[a] - origin[a]) as f32);
    // Pass 3 (and more where needed): the tiles, from histograms of the points per
    // octree cell, refined only inside the cells above capacity.
    let capacity = memory.tile_capacity();
    let budget = memory.histogram_bytes();
    let (mut tiles, _passes) = choose_tiles(near, capacity, budget, |open, depth, step| {
        let shift = 3 * u32::from(crate::lod::DEPTH - depth - step);
        let per = 1usize << (3 * u32::from(step));
        let mut counts = vec![0u64; open.len() * per];
        for_each_chunk(&spool_path, spool_expect, |c| {
            for r in c.iter().filter(|r| is_near(&r.pos)) {
                let k = octasplat_format::morton::key(local(r.pos), lmin, lmax) >> shift;
                if let Ok(i) = open.binary_search(&(k >> (3 * u32::from(step)))) {
                    counts[i * per + (k as usize & (per - 1))] += 1;
                }
            }
            Ok(())
        })?;
        Ok::<_, BakeError>(counts)
    })?;
    for t in &mut tiles {
        let (blo, bhi) = super::cell_box(t.prefix, t.depth, lmin, lmax);
        t.lo = blo;
        t.hi = bhi;
    }
    // Pass 4: every kept point to its tile's file, at most `group` files at a time.
    super::fs::ensure_dir(&work.tiles_dir())?;
    let starts: Vec<u64> = tiles.iter().map(|t| t.key_start()).collect();
    let key = |r: &PointRec| {
        is_near(&r.pos).then(|| octasplat_format::morton::key(local(r.pos), lmin, lmax))
    };
    let dist = Distribution {
        work,
        tiles: &tiles,
        starts: &starts,
        group: group.max(2),
        key: &key,
    };
    // The spool is no longer needed once its points are in the tile files (or, with
    // more tiles than a group, in the buckets): `distribute` removes it then.
    let files = dist.distribute(&spool_path, spool_expect, 0..tiles.len(), true)?;
    for (t, e) in tiles.iter_mut().zip(files) {
        t.xxh3 = e.xxh3;
    }
    let merge_level = super::merge_level(near, capacity);
    Ok(Manifest {
        kind: super::MANIFEST_KIND.into(),
        version: env!("CARGO_PKG_VERSION").into(),
        layout: super::WORK_LAYOUT,
        checksum: String::new(),
        options: opts.recipe.clone(),
        memory: memory.bytes(),
        inputs,
        sources: names,
        crs,
        scanners,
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

/// An I/O error on `path`, as a bake error.
fn werr(path: &Path) -> impl FnOnce(std::io::Error) -> BakeError + use<> {
    let path = path.to_path_buf();
    move |e| BakeError::from(TiledError::Io { path, source: e })
}

/// Unregisters a file from the signal cleanup when dropped (it was removed or kept).
struct Forget<'a>(&'a Path);

impl Drop for Forget<'_> {
    fn drop(&mut self) {
        super::keep_on_signal(self.0);
    }
}

/// The plan's last pass: every kept point of the spool to its tile's file, with at
/// most `group` files open at once, whatever the number of tiles.
///
/// With at most `group` tiles that is one pass over the spool, one file per tile.
/// With more, the pass writes each point to one of at most `group` *buckets*, each a
/// run of consecutive tiles (tiles are in Morton order), then splits every bucket the
/// same way, into its tiles or, when it still holds more than `group` tiles, into
/// smaller buckets: `ceil(log_group(tiles))` passes, each reading and writing every
/// point once. The passes read their files in order, so a tile file holds its points
/// in spool order: the tile files are those of one pass, byte for byte.
struct Distribution<'a, F> {
    work: &'a WorkDir,
    tiles: &'a [TileDesc],
    /// `tiles[i].key_start()`.
    starts: &'a [u64],
    /// Most files open at once (at least 2).
    group: usize,
    /// A spooled point's Morton key, `None` for a far outlier.
    key: &'a F,
}

impl<F: Fn(&PointRec) -> Option<u64>> Distribution<'_, F> {
    /// Write the points of `src`, all of which lie in `tiles` (or are far
    /// outliers), to those tiles' files (temporary names, synced, then renamed), by
    /// way of buckets when there are more than `group`; remove `src` once read when
    /// `remove_src`.
    fn distribute(
        &self,
        src: &Path,
        expect: Option<Expect>,
        tiles: Range<usize>,
        remove_src: bool,
    ) -> Result<Vec<Expect>, BakeError> {
        if tiles.is_empty() {
            // No tile (every point a far outlier): nothing to write.
            if remove_src {
                let _ = std::fs::remove_file(src);
            }
            return Ok(Vec::new());
        }
        let leaf = tiles.len() <= self.group;
        let per = if leaf {
            1
        } else {
            tiles.len().div_ceil(self.group)
        };
        let parts: Vec<Range<usize>> = tiles
            .clone()
            .step_by(per)
            .map(|a| a..(a + per).min(tiles.end))
            .collect();
        let mut writers = Vec::with_capacity(parts.len());
        for p in &parts {
            let name = if leaf {
                self.work.tile_points(p.start)
            } else {
                self.work.bucket(p.clone())
            };
            writers.push(RecWriter::create(&name)?);
        }
        let starts = &self.starts[tiles.clone()];
        for_each_chunk(src, expect, |c| {
            for r in c {
                let Some(k) = (self.key)(r) else { continue };
                let w = starts.partition_point(|&s| s <= k).saturating_sub(1) / per;
                let wr = &mut writers[w];
                wr.push(r).map_err(|e| TiledError::Io {
                    path: wr.temp_path().to_path_buf(),
                    source: e,
                })?;
            }
            Ok(())
        })?;
        if leaf {
            let mut out = Vec::with_capacity(writers.len());
            for (i, w) in writers.into_iter().enumerate() {
                let t = tiles.start + i;
                if w.count != self.tiles[t].points {
                    return Err(TiledError::BadPoints {
                        path: src.to_path_buf(),
                        reason: format!(
                            "tile {t} received {} points, its count was {}: the file changed \
                             while the plan read it",
                            w.count, self.tiles[t].points
                        ),
                    }
                    .into());
                }
                out.push(w.finish(true)?);
            }
            if remove_src {
                let _ = std::fs::remove_file(src);
            }
            return Ok(out);
        }
        // The buckets only feed the next pass, which a crash repeats: no sync. They
        // stay under their temporary names, removed when dropped.
        let mut buckets = Vec::with_capacity(writers.len());
        for w in writers {
            buckets.push(w.close()?);
        }
        if remove_src {
            let _ = std::fs::remove_file(src);
        }
        let mut out = Vec::with_capacity(tiles.len());
        for (p, (bucket, e)) in parts.into_iter().zip(buckets) {
            out.extend(self.distribute(bucket.path(), Some(e), p, false)?);
        }
        Ok(out)
    }
}

/// The tiles of `total` points: the largest octree cells of at most `cap` points
/// (a cell of [`FINEST_DEPTH`] with more is one tile), in Morton order, and the
/// passes over the points it took. `count(open, depth, step)` passes over the points
/// once and counts, for each cell `open[i]` (sorted prefixes at `depth`), its points
/// per descendant at `depth + step`: `8^step` dense counts per cell, in Morton order.
///
/// The first pass counts the whole box at the finest depth whose counts fit
/// `budget` bytes; each further pass refines only the cells still above capacity,
/// as deep as the budget allows for all of them (in batches when even one level does
/// not fit), so the histogram never holds more than `budget` bytes of counts,
/// whatever the input. Cells within capacity are decided on their total, which does
/// not depend on how deep they were counted: the tiles are those of one histogram at
/// the finest depth.
pub(crate) fn choose_tiles<E>(
    total: u64,
    cap: u64,
    budget: u64,
    mut count: impl FnMut(&[u64], u8, u8) -> Result<Vec<u64>, E>,
) -> Result<(Vec<TileDesc>, usize), E> {
    let mut tiles = Vec::new();
    if total == 0 {
        return Ok((tiles, 0));
    }
    let tile = |prefix, depth, points| TileDesc {
        prefix,
        depth,
        points,
        lo: [0.0; 3],
        hi: [0.0; 3],
        xxh3: 0,
    };
    if total <= cap {
        tiles.push(tile(0, 0, total));
        return Ok((tiles, 0));
    }
    let mut passes = 0;
    let mut open: Vec<u64> = vec![0];
    let mut depth = 0u8;
    while !open.is_empty() {
        let cells = budget / 8;
        let fits = |s: u8| {
            (open.len() as u64)
                .checked_mul(1 << (3 * u32::from(s)))
                .is_some_and(|n| n <= cells)
        };
        let mut step = 1u8;
        while depth + step < FINEST_DEPTH && fits(step + 1) {
            step += 1;
        }
        let per_pass = ((cells >> (3 * u32::from(step))) as usize).max(1);
        let mut next = Vec::new();
        for batch in open.chunks(per_pass) {
            let counts = count(batch, depth, step)?;
            passes += 1;
            let per = counts.len() / batch.len();
            for (&prefix, c) in batch.iter().zip(counts.chunks_exact(per)) {
                split(c, prefix, depth, cap, &mut tiles, &mut next);
            }
        }
        open = next;
        depth += step;
    }
    tiles.sort_unstable_by_key(TileDesc::key_start);
    Ok((tiles, passes))
}

/// Cut cell `prefix` at `depth`, whose points per descendant (dense, Morton order,
/// one level per factor of 8) are `counts`: a cell of at most `cap` points, or at
/// [`FINEST_DEPTH`], is a tile; a descendant at the counts' depth with more is left
/// `open` for a finer pass; the others are split into their children.
fn split(
    counts: &[u64],
    prefix: u64,
    depth: u8,
    cap: u64,
    tiles: &mut Vec<TileDesc>,
    open: &mut Vec<u64>,
) {
    let points: u64 = counts.iter().sum();
    if points == 0 {
        return;
    }
    if points <= cap || depth == FINEST_DEPTH {
        tiles.push(TileDesc {
            prefix,
            depth,
            points,
            lo: [0.0; 3],
            hi: [0.0; 3],
            xxh3: 0,
        });
        return;
    }
    if counts.len() == 1 {
        open.push(prefix);
        return;
    }
    let part = counts.len() / 8;
    for (c, child) in counts.chunks_exact(part).enumerate() {
        split(child, (prefix << 3) | c as u64, depth + 1, cap, tiles, open);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use octasplat_testkit::Rng;
    use std::collections::HashMap;

    /// (prefix, depth, points) of each tile.
    type Tiles = Vec<(u64, u8, u64)>;

    fn keys_of(points: &[[f32; 3]]) -> Vec<u64> {
        points
            .iter()
            .map(|&p| octasplat_format::morton::key(p, [0.0; 3], [1.0; 3]))
            .collect()
    }

    /// The planner before the refinement: one histogram at depth 9 in a hash map, a
    /// depth-9 cell one tile however many points it holds.
    fn old_tiles(keys: &[u64], cap: u64) -> Tiles {
        fn split(cells: &[(u64, u64)], prefix: u64, depth: u8, cap: u64, out: &mut Tiles) {
            if cells.is_empty() {
                return;
            }
            let count: u64 = cells.iter().map(|c| c.1).sum();
            if count <= cap || depth == 9 {
                out.push((prefix, depth, count));
                return;
            }
            let shift = 3 * u32::from(9 - depth - 1);
            let mut a = 0;
            while a < cells.len() {
                let child = cells[a].0 >> shift;
                let len = cells[a..].partition_point(|c| c.0 >> shift == child);
                split(&cells[a..a + len], child, depth + 1, cap, out);
                a += len;
            }
        }
        let mut hist: HashMap<u64, u64> = HashMap::new();
        for &k in keys {
            *hist
                .entry(k >> (3 * u32::from(FINEST_DEPTH - 9)))
                .or_insert(0) += 1;
        }
        let mut cells: Vec<(u64, u64)> = hist.into_iter().collect();
        cells.sort_unstable();
        let mut out = Vec::new();
        split(&cells, 0, 0, cap, &mut out);
        out
    }

    /// `choose_tiles` over keys in memory; panics if a pass's counts exceed `budget`.
    /// Returns the tiles, the passes and the largest counts array (bytes).
    fn new_tiles(keys: &[u64], cap: u64, budget: u64) -> (Tiles, usize, u64) {
        let mut most = 0u64;
        let (tiles, passes) = choose_tiles::<()>(keys.len() as u64, cap, budget, |open, d, s| {
            let per = 1usize << (3 * u32::from(s));
            let mut counts = vec![0u64; open.len() * per];
            let bytes = 8 * counts.len() as u64;
            assert!(bytes <= budget, "{bytes} B of counts, budget {budget}");
            most = most.max(bytes);
            let shift = 3 * u32::from(FINEST_DEPTH - d - s);
            for &k in keys {
                if let Ok(i) = open.binary_search(&((k >> shift) >> (3 * u32::from(s)))) {
                    counts[i * per + ((k >> shift) as usize & (per - 1))] += 1;
                }
            }
            Ok(counts)
        })
        .unwrap();
        let t = tiles
            .iter()
            .map(|t| (t.prefix, t.depth, t.points))
            .collect();
        (t, passes, most)
    }

    /// The tiles cover every key once, in Morton order, without overlap.
    fn check_partition(tiles: &[(u64, u8, u64)], keys: &[u64]) {
        let span = |&(p, d, _): &(u64, u8, u64)| {
            let sh = 3 * u32::from(FINEST_DEPTH - d);
            (p << sh, (p << sh) + ((1u64 << sh) - 1))
        };
        for w in tiles.windows(2) {
            assert!(
                span(&w[0]).1 < span(&w[1]).0,
                "tiles overlap or out of order"
            );
        }
        for t in tiles {
            let (a, b) = span(t);
            let n = keys.iter().filter(|&&k| k >= a && k <= b).count() as u64;
            assert_eq!(n, t.2, "tile {t:?} miscounted");
        }
        let total: u64 = tiles.iter().map(|t| t.2).sum();
        assert_eq!(total, keys.len() as u64);
    }

    /// Points on a sphere of radius 0.4 around the box centre.
    fn sphere(n: usize, rng: &mut Rng) -> Vec<[f32; 3]> {
        (0..n)
            .map(|_| {
                let z = 2.0 * rng.uniform() - 1.0;
                let a = std::f64::consts::TAU * rng.uniform();
                let r = (1.0 - z * z).sqrt();
                [r * a.cos(), r * a.sin(), z].map(|c| (0.5 + 0.4 * c) as f32)
            })
            .collect()
    }

    #[test]
    fn refining_gives_the_tiles_of_one_histogram_at_any_budget() {
        let mut rng = Rng::new(3);
        let keys = keys_of(&sphere(60_000, &mut rng));
        let want = old_tiles(&keys, 200);
        assert!(want.len() > 300, "{} tiles", want.len());
        assert!(
            want.iter().all(|t| t.2 <= 200),
            "no depth-9 cell above capacity"
        );
        // 1 MiB: one pass at depth 5 (about 30 points per cell); 4 KiB: depth 3 (about
        // 460 per cell), then the cells above capacity refined; 64 B: one level of
        // one cell per pass.
        let mut passes_seen = Vec::new();
        for budget in [1 << 20, 4 << 10, 64] {
            let (got, passes, most) = new_tiles(&keys, 200, budget);
            assert_eq!(got, want, "budget {budget}");
            check_partition(&got, &keys);
            assert!(most <= budget);
            passes_seen.push(passes);
        }
        println!("passes at 1 MiB, 4 KiB, 64 B: {passes_seen:?}");
        assert!(passes_seen[0] == 1 && passes_seen[1] >= 2 && passes_seen[2] > passes_seen[1]);
        // Within capacity at the root: no pass at all, one tile.
        assert_eq!(new_tiles(&keys, 60_000, 1 << 20).0, vec![(0, 0, 60_000)]);
        assert_eq!(new_tiles(&[], 10, 1 << 20), (vec![], 0, 0));
    }

    #[test]
    fn a_dense_cluster_is_cut_to_tiles_within_capacity() {
        // 20 k points over the box and 30 k in a cube of side 1e-4 (a twentieth of a
        // depth-9 cell, 2^-9 ≈ 2e-3).
        let mut rng = Rng::new(5);
        let mut pts: Vec<[f32; 3]> = (0..20_000)
            .map(|_| [0, 1, 2].map(|_| rng.uniform() as f32))
            .collect();
        pts.extend((0..30_000).map(|_| [0, 1, 2].map(|_| (0.3 + 1e-4 * rng.uniform()) as f32)));
        let keys = keys_of(&pts);
        let cap = 4_096;
        let old = old_tiles(&keys, cap);
        let most_old = old.iter().map(|t| t.2).max().unwrap();
        assert!(most_old > 20_000, "the old plan's cluster tile: {most_old}");
        let (tiles, passes, _) = new_tiles(&keys, cap, 1 << 20);
        check_partition(&tiles, &keys);
        let most = tiles.iter().map(|t| t.2).max().unwrap();
        let deepest = tiles.iter().map(|t| t.1).max().unwrap();
        println!(
            "{} tiles (old {}), most {most} points (old {most_old}), deepest {deepest}, {passes} passes",
            tiles.len(),
            old.len()
        );
        assert!(most <= cap, "a tile of {most} points");
        assert!(deepest > 9);
        // Every old tile within capacity is still a tile: only the cluster's cell changed.
        let kept: std::collections::HashSet<_> = tiles.iter().collect();
        let within: Vec<_> = old.iter().filter(|t| t.2 <= cap).collect();
        assert_eq!(within.len(), old.len() - 1);
        assert!(within.iter().all(|t| kept.contains(t)));
    }

    #[test]
    fn points_in_one_key_make_one_tile_at_the_finest_depth() {
        // 9 000 points within 2^-21 of the box (one key), 1 000 around them.
        let mut rng = Rng::new(9);
        let mut pts: Vec<[f32; 3]> = (0..9_000)
            .map(|_| [0, 1, 2].map(|_| (0.6 + 1e-7 * rng.uniform()) as f32))
            .collect();
        pts.extend((0..1_000).map(|_| [0, 1, 2].map(|_| (0.55 + 0.1 * rng.uniform()) as f32)));
        let keys = keys_of(&pts);
        let cap = 4_096;
        let (tiles, passes, most) = new_tiles(&keys, cap, 1 << 20);
        check_partition(&tiles, &keys);
        let over: Tiles = tiles.iter().copied().filter(|t| t.2 > cap).collect();
        println!(
            "{} tiles, {passes} passes, counts ≤ {most} B, over: {over:?}",
            tiles.len()
        );
        assert_eq!(over.len(), 1);
        assert_eq!(over[0].1, FINEST_DEPTH);
        assert!(over[0].2 >= 9_000);
    }

    /// Every file under `dir`, relative, sorted.
    fn files_under(dir: &Path) -> Vec<String> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p.clone());
                }
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
        out.sort();
        out
    }

    /// A noisy 120 k-point torus and the options of a `--memory 1M` plan (tiles of
    /// at most 4 096 points: dozens of them).
    fn many_tiles() -> (PointCloud, BakeOptions) {
        let cloud = crate::tiled::noisy_torus(120_000, 23);
        let mut opts = BakeOptions::quiet();
        opts.run.memory = MemoryBudget::new(1 << 20).unwrap();
        (cloud, opts)
    }

    fn plan_in(
        cloud: &PointCloud,
        dir: &Path,
        opts: &BakeOptions,
        group: usize,
    ) -> Result<Manifest, BakeError> {
        super::super::plan_grouped(Source::Memory(cloud), dir, opts, &|_, _| {}, group)
            .map(|(m, _)| m)
    }

    /// Nothing of `dir`'s is left for the signal handler to remove.
    fn none_registered(dir: &Path) {
        let cleanup = super::super::CLEANUP
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let left: Vec<_> = cleanup.iter().filter(|(p, _)| p.starts_with(dir)).collect();
        assert!(left.is_empty(), "still registered: {left:?}");
    }

    #[test]
    fn buckets_give_the_tile_files_of_one_pass_and_leave_nothing_behind() {
        let (cloud, opts) = many_tiles();
        let one = tempfile::tempdir().unwrap();
        let want = plan_in(&cloud, one.path(), &opts, GROUP).unwrap();
        let n = want.tiles.len();
        // More than 4² tiles (120 here): at group 4, three levels of buckets (of 30,
        // 8 and 2 tiles) before the tiles; at 3, four; at 2, six.
        println!("{n} tiles");
        assert!(n > 16 && n <= GROUP, "{n} tiles");
        let mut names: Vec<String> = (0..n)
            .map(|i| format!("tiles/{i:06}.pts"))
            .chain(["lock".into(), "manifest.json".into(), "tiles".into()])
            .collect();
        names.sort();
        assert_eq!(files_under(one.path()), names);
        for group in [4, 3, 2] {
            let dir = tempfile::tempdir().unwrap();
            let got = plan_in(&cloud, dir.path(), &opts, group).unwrap();
            assert_eq!(got, want, "group {group}: the manifest");
            assert_eq!(files_under(dir.path()), names, "group {group}: files left");
            for i in 0..n {
                let (a, b) = (
                    std::fs::read(WorkDir::new(one.path()).tile_points(i)).unwrap(),
                    std::fs::read(WorkDir::new(dir.path()).tile_points(i)).unwrap(),
                );
                assert_eq!(a.len() as u64, 48 * want.tiles[i].points);
                assert!(a == b, "group {group}: tile {i} differs");
            }
            none_registered(dir.path());
        }
    }

    #[test]
    fn a_plan_removes_the_temporary_files_of_a_killed_plan() {
        let (cloud, opts) = many_tiles();
        let dir = tempfile::tempdir().unwrap();
        let wd = WorkDir::new(dir.path());
        std::fs::create_dir_all(wd.tiles_dir()).unwrap();
        // What a SIGKILLed plan leaves (temporaries no process holds), and a live
        // writer's (held by another open file, as another process on any node would).
        let dead = [
            dir.path().join(".spool.bin.0a1b2c.tmp"),
            dir.path().join(".bucket-000000-000030.pts.aaaaaa.tmp"),
            wd.tiles_dir().join(".000003.pts.bbbbbb.tmp"),
        ];
        let live = wd.tiles_dir().join(".000004.tile.cccccc.tmp");
        for p in dead.iter().chain([&live]) {
            std::fs::write(p, b"left over").unwrap();
        }
        let holder = std::fs::File::open(&live).unwrap();
        holder.try_lock().unwrap();
        plan_in(&cloud, dir.path(), &opts, GROUP).unwrap();
        for p in &dead {
            assert!(!p.exists(), "{} left", p.display());
        }
        assert!(live.exists(), "a live writer's file was removed");
    }

    #[test]
    fn a_failed_distribution_names_the_file_and_removes_its_buckets() {
        let (cloud, opts) = many_tiles();
        let dir = tempfile::tempdir().unwrap();
        // A directory (not empty) where tile 5's file goes: its rename fails.
        let blocker = WorkDir::new(dir.path()).tile_points(5);
        std::fs::create_dir_all(blocker.join("x")).unwrap();
        let err = plan_in(&cloud, dir.path(), &opts, 4).unwrap_err();
        let msg = err.to_string();
        println!("{msg}");
        assert!(msg.contains(&blocker.display().to_string()), "{msg}");
        let left: Vec<String> = files_under(dir.path())
            .into_iter()
            .filter(|f| f.contains("bucket") || f.ends_with(".tmp") || f.contains("spool"))
            .collect();
        assert!(left.is_empty(), "left {left:?}");
        none_registered(dir.path());
    }

    #[test]
    fn the_sample_is_bounded_by_memory_within_its_floor_and_ceiling() {
        assert_eq!(
            sample_points(MemoryBudget::new(1 << 20).unwrap()),
            MIN_SAMPLE
        );
        assert_eq!(
            sample_points(MemoryBudget::new(256 << 20).unwrap()),
            MIN_SAMPLE
        );
        assert_eq!(
            sample_points(MemoryBudget::new(384 << 20).unwrap()),
            MIN_SAMPLE
        );
        assert_eq!(
            sample_points(MemoryBudget::new(512 << 20).unwrap()),
            (512 << 20) / 32 / 48
        );
        assert_eq!(sample_points(MemoryBudget::new(3 << 29).unwrap()), SAMPLE);
        assert_eq!(sample_points(MemoryBudget::new(u64::MAX).unwrap()), SAMPLE);
        for memory in [1 << 20, 1 << 30, 8 << 30] {
            let bytes = 2 * sample_points(MemoryBudget::new(memory).unwrap()) as u64 * 24;
            assert!(bytes <= (memory / 32).max(12 << 20), "{memory}: {bytes} B");
        }
        // The strided sample keeps every step-th point, the step doubling when full.
        let mut s = Sample::new(5);
        for id in 0..100u64 {
            s.push(id, [id as f64; 3]);
        }
        assert_eq!(s.step, 16);
        let ids: Vec<u64> = s.v.iter().map(|p| p[0] as u64).collect();
        assert_eq!(ids, (0..100).step_by(16).collect::<Vec<_>>());
    }
}
