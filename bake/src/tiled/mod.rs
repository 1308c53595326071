//! The tiled bake: `plan` (the counting pass), `tile` (one tile, with its halo) and
//! `merge` (orientation agreed across tiles, the upper levels, the file). `octabake
//! bake` runs the three in one process, so there is one implementation; the cluster
//! scripts (`deploy/`) run them as separate jobs. See `docs/scale-bake-design.md`.
//!
//! - **Tiles** are octree cells (of the 21-bit Morton grid over the cloud's box) of
//!   at most [`MemoryBudget::tile_capacity`] points, chosen from a histogram of the points that
//!   is refined only inside the cells above capacity and never holds more than
//!   [`MemoryBudget::histogram_bytes`] bytes (see [`Manifest::over_capacity`] for the one
//!   exception: points within one key of the Morton grid).
//! - **Tile files**: the plan's last pass writes every point to its tile's file with
//!   at most [`GROUP`] files open at once (64 KiB of buffer each): with more tiles it
//!   first writes the points to at most [`GROUP`] buckets of consecutive tiles (Morton
//!   order), then splits each bucket the same way, level by level, so the buffers and
//!   the open files stay bounded whatever the input and the tile files are the same,
//!   byte for byte, as one pass's.
//! - **Halos**: a tile is baked with a box halo (every point within a width `W` of
//!   its cell, `W` at most what holds a quarter of the tile's own points, at least
//!   8·k points) and then *spot gathers*: for each point within three neighbour hops
//!   of a tile point whose k-NN is not proven exact, its true k-th-neighbour distance
//!   is found over the neighbour tiles and every point within that ball (widened by
//!   the hops left) is added, round after round, until the k-NN of every such point is
//!   exact (after six rounds the box doubles instead, as before). So a tile's splats
//!   are those of an in-core bake of the same points up to the order of k-NN ties,
//!   and a few isolated returns no longer widen the halo of the whole tile (real
//!   lidar: 283 % of the points in halos before, 59 % now; BENCHMARKS.md).
//! - **Orientation**: each tile orients by MST over its points and halo; the merge
//!   compares the normals of halo points with their owners' and flips whole
//!   (tile, component) pieces so that every connected surface agrees, seeded at its
//!   highest point as the in-core MST is. Tiles write their votes grouped by the
//!   tile that owns the point, so the merge holds the votes about one tile at a time.
//! - **Levels**: a point's coarsest level comes from a hash of its position
//!   ([`point_level`]: a quarter of the points reach each next level), so every
//!   level's point set is defined independently of the tiling; tiles bake the levels
//!   below the manifest's `merge_level`, the merge the ones above in memory.

pub mod fs;
pub(crate) mod merge;
mod plan;
mod result;
pub mod spool;
mod tile;

pub use plan::{FINEST_DEPTH, GROUP, Source};
pub use tile::{TileOutcome, bake_tile};

use crate::io::CrsRecord;
use crate::{BakeError, BakeOptions, MemoryBudget, Recipe};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// `kind` of a manifest.
pub const MANIFEST_KIND: &str = "octabake-work";

/// The layout of a work directory this octabake writes (manifest fields, point-file
/// checksums, tile results): a manifest of another layout is planned again.
pub const WORK_LAYOUT: u32 = 3;

/// The first level the merge bakes: the smallest `L ≥ 1` whose point count
/// (`points / 4^L`) fits one tile.
pub fn merge_level(points: u64, capacity: u64) -> u8 {
    let mut l = 1u8;
    while l < 20 && points >> (2 * u32::from(l)) > capacity {
        l += 1;
    }
    l
}

/// The coarsest level a point belongs to: the number of trailing zero bit pairs of
/// a hash of its local f32 position (so duplicates share it), at most 30. Level
/// `L` holds about `4^-L` of the points, spread evenly, whatever the tiling.
pub fn point_level(p: [f32; 3]) -> u8 {
    let mut x = u64::from(p[0].to_bits())
        ^ (u64::from(p[1].to_bits()) << 21)
        ^ (u64::from(p[2].to_bits()) << 42)
        ^ (u64::from(p[2].to_bits()) >> 22);
    // splitmix64 finaliser.
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^= x >> 31;
    ((x.trailing_zeros() / 2) as u8).min(30)
}

