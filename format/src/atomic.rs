//! Atomic file output: a temporary file beside the target, fsync, rename.
//!
//! An interrupted write never leaves a file at the target path: until
//! [`AtomicFile::commit`] the bytes live in a hidden temporary file in the
//! same directory, removed when the [`AtomicFile`] is dropped.
//!
//! A process killed by a signal runs no destructors: the binaries install a
//! handler that calls [`remove_temp_files`], which deletes every temporary file
//! still registered here (registered on [`AtomicFile::create`], unregistered on
//! commit or drop). [`refuse_overwrite`] is the one check, shared by the
//! binaries, that an output is neither one of the inputs nor a non-regular file.

use crate::FormatError;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files of the live [`AtomicFile`]s of this process.
static LIVE_TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live_temps() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE_TEMPS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Delete every temporary file of a still-uncommitted [`AtomicFile`] of this process
/// and return how many were removed. For signal handlers (run on an ordinary thread,
/// as `signal-hook`'s iterator does), just before the process exits.
pub fn remove_temp_files() -> usize {
    live_temps()
        .drain(..)
        .filter(|p| std::fs::remove_file(p).is_ok())
        .count()
}

/// Unregisters a temporary file when its [`AtomicFile`] is committed or dropped.
struct Registered(PathBuf);

impl Drop for Registered {
    fn drop(&mut self) {
        let mut live = live_temps();
        if let Some(i) = live.iter().position(|p| *p == self.0) {
            live.swap_remove(i);
        }
    }
}

/// Refuse to write `output` when it exists and is one of `inputs` (the same device
/// and inode, so every spelling counts: `./x`, symlinks, hard links), or when it
/// exists and is not a regular file (a character device such as `/dev/null`, a
/// FIFO, a directory): an atomic write renames over the path, which would replace
/// the device node or the input instead of writing into it.
///
/// Inputs that do not exist are ignored (their readers report them).
pub fn refuse_overwrite(output: &Path, inputs: &[&Path]) -> Result<(), FormatError> {
    let refused = |why: String| FormatError::RefusedOutput {
        path: output.to_path_buf(),
        why,
    };
    let out = match std::fs::metadata(output) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => {
            return Err(FormatError::Io {
                path: output.to_path_buf(),
                source: e,
            });
        }
    };
    if !out.is_file() {
        let kind = if out.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(refused(format!(
            "it is {kind}; outputs are written to a temporary file and renamed into \
             place, which would replace it; name a regular file"
        )));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        for input in inputs {
            if let Ok(m) = std::fs::metadata(input)
                && m.dev() == out.dev()
                && m.ino() == out.ino()
            {
                return Err(refused(format!(
                    "it is the input {} (same file); choose another output path",
                    input.display()
                )));
            }
        }
    }
    #[cfg(not(unix))]
    for input in inputs {
        if let (Ok(a), Ok(b)) = (std::fs::canonicalize(input), std::fs::canonicalize(output))
            && a == b
        {
            return Err(refused(format!(
                "it is the input {} (same file); choose another output path",
                input.display()
            )));
        }
    }
    Ok(())
}

/// The prefix of the temporaries of an output named `name`: `.NAME.`, with a long
/// name cut to its first bytes and a hash of the whole so that `.NAME.` + 6 random
/// characters + `.tmp` fits `NAME_MAX` (255 bytes).
fn temp_prefix(name: &std::ffi::OsStr) -> std::ffi::OsString {
    let mut prefix = std::ffi::OsString::from(".");
    let bytes = name.as_encoded_bytes();
    if bytes.len() + 12 <= 255 {
        prefix.push(name);
    } else {
        let hash = xxhash_rust::xxh3::xxh3_64(bytes);
        let keep = String::from_utf8_lossy(&bytes[..255 - 12 - 17]).into_owned();
        prefix.push(format!("{}~{hash:016x}", keep.trim_end_matches('\u{FFFD}')));
    }
    prefix.push(".");
    prefix
}

