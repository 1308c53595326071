//! Shared test helpers: the GPU switch and analytic sphere files.
#![allow(dead_code)]

use glam::Vec3;
use octasplat_format::{ColorMode, WriterOptions};
use octasplat_player::{GpuOptions, Headless, check};
use std::path::{Path, PathBuf};

/// The only switch that skips GPU tests; CI never sets it.
pub const SKIP_ENV: &str = "OCTASPLAT_SKIP_GPU_TESTS";

/// A headless renderer on the CPU adapter (lavapipe) when present, with
/// validation; `None` only when `OCTASPLAT_SKIP_GPU_TESTS=1` (printed).
/// Any other failure to get an adapter fails the test.
pub fn headless(test: &str, w: u32, h: u32) -> Option<Headless> {
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU test {test}: {SKIP_ENV}=1");
        eprintln!("SKIPPED GPU test {test}: {SKIP_ENV}=1");
        return None;
    }
    match Headless::with_options(w, h, GpuOptions::testing()) {
        Ok(h) => Some(h),
        Err(e) => panic!("{test}: no usable GPU adapter ({e}); set {SKIP_ENV}=1 to skip GPU tests"),
    }
}

/// Dense sphere splats: `n` splats, angular radius 3 / sqrt(n) (the octagon
/// inradius, 0.8 of the Fibonacci spacing, exceeds the covering radius 0.58).
pub fn sphere(n: usize, centre: Vec3, radius: f32) -> Vec<octasplat_format::Splat> {
    check::sphere_splats(n, centre, radius, 3.0 / (n as f32).sqrt())
}

/// A colour that depends on the direction from the sphere centre (sRGB).
pub fn direction_color(s: &octasplat_format::Splat, k: usize, centre: Vec3) -> [u8; 4] {
    let d = (Vec3::from(s.positions[k]) - centre).normalize();
    let c = d * 0.5 + 0.5;
    [
        (c.x * 255.0) as u8,
        (c.y * 255.0) as u8,
        (c.z * 255.0) as u8,
        255,
    ]
}

/// Write a sphere file into `dir`.
pub fn write_sphere(dir: &Path, name: &str, n: usize, mode: ColorMode, chunk_size: u32) -> PathBuf {
    let centre = Vec3::new(0.5, -0.25, 2.0);
    let splats = sphere(n, centre, 1.0);
    let path = dir.join(name);
    check::write_splat_file(
        &path,
        &splats,
        WriterOptions {
            chunk_size,
            color_mode: mode,
            ..Default::default()
        },
        |i, k| direction_color(&splats[i], k, centre),
    )
    .expect("write sphere file");
    path
}

/// The sphere of [`write_sphere`].
pub const SPHERE_CENTRE: Vec3 = Vec3::new(0.5, -0.25, 2.0);
/// Its radius.
pub const SPHERE_RADIUS: f32 = 1.0;

/// `player/tests/data/NAME`.
pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}