/// The local-frame box (f64) of the Morton cell `prefix` at `depth` in `[lmin, lmax]`.
pub fn cell_box(prefix: u64, depth: u8, lmin: [f32; 3], lmax: [f32; 3]) -> ([f64; 3], [f64; 3]) {
    let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
    for a in 0..3 {
        let mut c = 0u64;
        for d in 0..depth {
            let bit = (prefix >> (3 * u32::from(depth - 1 - d) + a as u32)) & 1;
            c = (c << 1) | bit;
        }
        let (mn, ext) = (f64::from(lmin[a]), f64::from(lmax[a]) - f64::from(lmin[a]));
        let size = ext / (1u64 << depth) as f64;
        lo[a] = mn + c as f64 * size;
        hi[a] = mn + (c + 1) as f64 * size;
    }
    (lo, hi)
}

/// One input file as the manifest records it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestInput {
    /// The canonical absolute path (the same from any working directory).
    pub path: PathBuf,
    /// Size in bytes.
    pub size: u64,
    /// Modification time, ns since the epoch.
    pub mtime_ns: u64,
    /// xxh3-64 of the whole file, hex.
    pub xxh3: String,
    /// Device of the file when planned.
    pub dev: u64,
    /// Inode of the file when planned.
    pub ino: u64,
}

/// One tile: a Morton cell and its point count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TileDesc {
    /// The cell's key prefix.
    pub prefix: u64,
    /// Its octree depth.
    pub depth: u8,
    /// Points in it (after far-outlier removal, before duplicates are merged).
    pub points: u64,
    /// Its box in the local frame.
    pub lo: [f64; 3],
    /// Its box in the local frame.
    pub hi: [f64; 3],
    /// xxh3-64 of its point file.
    pub xxh3: u64,
}

impl TileDesc {
    /// The first 63-bit Morton key inside the cell.
    pub fn key_start(&self) -> u64 {
        self.prefix << (3 * u32::from(crate::lod::DEPTH - self.depth))
    }

    /// One past the last 63-bit Morton key inside the cell.
    pub fn key_end(&self) -> u64 {
        (self.prefix + 1) << (3 * u32::from(crate::lod::DEPTH - self.depth))
    }
}

/// The plan of a tiled bake (`DIR/manifest.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_KIND`].
    pub kind: String,
    /// The octabake version that wrote it; other versions refuse it.
    pub version: String,
    /// [`WORK_LAYOUT`].
    #[serde(default)]
    pub layout: u32,
    /// xxh3-64 (hex) of the manifest's JSON with this field empty.
    #[serde(default)]
    pub checksum: String,
    /// What the bake makes, as planned (verbatim: resuming compares it with `==`).
    pub options: Recipe,
    /// `--memory`, bytes.
    pub memory: u64,
    /// The input files (none for an in-memory cloud).
    pub inputs: Vec<ManifestInput>,
    /// Source names for messages and metadata.
    pub sources: Vec<String>,
    /// CRS records of the inputs.
    pub crs: Vec<CrsRecord>,
    /// Scanner poses of the inputs (absent when none, so such manifests are unchanged).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scanners: Vec<crate::io::ScannerPose>,
    /// Points the readers delivered, invalid ones included.
    pub points_read: u64,
    /// Invalid points skipped.
    pub skipped_invalid: u64,
    /// Far outliers removed.
    pub far_outliers: u64,
    /// Points without a known viewpoint.
    pub no_viewpoint: u64,
    /// Points in the tiles.
    pub points: u64,
    /// World origin of the local frame.
    pub origin: [f64; 3],
    /// Local box of the points (the Morton grid's box).
    pub lmin: [f32; 3],
    /// Local box of the points.
    pub lmax: [f32; 3],
    /// Every input has colour.
    pub has_color: bool,
    /// Every input has lidar attributes.
    pub has_lidar: bool,
    /// Known scanner positions, world.
    pub viewpoints: Vec<[f64; 3]>,
    /// Most points per tile.
    pub tile_capacity: u64,
    /// Levels `0..merge_level` are baked in the tiles, the rest in the merge.
    pub merge_level: u8,
    /// The tiles, in Morton order.
    pub tiles: Vec<TileDesc>,
}

