//! `octaplay export-web DIR`: the embedded page written out for a static host.

use super::ServeError;
use super::assets::ASSETS;
use octasplat_format::atomic::AtomicFile;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What a static host must send for the page to play a file; printed by
/// `export-web` (the README's "Share on the web" section says the same).
pub const HOST_REQUIREMENTS: &str = "\
A static host for this page must:
  - answer `Range: bytes=A-B` on the .osplat file with `206 Partial Content` and the
    bytes asked for (nginx, Apache, Caddy, S3, GCS, Azure Blob, R2 and GitHub Pages
    do by default); a host that answers 200 with the whole file is detected and
    refused by the page, which does not download it;
  - not compress the .osplat file (no Content-Encoding on it: ranges are of the file);
  - serve .html as text/html and .js as text/javascript (module scripts need a
    JavaScript type);
  - when the page and the file are on different origins, send on the file's
    responses `Access-Control-Allow-Origin: <the page's origin>` (or `*`); the page
    sends only single `Range: bytes=A-B` headers, which are CORS-safelisted, so no
    preflight (OPTIONS) is needed. `Access-Control-Expose-Headers: Content-Range,
    ETag` is welcome but not required.
No COOP/COEP (cross-origin isolation) headers are needed.
Open the page as index.html?file=URL (URL relative to the page, or absolute).";

/// Write every embedded asset under `dir` (created if missing), each atomically
/// (a temporary file renamed into place). Existing outputs are refused, all of
/// them checked before anything is written, unless `force`. Returns the files
/// written.
pub fn export_web(dir: &Path, force: bool) -> Result<Vec<PathBuf>, ServeError> {
    let targets: Vec<PathBuf> = ASSETS
        .iter()
        .map(|a| a.path.split('/').fold(dir.to_path_buf(), |p, s| p.join(s)))
        .collect();
    if !force {
        let existing: Vec<PathBuf> = targets
            .iter()
            .filter(|t| t.symlink_metadata().is_ok())
            .cloned()
            .collect();
        if !existing.is_empty() {
            return Err(ServeError::Exists(existing));
        }
    }
    for t in &targets {
        octasplat_format::atomic::refuse_overwrite(t, &[])?;
    }
    for (a, t) in ASSETS.iter().zip(&targets) {
        if let Some(parent) = t.parent() {
            std::fs::create_dir_all(parent).map_err(|source| ServeError::File {
                path: parent.to_path_buf(),
                source,
            })?;
        }
        let mut out = AtomicFile::create(t)?;
        out.write_all(a.bytes).map_err(|e| out.error(e))?;
        out.commit()?;
    }
    Ok(targets)
}
