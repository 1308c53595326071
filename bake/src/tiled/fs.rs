//! The work directory's file system rules: a lock that says who uses it, temporary
//! files that cannot be planted or stolen, and reads that follow no link.
//!
//! - **The lock** (`DIR/lock`, an `flock`): `plan` and `bake` hold it exclusively,
//!   `tile` and `merge` shared, so tiles run side by side while no plan can replace
//!   their inputs. A second holder is refused at once with a message naming the
//!   directory. On NFS, Linux implements `flock` with the server's byte-range locks,
//!   so it holds across nodes (Lustre needs its `flock` mount option).
//! - **Temporaries** are created with `O_CREAT | O_EXCL | O_NOFOLLOW` under a random
//!   name (`.NAME.obk-RANDOM.tmp`), and their writer holds an exclusive `flock` on
//!   each until it has renamed it into place. A temporary is stale when its lock can
//!   be taken: its writer is gone, whatever node it ran on (a pid would mean nothing
//!   across nodes). Only names of that pattern are ever swept.
//! - **Reads** open with `O_NOFOLLOW` and refuse anything but a regular file, so a
//!   link, FIFO or device planted in the directory is an error naming it.

use super::TiledError;
use std::fs::{File, OpenOptions};
use std::io;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The marker in every temporary name of a work directory (`.NAME.obk-RANDOM.tmp`).
const TEMP_MARK: &str = ".obk-";

/// Longest file name component most file systems accept (`NAME_MAX`).
pub const NAME_MAX: usize = 255;

fn io_at(path: &Path) -> impl Fn(io::Error) -> TiledError + '_ {
    move |source| TiledError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Open `path` for reading without following a link at its last component, and
/// refuse anything but a regular file.
pub fn open_regular(path: &Path) -> Result<File, TiledError> {
    let f = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| {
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

/// A temporary file being written, with its writer's lock held, until it is
/// renamed into place by [`TempFile::persist`] (or removed when dropped).
#[derive(Debug)]
pub struct TempFile {
    path: PathBuf,
    file: Option<File>,
}

impl TempFile {
    /// Create a new temporary file beside `target` (`.NAME.obk-RANDOM.tmp`), with
    /// `O_EXCL | O_NOFOLLOW`, locked exclusively while this lives; registered for
    /// removal if a signal stops the process. Readable and writable.
    pub fn create(target: &Path) -> Result<Self, TiledError> {
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let prefix = format!(
            ".{}{TEMP_MARK}",
            short_name(&name, 2 + TEMP_MARK.len() + 16)
        );
        let (file, path) = tempfile::Builder::new()
            .prefix(&prefix)
            .suffix(".tmp")
            .rand_bytes(12)
            .make_in(dir, |p| {
                OpenOptions::new()
                    .read(true)
                    .write(true)
                    .create_new(true)
                    .mode(0o644)
                    .custom_flags(libc::O_NOFOLLOW)
                    .open(p)
            })
            .map_err(io_at(target))?
            .keep()
            .map_err(|e| io_at(target)(e.error))?;
        super::remove_on_signal(&path, false);
        // A fresh file nobody else has opened: the lock is ours at once.
        if let Err(e) = file.try_lock() {
            let _ = std::fs::remove_file(&path);
            super::keep_on_signal(&path);
            return Err(io_at(&path)(io::Error::other(e.to_string())));
        }
        Ok(Self {
            path,
            file: Some(file),
        })
    }

    /// The temporary path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The open file.
    pub fn file(&self) -> &File {
        self.file.as_ref().expect("open until persisted")
    }

    /// Take the open file out, for a buffered writer; give it back with
    /// [`TempFile::persist_file`].
    pub fn take(&mut self) -> File {
        self.file.take().expect("open until persisted")
    }

    /// Give back the file taken by [`TempFile::take`] (the lock stays held).
    pub fn restore(&mut self, file: File) {
        self.file = Some(file);
    }

    /// Sync (when `durable`) and rename over `target` while still holding the lock, so
    /// no sweep can take it in between.
    pub fn persist(mut self, target: &Path, durable: bool) -> Result<(), TiledError> {
        let file = self.take();
        self.persist_file(file, target, durable)
    }

    /// [`TempFile::persist`] with the file taken out by [`TempFile::take`].
    pub fn persist_file(
        mut self,
        file: File,
        target: &Path,
        durable: bool,
    ) -> Result<(), TiledError> {
        if durable {
            file.sync_all().map_err(io_at(&self.path))?;
        }
        std::fs::rename(&self.path, target).map_err(io_at(target))?;
        super::keep_on_signal(&self.path);
        // Renamed: nothing left to remove on drop.
        self.path = PathBuf::new();
        drop(file);
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.path.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.path);
            super::keep_on_signal(&self.path);
        }
    }
}

