//! Image checks shared by this crate's tests, the root crate's tests and the
//! quality harness: reference comparison with ONE tolerance, and analytic
//! sphere silhouettes with erosion / dilation, and analytic sphere splat files.

use crate::{Camera, Image};
use glam::Vec3;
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

/// A boolean per pixel, row-major from the top left.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` flags.
    pub bits: Vec<bool>,
}

impl Mask {
    /// Flag of pixel (`x`, `y`).
    pub fn get(&self, x: u32, y: u32) -> bool {
        self.bits[(y * self.width + x) as usize]
    }

    /// Pixels whose centre ray hits the sphere (the analytic silhouette).
    pub fn sphere(camera: &Camera, width: u32, height: u32, centre: Vec3, radius: f32) -> Self {
        let mut bits = Vec::with_capacity((width * height) as usize);
        for y in 0..height {
            for x in 0..width {
                let (o, d) = camera.pixel_ray(x as f32, y as f32, width, height);
                let oc = o - centre;
                let b = oc.dot(d);
                let c = oc.length_squared() - radius * radius;
                bits.push(b * b - c >= 0.0 && (-b + (b * b - c).max(0.0).sqrt()) > 0.0);
            }
        }
        Self {
            width,
            height,
            bits,
        }
    }

    /// Pixels of `image` that are not exactly `background`.
    pub fn not_background(image: &Image, background: [u8; 3]) -> Self {
        Self {
            width: image.width,
            height: image.height,
            bits: image
                .rgba
                .chunks_exact(4)
                .map(|p| p[..3] != background)
                .collect(),
        }
    }

    fn morph(&self, r: i32, all: bool) -> Self {
        let (w, h) = (self.width as i32, self.height as i32);
        let mut bits = vec![false; self.bits.len()];
        for y in 0..h {
            for x in 0..w {
                let mut acc = all;
                'n: for dy in -r..=r {
                    for dx in -r..=r {
                        if dx * dx + dy * dy > r * r {
                            continue;
                        }
                        let (nx, ny) = (x + dx, y + dy);
                        let v = nx >= 0
                            && ny >= 0
                            && nx < w
                            && ny < h
                            && self.get(nx as u32, ny as u32);
                        if all && !v {
                            acc = false;
                            break 'n;
                        }
                        if !all && v {
                            acc = true;
                            break 'n;
                        }
                    }
                }
                bits[(y * w + x) as usize] = acc;
            }
        }
        Self {
            width: self.width,
            height: self.height,
            bits,
        }
    }

    /// Erosion by a disk of radius `r` pixels (outside the image counts as unset).
    pub fn eroded(&self, r: u32) -> Self {
        self.morph(r as i32, true)
    }

    /// Dilation by a disk of radius `r` pixels.
    pub fn dilated(&self, r: u32) -> Self {
        self.morph(r as i32, false)
    }

    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.bits.iter().filter(|&&b| b).count()
    }
}

/// Splats tiling a sphere analytically: `n` centres on a Fibonacci sphere,
/// each a curved octagon in the tangent frame of the sphere normal (any
/// tangent), whose 8 ring vertices lie exactly on the sphere at angular
/// radius `angular_radius` (radians) from the centre: the plane extent is
/// `ω = R·sin(a)·cos 22.5°` (the octagon's inradius; its vertices sit at
/// `R·sin a`), every lift is the sphere's exact sag `−(R − √(R² − d²))` at
/// the vertex's plane distance `d`, and the normals are the exact sphere
/// normals at the vertices. Dense enough `n` and an angular radius of about
/// `2 / sqrt(n)` cover the sphere with overlap.
pub fn sphere_splats(
    n: usize,
    centre: Vec3,
    radius: f32,
    angular_radius: f32,
) -> Vec<octasplat_format::Splat> {
    (0..n)
        .map(|i| sphere_splat(i, n, centre, radius, angular_radius))
        .collect()
}

