//! The input readers' test helpers: files from bytes, reads that must fail naming
//! the file, every truncation of a file read without a panic, position comparison.

use std::path::{Path, PathBuf};

/// Write bytes to `dir/name` and return the path.
pub fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write test file");
    path
}

/// No-op progress callback.
pub fn quiet() -> impl Fn(u64, u64) + Sync {
    |_, _| {}
}

/// Assert two position lists are equal within `tol` per coordinate.
pub fn assert_positions(got: &[[f64; 3]], want: &[[f64; 3]], tol: f64) {
    assert_eq!(got.len(), want.len(), "point count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        for k in 0..3 {
            assert!(
                (g[k] - w[k]).abs() <= tol,
                "point {i} coord {k}: got {} want {} (tol {tol})",
                g[k],
                w[k]
            );
        }
    }
}

/// Read a file expecting an error; return its message (which must name the file).
pub fn read_err(path: &Path) -> String {
    read_err_as(path, None)
}

/// Like [`read_err`] with a format override.
pub fn read_err_as(path: &Path, format: Option<octasplat_bake::io::InputFormat>) -> String {
    match octasplat_bake::io::read(path, format, &quiet()) {
        Ok(c) => panic!(
            "{}: expected an error, read {} points",
            path.display(),
            c.positions.len()
        ),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains(&path.display().to_string()),
                "error does not name the file: {msg}"
            );
            msg
        }
    }
}

/// Read every prefix of `bytes` (cut at `step` intervals) as `name`: each must
/// give a point cloud or an error, never a panic, and a strict prefix of a
/// file with at least one point must never read as the full file.
pub fn truncations_never_panic(
    dir: &Path,
    name: &str,
    bytes: &[u8],
    step: usize,
    full_points: usize,
) {
    let mut cut = 0;
    while cut < bytes.len() {
        let path = write(dir, name, &bytes[..cut]);
        if let Ok(c) = octasplat_bake::io::read(&path, None, &quiet()) {
            assert!(
                c.positions.len() < full_points || full_points == 0,
                "{name} cut at {cut}/{} bytes read all {} points without an error",
                bytes.len(),
                c.positions.len()
            );
        }
        cut += step;
    }
}
