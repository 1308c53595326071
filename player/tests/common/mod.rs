//! Shared test helpers: the GPU switch and analytic sphere files.
#![allow(dead_code)]

use glam::Vec3;
use octasplat_format::{AttrType, AttributeDesc, WriterOptions};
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

/// A colour that depends on the direction from the sphere centre to the splat centre (sRGB).
pub fn direction_color(s: &octasplat_format::Splat, centre: Vec3) -> [u8; 4] {
    let d = (Vec3::from(s.centre) - centre).normalize();
    let c = d * 0.5 + 0.5;
    [
        (c.x * 255.0) as u8,
        (c.y * 255.0) as u8,
        (c.z * 255.0) as u8,
        255,
    ]
}

/// Whether a test sphere file carries the `rgba8` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colour {
    /// No attributes.
    None,
    /// `rgba8` ([`direction_color`]), 4-byte records.
    Rgba8,
    /// `classification` (u8) then `rgba8`: a 5-byte record with the colour at
    /// offset 1, which the player cannot bind directly and repacks.
    Unaligned,
}

/// Write a sphere file into `dir`: `n` fine splats in leaves of at most
/// `leaf_size` (Morton order) under one coarse root (every 4th splat, twice
/// the angular radius; see `check::write_splat_file`).
pub fn write_sphere(dir: &Path, name: &str, n: usize, colour: Colour, leaf_size: usize) -> PathBuf {
    let centre = SPHERE_CENTRE;
    let (fine, coarse) = check::sphere_levels(n, centre, SPHERE_RADIUS, 3.0 / (n as f32).sqrt());
    let path = dir.join(name);
    let rgba = AttributeDesc {
        name: octasplat_format::attr::RGBA8.into(),
        ty: AttrType::U8,
        count: 4,
    };
    let attributes = match colour {
        Colour::None => vec![],
        Colour::Rgba8 => vec![rgba],
        Colour::Unaligned => vec![
            AttributeDesc {
                name: octasplat_format::attr::CLASSIFICATION.into(),
                ty: AttrType::U8,
                count: 1,
            },
            rgba,
        ],
    };
    check::write_splat_file(
        &path,
        &fine,
        &coarse,
        leaf_size,
        WriterOptions {
            attributes,
            ..Default::default()
        },
        |s| direction_color(s, centre),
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
