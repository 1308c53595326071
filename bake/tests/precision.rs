//! The v2 precision promises on real bakes (the embedded bunny scan; Igea and
//! the Autzen lidar tile in the `shared-data` suite): every decoded vertex and
//! normal of every node against the baker's own unquantized splats, and every
//! level of the hierarchy alone covering the surface.

#[cfg(feature = "shared-data")]
use octasplat_testkit as io_common;

use octasplat_bake::{BakeOptions, Baked, bake_cloud, bake_cloud_to_file};
use octasplat_format::{AlignedBytes, Splat, SplatFile, attr};
use std::path::Path;

fn bunny() -> octasplat_bake::io::PointCloud {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/bunny.ply");
    octasplat_bake::io::read(&path, None, &|_, _| {}).expect("assets/bunny.ply")
}

fn opts() -> BakeOptions {
    // Small nodes, so the bunny gets several levels.
    octasplat_testkit::opts_with_nodes(4096)
}

/// The default bake (the larger scans get several levels at the default node size).
#[cfg(feature = "shared-data")]
fn default_opts() -> BakeOptions {
    BakeOptions::quiet()
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3)
        .map(|i| (f64::from(a[i]) - f64::from(b[i])).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d: f64 = (0..3).map(|i| f64::from(a[i]) * f64::from(b[i])).sum();
    let la = (0..3).map(|i| f64::from(a[i]).powi(2)).sum::<f64>().sqrt();
    let lb = (0..3).map(|i| f64::from(b[i]).powi(2)).sum::<f64>().sqrt();
    (d / la / lb).clamp(-1.0, 1.0).acos().to_degrees()
}

fn all_splats(b: &Baked) -> impl Iterator<Item = &Splat> {
    b.splats.iter().chain(&b.coarse)
}

#[test]
fn bunny_bake_keeps_the_v2_precision_promises() {
    precision("bunny", &bunny(), &opts(), 3);
}

/// [`precision`] of the default bake of the shared scan `rel` (under ../shared/data),
/// with at least 3 levels.
#[cfg(feature = "shared-data")]
fn shared_scan_precision(name: &str, rel: &str) {
    let path = io_common::shared_data_dir().join(rel);
    let cloud = octasplat_bake::io::read(&path, None, &|_, _| {}).expect(rel);
    precision(name, &cloud, &default_opts(), 3);
}

#[cfg(feature = "shared-data")]
#[test]
fn igea_bake_keeps_the_v2_precision_promises() {
    shared_scan_precision("Igea", "igea/igea.ply");
}

#[cfg(feature = "shared-data")]
#[test]
fn lidar_bake_keeps_the_v2_precision_promises() {
    shared_scan_precision("Autzen lidar", "lidar/autzen_trim.laz");
}

