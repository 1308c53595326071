//! The one module that maps files into memory (and the one place in this
//! crate allowed `unsafe`).
//!
//! # A file that shrinks while it is mapped
//!
//! Reading a mapped page that lies past the end of a file that another program
//! truncated raises `SIGBUS`, which kills the process. Every [`MappedFile`] is
//! registered in a fixed table of live mappings, and a process-wide `SIGBUS`
//! handler (installed once, by the first map) looks the faulting address up in
//! it: inside one of our mappings, it maps an anonymous zero page over the
//! faulting page (`MAP_FIXED`), marks that mapping *shrunk* and returns, so the
//! read sees zeros (which fail the node checksums) instead of killing the
//! process. A fault anywhere else goes to the handler that was installed
//! before ours (Rust's stack-overflow handler, or the default action, which
//! ends the process as if ours were not there).
//!
//! Readers call [`MappedFile::check_intact`] after reading and before trusting
//! or committing what they read: it turns a fault, or a file now shorter than
//! its mapping, into [`FormatError::Shrunk`] naming the file.
//!
//! The handler is async-signal-safe: it reads atomics of a static table,
//! calls `mmap` (a plain system call on Linux) and `sigaction`, and allocates
//! nothing.

#![allow(unsafe_code)]

use crate::FormatError;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A read-only memory-mapped `.osplat` file.
pub struct MappedFile {
    path: PathBuf,
    map: memmap2::Mmap,
    /// Kept open to compare its length with the mapping's ([`MappedFile::check_intact`]).
    file: std::fs::File,
    /// This mapping's slot in the registry of live mappings (`None`: not
    /// registered: empty, or the table was full).
    slot: Option<usize>,
}

impl MappedFile {
    /// Map `path` read-only.
    pub fn open(path: &Path) -> Result<Self, FormatError> {
        let io_err = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io_err)?;
        // A directory or device cannot be mapped; say so instead of the kernel's
        // "No such device (os error 19)".
        let meta = file.metadata().map_err(io_err)?;
        if !meta.is_file() {
            let kind = if meta.is_dir() {
                "a directory"
            } else {
                "not a regular file (a device, FIFO or socket)"
            };
            return Err(io_err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("it is {kind}, expected an .osplat file"),
            )));
        }
        install_handler();
        // SAFETY: the mapping is read-only and private to this process. If
        // another process truncates the file while it is mapped, a read past
        // the new end faults with SIGBUS: the handler of this module maps a zero
        // page there and marks the mapping shrunk (see the module docs), and
        // `check_intact` reports it. Bytes rewritten in place are caught by the
        // checksums. Nothing in the mapped bytes is trusted: `Layout::validate`
        // validates them before any typed view.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| {
            io_err(std::io::Error::new(
                e.kind(),
                format!(
                    "cannot memory-map the file ({} bytes): {e} (raise the address-space \
                     limit, `ulimit -v`, or free memory)",
                    meta.len()
                ),
            ))
        })?;
        let slot = if map.is_empty() {
            None
        } else {
            register(map.as_ptr() as usize, map.len())
        };
        Ok(Self {
            path: path.to_path_buf(),
            map,
            file,
            slot,
        })
    }
    /// The mapped bytes (page-aligned, so suitable for `SplatFile::parse`).
    ///
    /// If the file shrinks while mapped, the bytes past its new end read as
    /// zeros; call [`check_intact`](Self::check_intact) before trusting them.
    pub fn bytes(&self) -> &[u8] {
        &self.map
    }
    /// The path that was mapped.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// Whether the bytes read so far are the file's: `Err(FormatError::Shrunk)`
    /// naming the file if a read faulted past its end, or if the file is now
    /// shorter than the mapping (it was truncated while mapped).
    pub fn check_intact(&self) -> Result<(), FormatError> {
        let mapped = self.map.len() as u64;
        let faulted = self
            .slot
            .is_some_and(|s| REGISTRY[s].shrunk.load(Ordering::Acquire));
        let now = self.file.metadata().map_or(0, |m| m.len());
        if faulted || now < mapped {
            return Err(FormatError::Shrunk {
                path: self.path.clone(),
                mapped,
                now,
            });
        }
        Ok(())
    }
}

impl Drop for MappedFile {
    fn drop(&mut self) {
        // Unregister before `map` is unmapped (fields drop after this).
        if let Some(s) = self.slot {
            unregister(s);
        }
    }
}

/// Live mappings the `SIGBUS` handler may repair.
const SLOTS: usize = 256;

struct Slot {
    /// Claimed by a mapping (set before `start`, cleared after it).
    used: AtomicBool,
    /// Start address; 0 while the slot is free or being filled.
    start: AtomicUsize,
    /// Length in bytes.
    len: AtomicUsize,
    /// Set by the handler when it repaired a fault in this mapping.
    shrunk: AtomicBool,
}

#[allow(clippy::declare_interior_mutable_const)]
const FREE: Slot = Slot {
    used: AtomicBool::new(false),
    start: AtomicUsize::new(0),
    len: AtomicUsize::new(0),
    shrunk: AtomicBool::new(false),
};
static REGISTRY: [Slot; SLOTS] = [FREE; SLOTS];
static PAGE: AtomicUsize = AtomicUsize::new(4096);
/// The `SIGBUS` action before ours, to chain to for faults outside our mappings.
static PREVIOUS: OnceLock<libc::sigaction> = OnceLock::new();

