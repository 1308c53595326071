//! Analytic sphere splats and the sphere files the player tests draw (exact
//! lifts and normals, a known silhouette), and the player tests' GPU switch.

use crate::format::attr_desc;
use glam::Vec3;
use octasplat_format::{AttrType, WriterOptions};
use octasplat_player::{GpuOptions, Headless};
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
    sphere_splats(n, centre, radius, 3.0 / (n as f32).sqrt())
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
/// the angular radius; see `write_splat_file`).
pub fn write_sphere(dir: &Path, name: &str, n: usize, colour: Colour, leaf_size: usize) -> PathBuf {
    let centre = SPHERE_CENTRE;
    let (fine, coarse) = sphere_levels(n, centre, SPHERE_RADIUS, 3.0 / (n as f32).sqrt());
    let path = dir.join(name);
    let rgba = attr_desc(octasplat_format::attr::RGBA8, AttrType::U8, 4);
    let attributes = match colour {
        Colour::None => vec![],
        Colour::Rgba8 => vec![rgba],
        Colour::Unaligned => vec![
            attr_desc(octasplat_format::attr::CLASSIFICATION, AttrType::U8, 1),
            rgba,
        ],
    };
    write_splat_file(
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

/// [`write_sphere`] into a fresh temporary directory: (the directory, the file).
pub fn temp_sphere(
    name: &str,
    n: usize,
    colour: Colour,
    leaf_size: usize,
) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("create a temporary directory");
    let path = write_sphere(dir.path(), name, n, colour, leaf_size);
    (dir, path)
}

/// The sphere of [`write_sphere`].
pub const SPHERE_CENTRE: Vec3 = Vec3::new(0.5, -0.25, 2.0);
/// Its radius.
pub const SPHERE_RADIUS: f32 = 1.0;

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
        options.metadata = r#"{"generator":"octasplat_testkit::write_splat_file"}"#.into();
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
        options.metadata = r#"{"generator":"octasplat_testkit::write_sphere_hierarchy"}"#.into();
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

/// Splats of the root of every bench file, whatever its size, so that time
/// to first frame measures what the file's size does, not its root's.
pub const ROOT_SPLATS: usize = 4096;

/// A level-of-detail sphere of `n` leaf splats, streamed to bound memory:
/// leaves of `LEAF` consecutive Fibonacci indices (latitude bands, since the
/// Fibonacci z is monotonic in the index); each parent groups 4 consecutive
/// nodes and holds the coarse level's splats (`max(n / 4^l, ROOT_SPLATS)`,
/// angular radius `3 / sqrt(m)` for `m` splats on the sphere) whose z falls
/// in its children's band grown by one coarse splat radius. Levels are
/// added until one node of exactly [`ROOT_SPLATS`] remains (a level of one
/// node over one child where the grouping alone would stop with a larger
/// root).
pub fn write_lod_sphere(dir: &Path, name: &str, n: usize) -> PathBuf {
    const LEAF: usize = 16_384;
    let path = dir.join(name);
    if path.exists() {
        return path;
    }
    let t = std::time::Instant::now();
    let mut w = octasplat_format::SplatWriter::create(&path, WriterOptions::default()).unwrap();
    let a0 = 3.0 / (n as f32).sqrt();
    let z_of = |i: usize, m: usize| 1.0 - (2.0 * i as f64 + 1.0) / m as f64;
    // (id, z max, z min) per node of the previous level.
    let mut prev = Vec::new();
    let mut buf = Vec::with_capacity(LEAF);
    for start in (0..n).step_by(LEAF) {
        let end = (start + LEAF).min(n);
        buf.clear();
        buf.extend((start..end).map(|i| sphere_splat(i, n, Vec3::ZERO, 1.0, a0)));
        let id = w.add_node(0, a0, &buf, &[], &[]).unwrap();
        prev.push((id, z_of(start, n), z_of(end - 1, n)));
    }
    let mut level = 0u8;
    let mut top = n;
    while prev.len() > 1 || top > ROOT_SPLATS {
        level += 1;
        let m = (n >> (2 * u32::from(level))).max(ROOT_SPLATS);
        top = m;
        let a = (3.0 / (m as f32).sqrt()).min(1.0);
        let mut next = Vec::new();
        for g in prev.chunks(4) {
            let zhi = (g[0].1 + f64::from(a)).min(1.0);
            let zlo = (g[g.len() - 1].2 - f64::from(a)).max(-1.0);
            // z_i = 1 - (2i + 1) / m  =>  i = ((1 - z) m - 1) / 2
            let i0 = (((1.0 - zhi) * m as f64 - 1.0) / 2.0).floor().max(0.0) as usize;
            let i1 = ((((1.0 - zlo) * m as f64 - 1.0) / 2.0).ceil() as usize).min(m - 1);
            buf.clear();
            buf.extend((i0..=i1.max(i0)).map(|i| sphere_splat(i, m, Vec3::ZERO, 1.0, a)));
            let kids: Vec<_> = g.iter().map(|x| x.0).collect();
            let id = w.add_node(level, a, &buf, &[], &kids).unwrap();
            next.push((id, g[0].1, g[g.len() - 1].2));
        }
        prev = next;
    }
    let sum = w.finish().unwrap();
    assert_eq!(top, ROOT_SPLATS.min(n), "root of {}", path.display());
    eprintln!(
        "  wrote {} ({} splats, {} nodes, {} levels, {:.0} MiB) in {:.1} s",
        path.display(),
        sum.splat_count,
        sum.node_count,
        sum.level_count,
        sum.file_len as f64 / (1 << 20) as f64,
        t.elapsed().as_secs_f64()
    );
    path
}

/// Assert that the cut of `lod` keeps the splat `budget`: at most `budget` splats
/// drawn, or the root alone when the root (`root_splats`) exceeds it. `what` names
/// the case in the failure.
pub fn assert_budget_kept(
    lod: &octasplat_player::lod::Lod,
    budget: u64,
    root_splats: u64,
    what: &str,
) {
    if root_splats > budget {
        assert_eq!(lod.draw_list(), &[0], "{what}: root alone");
    } else {
        let drawn = lod.stats().drawn_splats;
        assert!(
            drawn <= budget,
            "{what}: {drawn} splats drawn, budget {budget}"
        );
    }
}

/// A UV sphere mesh with exact radial normals: `rings` × `segs` quads, two
/// triangles each; (positions, normals, triangle indices).
pub fn uv_sphere(
    centre: Vec3,
    r: f32,
    rings: u32,
    segs: u32,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<u32>) {
    let (mut p, mut n, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..=rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segs {
            let ph = std::f32::consts::TAU * j as f32 / segs as f32;
            let d = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
            p.push((centre + d * r).to_array());
            n.push(d.to_array());
        }
    }
    for i in 0..rings {
        for j in 0..segs {
            let a = i * (segs + 1) + j;
            let b = a + segs + 1;
            idx.extend([a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    (p, n, idx)
}
