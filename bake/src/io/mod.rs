//! Point-cloud readers: PLY, XYZ/PTS/TXT, LAS/LAZ, E57, PCD.
//!
//! Contract shared by every reader: positions come out in f64 world
//! coordinates (the pipeline subtracts a local origin before anything becomes
//! f32); invalid points (NaN/Inf, or flagged invalid by the format) are
//! skipped and counted, never returned; colour is returned when the file has it.
//!
//! # Per-format decisions (details in each reader's module docs)
//! - **PLY** (hand-written, see `ply.rs` for why not `ply-rs-bw`): any element
//!   order, extra properties / elements / list properties skipped, unknown
//!   header lines ignored; colour from `red green blue [alpha]`; every declared
//!   element must be present (truncation names the element and instance).
//! - **XYZ/PTS/TXT/CSV**: separators whitespace `,` `;`; `#` comments; PTS
//!   count lines and one column-name header line skipped; colour from columns
//!   5-7 when the first data line has exactly 7 columns (PTS
//!   `x y z intensity r g b`), else columns 4-6 when it has 6 or more, and only
//!   if those are integers 0..=255 on every line.
//! - **LAS/LAZ**: f64 `raw * scale + offset`; RGB `>> 8` unless every value is
//!   <= 255 (8-bit data in 16-bit fields, kept as is).
//! - **E57**: every scan, pose applied, spherical converted; invalid / direction-only
//!   points skipped. A scan's viewpoint is its pose translation, recorded only
//!   when the scan has a pose or spherical coordinates (else it is probably a
//!   merged cloud or mesh, and its local origin means nothing).
//! - **PCD**: ascii / binary / binary_compressed (LZF, field-major); packed
//!   `rgb`/`rgba`; `VIEWPOINT` recorded only when not the default identity.
//! - Without a `format` override, a file whose magic says another format than
//!   its extension is an error naming both.
//!
//! # Streaming
//! Every reader streams: [`stream`] hands the points of one file to a sink in
//! batches of at most [`BATCH_POINTS`], in file order, and never holds the file
//! in memory; [`read`] (and so [`read_all`]) is [`stream`] collecting the
//! batches. What each reader holds at a time (no `unsafe` mmap anywhere):
//! - Every reader: the batch being made, made in place at its full size
//!   (24 bytes a point, 28 with colour, 32 with lidar attributes: 24-32 MiB).
//! - **PLY**: the header (up to 64 MiB); binary: one block of at most a
//!   quarter `BATCH_POINTS` records (16 MiB at most) decoded in parallel;
//!   ASCII: a few 4 MiB newline-aligned blocks parsed in parallel.
//! - **XYZ/PTS/TXT/CSV**: read twice when the first data line has colour
//!   columns: a first pass checks that they are integers 0..=255 on every line
//!   (it stops at the first line where they are not), the second parses; each
//!   pass holds a few 4 MiB blocks.
//! - **LAS/LAZ**: one `fill_points` batch (at most `BATCH_POINTS` points, 64 MiB
//!   of records); laz-parallel decompresses the chunks of a batch in parallel.
//!   A file with RGB is read twice unless its first batch already shows 16-bit
//!   colour: the `>> 8` decision needs every colour value.
//! - **E57**: scan by scan, each through the crate's point iterator, one batch
//!   at a time (a batch never spans two scans).
//! - **PCD**: ascii a few 4 MiB blocks, binary one block of records (as
//!   PLY); the one exception is `binary_compressed`, a single LZF block for the whole data
//!   section in field-major order: it is read and decompressed whole, so that
//!   variant needs memory for its compressed and decompressed data block.
//!
//! A line of a text format (ASCII PLY, XYZ, ASCII PCD) longer than 64 MiB is an
//! error (it would have to be held whole). Measured peak RSS growth of a
//! streaming read whose sink drops the batches (`tests/io_stream.rs`, 1.2 M
//! and 3.6 M points, the same for both): binary PLY and PCD ~40 MB, XYZ ~50 MB,
//! LAS ~67 MB, E57 ~32 MB.