/// Whether `file` is named like a temporary of [`AtomicFile`] (`.NAME.` + 6 random
/// letters or digits + `.tmp`), of the output `name` when given.
fn is_temp_of(file: &[u8], name: Option<&std::ffi::OsStr>) -> bool {
    let Some(body) = file.strip_suffix(b".tmp") else {
        return false;
    };
    if body.len() < 8 || !body[body.len() - 6..].iter().all(u8::is_ascii_alphanumeric) {
        return false;
    }
    let prefix = &body[..body.len() - 6];
    match name {
        Some(n) => prefix == temp_prefix(n).as_encoded_bytes(),
        None => prefix.len() >= 3 && prefix[0] == b'.' && prefix[prefix.len() - 1] == b'.',
    }
}

/// Remove the temporaries in `dir` that [`AtomicFile`]s of the output `name` (of any
/// output when `None`) left and no writer holds: each writer holds an `flock` on its
/// temporary until it is renamed or removed, so one that can be locked is a dead
/// writer's (killed by SIGKILL, or a power loss), on this machine or any other that
/// shares the file system. Links and other non-regular files are never opened.
/// Returns how many were removed.
pub fn sweep_stale(dir: &Path, name: Option<&std::ffi::OsStr>) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let file = e.file_name();
        if !is_temp_of(file.as_encoded_bytes(), name) || !e.file_type().is_ok_and(|t| t.is_file()) {
            continue;
        }
        let path = e.path();
        if let Ok(f) = std::fs::File::open(&path)
            && f.try_lock().is_ok()
            && std::fs::remove_file(&path).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// A file being written atomically. Implements [`Write`] and [`Seek`] (buffered).
pub struct AtomicFile {
    path: PathBuf,
    file: BufWriter<tempfile::NamedTempFile>,
    _registered: Registered,
}

impl AtomicFile {
    /// Start writing `path` (created on [`commit`](Self::commit), replacing any existing
    /// regular file). An existing non-regular `path` (a device, a directory) is refused
    /// (see [`refuse_overwrite`]).
    pub fn create(path: &Path) -> Result<Self, FormatError> {
        Self::open(path, 1 << 20, true)
    }

    /// [`AtomicFile::create`] with a write buffer of `capacity` bytes and without the
    /// sweep of stale temporaries: for the many files of a directory whose owner holds
    /// it exclusively and swept it once ([`sweep_stale`]), as a plan does its tile
    /// files (a sweep per file would read the directory once per file).
    pub fn in_swept_dir(path: &Path, capacity: usize) -> Result<Self, FormatError> {
        Self::open(path, capacity, false)
    }