impl Manifest {
    /// The xxh3-64 of the manifest's JSON: tile results carry it.
    pub fn hash(&self) -> u64 {
        xxhash_rust::xxh3::xxh3_64(serde_json::to_string(self).unwrap_or_default().as_bytes())
    }

    /// The tiles above [`Manifest::tile_capacity`]: cells of [`FINEST_DEPTH`] (one key
    /// of the Morton grid, 2^-21 of the box per axis) with more points than a tile
    /// may hold, which the plan cannot cut. Baking one needs about
    /// [`MemoryBudget::BYTES_PER_POINT`] per point (and its halo), over `--memory`.
    pub fn over_capacity(&self) -> Vec<usize> {
        (0..self.tiles.len())
            .filter(|&i| self.tiles[i].points > self.tile_capacity)
            .collect()
    }

    /// A line naming the tiles above capacity, if any.
    pub fn over_capacity_note(&self) -> Option<String> {
        let over = self.over_capacity();
        let most = over.iter().map(|&i| self.tiles[i].points).max()?;
        Some(format!(
            "octabake: warning: {} tile(s) ({}) hold more than the {} points a tile may \
             hold at --memory {:.2} GiB (at most {most}): their points lie within 2^-21 of the \
             box per axis, which the plan cannot cut; baking them needs about {:.2} GiB",
            over.len(),
            tile_list(&over),
            self.tile_capacity,
            self.memory as f64 / (1u64 << 30) as f64,
            MemoryBudget::for_tile(most) as f64 / (1u64 << 30) as f64,
        ))
    }
}