/// Splat `i` of [`sphere_splats`] (for streaming files too large to hold in memory).
pub fn sphere_splat(
    i: usize,
    n: usize,
    centre: Vec3,
    radius: f32,
    angular_radius: f32,
) -> octasplat_format::Splat {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = golden * i as f64;
    let c = glam::DVec3::new(r * phi.cos(), r * phi.sin(), z);
    let helper = if c.z.abs() < 0.9 {
        glam::DVec3::Z
    } else {
        glam::DVec3::X
    };
    // Right-handed: k1 × k2 = c.
    let k1 = helper.cross(c).normalize();
    let k2 = c.cross(k1);
    let big_r = f64::from(radius);
    let a = f64::from(angular_radius);
    let omega = (big_r * a.sin() * std::f64::consts::FRAC_PI_8.cos()) as f32;
    let sphere_c = centre.as_dvec3();
    let p0 = sphere_c + c * big_r;
    let mut s = octasplat_format::Splat {
        centre: p0.as_vec3().to_array(),
        frame: [
            k1.as_vec3().to_array(),
            k2.as_vec3().to_array(),
            c.as_vec3().to_array(),
        ],
        omega: [omega; 4],
        ..Default::default()
    };
    s.normals[0] = s.frame[2];
    for (k, xy) in octasplat_format::ring(s.omega).iter().enumerate() {
        let (x, y) = (f64::from(xy[0]), f64::from(xy[1]));
        let d2 = x * x + y * y;
        let lift = -(big_r - (big_r * big_r - d2).max(0.0).sqrt());
        s.lift[k] = lift as f32;
        let v = p0 + k1 * x + k2 * y + c * lift;
        s.normals[k + 1] = ((v - sphere_c) / big_r).normalize().as_vec3().to_array();
    }
    s
}

/// The fine splats of [`sphere_splats`] and a coarse level over the same
/// sphere: every 4th centre with twice the angular radius (about twice ω).
pub fn sphere_levels(
    n: usize,
    centre: Vec3,
    radius: f32,
    angular_radius: f32,
) -> (Vec<octasplat_format::Splat>, Vec<octasplat_format::Splat>) {
    let fine = sphere_splats(n, centre, radius, angular_radius);
    let coarse = (0..n)
        .step_by(4)
        .map(|i| sphere_splat(i, n, centre, radius, 2.0 * angular_radius))
        .collect();
    (fine, coarse)
}

