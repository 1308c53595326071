//! Fixed-size point records on disk: the plan's spool and the tile files.

use super::TiledError;
use bytemuck::{Pod, Zeroable};
use octasplat_format::atomic::{AtomicFile, KeptTemp};
use std::io::{BufReader, Read, Write};
use std::path::Path;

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

/// Appends records to a new temporary file beside its target (an
/// [`AtomicFile`]: created `O_EXCL`, locked by this writer), renamed into place by
/// [`RecWriter::finish`].
pub struct RecWriter {
    out: AtomicFile,
    hash: xxhash_rust::xxh3::Xxh3,
    /// Records written.
    pub count: u64,
}

impl RecWriter {
    /// Start writing the records of `target` into a new temporary file beside it.
    pub fn create(target: &Path) -> Result<Self, TiledError> {
        Ok(Self {
            // The plan swept its work directory when it started (holding it exclusively).
            out: AtomicFile::in_swept_dir(target, 1 << 16)?,
            hash: xxhash_rust::xxh3::Xxh3::new(),
            count: 0,
        })
    }
    /// The temporary file's path.
    pub fn temp_path(&self) -> &Path {
        self.out.temp_path()
    }
    /// Append one record.
    pub fn push(&mut self, r: &PointRec) -> std::io::Result<()> {
        self.count += 1;
        self.hash.update(bytemuck::bytes_of(r));
        self.out.write_all(bytemuck::bytes_of(r))
    }
    fn expect(&self) -> Expect {
        Expect {
            count: self.count,
            xxh3: self.hash.digest(),
        }
    }
    /// Flush, close and keep the file under its temporary name (removed when the
    /// returned [`KeptTemp`] is dropped): a bucket read by the plan's next pass. Closed,
    /// it is no longer locked: only the plan, which holds its work directory
    /// exclusively, sweeps such files, so open files stay bounded by one group.
    pub fn close(self) -> Result<(KeptTemp, Expect), TiledError> {
        let e = self.expect();
        Ok((self.out.into_kept()?, e))
    }
    /// Flush, sync when `durable` (what a resumed bake reads must survive a crash)
    /// and rename into place; returns what a reader must find there.
    pub fn finish(self, durable: bool) -> Result<Expect, TiledError> {
        let e = self.expect();
        if durable {
            self.out.commit()?;
        } else {
            self.out.commit_unsynced()?;
        }
        Ok(e)
    }
}

/// What a point file must hold: its record count and the xxh3-64 of its bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Expect {
    /// Records.
    pub count: u64,
    /// xxh3-64 of the file's bytes.
    pub xxh3: u64,
}

/// Call `f` on every record of `path`, in chunks, with bounded memory. The file
/// must be a regular file (no link is followed); with `expect`, its length must hold
/// exactly that many records and its bytes that checksum (checked at the end: the
/// callers keep what `f` gathered only when this returns `Ok`).
pub fn for_each_chunk(
    path: &Path,
    expect: Option<Expect>,
    mut f: impl FnMut(&[PointRec]) -> Result<(), TiledError>,
) -> Result<(), TiledError> {
    let file = super::fs::open_regular(path)?;
    let io = |e| TiledError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let bad = |reason: String| TiledError::BadPoints {
        path: path.to_path_buf(),
        reason,
    };
    let len = file.metadata().map_err(io)?.len();
    let size = std::mem::size_of::<PointRec>() as u64;
    if !len.is_multiple_of(size) {
        return Err(bad(format!(
            "{len} bytes, not a whole number of {size}-byte point records"
        )));
    }
    if let Some(e) = expect
        && len / size != e.count
    {
        return Err(bad(format!(
            "{} points, the plan wrote {}",
            len / size,
            e.count
        )));
    }
    let mut hash = xxhash_rust::xxh3::Xxh3::new();
    let mut r = BufReader::with_capacity(1 << 20, file);
    let mut buf = vec![PointRec::default(); CHUNK];
    let mut total = 0u64;
    loop {
        let bytes = bytemuck::cast_slice_mut::<PointRec, u8>(&mut buf);
        let mut got = 0;
        while got < bytes.len() {
            let n = r.read(&mut bytes[got..]).map_err(io)?;
            if n == 0 {
                break;
            }
            got += n;
        }
        hash.update(&bytes[..got]);
        total += got as u64;
        if !(got as u64).is_multiple_of(size) || total > len {
            return Err(bad("the file changed while it was read".into()));
        }
        let n = got / size as usize;
        if n > 0 {
            f(&buf[..n])?;
        }
        if n < CHUNK {
            break;
        }
    }
    if total != len {
        return Err(bad("the file changed while it was read".into()));
    }
    if let Some(e) = expect
        && hash.digest() != e.xxh3
    {
        return Err(bad("its checksum does not match the plan's".into()));
    }
    Ok(())
}

/// Read every record of `path` (a tile file: bounded by the tile capacity, which
/// `expect` and the file's length are checked against before anything is allocated).
pub fn read_all(path: &Path, expect: Option<Expect>) -> Result<Vec<PointRec>, TiledError> {
    let mut out = Vec::new();
    for_each_chunk(path, expect, |c| {
        out.extend_from_slice(c);
        Ok(())
    })?;
    Ok(out)
}
