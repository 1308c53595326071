//! The one module that maps files into memory (and the one place in this
//! crate allowed `unsafe`).

#![allow(unsafe_code)]

use crate::FormatError;
use std::path::{Path, PathBuf};

/// A read-only memory-mapped `.osplat` file.
pub struct MappedFile {
    path: PathBuf,
    map: memmap2::Mmap,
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
        // SAFETY: the mapping is read-only and private to this process. If
        // another process truncates or rewrites the file while it is mapped,
        // reads may fault or see changed bytes; `.osplat` files are written
        // atomically (temporary file + rename), so a completed file is never
        // modified in place by our own tools. Nothing in the mapped bytes is
        // trusted: `SplatFile::parse` validates them before any typed view.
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
        Ok(Self {
            path: path.to_path_buf(),
            map,
        })
    }
    /// The mapped bytes (page-aligned, so suitable for `SplatFile::parse`).
    pub fn bytes(&self) -> &[u8] {
        &self.map
    }
    /// The path that was mapped.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