use std::path::{Path, PathBuf};

mod stream;
pub use stream::{BATCH_POINTS, Batch, FileSummary, stream};
pub(crate) use stream::{Emitter, Sink};

mod e57scan;
mod lidar;
mod pcd;
mod ply;
pub use ply::Scalar as PlyScalar;
mod text;
mod text_util;

/// Which reader to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputFormat {
    /// Stanford PLY (ascii, binary little- and big-endian).
    Ply,
    /// Text: XYZ, PTS (count line skipped), TXT; whitespace or comma separated.
    Xyz,
    /// ASPRS LAS 1.0-1.4 and LAZ.
    Las,
    /// ASTM E57 (every scan, pose applied).
    E57,
    /// PCL PCD 0.7 (ascii, binary, binary_compressed).
    Pcd,
}

/// A point cloud read from one or more files.
#[derive(Clone, Debug, Default)]
pub struct PointCloud {
    /// Point positions, f64 world coordinates.
    pub positions: Vec<[f64; 3]>,
    /// Per-point RGBA8 colour, when the source has colour (same length as `positions`).
    pub colors: Option<Vec<[u8; 4]>>,
    /// Per-point index into `viewpoints` (scanner position known per scan), same length as `positions`.
    pub viewpoint_index: Option<Vec<u32>>,
    /// Known scanner positions (f64 world coordinates).
    pub viewpoints: Vec<[f64; 3]>,
    /// Points skipped because a coordinate was NaN/Inf or the format flagged them invalid.
    pub skipped_invalid: u64,
    /// The files read, in order.
    pub sources: Vec<PathBuf>,
    /// Per-point lidar attributes, when every source has them (LAS/LAZ).
    pub lidar: Option<LidarAttributes>,
    /// Coordinate reference system records found in the sources, in file order.
    pub crs: Vec<CrsRecord>,
    /// Scanner poses recorded by the sources (E57 poses, PCD `VIEWPOINT`), in file order.
    pub scanners: Vec<ScannerPose>,
}

/// Where a scanner stood, as its input file records it: an E57 scan's pose, a
/// PCD header's `VIEWPOINT`. In the scan's WORLD coordinates (the frame the
/// reader delivers points in), so the scanner sits where it stood relative to
/// the points.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScannerPose {
    /// The file it came from (its name, in the metadata).
    pub source: PathBuf,
    /// The scanner's position (world coordinates).
    pub position: [f64; 3],
    /// The scanner's orientation, a unit quaternion `[w, x, y, z]` that turns
    /// the scanner's own axes into world axes.
    pub rotation: [f64; 4],
}

/// One coordinate reference system record of an input file, kept verbatim.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CrsRecord {
    /// The file it came from (its name, in the metadata).
    pub source: PathBuf,
    /// `ogc_wkt` (LAS `LASF_Projection` record 2112), `geotiff_34735`,
    /// `geotiff_34736`, `geotiff_34737` (LAS GeoTIFF key, double and ASCII
    /// parameter records) or `e57_coordinate_metadata`.
    pub kind: String,
    /// The record: text as is (trailing NULs removed) for WKT, the GeoTIFF ASCII
    /// parameters and E57; lowercase hex of the bytes for the binary GeoTIFF records.
    pub value: String,
}

/// Per-point lidar attributes (LAS/LAZ), each the same length as the positions.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LidarAttributes {
    /// Return intensity.
    pub intensity: Vec<u16>,
    /// ASPRS classification code.
    pub classification: Vec<u8>,
    /// Return number (1-based).
    pub return_number: Vec<u8>,
}

impl LidarAttributes {
    /// Append `other`'s values.
    pub fn extend(&mut self, other: &Self) {
        self.intensity.extend_from_slice(&other.intensity);
        self.classification.extend_from_slice(&other.classification);
        self.return_number.extend_from_slice(&other.return_number);
    }
    /// The values of point `i`, in the order of the `.osplat` attributes
    /// (intensity, classification, return number).
    pub fn get(&self, i: usize) -> (u16, u8, u8) {
        (
            self.intensity[i],
            self.classification[i],
            self.return_number[i],
        )
    }
}

