//! The named files and the one way a request reaches them.
//!
//! A request path is percent-decoded once and looked up **exactly** in a table of
//! the page's assets and the named files (`/files/NAME`); nothing is ever joined
//! onto a directory, so `..`, `%2e%2e`, `%2f`, `//`, absolute paths and names that
//! were not given on the command line all miss the table (`404`).
//!
//! Each named file is opened for every request (so a file rewritten or replaced
//! while serving is served anew, with a new ETag) by `openat(2)` under its directory,
//! which was opened once at start, with `O_NOFOLLOW`: a file swapped for a symlink
//! after start is refused, and a parent directory renamed or swapped for a link
//! does not redirect the server elsewhere. Only regular files are served (a FIFO or
//! device put in its place is refused, opened with `O_NONBLOCK` so it cannot hang).

use super::ServeError;
use rustix::fs::{Mode, OFlags};
use std::ffi::OsString;
use std::io;
use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};

/// The URL prefix of the named files: `/files/NAME`.
pub const FILES_PREFIX: &str = "/files/";

/// A file named on the command line.
#[derive(Debug)]
pub struct NamedFile {
    /// The path as given (for messages).
    pub given: PathBuf,
    /// Its file name, the last part of its URL path.
    pub name: String,
    dir: OwnedFd,
    leaf: OsString,
}

impl NamedFile {
    /// Check `path` (an existing regular file, symlinks resolved once, now) and open
    /// its directory.
    pub fn new(path: &Path) -> Result<Self, ServeError> {
        let err = |source: io::Error| ServeError::File {
            path: path.to_path_buf(),
            source,
        };
        let real = std::fs::canonicalize(path).map_err(err)?;
        let meta = std::fs::metadata(&real).map_err(err)?;
        if !meta.is_file() {
            return Err(ServeError::NotRegular(path.to_path_buf()));
        }
        let (Some(parent), Some(leaf)) = (real.parent(), real.file_name()) else {
            return Err(ServeError::NotRegular(path.to_path_buf()));
        };
        let name = leaf
            .to_str()
            .ok_or_else(|| ServeError::NotUtf8(path.to_path_buf()))?
            .to_owned();
        let dir = rustix::fs::open(
            parent,
            OFlags::RDONLY | OFlags::DIRECTORY | OFlags::CLOEXEC,
            Mode::empty(),
        )
        .map_err(|e| err(e.into()))?;
        Ok(Self {
            given: path.to_path_buf(),
            name,
            dir,
            leaf: leaf.to_owned(),
        })
    }

    /// Its URL path, percent-encoded: `/files/NAME`.
    pub fn url_path(&self) -> String {
        format!("{FILES_PREFIX}{}", encode(&self.name, PATH_SAFE))
    }

    /// Open it now (no symlink followed; a regular file only) and read its metadata.
    pub fn open(&self) -> io::Result<(std::fs::File, std::fs::Metadata)> {
        let fd = rustix::fs::openat(
            &self.dir,
            &self.leaf,
            OFlags::RDONLY | OFlags::NOFOLLOW | OFlags::CLOEXEC | OFlags::NONBLOCK | OFlags::NOCTTY,
            Mode::empty(),
        )?;
        let file = std::fs::File::from(fd);
        let meta = file.metadata()?;
        if !meta.is_file() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a regular file",
            ));
        }
        Ok((file, meta))
    }
}

/// Characters left as they are in a path segment (RFC 3986 unreserved).
const PATH_SAFE: &[u8] = b"-._~";
/// Characters left as they are in a query value (unreserved, and `/`).
pub(crate) const QUERY_SAFE: &[u8] = b"-._~/";

/// Percent-encode every byte of `s` but ASCII letters, digits and `keep`.
pub(crate) fn encode(s: &str, keep: &[u8]) -> String {
    let mut out = String::with_capacity(s.len());
    for &b in s.as_bytes() {
        if b.is_ascii_alphanumeric() || keep.contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Percent-decode a request path once. `None` for a bad escape (`%`, `%zz`), a
/// result that is not UTF-8, or one holding a NUL or a backslash.
pub fn decode_path(raw: &str) -> Option<String> {
    let b = raw.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = |c: u8| (c as char).to_digit(16);
            let (Some(hi), Some(lo)) = (
                b.get(i + 1).copied().and_then(hex),
                b.get(i + 2).copied().and_then(hex),
            ) else {
                return None;
            };
            out.push((hi * 16 + lo) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    let s = String::from_utf8(out).ok()?;
    (!s.contains(['\0', '\\'])).then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoding_round_trips_through_decoding() {
        for s in [
            "scan.osplat",
            "my scan (2).osplat",
            "a%b&c#d?.osplat",
            "ünï.osplat",
        ] {
            let e = encode(s, PATH_SAFE);
            assert!(!e.contains(['/', ' ', '%', '&', '#', '?']) || e.contains('%'));
            assert_eq!(decode_path(&e).as_deref(), Some(s), "{e}");
        }
        assert_eq!(encode("a b/c", QUERY_SAFE), "a%20b/c");
    }

    #[test]
    fn bad_paths_do_not_decode() {
        for raw in ["%", "%2", "%zz", "a%g0", "%00", "%5c", "a\\b", "%ff"] {
            assert_eq!(decode_path(raw), None, "{raw}");
        }
        assert_eq!(decode_path("/%2e%2e%2F").as_deref(), Some("/../"));
    }
}
