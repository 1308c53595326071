//! Shared helpers of the `io_*` integration tests: the shared data folder and
//! small deterministic point sets.

#![allow(dead_code)]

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

/// A deterministic pseudo-random generator (xorshift64*), so test inputs need no crate.
pub struct Rng(pub u64);

impl Rng {
    /// Next value in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` points on a unit sphere around (1, -2, 3), with colours; positions are
/// f32-representable so any float encoding round-trips them exactly.
pub fn sphere(n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<[u8; 4]>) {
    let mut rng = Rng(seed | 1);
    let mut p = Vec::with_capacity(n);
    let mut c = Vec::with_capacity(n);
    for i in 0..n {
        let z = rng.next_f64() * 2.0 - 1.0;
        let a = rng.next_f64() * std::f64::consts::TAU;
        let r = (1.0 - z * z).sqrt();
        let q = [1.0 + r * a.cos(), -2.0 + r * a.sin(), 3.0 + z];
        p.push(q.map(|v| f64::from(v as f32)));
        c.push([
            (i % 256) as u8,
            (i * 7 % 256) as u8,
            (i * 13 % 256) as u8,
            255,
        ]);
    }
    (p, c)
}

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
