//! The work directory's file system rules: a lock that says who uses it, temporary
//! files that cannot be planted or stolen, and reads that follow no link.
//!
//! - **The lock** (`DIR/lock`, an `flock`): `plan` and `bake` hold it exclusively,
//!   `tile` and `merge` shared, so tiles run side by side while no plan can replace
//!   their inputs. A second holder is refused at once with a message naming the
//!   directory. On NFS, Linux implements `flock` with the server's byte-range locks,
//!   so it holds across nodes (Lustre needs its `flock` mount option).
//! - **Temporaries** are [`octasplat_format::atomic::AtomicFile`]s, as every output
//!   of the project: created `O_CREAT | O_EXCL` (which follows no link) under a random
//!   name, held under an exclusive `flock` by their writer until renamed into place,
//!   and swept ([`octasplat_format::atomic::sweep_stale`]) only when that lock can be
//!   taken: their writer is gone, whatever node it ran on (a pid would mean nothing
//!   across nodes).
//! - **Reads** open with `O_NOFOLLOW` and refuse anything but a regular file, so a
//!   link, FIFO or device planted in the directory is an error naming it.

use super::TiledError;
use std::fs::{File, OpenOptions};
use std::io;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Longest file name component most file systems accept (`NAME_MAX`).
pub const NAME_MAX: usize = 255;

/// An I/O error on `path`, as a [`TiledError`].
pub(crate) fn io_at(path: &Path) -> impl Fn(io::Error) -> TiledError + '_ {
    move |source| TiledError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Open `path` for reading without following a link at its last component, and
/// refuse anything but a regular file.
pub fn open_regular(path: &Path) -> Result<File, TiledError> {
    regular(path, OpenOptions::new().read(true).open_nofollow(path))
}

/// Opening without following a link at the last component.
trait OpenNoFollow {
    fn open_nofollow(&mut self, path: &Path) -> std::io::Result<File>;
}

impl OpenNoFollow for OpenOptions {
    fn open_nofollow(&mut self, path: &Path) -> std::io::Result<File> {
        self.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(path)
    }
}

/// The file `opened` at `path`, if it is a regular file; a link (`ELOOP` from
/// `O_NOFOLLOW`) or anything else is [`TiledError::NotRegular`].
fn regular(path: &Path, opened: std::io::Result<File>) -> Result<File, TiledError> {
    let f = opened.map_err(|e| {
        if e.raw_os_error() == Some(libc::ELOOP) {
            TiledError::NotRegular {
                path: path.to_path_buf(),
                what: "a symbolic link".into(),
            }
        } else {
            io_at(path)(e)
        }
    })?;
    let meta = f.metadata().map_err(io_at(path))?;
    if !meta.is_file() {
        return Err(TiledError::NotRegular {
            path: path.to_path_buf(),
            what: kind_of(&meta).into(),
        });
    }
    Ok(f)
}

fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Create the directory `dir` if it is missing; refuse it when it is a symbolic link
/// or not a directory (nothing in a work directory is reached through a link).
pub fn ensure_dir(dir: &Path) -> Result<(), TiledError> {
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.file_type().is_symlink() => Err(TiledError::NotRegular {
            path: dir.to_path_buf(),
            what: "a symbolic link (a work directory and everything in it are used only \
                   as themselves; name the directory the link points to)"
                .into(),
        }),
        Ok(m) if m.is_dir() => Ok(()),
        Ok(m) => Err(TiledError::NotRegular {
            path: dir.to_path_buf(),
            what: format!("{}, not a directory", kind_of(&m)),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => match std::fs::create_dir(dir) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => ensure_dir(dir),
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
                    std::fs::create_dir_all(parent).map_err(io_at(parent))?;
                    ensure_dir(dir)
                } else {
                    Err(io_at(dir)(e))
                }
            }
            Err(e) => Err(io_at(dir)(e)),
        },
        Err(e) => Err(io_at(dir)(e)),
    }
}

/// A file name for `name` that fits `NAME_MAX` with `extra` bytes added around it:
/// `name` itself when it fits, else its first bytes and a hash of the whole.
pub fn short_name(name: &str, extra: usize) -> String {
    if name.len() + extra <= NAME_MAX {
        return name.to_string();
    }
    let hash = format!("~{:016x}", xxhash_rust::xxh3::xxh3_64(name.as_bytes()));
    let mut keep = NAME_MAX.saturating_sub(extra + hash.len());
    while keep > 0 && !name.is_char_boundary(keep) {
        keep -= 1;
    }
    format!("{}{hash}", &name[..keep])
}

/// How a command uses a work directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LockMode {
    /// `tile`, `merge`: several at once.
    Shared,
    /// `plan`, `bake`: alone.
    Exclusive,
}