/// Bake `cloud` in memory and to a file, and hold every decoded vertex and
/// normal of the file to the v2 bounds against the in-memory splats.
fn precision(name: &str, cloud: &octasplat_bake::io::PointCloud, o: &BakeOptions, min_levels: u32) {
    let baked = bake_cloud(cloud, o).unwrap();
    for (k, s) in all_splats(&baked).enumerate() {
        assert!(s.invalid().is_none(), "splat {k}: {:?}", s.invalid());
    }
    let (_dir, out) = octasplat_testkit::temp_path("bunny.osplat");
    let summary = bake_cloud_to_file(cloud, &out, o).unwrap();
    let bytes = AlignedBytes::read(&out).unwrap();
    let f = SplatFile::parse(bytes.bytes()).unwrap();
    f.verify().unwrap();
    let order = baked.file_order();
    assert_eq!(order.len(), f.node_count());
    assert!(f.level_count() >= min_levels, "{} levels", f.level_count());
    let (lo, hi) = f.bounds();
    let diag = dist(lo, hi);
    let rgba = f.attribute(attr::RGBA8).cloned();
    let (mut max_abs, mut max_rel, mut max_deg) = (0f64, 0f64, 0f64);
    let (mut max_centre, mut max_ring) = (0f64, 0f64);
    let mut max_small = 0f64;
    // Per level: largest vertex error against the diagonal, and the largest radius.
    let mut per_level = vec![(0f64, 0f64); f.level_count() as usize];
    let mut worst = (0usize, 0usize);
    // The splat with the largest error relative to the diagonal, and its fields' errors.
    let mut worst_abs = (0f64, String::new());
    for (k, &b) in order.iter().enumerate() {
        let n = &f.nodes()[k];
        let want = baked.node_splats(b);
        assert_eq!(n.level, baked.nodes[b].level, "node {k}");
        assert_eq!(n.splat_count as usize, want.len(), "node {k}");
        assert_eq!(
            n.geometric_error, baked.nodes[b].geometric_error,
            "node {k}"
        );
        let colors = baked.node_colors(b);
        for (j, (got, want)) in f.node_splats(k).zip(want).enumerate() {
            let (gv, wv) = (got.vertices(), want.vertices());
            let radius = f64::from(want.radius());
            let pl = &mut per_level[n.level as usize];
            pl.1 = pl.1.max(radius / diag);
            for v in 0..9 {
                let e = dist(gv[v], wv[v]);
                if v == 0 {
                    max_centre = max_centre.max(e / diag);
                } else {
                    max_ring = max_ring.max(e / diag);
                }
                if e / diag > worst_abs.0 {
                    let wmax = want.omega.iter().fold(0f32, |a, &b| a.max(b));
                    let lmax = want.lift.iter().fold(0f32, |a, &b| a.max(b.abs()));
                    let d_omega = (0..4)
                        .map(|i| (got.omega[i] - want.omega[i]).abs())
                        .fold(0f32, f32::max);
                    let d_lift = (0..8)
                        .map(|i| (got.lift[i] - want.lift[i]).abs())
                        .fold(0f32, f32::max);
                    let d_frame = (0..3)
                        .map(|i| angle_deg(got.frame[i], want.frame[i]))
                        .fold(0f64, f64::max);
                    worst_abs = (
                        e / diag,
                        format!(
                            "node {k} level {} splat {j} vertex {v}: radius {:.3e} of the diagonal, \
                             max ω {wmax:.3e}, max |lift| {lmax:.3e} ({:.2} of ω); field errors: \
                             centre {:.3e}, ω {d_omega:.3e}, lift {d_lift:.3e}, frame {d_frame:.4}° \
                             (× radius {:.3e})",
                            n.level,
                            radius / diag,
                            lmax / wmax,
                            dist(got.centre, want.centre),
                            d_frame.to_radians() * radius
                        ),
                    );
                }
                max_abs = max_abs.max(e / diag);
                // SPEC.md "Error bounds": the absolute 1e-5 bound is promised for splats
                // under 8 % of the diagonal (the ring error is ~1.2e-4 of the radius).
                if radius / diag <= 0.08 {
                    max_small = max_small.max(e / diag);
                }
                let pl = &mut per_level[n.level as usize];
                pl.0 = pl.0.max(e / diag);
                if e / radius > max_rel {
                    max_rel = e / radius;
                    worst = (k, j);
                }
                max_deg = max_deg.max(angle_deg(got.normals[v], want.normals[v]));
            }
            if let (Some(a), Some(c)) = (&rgba, colors) {
                assert_eq!(
                    f.splat_attribute(k, j, a).unwrap(),
                    &c[j],
                    "node {k} splat {j}"
                );
            }
        }
    }
    println!(
        "{name}, {} splats in {} nodes over {} levels, {} bytes ({:.2} bytes/splat): \
         vertex error max {max_abs:.3e} of the diagonal (centre {max_centre:.3e}, ring \
         {max_ring:.3e}), {:.4}% of the splat radius (node {}, splat {}), normal {max_deg:.4}°",
        f.splat_count(),
        f.node_count(),
        f.level_count(),
        f.file_len(),
        f.file_len() as f64 / f.splat_count() as f64,
        100.0 * max_rel,
        worst.0,
        worst.1
    );
    println!("largest error against the diagonal: {}", worst_abs.1);
    for (l, (e, r)) in per_level.iter().enumerate() {
        println!("level {l}: vertex error max {e:.3e} of the diagonal, largest radius {r:.3e}");
    }
    assert_eq!(summary.output_bytes, Some(f.file_len()));
    assert!(rgba.is_none() == baked.colors.is_none());
    println!("splats under 8 % of the diagonal: vertex error max {max_small:.3e} of the diagonal");
    assert!(
        max_small <= 1e-5,
        "vertex error {max_small:.3e} of the diagonal on a splat under 8 % of it (per level, \
         error and radius: {per_level:.3?}); largest overall: {}",
        worst_abs.1
    );
    assert!(
        max_rel <= 0.01,
        "vertex error {:.4}% of the radius",
        100.0 * max_rel
    );
    assert!(max_deg <= 0.5, "normal error {max_deg}°");
}

/// Every level shown alone covers the surface: nearly every level-0 point lies on
/// (within the extent of, and close to the plane of) some splat of the level's cut.
/// And every splat of every level is encodable (`Splat::invalid` is `None`).
#[test]
fn every_bunny_level_alone_covers_the_scan() {
    let baked = bake_cloud(&bunny(), &opts()).unwrap();
    for (k, s) in all_splats(&baked).enumerate() {
        assert!(s.invalid().is_none(), "splat {k}: {:?}", s.invalid());
    }
    let top = baked.nodes.last().unwrap().level;
    assert!(top >= 2, "{top}");
    for level in 0..=top {
        // The cut: nodes of this level, and lower nodes without a parent at or below it.
        let mut parent_level = vec![u8::MAX; baked.nodes.len()];
        for n in &baked.nodes {
            for &c in &n.children {
                parent_level[c] = n.level;
            }
        }
        let cut: Vec<&Splat> = (0..baked.nodes.len())
            .filter(|&i| baked.nodes[i].level <= level && parent_level[i] > level)
            .flat_map(|i| baked.node_splats(i))
            .collect();
        let (mut missed, mut tried) = (0usize, 0usize);
        for p in baked.splats.iter().step_by(11).map(|s| s.centre) {
            tried += 1;
            let covered = cut.iter().any(|s| {
                let d = [0, 1, 2].map(|a| p[a] - s.centre[a]);
                let [k1, k2, n] = s.frame;
                let dot = |v: [f32; 3]| d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
                let (x, y, z) = (dot(k1), dot(k2), dot(n));
                let w = s.omega;
                let inside = x <= w[0] && y <= w[1] && -x <= w[2] && -y <= w[3];
                inside && z.abs() <= 0.5 * w.iter().fold(0f32, |a, &b| a.max(b))
            });
            missed += !covered as usize;
        }
        let share = missed as f64 / tried as f64;
        println!(
            "level {level}: {} splats, {missed} of {tried} sampled points uncovered ({:.3}%)",
            cut.len(),
            100.0 * share
        );
        // A CPU proxy for holes: points outside every splat's rectangle-and-slab.
        // The acceptance check is the rendered one (tests/lod_levels.rs: 0 holes at
        // every level against the bunny's mesh); this one guards against levels
        // that stop covering at all. Measured: levels 1 and 2 leave 0.16 % and
        // 1.17 % (the root's 2 165 splats, each tilted to its level-0 normal).
        assert!(
            share < 0.015,
            "level {level}: {:.3}% uncovered",
            100.0 * share
        );
    }
}