/// Claim a slot for `len` bytes at `start`; `None` when all are taken (the
/// mapping is then unprotected: a fault past a new end kills the process, as
/// without this module).
fn register(start: usize, len: usize) -> Option<usize> {
    for (i, s) in REGISTRY.iter().enumerate() {
        if s.used
            .compare_exchange(false, true, Ordering::AcqRel, Ordering::Relaxed)
            .is_ok()
        {
            s.shrunk.store(false, Ordering::Release);
            s.len.store(len, Ordering::Release);
            s.start.store(start, Ordering::Release);
            return Some(i);
        }
    }
    None
}

fn unregister(i: usize) {
    let s = &REGISTRY[i];
    s.start.store(0, Ordering::Release);
    s.len.store(0, Ordering::Release);
    s.used.store(false, Ordering::Release);
}

/// Install the `SIGBUS` handler once per process.
fn install_handler() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // SAFETY: plain libc calls with valid pointers to local structs; the
        // handler below only touches statics and async-signal-safe calls.
        unsafe {
            let page = libc::sysconf(libc::_SC_PAGESIZE);
            if page > 0 {
                PAGE.store(page as usize, Ordering::Relaxed);
            }
            let mut old: libc::sigaction = std::mem::zeroed();
            if libc::sigaction(libc::SIGBUS, std::ptr::null(), &mut old) != 0 {
                return;
            }
            let _ = PREVIOUS.set(old);
            let mut act: libc::sigaction = std::mem::zeroed();
            act.sa_sigaction = on_sigbus as *const () as usize;
            act.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK | libc::SA_RESTART;
            libc::sigemptyset(&mut act.sa_mask);
            libc::sigaction(libc::SIGBUS, &act, std::ptr::null_mut());
        }
    });
}

type SigInfoHandler = extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void);
type PlainHandler = extern "C" fn(libc::c_int);

extern "C" fn on_sigbus(sig: libc::c_int, info: *mut libc::siginfo_t, ctx: *mut libc::c_void) {
    // SAFETY: the kernel passes a valid siginfo; everything below is
    // async-signal-safe (atomics, mmap, sigaction, raise).
    unsafe {
        let addr = (*info).si_addr() as usize;
        let page = PAGE.load(Ordering::Relaxed);
        for s in &REGISTRY {
            let start = s.start.load(Ordering::Acquire);
            if start == 0 {
                continue;
            }
            let len = s.len.load(Ordering::Acquire);
            if addr >= start && addr - start < len {
                let p = addr & !(page - 1);
                let r = libc::mmap(
                    p as *mut libc::c_void,
                    page,
                    libc::PROT_READ,
                    libc::MAP_PRIVATE | libc::MAP_ANONYMOUS | libc::MAP_FIXED,
                    -1,
                    0,
                );
                if r != libc::MAP_FAILED {
                    s.shrunk.store(true, Ordering::Release);
                    return;
                }
                break;
            }
        }
        // Not ours: what would have happened without this handler.
        match PREVIOUS.get() {
            Some(old) if old.sa_sigaction != libc::SIG_DFL && old.sa_sigaction != libc::SIG_IGN => {
                if old.sa_flags & libc::SA_SIGINFO != 0 {
                    let f: SigInfoHandler = std::mem::transmute(old.sa_sigaction);
                    f(sig, info, ctx);
                } else {
                    let f: PlainHandler = std::mem::transmute(old.sa_sigaction);
                    f(sig);
                }
            }
            _ => {
                let mut dfl: libc::sigaction = std::mem::zeroed();
                dfl.sa_sigaction = libc::SIG_DFL;
                libc::sigaction(libc::SIGBUS, &dfl, std::ptr::null_mut());
                // A real fault repeats on return and now kills the process; a
                // SIGBUS sent with kill(2) does not repeat, so raise it again
                // (it is delivered once this handler returns).
                if (*info).si_code <= 0 {
                    libc::raise(sig);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_truncated_while_mapped_reads_zeros_and_reports_shrunk() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.osplat");
        let len = 1 << 20;
        std::fs::write(&p, vec![0xa5u8; len]).unwrap();
        let m = MappedFile::open(&p).unwrap();
        assert_eq!(m.bytes()[len - 1], 0xa5);
        m.check_intact().unwrap();
        std::fs::OpenOptions::new()
            .write(true)
            .open(&p)
            .unwrap()
            .set_len(4096)
            .unwrap();
        // Past the new end: a zero page instead of SIGBUS.
        let tail: u64 = m.bytes()[8192..].iter().map(|&b| u64::from(b)).sum();
        assert_eq!(tail, 0);
        let err = m.check_intact().unwrap_err().to_string();
        assert!(
            err.contains("big.osplat") && err.contains("shrank while being read"),
            "{err}"
        );
        assert!(
            err.contains(&format!("mapped {len} bytes, now 4096")),
            "{err}"
        );
        drop(m);
        // The slot is free again: a new mapping of the (now short) file is intact.
        let m = MappedFile::open(&p).unwrap();
        m.check_intact().unwrap();
    }
}