/// Write a small two-level hierarchy to `path` with the format crate's
/// writer: the `fine` splats in Morton order as leaves (level 0) of at most
/// `leaf_size` splats, under one root (level 1) made of the `coarse`
/// splats. With `coarse` empty, `fine` is written as one single node.
/// When `options` declares the `rgba8` attribute, every splat gets
/// `color(splat)` (sRGB, straight alpha); other attributes are zero.
pub fn write_splat_file(
    path: &Path,
    fine: &[octasplat_format::Splat],
    coarse: &[octasplat_format::Splat],
    leaf_size: usize,
    options: octasplat_format::WriterOptions,
    color: impl Fn(&octasplat_format::Splat) -> [u8; 4],
) -> Result<octasplat_format::WriteSummary, octasplat_format::FormatError> {
    use octasplat_format::NodeId;
    let mut options = options;
    if options.metadata.is_empty() {
        options.metadata = r#"{"generator":"octasplat_player::check"}"#.into();
    }
    let mut w = octasplat_format::SplatWriter::create(path, options)?;
    let stride = w.attribute_stride();
    let color_at = w.attribute_offset(octasplat_format::attr::RGBA8);
    let attrs = |splats: &[octasplat_format::Splat]| {
        let mut out = vec![0u8; stride * splats.len()];
        if let Some(o) = color_at {
            for (j, s) in splats.iter().enumerate() {
                out[j * stride + o..j * stride + o + 4].copy_from_slice(&color(s));
            }
        }
        out
    };
    let error = |splats: &[octasplat_format::Splat]| {
        splats
            .iter()
            .flat_map(|s| s.omega)
            .fold(f32::MIN_POSITIVE, f32::max)
    };
    if coarse.is_empty() {
        w.add_node(0, error(fine), fine, &attrs(fine), &[])?;
        return w.finish();
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for s in fine {
        for a in 0..3 {
            lo[a] = lo[a].min(s.centre[a]);
            hi[a] = hi[a].max(s.centre[a]);
        }
    }
    let mut order: Vec<usize> = (0..fine.len()).collect();
    order.sort_by_key(|&i| octasplat_format::morton::key(fine[i].centre, lo, hi));
    let mut leaves: Vec<NodeId> = Vec::new();
    for ids in order.chunks(leaf_size.max(1)) {
        let splats: Vec<_> = ids.iter().map(|&i| fine[i]).collect();
        leaves.push(w.add_node(0, error(&splats), &splats, &attrs(&splats), &[])?);
    }
    w.add_node(1, error(coarse), coarse, &attrs(coarse), &leaves)?;
    w.finish()
}

/// Write a multi-level analytic sphere hierarchy to `path`: level 0 is `n`
/// splats of [`sphere_splats`] (angular radius `3 / sqrt(n)`) in Morton
/// order, in leaves of at most `leaf_size`; each coarser level `l` is a fresh
/// Fibonacci sphere of `n / 4^l` splats resized for its spacing (angular
/// radius `2^l × 3 / sqrt(n)`), split among parents of up to 4 consecutive
/// nodes of the level below: a parent holds the coarse splats whose centres
/// lie in its children's box grown by one coarse splat radius (so parents
/// cover their children's surface; neighbours may share a splat). Levels are
/// added until one node (the root) remains. Returns the write summary and
/// the number of splats at each level (finest first). `fill(splat, record)`
/// writes each splat's attribute record (`attribute_stride` bytes, zeroed).
pub fn write_sphere_hierarchy(
    path: &Path,
    n: usize,
    centre: Vec3,
    radius: f32,
    leaf_size: usize,
    options: octasplat_format::WriterOptions,
    fill: impl Fn(&octasplat_format::Splat, &mut [u8]),
) -> Result<(octasplat_format::WriteSummary, Vec<u64>), octasplat_format::FormatError> {
    use octasplat_format::{NodeId, Splat};
    let mut options = options;
    if options.metadata.is_empty() {
        options.metadata =
            r#"{"generator":"octasplat_player::check::write_sphere_hierarchy"}"#.into();
    }
    let mut w = octasplat_format::SplatWriter::create(path, options)?;
    let stride = w.attribute_stride();
    let attrs = |splats: &[Splat]| {
        let mut out = vec![0u8; stride * splats.len()];
        if stride > 0 {
            for (s, rec) in splats.iter().zip(out.chunks_exact_mut(stride)) {
                fill(s, rec);
            }
        }
        out
    };
    let error = |splats: &[Splat]| {
        splats
            .iter()
            .flat_map(|s| s.omega)
            .fold(f32::MIN_POSITIVE, f32::max)
    };
    let bbox = |splats: &[Splat]| {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for s in splats {
            lo = lo.min(Vec3::from(s.centre));
            hi = hi.max(Vec3::from(s.centre));
        }
        (lo, hi)
    };
    let a0 = 3.0 / (n as f32).sqrt();
    let fine = sphere_splats(n, centre, radius, a0);
    let (lo, hi) = bbox(&fine);
    let mut order: Vec<usize> = (0..fine.len()).collect();
    order.sort_by_key(|&i| octasplat_format::morton::key(fine[i].centre, lo.into(), hi.into()));
    let mut per_level = vec![fine.len() as u64];
    // (id, box of the centres it covers)
    let mut prev: Vec<(NodeId, Vec3, Vec3)> = Vec::new();
    for ids in order.chunks(leaf_size.max(1)) {
        let splats: Vec<Splat> = ids.iter().map(|&i| fine[i]).collect();
        let (l, h) = bbox(&splats);
        let id = w.add_node(0, error(&splats), &splats, &attrs(&splats), &[])?;
        prev.push((id, l, h));
    }
    let mut level = 0u8;
    while prev.len() > 1 {
        level += 1;
        let nl = (n >> (2 * u32::from(level))).max(16);
        let a = a0 * f32::from(1u16 << level.min(15));
        let coarse = sphere_splats(nl, centre, radius, a.min(1.0));
        let margin = radius * a.min(1.0);
        let mut next = Vec::new();
        let mut total = 0u64;
        for group in prev.chunks(4) {
            let mut l = Vec3::splat(f32::INFINITY);
            let mut h = Vec3::splat(f32::NEG_INFINITY);
            for &(_, gl, gh) in group {
                l = l.min(gl);
                h = h.max(gh);
            }
            let (gl, gh) = (l - Vec3::splat(margin), h + Vec3::splat(margin));
            let mut splats: Vec<Splat> = coarse
                .iter()
                .filter(|s| {
                    let c = Vec3::from(s.centre);
                    c.cmpge(gl).all() && c.cmple(gh).all()
                })
                .copied()
                .collect();
            if splats.is_empty() {
                let mid = (l + h) * 0.5;
                let nearest = coarse
                    .iter()
                    .min_by(|p, q| {
                        let dp = (Vec3::from(p.centre) - mid).length_squared();
                        let dq = (Vec3::from(q.centre) - mid).length_squared();
                        dp.total_cmp(&dq)
                    })
                    .copied()
                    .into_iter();
                splats.extend(nearest);
            }
            total += splats.len() as u64;
            let children: Vec<NodeId> = group.iter().map(|g| g.0).collect();
            let id = w.add_node(level, error(&splats), &splats, &attrs(&splats), &children)?;
            next.push((id, l, h));
        }
        per_level.push(total);
        prev = next;
    }
    Ok((w.finish()?, per_level))
}
