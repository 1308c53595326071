//! Image comparison: against a reference PNG with ONE tolerance (blessing with
//! `OCTASPLAT_BLESS=1`), PSNR, and hole counts inside a silhouette. The silhouette
//! [`Mask`] itself is the player library's (the quality harness uses it at run time).

use octasplat_player::Image;
pub use octasplat_player::Mask;
use std::path::{Path, PathBuf};

/// A channel differing by more than this (0..=255) marks a pixel as different.
pub const CHANNEL_TOLERANCE: u8 = 24;
/// A comparison fails when more than this fraction of pixels differ.
pub const MAX_DIFFERENT_FRACTION: f64 = 0.01;
/// Set to `1` to (re)write missing or failing reference images.
pub const BLESS_ENV: &str = "OCTASPLAT_BLESS";

/// Paths written beside a reference on failure: `NAME.actual.png`, `NAME.diff.png`.
pub fn failure_paths(reference: &Path) -> (PathBuf, PathBuf) {
    let stem = reference
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = reference.parent().unwrap_or(Path::new("."));
    (
        dir.join(format!("{stem}.actual.png")),
        dir.join(format!("{stem}.diff.png")),
    )
}

/// Compare `actual` with the PNG at `reference` using [`CHANNEL_TOLERANCE`]
/// and [`MAX_DIFFERENT_FRACTION`]. A missing reference is an error (set
/// `OCTASPLAT_BLESS=1` to write it). On failure the actual image and a
/// difference image (red where pixels differ) are written beside the reference.
pub fn compare_to_reference(actual: &Image, reference: &Path) -> Result<(), String> {
    let bless = std::env::var(BLESS_ENV).is_ok_and(|v| v == "1");
    let (actual_path, diff_path) = failure_paths(reference);
    if bless {
        actual
            .save_png(reference)
            .map_err(|e| format!("blessing failed: {e}"))?;
        eprintln!("blessed {}", reference.display());
        let _ = std::fs::remove_file(&actual_path);
        let _ = std::fs::remove_file(&diff_path);
        return Ok(());
    }
    if !reference.exists() {
        return Err(format!(
            "missing reference image {}: run the test with {BLESS_ENV}=1 to create it, \
             look at it, and commit it",
            reference.display()
        ));
    }
    let expected = Image::load_png(reference).map_err(|e| e.to_string())?;
    let write_failure = |diff: &Image| {
        let a = actual.save_png(&actual_path);
        let d = diff.save_png(&diff_path);
        format!(
            "actual image: {} ({}), difference: {} ({})",
            actual_path.display(),
            a.map_or_else(|e| e.to_string(), |_| "written".into()),
            diff_path.display(),
            d.map_or_else(|e| e.to_string(), |_| "written".into()),
        )
    };
    if (expected.width, expected.height) != (actual.width, actual.height) {
        let msg = write_failure(actual);
        return Err(format!(
            "{}: reference is {}x{}, actual {}x{}; {msg}",
            reference.display(),
            expected.width,
            expected.height,
            actual.width,
            actual.height
        ));
    }
    let mut diff = Image::filled(actual.width, actual.height, [0, 0, 0, 255]);
    let mut different = 0usize;
    for (i, (a, e)) in actual
        .rgba
        .chunks_exact(4)
        .zip(expected.rgba.chunks_exact(4))
        .enumerate()
    {
        let d = a
            .iter()
            .zip(e)
            .map(|(x, y)| x.abs_diff(*y))
            .max()
            .unwrap_or(0);
        let o = &mut diff.rgba[i * 4..i * 4 + 4];
        if d > CHANNEL_TOLERANCE {
            different += 1;
            o.copy_from_slice(&[255, 0, 0, 255]);
        } else {
            let g = e[0] / 4 + e[1] / 4 + e[2] / 4;
            o.copy_from_slice(&[g, g, g, 255]);
        }
    }
    let total = (actual.width * actual.height) as usize;
    let fraction = different as f64 / total as f64;
    if fraction > MAX_DIFFERENT_FRACTION {
        let msg = write_failure(&diff);
        return Err(format!(
            "{}: {different} of {total} pixels ({:.2}%) differ by more than {CHANNEL_TOLERANCE} \
             (allowed {:.2}%); {msg}",
            reference.display(),
            fraction * 100.0,
            MAX_DIFFERENT_FRACTION * 100.0
        ));
    }
    Ok(())
}

/// PSNR (dB) of `b` against `a` over every pixel: the quality harness's metric
/// (`octasplat::quality::metrics::psnr`, capped at its `PSNR_CAP_DB`) with an
/// all-pixels mask. Panics when the sizes differ.
pub fn psnr(a: &Image, b: &Image) -> f64 {
    let all = Mask {
        width: a.width,
        height: a.height,
        bits: vec![true; (a.width * a.height) as usize],
    };
    octasplat::quality::metrics::psnr(a, b, &all)
}

/// Pixels differing by more than [`CHANNEL_TOLERANCE`] in some channel, as a
/// fraction of the image (of one size).
pub fn differing(a: &Image, b: &Image) -> f64 {
    let n = a
        .rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .filter(|(p, q)| {
            p.iter()
                .zip(*q)
                .any(|(x, y)| x.abs_diff(*y) > CHANNEL_TOLERANCE)
        })
        .count();
    n as f64 / (a.width * a.height) as f64
}

/// Background pixels (exactly `background`) that the image border cannot reach
/// through background: holes enclosed by the drawn surface (4-connected).
pub fn enclosed_holes(img: &Image, background: [u8; 3]) -> usize {
    let (w, h) = (img.width as usize, img.height as usize);
    let bg = |i: usize| img.rgba[4 * i..4 * i + 3] == background;
    let mut seen = vec![false; w * h];
    let mut stack: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let (x, y) = (i % w, i / w);
            (x == 0 || y == 0 || x == w - 1 || y == h - 1) && bg(i)
        })
        .collect();
    for &i in &stack {
        seen[i] = true;
    }
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        let mut visit = |j: usize| {
            if !seen[j] && bg(j) {
                seen[j] = true;
                stack.push(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < w {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - w);
        }
        if y + 1 < h {
            visit(i + w);
        }
    }
    (0..w * h).filter(|&i| bg(i) && !seen[i]).count()
}

/// Pixels of `inner` that `drawn` leaves unset (holes), as a fraction of `inner`'s pixels.
pub fn hole_fraction(drawn: &Mask, inner: &Mask) -> f64 {
    inner.count_outside(drawn) as f64 / inner.count().max(1) as f64
}

/// Save `img` as `NAME` in the temporary directory (a failed test's evidence) and
/// return the path.
pub fn save_temp_png(img: &Image, name: &str) -> PathBuf {
    let p = std::env::temp_dir().join(name);
    img.save_png(&p)
        .unwrap_or_else(|e| panic!("save {}: {e}", p.display()));
    p
}
