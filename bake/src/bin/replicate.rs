//! Replicate a lidar tile side by side into one big LAS/LAZ: the real-texture
//! scale input (issue 22).
//!
//! `cargo run --release -p octasplat-bake --bin octabake-replicate -- IN.laz OUT.laz NX NY`
//!
//! Copy `(i, j)` (`0 ≤ i < NX`, `0 ≤ j < NY`) is the input moved by `i` times its
//! x extent and `j` times its y extent, plus one coordinate quantum (the file's
//! scale) per step: copies never share a position (no duplicate points at a seam),
//! and the gap is too small to change the neighbourhoods there. The shift is added
//! to the stored integers, so every copy is the input exactly, point for point,
//! with every attribute (intensity, returns, class, GPS time, colour) kept.
//!
//! Streaming: the input tile is held once (its decompressed records, 34 B a point
//! for format 3) and one copy of it; the output is written copy by copy, so any
//! output size (3·10⁸ points and more) runs in the input tile's memory. The output
//! is compressed when its name ends in `.laz`.
//!
//! A binary of its own rather than an `octabake` subcommand: it makes benchmark
//! inputs, which is no part of baking, and it needs nothing of the library.

use anyhow::{Context, bail};
use clap::Parser;
use std::path::PathBuf;

/// Replicate a LAS/LAZ tile NX × NY times side by side.
#[derive(Parser)]
struct Args {
    /// The tile (LAS or LAZ).
    input: PathBuf,
    /// The output (`.laz`: compressed; else LAS).
    output: PathBuf,
    /// Copies along x.
    nx: u32,
    /// Copies along y.
    ny: u32,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    if a.nx == 0 || a.ny == 0 {
        bail!("NX and NY must be at least 1");
    }
    let inp = a.input.display();
    let mut reader = las::Reader::from_path(&a.input).with_context(|| format!("{inp}"))?;
    let header = reader.header().clone();
    let tile = reader
        .read_all()
        .with_context(|| format!("{inp}: reading the points"))?;
    if tile.is_empty() {
        bail!("{inp}: no points");
    }
    let (rec, t) = (tile.record_len(), *tile.transforms());
    // The extent in stored integers, one quantum added: the step between copies.
    let span = |v: Vec<i32>| -> i64 {
        let (lo, hi) = v
            .iter()
            .fold((i32::MAX, i32::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        i64::from(hi) - i64::from(lo) + 1
    };
    let (sx, sy) = (span(tile.x_raw().collect()), span(tile.y_raw().collect()));
    let top = |raw: Vec<i32>, n: u32, s: i64| -> i64 {
        i64::from(raw.into_iter().max().unwrap_or(0)) + i64::from(n - 1) * s
    };
    if top(tile.x_raw().collect(), a.nx, sx) > i64::from(i32::MAX)
        || top(tile.y_raw().collect(), a.ny, sy) > i64::from(i32::MAX)
    {
        bail!(
            "{inp}: {} × {} copies overflow LAS's 32-bit coordinates at scale {}",
            a.nx,
            a.ny,
            t.x.scale
        );
    }
    let mut builder = las::Builder::from(header);
    // LAS 1.4 holds 64-bit point counts; the point format is the input's.
    builder.version = las::Version::new(1, 4);
    builder.evlrs.clear();
    let out_header = builder
        .into_header()
        .context("the output header (the input's, as LAS 1.4)")?;
    let out = a.output.display();
    let mut writer =
        las::Writer::from_path(&a.output, out_header).with_context(|| format!("{out}"))?;
    let mut bytes = tile.raw_bytes().to_vec();
    let base = tile.raw_bytes();
    let format = *tile.format();
    for j in 0..i64::from(a.ny) {
        for i in 0..i64::from(a.nx) {
            let (dx, dy) = (i * sx, j * sy);
            for (r, src) in bytes.chunks_exact_mut(rec).zip(base.chunks_exact(rec)) {
                // Records start with x, y, z as little-endian i32.
                for (at, d) in [(0, dx), (4, dy)] {
                    let v = i32::from_le_bytes(src[at..at + 4].try_into().expect("4 bytes"));
                    let v = i32::try_from(i64::from(v) + d).expect("range checked above");
                    r[at..at + 4].copy_from_slice(&v.to_le_bytes());
                }
            }
            let copy = las::PointDataBuilder::new()
                .with_format(format)
                .with_transforms(t)
                .build_from_bytes(bytes)
                .expect("the input's own record length");
            writer
                .write_points(&copy)
                .with_context(|| format!("{out}: writing copy ({i}, {j})"))?;
            bytes = copy.raw_bytes().to_vec();
        }
    }
    writer.close().with_context(|| format!("{out}: closing"))?;
    eprintln!(
        "{out}: {} × {} copies of {} points = {} points",
        a.nx,
        a.ny,
        tile.len(),
        tile.len() as u64 * u64::from(a.nx) * u64::from(a.ny)
    );
    Ok(())
}