/// Errors of the tiled bake's work directory.
#[derive(Debug, thiserror::Error)]
pub enum TiledError {
    /// I/O on a work file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The manifest is unreadable or from another version.
    #[error("{path}: {reason}")]
    Manifest {
        /// The manifest.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// Tiles not baked yet.
    #[error(
        "{work}: {} of {total} tiles are not baked: {list}; run `octabake tile --work {work} --index I` for each (nothing was written)",
        missing.len(),
        list = tile_list(missing)
    )]
    MissingTiles {
        /// The work directory.
        work: PathBuf,
        /// The missing tile indices.
        missing: Vec<usize>,
        /// Tiles in the plan.
        total: usize,
    },
    /// A tile result written by another octabake, in another layout: bake the tile again.
    #[error(
        "{path}: a tile result of layout {layout}, this octabake writes layout {}; bake the tile again",
        result::TILE_LAYOUT
    )]
    OtherLayout {
        /// The file.
        path: PathBuf,
        /// Its layout.
        layout: u32,
    },
    /// A file in the work directory is a link, FIFO, device or directory.
    #[error("{path}: is {what}; octabake reads and writes only regular files in a work directory")]
    NotRegular {
        /// The file.
        path: PathBuf,
        /// What it is.
        what: String,
    },
    /// Another octabake holds the work directory.
    #[error("{work}: the work directory is in use: {why}")]
    Busy {
        /// The work directory.
        work: PathBuf,
        /// Who holds it.
        why: String,
    },
    /// An input changed while the plan read it, or since.
    #[error(
        "{path}: {what}; nothing was baked from it (run the command again once the file is complete)"
    )]
    InputChanged {
        /// The input.
        path: PathBuf,
        /// What changed.
        what: String,
    },
    /// A spool, bucket or tile point file is damaged.
    #[error(
        "{path}: damaged point file of the plan ({reason}); remove the work directory and plan again"
    )]
    BadPoints {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// An output would replace a file of the bake itself.
    #[error("{path}: refused as the output: {why}")]
    RefusedOutput {
        /// The output.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// Writing a file of the work directory failed.
    #[error(transparent)]
    Write(#[from] octasplat_format::FormatError),
    /// A tile result is damaged.
    #[error(
        "{path}: damaged tile result ({reason}); bake the tile again: `octabake tile` (or the \
         same `octabake bake` command) replaces a result that does not check out"
    )]
    BadResult {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

fn tile_list(m: &[usize]) -> String {
    let mut s: Vec<String> = m.iter().take(20).map(|i| i.to_string()).collect();
    if m.len() > 20 {
        s.push(format!("… ({} more)", m.len() - 20));
    }
    s.join(", ")
}

/// The files of a work directory.
#[derive(Clone, Debug)]
pub struct WorkDir {
    /// The directory.
    pub root: PathBuf,
}

impl WorkDir {
    /// `root` as a work directory.
    pub fn new(root: &Path) -> Self {
        Self {
            root: root.to_path_buf(),
        }
    }
    /// `manifest.json`.
    pub fn manifest(&self) -> PathBuf {
        self.root.join("manifest.json")
    }
    /// The plan's spool (removed once the tiles are written).
    pub fn spool(&self) -> PathBuf {
        self.root.join("spool.bin")
    }
    /// `tiles/`.
    pub fn tiles_dir(&self) -> PathBuf {
        self.root.join("tiles")
    }
    /// A bucket of the plan's last pass: the points of tiles `tiles` on their way to
    /// the tile files (only ever under a temporary name, removed once split).
    pub fn bucket(&self, tiles: std::ops::Range<usize>) -> PathBuf {
        self.root
            .join(format!("bucket-{:06}-{:06}.pts", tiles.start, tiles.end))
    }
    /// The points of tile `i`.
    pub fn tile_points(&self, i: usize) -> PathBuf {
        self.tiles_dir().join(format!("{i:06}.pts"))
    }
    /// The result of tile `i`.
    pub fn tile_result(&self, i: usize) -> PathBuf {
        self.tiles_dir().join(format!("{i:06}.tile"))
    }

    /// Lock the directory for a command (see [`fs`]): it must exist and be a
    /// directory, not a link.
    pub fn lock(&self, mode: fs::LockMode) -> Result<fs::WorkLock, TiledError> {
        match std::fs::symlink_metadata(&self.root) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(TiledError::Manifest {
                    path: self.manifest(),
                    reason: "no such work directory (run `octabake plan` first)".into(),
                });
            }
            _ => fs::ensure_dir(&self.root)?,
        }
        fs::lock(&self.root, mode)
    }

    /// Read and check the manifest: the right kind, this octabake's version and
    /// layout, its checksum, and every value in range.
    pub fn load(&self) -> Result<Manifest, TiledError> {
        use std::io::Read;
        let path = self.manifest();
        let io = |e| TiledError::Io {
            path: path.clone(),
            source: e,
        };
        let bad = |reason: String| TiledError::Manifest {
            path: path.clone(),
            reason,
        };
        let file = fs::open_regular(&path)?;
        let len = file.metadata().map_err(io)?.len();
        // A manifest is about 300 bytes a tile; a million tiles is 300 MB.
        if len > MANIFEST_MAX {
            return Err(bad(format!("{len} bytes, more than any plan writes")));
        }
        let mut text = String::new();
        file.take(MANIFEST_MAX)
            .read_to_string(&mut text)
            .map_err(io)?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
            bad(format!(
                "not a manifest: {e}; remove the work directory and plan again"
            ))
        })?;
        if v.get("kind").and_then(|k| k.as_str()) != Some(MANIFEST_KIND) {
            return Err(bad("not an octabake work manifest".into()));
        }
        let version = v.get("version").and_then(|k| k.as_str()).unwrap_or("?");
        if version != env!("CARGO_PKG_VERSION") {
            return Err(bad(format!(
                "written by octabake {version}, this is {}: tiles from another version may \
                 differ; plan again with this version (or use octabake {version})",
                env!("CARGO_PKG_VERSION")
            )));
        }
        let layout = v.get("layout").and_then(|k| k.as_u64()).unwrap_or(1);
        if layout != u64::from(WORK_LAYOUT) {
            return Err(bad(format!(
                "a work directory of layout {layout}, this octabake uses layout {WORK_LAYOUT}: \
                 remove it and plan again"
            )));
        }
        let m: Manifest = serde_json::from_value(v).map_err(|e| {
            bad(format!(
                "damaged manifest: {e}; remove the work directory and plan again"
            ))
        })?;
        if m.checksum != m.checksum_now() {
            return Err(bad(
                "damaged manifest: its checksum does not match its contents; remove the work \
                 directory and plan again"
                    .into(),
            ));
        }
        m.check().map_err(|e| {
            bad(format!(
                "damaged manifest: {e}; remove the work directory and plan again"
            ))
        })?;
        Ok(m)
    }

    /// Write the manifest atomically, with its checksum.
    pub fn store(&self, m: &Manifest) -> Result<(), TiledError> {
        use std::io::Write;
        let path = self.manifest();
        let mut m = m.clone();
        m.checksum = m.checksum_now();
        let text = serde_json::to_string_pretty(&m).expect("a manifest serializes");
        let mut f = octasplat_format::atomic::AtomicFile::create(&path)?;
        f.write_all(text.as_bytes()).map_err(|e| f.error(e))?;
        f.commit()?;
        Ok(())
    }
}