/// The work directories this process holds locked (canonical path, mode, holders):
/// a `bake` holds its directory exclusively, and the plan, tiles and merge it runs
/// inside must not lock it again (a second `flock` from this process would conflict).
static HELD: Mutex<Vec<Held>> = Mutex::new(Vec::new());

/// A lock this process holds: (canonical directory, mode, holders, the lock file).
type Held = (PathBuf, LockMode, usize, std::sync::Arc<File>);

/// A held lock on a work directory; released when dropped.
#[derive(Debug)]
pub struct WorkLock {
    key: PathBuf,
}

impl Drop for WorkLock {
    fn drop(&mut self) {
        let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(i) = held.iter().position(|h| h.0 == self.key) {
            held[i].2 -= 1;
            if held[i].2 == 0 {
                held.swap_remove(i);
            }
        }
    }
}

/// Lock the work directory `dir` (which must exist) in `mode`, or fail at once
/// naming who holds it. Within this process a lock already held (at least as
/// strong) is shared.
pub fn lock(dir: &Path, mode: LockMode) -> Result<WorkLock, TiledError> {
    let key = std::fs::canonicalize(dir).map_err(io_at(dir))?;
    let mut held = HELD.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(h) = held.iter_mut().find(|h| h.0 == key) {
        if h.1 == LockMode::Exclusive || mode == LockMode::Shared {
            h.2 += 1;
            return Ok(WorkLock { key });
        }
        // Shared held here, exclusive wanted: upgrade on the same open file.
        h.3.try_lock().map_err(|_| busy(dir, mode))?;
        h.1 = LockMode::Exclusive;
        h.2 += 1;
        return Ok(WorkLock { key });
    }
    let path = dir.join("lock");
    let open = |write: bool| {
        OpenOptions::new()
            .read(true)
            .write(write)
            .create(write)
            .truncate(false)
            .mode(0o644)
            .open_nofollow(&path)
    };
    // A work directory on a read-only file system (a merge from an archived plan) is
    // locked through a read-only open of the lock file it has.
    let opened = open(true).or_else(|e| match e.raw_os_error() {
        Some(libc::EROFS | libc::EACCES) if mode == LockMode::Shared => open(false),
        _ => Err(e),
    });
    let file = regular(&path, opened)?;
    let got = match mode {
        LockMode::Shared => file.try_lock_shared(),
        LockMode::Exclusive => file.try_lock(),
    };
    match got {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => return Err(busy(dir, mode)),
        Err(std::fs::TryLockError::Error(e)) => return Err(io_at(&path)(e)),
    }
    held.push((key.clone(), mode, 1, std::sync::Arc::new(file)));
    Ok(WorkLock { key })
}

fn busy(dir: &Path, mode: LockMode) -> TiledError {
    TiledError::Busy {
        work: dir.to_path_buf(),
        why: match mode {
            LockMode::Exclusive => {
                "another octabake (a plan, bake, tile or merge) is using it; wait for it to \
                 end, or choose another --work"
            }
            LockMode::Shared => {
                "an octabake plan or bake is writing it; wait for the plan to end before \
                 running its tiles or merge"
            }
        }
        .into(),
    }
}

/// The canonical absolute path of `path` when it exists, else of its parent joined
/// with its name (an output not written yet).
pub fn resolved(path: &Path) -> Option<PathBuf> {
    if let Ok(p) = std::fs::canonicalize(path) {
        return Some(p);
    }
    let name = path.file_name()?;
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    Some(std::fs::canonicalize(parent).ok()?.join(name))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let a = lock(d, LockMode::Shared).unwrap();
        // In this process: shared again, then upgraded.
        let b = lock(d, LockMode::Shared).unwrap();
        drop(b);
        // Another open file description (as another process has).
        let other = OpenOptions::new().read(true).open(d.join("lock")).unwrap();
        assert!(other.try_lock_shared().is_ok());
        assert!(
            other.try_lock().is_err(),
            "an exclusive lock waits for the shared one"
        );
        other.unlock().unwrap();
        let c = lock(d, LockMode::Exclusive).unwrap();
        assert!(other.try_lock_shared().is_err());
        drop(c);
        drop(a);
        assert!(other.try_lock().is_ok(), "released");
    }

    #[test]
    fn long_names_are_shortened_to_fit() {
        let long = "x".repeat(300);
        let s = short_name(&long, 30);
        assert!(s.len() + 30 <= NAME_MAX);
        assert_ne!(short_name(&"y".repeat(300), 30), s);
        assert_eq!(short_name("scan.osplat", 30), "scan.osplat");
    }
}