/// An input file that could not be read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// I/O error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file's extension names no supported format and `--format` was not given.
    #[error(
        "{path}: unknown input format (extension {ext:?}); supported: .ply .xyz .pts .txt .las .laz .e57 .pcd, or pass --format"
    )]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// Its extension.
        ext: String,
    },
    /// The file is malformed; `what` says how and where (line, byte offset, element).
    #[error("{path}: {what}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
}

impl InputFormat {
    /// Guess from the extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self, InputError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        Self::from_name(&ext).ok_or_else(|| InputError::UnknownFormat {
            path: path.to_path_buf(),
            ext,
        })
    }

    /// The format of an extension or `--format` name (case-insensitive): `ply`,
    /// `xyz` (also `pts`, `txt`, `csv`), `las` (also `laz`), `e57`, `pcd`.
    fn from_name(name: &str) -> Option<Self> {
        Some(match name.to_ascii_lowercase().as_str() {
            "ply" => Self::Ply,
            "xyz" | "pts" | "txt" | "csv" => Self::Xyz,
            "las" | "laz" => Self::Las,
            "e57" => Self::E57,
            "pcd" => Self::Pcd,
            _ => return None,
        })
    }
}

/// Progress callback of a reader: `(bytes or points done, total)`; called now and then, cheaply.
pub type ReadProgress<'a> = &'a (dyn Fn(u64, u64) + Sync);

impl InputFormat {
    /// All formats, for help texts and CLI value lists.
    pub const ALL: [InputFormat; 5] = [Self::Ply, Self::Xyz, Self::Las, Self::E57, Self::Pcd];

    /// The short lower-case name used by `--format` (`ply`, `xyz`, `las`, `e57`, `pcd`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Ply => "ply",
            Self::Xyz => "xyz",
            Self::Las => "las",
            Self::E57 => "e57",
            Self::Pcd => "pcd",
        }
    }

    /// Recognize a format from the first bytes of a file by its magic / header
    /// keywords. Text point lists (XYZ) have no magic and give `None`.
    pub fn sniff(head: &[u8]) -> Option<Self> {
        if head.starts_with(b"ply\n") || head.starts_with(b"ply\r\n") {
            return Some(Self::Ply);
        }
        if head.starts_with(b"LASF") {
            return Some(Self::Las);
        }
        if head.starts_with(b"ASTM-E57") {
            return Some(Self::E57);
        }
        // PCD: optional '#' comment lines, then VERSION or FIELDS.
        for (_, line) in text_util::lines(head) {
            let line = line.trim_ascii();
            if line.is_empty() {
                continue;
            }
            if line.starts_with(b"#") {
                if line.windows(4).any(|w| w == b".PCD") {
                    return Some(Self::Pcd);
                }
                continue;
            }
            if line.starts_with(b"VERSION") || line.starts_with(b"FIELDS") {
                return Some(Self::Pcd);
            }
            break;
        }
        None
    }
}

impl std::fmt::Display for InputFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for InputFormat {
    type Err = String;
    /// Parse a `--format` value: `ply`, `xyz` (also `pts`, `txt`, `csv`),
    /// `las` (also `laz`), `e57`, `pcd`; case-insensitive.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s).ok_or_else(|| {
            format!("unknown input format {s:?}; expected one of ply, xyz, las, e57, pcd")
        })
    }
}

/// The size of `path` in bytes.
pub(crate) fn file_len(path: &Path) -> Result<u64, InputError> {
    Ok(std::fs::metadata(path)
        .map_err(|e| io_error(path, e))?
        .len())
}

/// One file's reading progress (`done` of `of`) as the progress over several files:
/// the file spans bytes `offset .. offset + size` of `total`.
pub(crate) fn file_progress(
    progress: ReadProgress<'_>,
    offset: u64,
    size: u64,
    total: u64,
) -> impl Fn(u64, u64) + Sync + '_ {
    move |done: u64, of: u64| {
        let frac = if of == 0 {
            1.0
        } else {
            (done as f64 / of as f64).min(1.0)
        };
        progress(offset + (frac * size as f64) as u64, total);
    }
}