/// Largest manifest read (bytes).
const MANIFEST_MAX: u64 = 1 << 30;

impl Manifest {
    /// The checksum of this manifest's contents (its `checksum` field left out).
    fn checksum_now(&self) -> String {
        let mut c = self.clone();
        c.checksum.clear();
        format!(
            "{:016x}",
            xxhash_rust::xxh3::xxh3_64(serde_json::to_string(&c).unwrap_or_default().as_bytes())
        )
    }

    /// Every value in range, as the CLI checks its flags, and the tiles a partition of
    /// the points: what a tile and the merge may then trust.
    pub fn check(&self) -> Result<(), String> {
        self.options
            .validate()
            .map_err(|e| format!("options: {e}"))?;
        if self.memory < 1 << 20 {
            return Err(format!("memory {} bytes, under 1 MiB", self.memory));
        }
        let finite = |v: &[f64]| v.iter().all(|c| c.is_finite());
        if !finite(&self.origin)
            || !self.lmin.iter().chain(&self.lmax).all(|c| c.is_finite())
            || (0..3).any(|a| self.lmin[a] > self.lmax[a])
        {
            return Err("the local frame (origin, box) is not finite or empty".into());
        }
        if !self.viewpoints.iter().all(|v| finite(v)) {
            return Err("a viewpoint is not finite".into());
        }
        if self.tile_capacity != MemoryBudget::capacity_of(self.memory) {
            return Err(format!(
                "tile capacity {}, but --memory {} gives {}",
                self.tile_capacity,
                self.memory,
                MemoryBudget::capacity_of(self.memory)
            ));
        }
        if self.merge_level != merge_level(self.points, self.tile_capacity) {
            return Err(format!(
                "merge level {} does not match the points",
                self.merge_level
            ));
        }
        let finite_pts = self
            .points_read
            .checked_sub(self.skipped_invalid)
            .ok_or("more invalid points than points read")?;
        if self.points.checked_add(self.far_outliers) != Some(finite_pts) {
            return Err("point counts do not add up".into());
        }
        if self.no_viewpoint > finite_pts {
            return Err("more points without a viewpoint than points".into());
        }
        if self.sources.is_empty() {
            return Err("no sources".into());
        }
        let mut sum = 0u64;
        let mut next_key = 0u64;
        for (i, t) in self.tiles.iter().enumerate() {
            if t.depth > FINEST_DEPTH || t.prefix >> (3 * u32::from(t.depth)) != 0 || t.points == 0
            {
                return Err(format!("tile {i}: no such cell"));
            }
            if t.key_start() < next_key {
                return Err(format!("tile {i}: overlaps the tile before it"));
            }
            next_key = t.key_end();
            if (t.lo, t.hi) != cell_box(t.prefix, t.depth, self.lmin, self.lmax) {
                return Err(format!("tile {i}: its box is not its cell's"));
            }
            if t.points > self.tile_capacity && t.depth < FINEST_DEPTH {
                return Err(format!(
                    "tile {i} holds {} points, over the capacity {}, at depth {}: planned by \
                     an older octabake, which did not cut such cells",
                    t.points, self.tile_capacity, t.depth
                ));
            }
            sum = sum.checked_add(t.points).ok_or("tile points overflow")?;
        }
        if sum != self.points {
            return Err(format!(
                "the tiles hold {sum} points, the plan says {}",
                self.points
            ));
        }
        Ok(())
    }

