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

/// The name and pid of a [`temp_name`] (`.NAME.PID.SEQ.tmp`; NAME may hold dots,
/// PID and SEQ do not), if `file` is one.
fn parse_temp(file: &str) -> Option<(&str, u32)> {
    let body = file.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts = body.rsplitn(3, '.');
    let (seq, pid, name) = (parts.next()?, parts.next()?, parts.next()?);
    seq.parse::<u64>().ok()?;
    Some((name, pid.parse().ok()?))
}

/// Whether a temporary file written by `pid` is stale: its process no longer runs
/// on this machine (a SIGKILLed or crashed writer). This process's own are not.
fn stale(pid: u32) -> bool {
    pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()
}

/// Remove the temporary files of `path` ([`temp_name`]) left by processes that no
/// longer run; a live writer's (a second copy running now) is left alone.
pub fn remove_stale_temps(path: &Path) {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else {
        return;
    };
    let name = name.to_string_lossy();
    remove_stale_where(dir, |f| {
        parse_temp(f).and_then(|(n, pid)| (n == name).then_some(pid))
    });
}

/// Remove every temporary file in `dir` (any name's, [`temp_name`]) left by
/// processes that no longer run, and return how many. A plan killed by SIGKILL or a
/// power loss leaves its spool (48 B per point), its buckets and its tile files
/// under such names; the plan that runs again removes them first.
pub fn remove_stale_temps_in(dir: &Path) -> usize {
    remove_stale_where(dir, |f| parse_temp(f).map(|(_, pid)| pid))
}

fn remove_stale_where(dir: &Path, pid_of: impl Fn(&str) -> Option<u32>) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let f = e.file_name().to_string_lossy().into_owned();
        if pid_of(&f).is_some_and(stale) && std::fs::remove_file(e.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_temporary_files_are_removed_and_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        // pid 1 always runs; 4194304 is above Linux's largest pid (2^22), so never.
        let dead = 4_194_304u32;
        let own = std::process::id();
        let files = [
            format!(".spool.pts.{dead}.0.tmp"),
            format!(".bucket-000000-000003.pts.{dead}.17.tmp"),
            format!(".000007.pts.{dead}.3.tmp"),
            ".spool.pts.1.0.tmp".to_string(),
            format!(".spool.pts.{own}.1.tmp"),
            "000007.pts".to_string(),
            format!(".notes.{dead}.tmp"),
            format!("spool.pts.{dead}.0.tmp"),
        ];
        for f in &files {
            std::fs::write(d.join(f), b"x").unwrap();
        }
        // One name's only.
        remove_stale_temps(&d.join("000007.pts"));
        assert!(!d.join(&files[2]).exists());
        assert!(d.join(&files[0]).exists());
        // Every name's.
        assert_eq!(remove_stale_temps_in(d), 2);
        let mut left: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        let mut want: Vec<String> = files[3..].to_vec();
        want.sort();
        assert_eq!(left, want);
    }

    #[test]
    fn a_temp_name_carries_this_process_pid() {
        let p = Path::new("/w/tiles/000001.pts");
        let t = temp_name(p);
        let f = t.file_name().unwrap().to_string_lossy().into_owned();
        assert_eq!(parse_temp(&f), Some(("000001.pts", std::process::id())));
        assert_eq!(parse_temp("000001.pts"), None);
    }
}