pub(crate) fn malformed(path: &Path, what: impl Into<String>) -> InputError {
    InputError::Malformed {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

pub(crate) fn io_error(path: &Path, source: std::io::Error) -> InputError {
    InputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Points decoded by one reader or one parallel block of it.
#[derive(Default)]
pub(crate) struct Points {
    pub positions: Vec<[f64; 3]>,
    /// Empty when the source has no colour, else one per position.
    pub colors: Vec<[u8; 4]>,
    pub skipped: u64,
}

impl Points {
    pub(crate) fn with_capacity(n: usize, color: bool) -> Self {
        Points {
            positions: Vec::with_capacity(n),
            colors: if color {
                Vec::with_capacity(n)
            } else {
                Vec::new()
            },
            skipped: 0,
        }
    }

    /// Keep a point if all its coordinates are finite, else count it as skipped.
    #[inline]
    pub(crate) fn push(&mut self, p: [f64; 3], color: Option<[u8; 4]>) {
        if p.iter().all(|c| c.is_finite()) {
            self.positions.push(p);
            if let Some(c) = color {
                self.colors.push(c);
            }
        } else {
            self.skipped += 1;
        }
    }

    /// From full-length decoded positions (and colours, or an empty vector):
    /// drop the non-finite points, colours in lockstep, and count them.
    pub(crate) fn from_unfiltered(
        mut positions: Vec<[f64; 3]>,
        mut colors: Vec<[u8; 4]>,
    ) -> Points {
        let finite = |p: &[f64; 3]| p.iter().all(|c| c.is_finite());
        let bad = positions.iter().filter(|p| !finite(p)).count();
        if bad > 0 {
            let has_color = !colors.is_empty();
            let mut w = 0;
            for r in 0..positions.len() {
                if finite(&positions[r]) {
                    positions[w] = positions[r];
                    if has_color {
                        colors[w] = colors[r];
                    }
                    w += 1;
                }
            }
            positions.truncate(w);
            if has_color {
                colors.truncate(w);
            }
        }
        Points {
            positions,
            colors,
            skipped: bad as u64,
        }
    }
}

/// Read one file; `format` overrides the guess from the extension.
///
/// This is [`stream`] collecting the batches into one cloud (the cloud is in
/// memory, the file never is).
///
/// Without `format`, a file whose content is recognizably another format than
/// its extension says (for example a PLY renamed `.las`) is rejected with an
/// error naming both. With `format`, the chosen reader runs and reports what
/// it finds wrong.
pub fn read(
    path: &Path,
    format: Option<InputFormat>,
    progress: ReadProgress<'_>,
) -> Result<PointCloud, InputError> {
    stream::read_via_stream(path, format, progress)
}

/// The checks before any reader runs (format, regular file, sniffing), then the reader.
pub(crate) fn stream_events(
    path: &Path,
    format: Option<InputFormat>,
    progress: ReadProgress<'_>,
    sink: Sink<'_>,
) -> Result<FileSummary, InputError> {
    let fmt = match format {
        Some(f) => f,
        None => InputFormat::from_path(path)?,
    };
    // A pipe or device (`/dev/stdin`) cannot be re-read after the format sniffing
    // below, and the readers seek or read twice: refuse it rather than silently
    // lose its first bytes.
    let meta = std::fs::metadata(path).map_err(|e| io_error(path, e))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "not a regular file (a pipe, FIFO or device)"
        };
        return Err(malformed(
            path,
            format!(
                "it is {kind}; the readers need a regular, seekable file \
                 (save piped data to a file first)"
            ),
        ));
    }
    let head = read_head(path, 4096)?;
    if format.is_none()
        && let Some(actual) = InputFormat::sniff(&head)
        && actual != fmt
    {
        return Err(malformed(
            path,
            format!(
                "the extension says {fmt} but the content is {actual} (starts with {:?}); \
                 rename the file or pass --format {actual}",
                String::from_utf8_lossy(&head[..head.len().min(8)])
            ),
        ));
    }
    match fmt {
        InputFormat::Ply => ply::stream(path, progress, sink),
        InputFormat::Xyz => text::stream(path, progress, sink),
        InputFormat::Las => lidar::stream(path, progress, sink),
        InputFormat::E57 => e57scan::stream(path, progress, sink),
        InputFormat::Pcd => pcd::stream(path, progress, sink),
    }
}

pub(crate) fn read_head(path: &Path, n: usize) -> Result<Vec<u8>, InputError> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    let mut head = Vec::with_capacity(n);
    f.by_ref()
        .take(n as u64)
        .read_to_end(&mut head)
        .map_err(|e| io_error(path, e))?;
    Ok(head)
}