    fn open(path: &Path, capacity: usize, sweep: bool) -> Result<Self, FormatError> {
        refuse_overwrite(path, &[])?;
        let io_err = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let name = path.file_name().ok_or_else(|| {
            io_err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "path has no file name",
            ))
        })?;
        let prefix = temp_prefix(name);
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // Like any ordinary output file (the umask still applies), not 0600.
            builder.permissions(std::fs::Permissions::from_mode(0o644));
        }
        // The temporaries of writers of this output that were killed (SIGKILL, power
        // loss) before they could remove them: unlocked, so provably dead.
        if sweep {
            sweep_stale(dir, Some(name));
        }
        // Registered before it exists on disk, so a signal cannot slip in between.
        let mut live = live_temps();
        let tmp = builder.tempfile_in(dir).map_err(io_err)?;
        // Held until the file is renamed or removed: a later writer's sweep (on any
        // node of a shared file system) leaves it alone.
        if let Err(e) = tmp.as_file().try_lock() {
            return Err(io_err(io::Error::other(e.to_string())));
        }
        let registered = Registered(tmp.path().to_path_buf());
        live.push(registered.0.clone());
        drop(live);
        Ok(Self {
            path: path.to_path_buf(),
            file: BufWriter::with_capacity(capacity, tmp),
            _registered: registered,
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The temporary file's path.
    pub fn temp_path(&self) -> &Path {
        self.file.get_ref().path()
    }

    /// Flush the buffer and give the open temporary file, for positional reads and
    /// writes over what was written (`FileExt::read_exact_at`, `write_all_at`).
    pub fn flushed_file(&mut self) -> io::Result<&std::fs::File> {
        self.file.flush()?;
        Ok(self.file.get_ref().as_file())
    }

    /// Flush and close the temporary file but keep it, under its temporary name and
    /// registered for removal on a signal, until the returned [`KeptTemp`] is dropped:
    /// an intermediate file that a later step of the same process reads. Closed, it is
    /// no longer locked (its owner must hold a lock over its directory instead).
    pub fn into_kept(self) -> Result<KeptTemp, FormatError> {
        let path = self.path;
        let tmp = self.file.into_inner().map_err(|e| FormatError::Io {
            path: path.clone(),
            source: e.into_error(),
        })?;
        Ok(KeptTemp {
            path: tmp.into_temp_path(),
            _registered: self._registered,
        })
    }

    /// [`AtomicFile::commit`] without the fsyncs: for a file that only this process
    /// reads again, which a crash makes it write anew.
    pub fn commit_unsynced(self) -> Result<u64, FormatError> {
        self.commit_as(false)
    }

    /// An I/O error on this file, as a [`FormatError`].
    pub fn error(&self, source: io::Error) -> FormatError {
        FormatError::Io {
            path: self.path.clone(),
            source,
        }
    }

    /// Flush, fsync and rename into place; then fsync the directory (best effort).
    /// Returns the file length in bytes.
    pub fn commit(self) -> Result<u64, FormatError> {
        self.commit_as(true)
    }

    fn commit_as(self, durable: bool) -> Result<u64, FormatError> {
        let path = self.path;
        let io_err = |source| FormatError::Io {
            path: path.clone(),
            source,
        };
        let tmp = self.file.into_inner().map_err(|e| io_err(e.into_error()))?;
        if durable {
            tmp.as_file().sync_all().map_err(io_err)?;
        }
        let len = tmp.as_file().metadata().map_err(io_err)?.len();
        // Renamed while still open, so still locked: no sweep can take it meanwhile.
        tmp.persist(&path).map_err(|e| io_err(e.error))?;
        #[cfg(unix)]
        if let Some(dir) = path.parent().filter(|_| durable) {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            // Durability of the rename itself; not all file systems support it.
            if let Ok(d) = std::fs::File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(len)
    }
}

/// A temporary file kept by [`AtomicFile::into_kept`]; removed when dropped.
pub struct KeptTemp {
    path: tempfile::TempPath,
    _registered: Registered,
}

impl KeptTemp {
    /// Its path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.file.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.file.write_all(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file.flush()
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.file.seek(pos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A writer killed before it could remove its temporary leaves it unlocked: the
    /// next write of the same output removes it; a live writer's (locked) is kept, and
    /// so is anything not named like ours.
    #[test]
    fn a_killed_writers_temporary_is_swept_by_the_next_write() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("scan.osplat");
        let dead = dir.path().join(".scan.osplat.Ab3dE9.tmp");
        let live = dir.path().join(".scan.osplat.Zz9yX8.tmp");
        let other = [
            ".scan.osplat.tmp",
            ".other.osplat.Ab3dE9.tmp",
            ".scan.osplat.long-name.tmp",
        ];
        for p in [&dead, &live] {
            std::fs::write(p, b"partial").unwrap();
        }
        for o in other {
            std::fs::write(dir.path().join(o), b"x").unwrap();
        }
        let holder = std::fs::File::open(&live).unwrap();
        holder.try_lock().unwrap();
        let mut f = AtomicFile::create(&out).unwrap();
        f.write_all(b"new").unwrap();
        f.commit().unwrap();
        assert!(!dead.exists(), "the dead writer's temporary is left");
        assert!(live.exists(), "a live writer's temporary was removed");
        for o in other {
            assert!(dir.path().join(o).exists(), "{o}");
        }
        assert_eq!(std::fs::read(&out).unwrap(), b"new");
    }
}
