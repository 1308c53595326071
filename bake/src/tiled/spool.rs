//! Fixed-size point records on disk: the plan's spool and the tile files.

use bytemuck::{Pod, Zeroable};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// No viewpoint (the point's file gave no scanner position).
pub const NO_VIEWPOINT: u32 = u32::MAX;

/// One input point as the plan spools it (48 bytes, little-endian on disk).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PointRec {
    /// World position.
    pub pos: [f64; 3],
    /// Global point id: the point's ordinal among the finite input points, in input order.
    pub id: u64,
    /// Colour (zero when the inputs have none).
    pub rgba: [u8; 4],
    /// Lidar intensity (zero when none).
    pub intensity: u16,
    /// Lidar classification.
    pub class: u8,
    /// Lidar return number.
    pub ret: u8,
    /// Index into the manifest's viewpoints, or [`NO_VIEWPOINT`].
    pub vp: u32,
    /// Zero.
    pub pad: u32,
}
const _: () = assert!(std::mem::size_of::<PointRec>() == 48);

/// Records per buffered read or write.
const CHUNK: usize = 1 << 16;

/// Appends records to a file.
pub struct RecWriter {
    out: BufWriter<File>,
    /// Records written.
    pub count: u64,
}

impl RecWriter {
    /// Create (truncate) `path`.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(Self {
            out: BufWriter::with_capacity(1 << 16, File::create(path)?),
            count: 0,
        })
    }
    /// Append one record.
    pub fn push(&mut self, r: &PointRec) -> std::io::Result<()> {
        self.count += 1;
        self.out.write_all(bytemuck::bytes_of(r))
    }
    /// Flush, and sync when `durable` (what a resumed bake reads must survive a crash).
    pub fn finish(self, durable: bool) -> std::io::Result<()> {
        let f = self.out.into_inner().map_err(|e| e.into_error())?;
        if durable { f.sync_all() } else { Ok(()) }
    }
}

/// Call `f` on every record of `path`, in chunks, with bounded memory.
pub fn for_each_chunk(
    path: &Path,
    mut f: impl FnMut(&[PointRec]) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut r = BufReader::with_capacity(1 << 20, File::open(path)?);
    let mut buf = vec![PointRec::default(); CHUNK];
    loop {
        let bytes = bytemuck::cast_slice_mut::<PointRec, u8>(&mut buf);
        let mut got = 0;
        while got < bytes.len() {
            let n = r.read(&mut bytes[got..])?;
            if n == 0 {
                break;
            }
            got += n;
        }
        if got % std::mem::size_of::<PointRec>() != 0 {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("{}: truncated point record", path.display()),
            ));
        }
        let n = got / std::mem::size_of::<PointRec>();
        if n > 0 {
            f(&buf[..n])?;
        }
        if n < CHUNK {
            return Ok(());
        }
    }
}

/// Read every record of `path` (a tile file: bounded by the tile capacity).
pub fn read_all(path: &Path) -> std::io::Result<Vec<PointRec>> {
    let mut out = Vec::new();
    for_each_chunk(path, |c| {
        out.extend_from_slice(c);
        Ok(())
    })?;
    Ok(out)
}

/// A temporary name next to `path`, unique to this process and call.
pub fn temp_name(path: &Path) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static SEQ: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(
        ".{name}.{}.{}.tmp",
        std::process::id(),
        SEQ.fetch_add(1, Ordering::Relaxed)
    ))
}