/// Read several files and merge them into one cloud, keeping each point's own viewpoint
/// (a file without a known scanner position contributes no viewpoint for its points: the
/// merged `viewpoint_index` uses `u32::MAX` for those). Colour is kept only if every file has it.
///
/// Progress is reported in bytes over all files together.
pub fn read_all(
    paths: &[PathBuf],
    format: Option<InputFormat>,
    progress: ReadProgress<'_>,
) -> Result<PointCloud, InputError> {
    let sizes: Vec<u64> = paths
        .iter()
        .map(|p| {
            std::fs::metadata(p)
                .map(|m| m.len().max(1))
                .map_err(|e| io_error(p, e))
        })
        .collect::<Result<_, _>>()?;
    let total: u64 = sizes.iter().sum();
    let mut merged = PointCloud::default();
    let mut all_color = true;
    let mut any_viewpoint = false;
    let mut clouds = Vec::with_capacity(paths.len());
    let mut offset = 0u64;
    for (path, &size) in paths.iter().zip(&sizes) {
        let per_file = file_progress(progress, offset, size, total);
        let cloud = read(path, format, &per_file)?;
        offset += size;
        progress(offset, total);
        all_color &= cloud.colors.is_some();
        any_viewpoint |= cloud.viewpoint_index.is_some();
        clouds.push(cloud);
    }
    if clouds.len() == 1 {
        let mut c = clouds.pop().unwrap_or_default();
        if !all_color {
            c.colors = None;
        }
        return Ok(c);
    }
    let all_lidar = clouds.iter().all(|c| c.lidar.is_some());
    let n: usize = clouds.iter().map(|c| c.positions.len()).sum();
    merged.positions.reserve_exact(n);
    let mut colors = all_color.then(|| Vec::with_capacity(n));
    let mut vindex = any_viewpoint.then(|| Vec::with_capacity(n));
    let mut lidar = all_lidar.then(LidarAttributes::default);
    for c in clouds {
        if let (Some(out), Some(l)) = (lidar.as_mut(), &c.lidar) {
            out.extend(l);
        }
        let base = u32::try_from(merged.viewpoints.len()).unwrap_or(u32::MAX);
        if let Some(vi) = vindex.as_mut() {
            match &c.viewpoint_index {
                Some(idx) => vi.extend(idx.iter().map(|&i| {
                    if i == u32::MAX {
                        u32::MAX
                    } else {
                        base.saturating_add(i)
                    }
                })),
                None => vi.extend(std::iter::repeat_n(u32::MAX, c.positions.len())),
            }
        }
        merged.viewpoints.extend_from_slice(&c.viewpoints);
        if let (Some(out), Some(cc)) = (colors.as_mut(), &c.colors) {
            out.extend_from_slice(cc);
        }
        merged.positions.extend_from_slice(&c.positions);
        merged.skipped_invalid += c.skipped_invalid;
        merged.sources.extend(c.sources);
        merged.crs.extend(c.crs);
        merged.scanners.extend(c.scanners);
    }
    merged.colors = colors;
    merged.viewpoint_index = vindex;
    merged.lidar = lidar;
    Ok(merged)
}