/// The target name of a temporary file name (`.NAME.obk-RANDOM.tmp` → `NAME`).
fn temp_target(file: &str) -> Option<&str> {
    let body = file.strip_prefix('.')?.strip_suffix(".tmp")?;
    let at = body.rfind(TEMP_MARK)?;
    let rand = &body[at + TEMP_MARK.len()..];
    (!rand.is_empty() && rand.bytes().all(|b| b.is_ascii_alphanumeric())).then_some(&body[..at])
}

/// Remove the temporary files in `dir` whose writers are gone (their lock can be
/// taken), of the target `name` only when given; return how many. A live writer's
/// temporary, on this node or another, is left alone; a link planted under such a
/// name is removed (the link, never its target).
pub fn sweep_temps(dir: &Path, name: Option<&str>) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for e in entries.flatten() {
        let f = e.file_name().to_string_lossy().into_owned();
        let Some(target) = temp_target(&f) else {
            continue;
        };
        if name.is_some_and(|n| short_name(n, 2 + TEMP_MARK.len() + 16) != target) {
            continue;
        }
        let path = e.path();
        match e.file_type() {
            Ok(t) if t.is_file() => {
                let Ok(file) = OpenOptions::new()
                    .read(true)
                    .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
                    .open(&path)
                else {
                    continue;
                };
                // Ours to remove only if no writer holds it.
                if file.try_lock().is_ok() && std::fs::remove_file(&path).is_ok() {
                    removed += 1;
                }
            }
            Ok(t) if t.is_symlink() && std::fs::remove_file(&path).is_ok() => removed += 1,
            _ => {}
        }
    }
    removed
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
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(&path)
    };
    // A work directory on a read-only file system (a merge from an archived plan) is
    // locked through a read-only open of the lock file it has.
    let file = open(true)
        .or_else(|e| match e.raw_os_error() {
            Some(libc::EROFS | libc::EACCES) if mode == LockMode::Shared => open(false),
            _ => Err(e),
        })
        .map_err(|e| {
            if e.raw_os_error() == Some(libc::ELOOP) {
                TiledError::NotRegular {
                    path: path.clone(),
                    what: "a symbolic link".into(),
                }
            } else {
                io_at(&path)(e)
            }
        })?;
    let meta = file.metadata().map_err(io_at(&path))?;
    if !meta.is_file() {
        return Err(TiledError::NotRegular {
            path,
            what: kind_of(&meta).into(),
        });
    }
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
    fn a_temporary_is_swept_only_when_its_writer_is_gone() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let target = d.join("000007.pts");
        let live = TempFile::create(&target).unwrap();
        let name = live
            .path()
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        assert_eq!(temp_target(&name), Some("000007.pts"));
        // Held: kept, by this or any other sweep.
        assert_eq!(sweep_temps(d, None), 0);
        assert!(live.path().exists());
        // A writer that died: its file is unlocked.
        let dead = d.join(".000007.pts.obk-deadbeef0000.tmp");
        std::fs::write(&dead, b"x").unwrap();
        let other = d.join(".spool.bin.obk-0123456789ab.tmp");
        std::fs::write(&other, b"x").unwrap();
        // Not ours: never touched.
        let foreign = [".notes.obk-.tmp", "000007.pts", ".x.4194304.0.tmp"];
        for f in foreign {
            std::fs::write(d.join(f), b"x").unwrap();
        }
        assert_eq!(sweep_temps(d, Some("000007.pts")), 1);
        assert!(!dead.exists() && other.exists());
        assert_eq!(sweep_temps(d, None), 1);
        assert!(!other.exists() && live.path().exists());
        for f in foreign {
            assert!(d.join(f).exists(), "{f}");
        }
        let path = live.path().to_path_buf();
        live.persist(&target, false).unwrap();
        assert!(target.exists() && !path.exists());
    }

    #[test]
    fn a_temporary_is_never_written_through_a_planted_link() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let victim = d.join("victim");
        std::fs::write(&victim, b"precious").unwrap();
        // A link at every name the creator might choose is impossible to plant
        // (random names); one at a given name is refused by O_EXCL | O_NOFOLLOW.
        let link = d.join(".t.obk-aaaaaaaaaaaa.tmp");
        std::os::unix::fs::symlink(&victim, &link).unwrap();
        let e = OpenOptions::new()
            .write(true)
            .create_new(true)
            .custom_flags(libc::O_NOFOLLOW)
            .open(&link)
            .unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::AlreadyExists);
        assert!(matches!(
            open_regular(&link),
            Err(TiledError::NotRegular { .. })
        ));
        assert_eq!(sweep_temps(d, None), 1, "the planted link is removed");
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
    }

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
