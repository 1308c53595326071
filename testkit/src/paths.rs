//! Paths of the workspace's test data: the shared scans, the player's reference images
//! and temporary files.

use std::path::{Path, PathBuf};

/// `../shared/data` of the project (`/work/shared/data` beside `/work/main`).
///
/// Panics with a clear message when it is missing: the tests that call this
/// are behind the `shared-data` feature and must fail loudly, not pass
/// vacuously, when the data is not there.
pub fn shared_data_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    assert!(
        dir.join("PROVENANCE.md").is_file(),
        "the `shared-data` feature is on but {} is missing (expected ../shared/data beside the \
         project root, with PROVENANCE.md); run without --features shared-data or provide it",
        dir.display()
    );
    dir
}

/// `player/tests/data/NAME`.
pub fn player_data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../player/tests/data")
        .join(name)
}

/// Every file under `dir`, recursively (directories are entered, not listed), sorted.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// A fresh temporary directory and the path `name` inside it (not created). Keep the
/// directory guard alive while the path is in use: it removes the directory on drop.
pub fn temp_path(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("create a temporary directory");
    let path = dir.path().join(name);
    (dir, path)
}
