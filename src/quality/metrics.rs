//! Image metrics against a reference render: silhouettes (holes, blobs),
//! PSNR and SSIM over the reference's object pixels, and the per-pixel angle
//! between decoded normal passes.

use octasplat_player::Image;
use octasplat_player::Mask;

/// Silhouette tolerance in pixels: holes are counted inside the reference
/// silhouette eroded by this much, blobs outside it dilated by this much, so
/// a boundary that moves by less than a pixel (rasterization of two different
/// surfaces at their rims) counts as neither.
pub const RIM_PIXELS: u32 = 1;

/// PSNR reported for identical images (instead of infinity).
pub const PSNR_CAP_DB: f64 = 99.0;

/// A reference's or candidate's renders of one view: lit, and its normal pass
/// (`Shading::WorldNormals`, `RGB = (n + 1) / 2`).
#[derive(Clone, Debug)]
pub struct Renders {
    /// The lit image.
    pub lit: Image,
    /// The world-normal pass.
    pub normals: Image,
}

/// The scores of one candidate render against the reference render of the same view.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Scores {
    /// Background pixels of the candidate inside the (eroded) reference silhouette,
    /// over the eroded silhouette's pixels.
    pub hole_fraction: f64,
    /// Object pixels of the candidate outside the (dilated) reference silhouette,
    /// over the reference silhouette's pixels.
    pub blob_fraction: f64,
    /// PSNR (dB) of the lit RGB over the reference's object pixels.
    pub psnr_db: f64,
    /// PSNR (dB) of the lit RGB over the pixels where both show the object:
    /// shading alone, holes and blobs left out.
    pub psnr_covered_db: f64,
    /// Mean SSIM (luma, Gaussian window σ = 1.5) over the reference's object pixels.
    pub ssim: f64,
    /// Mean angle (degrees) between the candidate's and the reference's normals
    /// over the pixels where both show the object.
    pub normal_mean_deg: f64,
    /// 95th percentile of that angle (degrees).
    pub normal_p95_deg: f64,
    /// Pixels of the reference silhouette.
    pub object_pixels: usize,
}

/// Fraction of the eroded `reference` silhouette that `candidate` leaves uncovered.
pub fn hole_fraction(reference: &Mask, candidate: &Mask) -> f64 {
    let inner = reference.eroded(RIM_PIXELS);
    let total = inner.count();
    if total == 0 {
        return 0.0;
    }
    inner.count_outside(candidate) as f64 / total as f64
}

/// Object pixels of `candidate` outside the dilated `reference`, over the reference's pixels.
pub fn blob_fraction(reference: &Mask, candidate: &Mask) -> f64 {
    let outer = reference.dilated(RIM_PIXELS);
    let total = reference.count();
    if total == 0 {
        return 0.0;
    }
    candidate.count_outside(&outer) as f64 / total as f64
}

fn check_sizes(a: &Image, b: &Image, mask: &Mask) {
    assert!(
        (a.width, a.height) == (b.width, b.height)
            && (a.width, a.height) == (mask.width, mask.height),
        "image sizes differ: {}x{}, {}x{}, mask {}x{}",
        a.width,
        a.height,
        b.width,
        b.height,
        mask.width,
        mask.height
    );
}

/// PSNR (dB, peak 255) of the RGB channels over the pixels of `mask`;
/// [`PSNR_CAP_DB`] when they are identical there (or the mask is empty).
///
/// # Panics
/// When the sizes of `a`, `b` and `mask` differ (a harness bug, not bad input).
pub fn psnr(a: &Image, b: &Image, mask: &Mask) -> f64 {
    check_sizes(a, b, mask);
    let mut se = 0f64;
    let mut n = 0usize;
    for ((pa, pb), &m) in a
        .rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .zip(&mask.bits)
    {
        if m {
            for k in 0..3 {
                let d = f64::from(pa[k]) - f64::from(pb[k]);
                se += d * d;
            }
            n += 3;
        }
    }
    if n == 0 || se == 0.0 {
        return PSNR_CAP_DB;
    }
    let mse = se / n as f64;
    (10.0 * (255.0f64 * 255.0 / mse).log10()).min(PSNR_CAP_DB)
}

fn luma(img: &Image) -> Vec<f64> {
    img.rgba
        .chunks_exact(4)
        .map(|p| 0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2]))
        .collect()
}

/// Separable Gaussian blur (σ = 1.5, radius 5), edges clamped.
fn blur(v: &[f64], w: usize, h: usize) -> Vec<f64> {
    const R: usize = 5;
    let sigma = 1.5f64;
    let k: Vec<f64> = (0..=2 * R)
        .map(|i| (-((i as f64 - R as f64).powi(2)) / (2.0 * sigma * sigma)).exp())
        .collect();
    let ks: f64 = k.iter().sum();
    let k: Vec<f64> = k.iter().map(|x| x / ks).collect();
    let tmp = blur_pass(v, w, h, &k, true);
    blur_pass(&tmp, w, h, &k, false)
}