    /// What tile `i`'s point file must hold.
    pub fn tile_expect(&self, i: usize) -> spool::Expect {
        spool::Expect {
            count: self.tiles[i].points,
            xxh3: self.tiles[i].xxh3,
        }
    }
}

/// Work directories and temporary files to remove if the process is stopped by a
/// signal (see [`on_signal`]).
static CLEANUP: Mutex<Vec<(PathBuf, bool)>> = Mutex::new(Vec::new());

/// Remove `dir` (a work directory, `true`) or a file (`false`) if a signal stops the process.
pub fn remove_on_signal(path: &Path, dir: bool) {
    CLEANUP
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push((path.to_path_buf(), dir));
}

/// Forget `path` (it was committed or removed).
pub fn keep_on_signal(path: &Path) {
    CLEANUP
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .retain(|(p, _)| p != path);
}

/// For the binaries' signal handler: remove every registered work directory and file.
pub fn on_signal() {
    for (p, dir) in CLEANUP.lock().unwrap_or_else(|e| e.into_inner()).drain(..) {
        if !dir {
            let _ = std::fs::remove_file(&p);
            continue;
        }
        // The workers still run while this thread removes: a file they create in the
        // meantime makes one pass fail, so try again.
        for _ in 0..50 {
            if std::fs::remove_dir_all(&p).is_ok() || !p.exists() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
    }
}

/// Plan a bake into `work` (created if needed): spool the inputs into tile files and
/// write the manifest. A work directory holding a finished plan of the same inputs
/// (size, time, xxh3) and options is reused as is; one holding another plan is refused.
pub fn plan(
    source: Source<'_>,
    work: &Path,
    opts: &BakeOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(Manifest, bool), BakeError> {
    plan_grouped(source, work, opts, progress, plan::GROUP)
}

/// [`plan`] with at most `group` tile or bucket files open at once (at least 2; the
/// plan's files do not depend on it).
pub(crate) fn plan_grouped(
    source: Source<'_>,
    work: &Path,
    opts: &BakeOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
    group: usize,
) -> Result<(Manifest, bool), BakeError> {
    opts.validate()?;
    let wd = WorkDir::new(work);
    fs::ensure_dir(work)?;
    let _lock = wd.lock(fs::LockMode::Exclusive)?;
    if std::fs::symlink_metadata(wd.manifest()).is_ok() {
        let m = wd.load()?;
        let same_inputs = match &source {
            Source::Files(paths, _) => {
                m.inputs.len() == paths.len()
                    && m.inputs.iter().zip(paths.iter()).all(|(a, p)| {
                        plan::fingerprint(p).is_ok_and(|f| {
                            (&f.path, f.size, f.mtime_ns, &f.xxh3)
                                == (&a.path, a.size, a.mtime_ns, &a.xxh3)
                        })
                    })
            }
            Source::Memory(_) => false,
        };
        if same_inputs && m.options == opts.recipe && m.memory == opts.run.memory.bytes() {
            return Ok((m, true));
        }
        return Err(TiledError::Manifest {
            path: wd.manifest(),
            reason: "this work directory holds the plan of another bake (other inputs, \
                     input contents or options); remove it or choose another --work"
                .into(),
        }
        .into());
    }
    // A plan killed before its manifest (SIGKILL, power loss) leaves its spool,
    // buckets and tile files under temporary names: remove them before planning
    // again, or a re-run after each kill would hold one more spool on disk. This
    // plan holds the directory exclusively, and each writer its own temporaries.
    let stale = octasplat_format::atomic::sweep_stale(work, None)
        + octasplat_format::atomic::sweep_stale(&wd.tiles_dir(), None);
    let _ = std::fs::remove_file(wd.spool());
    if stale > 0 && !opts.run.quiet {
        eprintln!(
            "octabake: removed {stale} temporary file(s) of an interrupted plan in {}",
            work.display()
        );
    }
    let m = plan::plan(source, &wd, opts, progress, group)?;
    wd.store(&m)?;
    // Read back as every later command will: what was written is what they trust.
    let m = wd.load()?;
    Ok((m, false))
}

/// Refuse an `output` that lies inside the work directory `work` (its manifest, its
/// tiles, anything in it: a merge there would destroy the plan it reads), through any
/// spelling of either path.
pub fn refuse_output_in(output: &Path, work: &Path) -> Result<(), TiledError> {
    let (Some(out), Some(w)) = (fs::resolved(output), fs::resolved(work)) else {
        return Ok(());
    };
    if out.starts_with(&w) {
        return Err(TiledError::RefusedOutput {
            path: output.to_path_buf(),
            why: format!(
                "it lies inside the work directory {}, whose files the bake reads; write \
                 the output elsewhere",
                work.display()
            ),
        });
    }
    Ok(())
}

/// Refuse an `output` that is one of the plan's inputs: the same canonical path, or
/// the same device and inode as when planned (so a merge run from any folder, with
/// any spelling of the path, cannot replace a scan).
pub fn refuse_input_output(output: &Path, m: &Manifest) -> Result<(), TiledError> {
    use std::os::unix::fs::MetadataExt;
    let out = fs::resolved(output);
    let meta = std::fs::metadata(output).ok();
    for input in &m.inputs {
        let same_path = out.as_ref().is_some_and(|o| *o == input.path);
        let same_file = meta
            .as_ref()
            .is_some_and(|o| (o.dev(), o.ino()) == (input.dev, input.ino));
        if same_path || same_file {
            return Err(TiledError::RefusedOutput {
                path: output.to_path_buf(),
                why: format!(
                    "it is the input {} of this bake (same file); choose another output path",
                    input.path.display()
                ),
            });
        }
    }
    Ok(())
}

/// Empty the work directory `work` for a new plan, keeping its lock file (which this
/// process holds).
pub(crate) fn clear(work: &Path) -> Result<(), TiledError> {
    let io = |path: PathBuf| move |source| TiledError::Io { path, source };
    let entries = std::fs::read_dir(work).map_err(io(work.to_path_buf()))?;
    for e in entries.flatten() {
        if e.file_name() == "lock" {
            continue;
        }
        let p = e.path();
        let r = match e.file_type() {
            Ok(t) if t.is_dir() => std::fs::remove_dir_all(&p),
            _ => std::fs::remove_file(&p),
        };
        r.map_err(io(p))?;
    }
    Ok(())
}

/// A noisy torus of `n` points for the tests that want dozens of tiles (with a
/// `--memory 1M` plan): the test kit's cloud is the bake library's type as the kit's
/// dependency, not this test build's, so its positions are moved over.
#[cfg(test)]
pub(crate) fn noisy_torus(n: usize, seed: u64) -> crate::io::PointCloud {
    use octasplat_testkit::synth::{Sampling, Surface, sample};
    crate::io::PointCloud {
        positions: sample(
            Surface::Torus {
                major: 1.0,
                minor: 0.35,
            },
            Sampling {
                n,
                density_ratio: 4.0,
                noise: 0.1,
                seed,
            },
        )
        .cloud
        .positions,
        ..Default::default()
    }
}