/// One pass of a separable blur with the kernel `k` (of radius `k.len() / 2`) along
/// x (`along_x`) or y, edges clamped.
fn blur_pass(v: &[f64], w: usize, h: usize, k: &[f64], along_x: bool) -> Vec<f64> {
    let r = k.len() / 2;
    let mut out = vec![0f64; v.len()];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (i, kv) in k.iter().enumerate() {
                let at = if along_x {
                    y * w + (x + i).saturating_sub(r).min(w - 1)
                } else {
                    (y + i).saturating_sub(r).min(h - 1) * w + x
                };
                s += kv * v[at];
            }
            out[y * w + x] = s;
        }
    }
    out
}

/// Mean SSIM (Wang et al. 2004: luma, Gaussian window σ = 1.5, K1 = 0.01,
/// K2 = 0.03, L = 255) over the pixels of `mask`; 1 for an empty mask.
///
/// # Panics
/// When the sizes differ.
pub fn ssim(a: &Image, b: &Image, mask: &Mask) -> f64 {
    check_sizes(a, b, mask);
    let (w, h) = (a.width as usize, a.height as usize);
    let x = luma(a);
    let y = luma(b);
    let xx: Vec<f64> = x.iter().map(|v| v * v).collect();
    let yy: Vec<f64> = y.iter().map(|v| v * v).collect();
    let xy: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a * b).collect();
    let (mx, my) = (blur(&x, w, h), blur(&y, w, h));
    let (sxx, syy, sxy) = (blur(&xx, w, h), blur(&yy, w, h), blur(&xy, w, h));
    let c1 = (0.01f64 * 255.0).powi(2);
    let c2 = (0.03f64 * 255.0).powi(2);
    let mut sum = 0.0;
    let mut n = 0usize;
    for i in 0..w * h {
        if !mask.bits[i] {
            continue;
        }
        let (ux, uy) = (mx[i], my[i]);
        let vx = sxx[i] - ux * ux;
        let vy = syy[i] - uy * uy;
        let cov = sxy[i] - ux * uy;
        sum +=
            ((2.0 * ux * uy + c1) * (2.0 * cov + c2)) / ((ux * ux + uy * uy + c1) * (vx + vy + c2));
        n += 1;
    }
    if n == 0 { 1.0 } else { sum / n as f64 }
}

/// Decode a normal-pass pixel (`RGB = (n + 1) / 2`) to a unit vector.
pub fn decode_normal(p: [u8; 4]) -> [f64; 3] {
    let v = [0, 1, 2].map(|k| f64::from(p[k]) / 255.0 * 2.0 - 1.0);
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12);
    v.map(|c| c / l)
}

/// Mean and 95th percentile (degrees) of the angle between the decoded
/// normals of `a` and `b` over the pixels of `mask`; `(0, 0)` for an empty mask.
///
/// # Panics
/// When the sizes differ.
pub fn normal_angles(a: &Image, b: &Image, mask: &Mask) -> (f64, f64) {
    check_sizes(a, b, mask);
    let mut angles: Vec<f64> = a
        .rgba
        .chunks_exact(4)
        .zip(b.rgba.chunks_exact(4))
        .zip(&mask.bits)
        .filter(|(_, m)| **m)
        .map(|((pa, pb), _)| {
            let na = decode_normal([pa[0], pa[1], pa[2], pa[3]]);
            let nb = decode_normal([pb[0], pb[1], pb[2], pb[3]]);
            let d = (na[0] * nb[0] + na[1] * nb[1] + na[2] * nb[2]).clamp(-1.0, 1.0);
            d.acos().to_degrees()
        })
        .collect();
    if angles.is_empty() {
        return (0.0, 0.0);
    }
    let mean = angles.iter().sum::<f64>() / angles.len() as f64;
    angles.sort_by(f64::total_cmp);
    let p95 = angles[((angles.len() - 1) as f64 * 0.95).round() as usize];
    (mean, p95)
}

/// Score `candidate` against `reference` (both rendered over `background`).
pub fn score(reference: &Renders, candidate: &Renders, background: [u8; 3]) -> Scores {
    let rm = Mask::not_background(&reference.lit, background);
    let cm = Mask::not_background(&candidate.lit, background);
    let both = Mask {
        width: rm.width,
        height: rm.height,
        bits: rm
            .bits
            .iter()
            .zip(&cm.bits)
            .map(|(a, b)| *a && *b)
            .collect(),
    };
    let (normal_mean_deg, normal_p95_deg) =
        normal_angles(&reference.normals, &candidate.normals, &both);
    Scores {
        hole_fraction: hole_fraction(&rm, &cm),
        blob_fraction: blob_fraction(&rm, &cm),
        psnr_db: psnr(&reference.lit, &candidate.lit, &rm),
        psnr_covered_db: psnr(&reference.lit, &candidate.lit, &both),
        ssim: ssim(&reference.lit, &candidate.lit, &rm),
        normal_mean_deg,
        normal_p95_deg,
        object_pixels: rm.count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disk(w: u32, r: f64, fg: [u8; 4], bg: [u8; 4]) -> Image {
        let mut img = Image::filled(w, w, bg);
        let c = f64::from(w) / 2.0;
        for y in 0..w {
            for x in 0..w {
                if (f64::from(x) + 0.5 - c).hypot(f64::from(y) + 0.5 - c) < r {
                    let i = ((y * w + x) * 4) as usize;
                    img.rgba[i..i + 4].copy_from_slice(&fg);
                }
            }
        }
        img
    }

    const BG: [u8; 4] = [255, 255, 255, 255];
    const FG: [u8; 4] = [100, 120, 140, 255];

    #[test]
    fn identical_images_score_perfectly() {
        let a = disk(64, 20.0, FG, BG);
        let m = Mask::not_background(&a, [255; 3]);
        assert_eq!(psnr(&a, &a, &m), PSNR_CAP_DB);
        assert!((ssim(&a, &a, &m) - 1.0).abs() < 1e-12);
        assert_eq!(hole_fraction(&m, &m), 0.0);
        assert_eq!(blob_fraction(&m, &m), 0.0);
        assert_eq!(normal_angles(&a, &a, &m), (0.0, 0.0));
    }

    #[test]
    fn holes_and_blobs_are_measured_beyond_the_rim() {
        let r = disk(64, 20.0, FG, BG);
        let rm = Mask::not_background(&r, [255; 3]);
        // A smaller disk: the ring between radius 12 and the eroded rim are holes.
        let small = Mask::not_background(&disk(64, 12.0, FG, BG), [255; 3]);
        let inner = rm.eroded(RIM_PIXELS).count() as f64;
        let expect = (inner - small.count() as f64) / inner;
        assert!((hole_fraction(&rm, &small) - expect).abs() < 1e-12);
        assert!(hole_fraction(&rm, &small) > 0.5);
        // A disk one pixel larger is within the rim tolerance; a much larger one is a blob.
        let slightly = Mask::not_background(&disk(64, 20.6, FG, BG), [255; 3]);
        assert_eq!(blob_fraction(&rm, &slightly), 0.0);
        let big = Mask::not_background(&disk(64, 28.0, FG, BG), [255; 3]);
        let b = blob_fraction(&rm, &big);
        assert!(b > 0.5 && b < 1.0, "{b}");
    }

    #[test]
    fn psnr_of_a_known_error() {
        let a = disk(32, 10.0, FG, BG);
        let mut b = a.clone();
        let m = Mask::not_background(&a, [255; 3]);
        for (p, &on) in b.rgba.chunks_exact_mut(4).zip(&m.bits) {
            if on {
                p[0] += 10; // MSE over 3 channels = 100 / 3
            }
        }
        let want = 10.0 * (255.0f64 * 255.0 / (100.0 / 3.0)).log10();
        assert!((psnr(&a, &b, &m) - want).abs() < 1e-9);
        // Background differences outside the mask do not count.
        b.rgba[0] = 0;
        assert!((psnr(&a, &b, &m) - want).abs() < 1e-9);
    }

    #[test]
    fn ssim_drops_with_structure_not_with_mask_outside() {
        let a = disk(48, 15.0, FG, BG);
        let m = Mask::not_background(&a, [255; 3]);
        // Checkerboard noise inside the disk destroys structure.
        let mut noisy = a.clone();
        for (i, p) in noisy.rgba.chunks_exact_mut(4).enumerate() {
            if m.bits[i] && (i % 2 == 0) {
                p[0] = p[0].saturating_add(60);
                p[1] = p[1].saturating_add(60);
            }
        }
        let s = ssim(&a, &noisy, &m);
        assert!(s < 0.9 && s > 0.0, "{s}");
        // A uniform brightness offset of 5 keeps SSIM close to 1.
        let mut shifted = a.clone();
        for p in shifted.rgba.chunks_exact_mut(4) {
            p[0] = p[0].saturating_sub(5);
        }
        assert!(ssim(&a, &shifted, &m) > 0.97);
    }

    #[test]
    fn normal_angle_between_known_directions() {
        // +z encoded as (128,128,255) vs +x encoded as (255,128,128): about 90°.
        let a = Image::filled(4, 4, [128, 128, 255, 255]);
        let b = Image::filled(4, 4, [255, 128, 128, 255]);
        let m = Mask {
            width: 4,
            height: 4,
            bits: vec![true; 16],
        };
        let (mean, p95) = normal_angles(&a, &b, &m);
        assert!((mean - 90.0).abs() < 0.5, "{mean}");
        assert!((p95 - 90.0).abs() < 0.5);
    }
}
