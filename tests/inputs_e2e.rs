//! Issue 6 end to end, on data generated in temporary directories (runs on a fresh clone):
//! georeferenced precision, per-scan viewpoints of merged scans, colour from every
//! format to the exported PLY and the splat file, and clear errors for truncated and
//! mislabelled files. Every case goes through `octasplat_bake::bake_files` (what
//! `octabake bake` calls), the `octabake verify` and `octabake export` commands and a
//! read-back.

use octasplat_testkit as common;

use common::*;
use octasplat_bake::io::InputFormat;
use octasplat_bake::{BakeOptions, Orient, bake_files};
use std::path::{Path, PathBuf};

/// A 40 × 40 grid, 1 mm apart (in `unit` units per metre), on the tilted plane
/// `z = 0.5 x + 0.3 y` around `base`, every point on the LAS `scale` grid relative
/// to `offset` (so the LAS file stores exactly these values).
fn georef_grid(base: [f64; 3], offset: [f64; 3], unit: f64, scale: f64) -> Vec<[f64; 3]> {
    let spacing = 0.001 * unit;
    let mut pts = Vec::new();
    for j in 0..40 {
        for i in 0..40 {
            let (x, y) = (i as f64 * spacing, j as f64 * spacing);
            let local = [x, y, 0.5 * x + 0.3 * y];
            pts.push([0, 1, 2].map(|a| {
                let steps = ((base[a] + local[a] - offset[a]) / scale).round();
                offset[a] + steps * scale
            }));
        }
    }
    pts
}

/// Largest distance from an exported centre to its nearest input point.
fn max_nearest(export: &[Vtx], input: &[[f64; 3]]) -> f64 {
    export
        .iter()
        .map(|v| nearest(input, v.p).1)
        .fold(0.0, f64::max)
}

/// The largest error that keeping these coordinates in f32 would cause: what the
/// precision checks must be far below for them to mean anything.
fn f32_loss(pts: &[[f64; 3]]) -> f64 {
    pts.iter()
        .flat_map(|p| p.iter().map(|&v| (v - f64::from(v as f32)).abs()))
        .fold(0.0, f64::max)
}

/// `octabake info` (JSON and text) restores the world frame: the origin lies inside the
/// input's box, and the world bounds enclose the input with at most `margin` to spare.
fn assert_info_world_bounds(b: &Baked, input: &[[f64; 3]], margin: f64, what: &str) {
    let (lo, hi) = bbox(input);
    let file = b.splat_path.as_os_str();
    let json = octabake_ok(&[
        std::ffi::OsStr::new("info"),
        std::ffi::OsStr::new("--json"),
        file,
    ]);
    let v: serde_json::Value =
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("{what}: info --json: {e}\n{json}"));
    let vec3 =
        |x: &serde_json::Value| -> [f64; 3] { [0, 1, 2].map(|a| x[a].as_f64().expect("number")) };
    // serde_json's default float parsing may be 1 ulp off (about 1e-10 at 1e6).
    let origin = vec3(&v["origin"]);
    let ulps = |x: [f64; 3], y: [f64; 3]| {
        (0..3).all(|a| (x[a] - y[a]).abs() <= 4.0 * f64::EPSILON * x[a].abs())
    };
    assert!(
        ulps(origin, b.origin),
        "{what}: info origin {origin:?} vs file {:?}",
        b.origin
    );
    assert_eq!(b.origin, b.summary.origin, "{what}: summary origin");
    let origin = b.origin;
    let world = |l: [f32; 3]| [0, 1, 2].map(|a| origin[a] + f64::from(l[a]));
    let (wmin, wmax) = (world(b.bounds.0), world(b.bounds.1));
    assert!(ulps(vec3(&v["bounds_world"]["min"]), wmin), "{what}: {v}");
    assert!(ulps(vec3(&v["bounds_world"]["max"]), wmax), "{what}: {v}");
    for a in 0..3 {
        assert!(
            lo[a] <= origin[a] && origin[a] <= hi[a],
            "{what}: origin {origin:?} outside the input box"
        );
        assert!(
            wmin[a] <= lo[a] + 1e-6 && wmin[a] >= lo[a] - margin,
            "{what}: world min {wmin:?} vs input min {lo:?} (axis {a})"
        );
        assert!(
            wmax[a] >= hi[a] - 1e-6 && wmax[a] <= hi[a] + margin,
            "{what}: world max {wmax:?} vs input max {hi:?} (axis {a})"
        );
    }
    let text = octabake_ok(&[std::ffi::OsStr::new("info"), file]);
    assert!(
        text.contains(&format!("{origin:?}")),
        "{what}: info text lacks the origin:\n{text}"
    );
    assert!(
        text.contains(&format!("bounds (world):  {wmin:?} .. {wmax:?}")),
        "{what}:\n{text}"
    );
}

#[test]
fn georeferenced_las_and_laz_at_1e6_lose_no_precision() {
    let dir = tempfile::tempdir().unwrap();
    let scale = 0.0001;
    // Metres, and US survey feet (3.2808333 ft per metre: a 1 mm grid is 0.00328 ft).
    for (units, unit) in [("metres", 1.0), ("feet", 3.280_833_333_333)] {
        let base = [1e6 * unit, 2e6 * unit, 1e6 * unit];
        let offset = base.map(f64::round);
        let pts = georef_grid(base, offset, unit, scale);
        let loss = f32_loss(&pts);
        assert!(
            loss > 0.01 * unit.min(1.0),
            "{units}: f32 would lose only {loss}"
        );
        for compressed in [false, true] {
            let name = format!("grid-{units}.{}", if compressed { "laz" } else { "las" });
            let path = dir.path().join(&name);
            write_las(&path, &pts, None, scale, offset, compressed);
            let b = bake_verify_export(&[path], dir.path(), &name, &opts());
            b.assert_count(&name);
            assert_eq!(b.summary.points.read, pts.len() as u64, "{name}");
            let worst = max_nearest(&b.export, &pts);
            eprintln!(
                "{name}: worst exported centre {worst:.3e} {units} from an input point; f32 would lose {loss:.3e}"
            );
            // 1e-4 units: the LAS resolution itself; f32 world coordinates would be off by ~3e-2.
            assert!(
                worst < 1e-4,
                "{name}: an exported centre is {worst} {units} from every input point"
            );
            // The splat file's own (local f32 + f64 origin) centres agree with the export.
            for (s, v) in b.splats.iter().zip(&b.export) {
                assert!(
                    dist2(s.p, v.p) < 1e-18,
                    "{name}: file {:?} vs export {:?}",
                    s.p,
                    v.p
                );
            }
            assert_info_world_bounds(&b, &pts, 20.0 * 0.001 * unit, &name);
        }
    }
}

#[test]
fn georeferenced_double_ply_sphere_at_1e6_loses_no_precision() {
    let dir = tempfile::tempdir().unwrap();
    let centre = [1e6 + 0.123_456_7, 2e6 - 0.456_789_1, 1e6 + 0.789_012_3];
    let pts: Vec<[f64; 3]> = fibonacci_sphere(3000, centre, 0.05)
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    let loss = f32_loss(&pts);
    for binary in [true, false] {
        let name = format!("sphere-{}.ply", if binary { "bin" } else { "ascii" });
        let path = dir.path().join(&name);
        write_ply(&path, &pts, None, binary, true);
        let b = bake_verify_export(&[path], dir.path(), &name, &opts());
        b.assert_count(&name);
        assert_eq!(
            b.export.len(),
            pts.len(),
            "{name}: nothing merged or removed"
        );
        let worst = max_nearest(&b.export, &pts);
        eprintln!(
            "{name}: worst exported centre {worst:.3e} m from an input point; f32 would lose {loss:.3e}"
        );
        assert!(worst < 1e-5, "{name}: worst {worst}");
        assert!(
            loss > 1e3 * 1e-5,
            "f32 loss {loss} must dwarf the tolerance"
        );
        // Radius preserved to 1e-4 relative (the cubic MLS projection of the centre, not
        // the coordinates, sets this): the local frame kept the shape.
        let worst_r = b
            .export
            .iter()
            .map(|v| (dist2(v.p, centre).sqrt() - 0.05).abs())
            .fold(0.0, f64::max);
        assert!(worst_r < 5e-6, "{name}: radius off by {worst_r}");
        assert_info_world_bounds(&b, &pts, 0.02, &name);
    }
}

/// The merged-scans scene: a unit sphere scanned from two stations outside it (one
/// E57 scan each, the points each station sees), and a flat patch below it, a PLY
/// scanned from further below. Returns (inputs, points with their scanner).
struct Scene {
    /// Every input point and the scanner that saw it.
    labelled: Vec<([f64; 3], [f64; 3])>,
    /// Scanner positions: A, B (E57 poses) and V (the PLY's `--viewpoint`).
    a: [f64; 3],
    b: [f64; 3],
    v: [f64; 3],
    /// Points of the PLY patch.
    patch: usize,
}

fn scene(dir: &Path, separate_e57_files: bool) -> (Vec<PathBuf>, Scene) {
    let c = [2.0, -1.0, 0.5];
    let a = [c[0] + 6.0, c[1] + 0.5, c[2] + 1.0];
    let b = [c[0] - 6.0, c[1] - 0.5, c[2] - 1.0];
    let v = [0.5, -1.0, -9.0];
    let (mut seen_a, mut seen_b) = (Vec::new(), Vec::new());
    for (p, n) in fibonacci_sphere(4000, c, 1.0) {
        let sees = |s: [f64; 3]| {
            let d = [0, 1, 2].map(|k| s[k] - p[k]);
            let l = dist2(s, p).sqrt();
            (0..3).map(|k| n[k] * d[k]).sum::<f64>() / l > 0.15
        };
        if sees(a) {
            seen_a.push(p);
        } else if sees(b) {
            seen_b.push(p);
        }
    }
    // A flat 25 × 25 patch at z = −4, seen from V below it.
    let mut patch = Vec::new();
    for j in 0..25 {
        for i in 0..25 {
            patch.push([i as f64 * 0.04, -1.5 + j as f64 * 0.04, -4.0]);
        }
    }
    let scan_a = E57Scan {
        world: seen_a.clone(),
        rotation: quat([0.0, 0.0, 1.0], 1.0),
        scanner: a,
        rgb: None,
    };
    let scan_b = E57Scan {
        world: seen_b.clone(),
        rotation: quat([1.0, 1.0, 0.0], -2.0),
        scanner: b,
        rgb: None,
    };
    let mut inputs = Vec::new();
    if separate_e57_files {
        let (pa, pb) = (dir.join("a.e57"), dir.join("b.e57"));
        write_e57(&pa, &[scan_a]);
        write_e57(&pb, &[scan_b]);
        inputs.extend([pa, pb]);
    } else {
        let p = dir.join("halves.e57");
        write_e57(&p, &[scan_a, scan_b]);
        inputs.push(p);
    }
    let pp = dir.join("patch.ply");
    write_ply(&pp, &patch, None, true, true);
    inputs.push(pp);
    let mut labelled: Vec<([f64; 3], [f64; 3])> = seen_a.iter().map(|&p| (p, a)).collect();
    labelled.extend(seen_b.iter().map(|&p| (p, b)));
    labelled.extend(patch.iter().map(|&p| (p, v)));
    assert!(
        seen_a.len() > 1200 && seen_b.len() > 1200,
        "{} {}",
        seen_a.len(),
        seen_b.len()
    );
    (
        inputs,
        Scene {
            labelled,
            a,
            b,
            v,
            patch: patch.len(),
        },
    )
}

/// Each splat's own scanner (that of its nearest input point).
fn own_scanners(b: &Baked, s: &Scene) -> Vec<[f64; 3]> {
    let pts: Vec<[f64; 3]> = s.labelled.iter().map(|l| l.0).collect();
    b.export
        .iter()
        .map(|v| {
            let (i, d) = nearest(&pts, v.p);
            assert!(d < 1e-3, "splat {:?} is {d} from every input point", v.p);
            s.labelled[i].1
        })
        .collect()
}

#[test]
fn merged_scans_orient_each_point_towards_its_own_scanner() {
    for separate in [false, true] {
        let dir = tempfile::tempdir().unwrap();
        let (inputs, s) = scene(dir.path(), separate);
        let what = if separate {
            "a.e57 b.e57 patch.ply"
        } else {
            "halves.e57 patch.ply"
        };
        // --viewpoint gives the PLY (which knows no scanner) its scanner; the E57 scans keep their poses.
        let o = BakeOptions {
            recipe: octasplat_bake::Recipe {
                viewpoint: Some(s.v),
                ..opts().recipe
            },
            ..opts()
        };
        let b = bake_verify_export(&inputs, dir.path(), "merged", &o);
        b.assert_count(what);
        assert_eq!(b.summary.params.orient_used, "viewpoint", "{what}");
        assert_eq!(b.summary.points.no_viewpoint, 0, "{what}");
        let own = own_scanners(&b, &s);
        let facing_own: Vec<f64> = b
            .export
            .iter()
            .zip(&own)
            .map(|(v, o)| facing(v.n, v.p, *o))
            .collect();
        let wrong = facing_own
            .iter()
            .filter(|&&d| d.is_nan() || d <= 0.0)
            .count();
        eprintln!(
            "{what}: {} splats, {wrong} not facing their own scanner",
            b.export.len()
        );
        assert_eq!(
            wrong, 0,
            "{what}: {wrong} splats face away from their own scanner"
        );
        // The same normals, from the file itself (format crate), agree.
        for (f, v) in b.splats.iter().zip(&b.export) {
            assert!((0..3).all(|k| (f.n[k] - v.n[k]).abs() < 1e-6));
        }

        // The scene is built so that per-point viewpoints matter: a single shared
        // viewpoint (any of the three scanners) would flip a large share of the splats...
        let n = b.export.len();
        for (name, shared) in [("A", s.a), ("B", s.b), ("V", s.v)] {
            let flipped = b
                .export
                .iter()
                .zip(&facing_own)
                .filter(|(v, own)| (facing(v.n, v.p, shared) > 0.0) != (**own > 0.0))
                .count();
            eprintln!("{what}: one shared viewpoint {name} would misorient {flipped} of {n}");
            assert!(
                flipped * 10 > n,
                "{what}: viewpoint {name} misorients only {flipped} of {n}"
            );
        }
        // ...and the viewpoint-free MST (seeded towards +z) gets the patch seen from below wrong.
        let mst = bake_verify_export(
            &inputs,
            dir.path(),
            "mst",
            &BakeOptions {
                recipe: octasplat_bake::Recipe {
                    orient: Orient::Mst,
                    ..o.recipe.clone()
                },
                ..o.clone()
            },
        );
        let own = own_scanners(&mst, &s);
        let wrong = mst
            .export
            .iter()
            .zip(&own)
            .filter(|(v, o)| facing(v.n, v.p, **o).is_nan() || facing(v.n, v.p, **o) <= 0.0)
            .count();
        eprintln!(
            "{what}: MST misorients {wrong} of {} (patch: {})",
            mst.export.len(),
            s.patch
        );
        assert!(
            wrong * 10 >= s.patch * 9,
            "{what}: MST misorients only {wrong}"
        );

        // Without --viewpoint the PLY's points have none: auto falls back to MST and says so.
        let fallback = bake_files(&inputs, &dir.path().join("fallback.osplat"), &opts()).unwrap();
        assert_eq!(fallback.params.orient_used, "mst", "{what}");
        assert_eq!(fallback.points.no_viewpoint, s.patch as u64, "{what}");
    }
}

/// Every splat's colour, in the exported PLY and in the splat file, is that of its nearest input point.
fn assert_colours(b: &Baked, pts: &[[f64; 3]], rgb: &[[u8; 3]], what: &str) {
    assert!(b.has_color, "{what}");
    assert!(
        b.readback.colors.is_some(),
        "{what}: the exported PLY has no colour"
    );
    let cols = b.readback.colors.as_ref().unwrap();
    for ((v, c), f) in b.export.iter().zip(cols).zip(&b.splats) {
        let (i, d) = nearest(pts, v.p);
        assert!(
            d < 1e-4,
            "{what}: splat {:?} is {d} from every input point",
            v.p
        );
        let want = [rgb[i][0], rgb[i][1], rgb[i][2], 255];
        assert_eq!(*c, want, "{what}: exported colour at {:?}", v.p);
        assert_eq!(f.c, Some(want), "{what}: splat-file colour at {:?}", v.p);
    }
}

#[test]
fn colour_survives_from_ply_pcd_las_and_e57_to_the_export_and_the_splat_file() {
    let dir = tempfile::tempdir().unwrap();
    let pts: Vec<[f64; 3]> = fibonacci_sphere(2000, [0.3, -0.2, 1.1], 0.5)
        .into_iter()
        .map(|(p, _)| f32_exact(p))
        .collect();
    let rgb: Vec<[u8; 3]> = (0..pts.len()).map(color_of).collect();
    let d = dir.path();
    let mut files: Vec<PathBuf> = Vec::new();
    let f = |name: &str| d.join(name);
    write_ply(&f("c-ascii.ply"), &pts, Some(&rgb), false, false);
    write_ply(&f("c-bin.ply"), &pts, Some(&rgb), true, false);
    write_pcd(&f("c-ascii.pcd"), &pts, Some(&rgb), false);
    write_pcd(&f("c-bin.pcd"), &pts, Some(&rgb), true);
    // LAS on a 1e-7 grid: the f32-exact positions round to within 5e-8.
    let las_pts: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| p.map(|v| (v / 1e-7).round() * 1e-7))
        .collect();
    let rgb16: Vec<[u16; 3]> = rgb.iter().map(|c| c.map(|v| u16::from(v) * 257)).collect();
    write_las(&f("c.las"), &las_pts, Some(&rgb16), 1e-7, [0.0; 3], false);
    write_las(&f("c.laz"), &las_pts, Some(&rgb16), 1e-7, [0.0; 3], true);
    write_e57(
        &f("c.e57"),
        &[E57Scan {
            world: pts.clone(),
            rotation: quat([0.2, 1.0, 0.3], 0.7),
            scanner: [0.3, -0.2, 1.1],
            rgb: Some(rgb.clone()),
        }],
    );
    files.extend(
        [
            "c-ascii.ply",
            "c-bin.ply",
            "c-ascii.pcd",
            "c-bin.pcd",
            "c.las",
            "c.laz",
            "c.e57",
        ]
        .map(f),
    );
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let b = bake_verify_export(std::slice::from_ref(path), d, &name, &opts());
        b.assert_count(&name);
        assert_eq!(b.export.len(), pts.len(), "{name}");
        assert_colours(&b, &pts, &rgb, &name);
    }
    // No colour in, no colour out; merging a coloured and an uncoloured file drops it.
    write_ply(&f("plain.ply"), &pts, None, true, false);
    let b = bake_verify_export(&[f("plain.ply")], d, "plain", &opts());
    assert!(!b.has_color);
    assert!(b.readback.colors.is_none() && b.export.iter().all(|v| v.c.is_none()));
    let shifted: Vec<[f64; 3]> = pts.iter().map(|p| [p[0] + 5.0, p[1], p[2]]).collect();
    write_pcd(&f("plain.pcd"), &shifted, None, true);
    let b = bake_verify_export(&[f("c-bin.ply"), f("plain.pcd")], d, "mixed", &opts());
    assert!(!b.has_color);
    assert!(b.readback.colors.is_none());
}

/// `bake_files` on `inputs` fails with an error naming `bad`, and leaves nothing
/// but the inputs in `dir`.
fn assert_fails_cleanly(dir: &Path, inputs: &[PathBuf], bad: &Path, keyword: &str) -> String {
    let before = dir_names(dir);
    let out = dir.join("out.osplat");
    let err = match bake_files(inputs, &out, &opts()) {
        Ok(s) => panic!(
            "{}: baked {} splats instead of failing",
            bad.display(),
            s.points.used
        ),
        Err(e) => e.to_string(),
    };
    eprintln!("{err}");
    assert!(
        err.contains(&bad.display().to_string()),
        "error does not name {}: {err}",
        bad.display()
    );
    assert!(
        err.to_lowercase().contains(keyword),
        "error lacks {keyword:?}: {err}"
    );
    assert!(!out.exists(), "{}: an output file was left", bad.display());
    assert_eq!(dir_names(dir), before, "files left behind");
    err
}

#[test]
fn truncated_and_mislabelled_files_give_errors_naming_the_file_and_no_output() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let pts: Vec<[f64; 3]> = fibonacci_sphere(3000, [0.0; 3], 1.0)
        .into_iter()
        .map(|(p, _)| f32_exact(p))
        .collect();
    let las_pts: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| p.map(|v| (v / 1e-6).round() * 1e-6))
        .collect();
    // Good files of each format.
    write_ply(&d.join("good.ply"), &pts, None, true, false);
    write_las(&d.join("good.las"), &las_pts, None, 1e-6, [0.0; 3], false);
    write_las(&d.join("good.laz"), &las_pts, None, 1e-6, [0.0; 3], true);
    write_pcd(&d.join("good.pcd"), &pts, None, true);
    write_e57(
        &d.join("good.e57"),
        &[E57Scan {
            world: pts.clone(),
            rotation: [1.0, 0.0, 0.0, 0.0],
            scanner: [0.0; 3],
            rgb: None,
        }],
    );
    let bytes = |n: &str| std::fs::read(d.join(n)).unwrap();

    // Mislabelled: the content is recognizably another format than the name says.
    let mislabelled = [
        ("ply-named.las", "good.ply", "ply"),
        ("las-named.ply", "good.las", "las"),
        ("laz-named.pcd", "good.laz", "las"),
        ("e57-named.ply", "good.e57", "e57"),
        ("pcd-named.ply", "good.pcd", "pcd"),
    ];
    for (name, from, actual) in mislabelled {
        let case = tempfile::tempdir().unwrap();
        let bad = case.path().join(name);
        std::fs::write(&bad, bytes(from)).unwrap();
        let err = assert_fails_cleanly(case.path(), std::slice::from_ref(&bad), &bad, "content is");
        assert!(err.contains(&format!("--format {actual}")), "{err}");
        // The override reads it as what it is.
        let o = BakeOptions {
            recipe: octasplat_bake::Recipe {
                format: Some(actual.parse::<InputFormat>().unwrap()),
                ..opts().recipe
            },
            ..opts()
        };
        let s = bake_files(&[bad], &case.path().join("ok.osplat"), &o).unwrap();
        assert_eq!(
            s.points.read,
            pts.len() as u64,
            "{name} with --format {actual}"
        );
    }

    // Truncated: cut inside the point data (E57: also inside its XML section at the end,
    // and on a 1 KiB page boundary, where the page CRCs alone cannot tell).
    let truncated: [(&str, &str, f64, &str); 7] = [
        ("cut.laz", "good.laz", 0.6, "truncated"),
        ("cut.las", "good.las", 0.6, "truncated"),
        ("cut.pcd", "good.pcd", 0.6, "truncated"),
        ("cut.ply", "good.ply", 0.6, "truncated"),
        ("cut.e57", "good.e57", 0.5, "truncated"),
        ("cut-end.e57", "good.e57", 0.98, "truncated"),
        ("cut-page.e57", "good.e57", -0.5, "truncated"),
    ];
    for (name, from, frac, keyword) in truncated {
        let case = tempfile::tempdir().unwrap();
        let b = bytes(from);
        let bad = case.path().join(name);
        let cut = if frac < 0.0 {
            (b.len() as f64 * -frac) as usize / 1024 * 1024
        } else {
            (b.len() as f64 * frac) as usize
        };
        std::fs::write(&bad, &b[..cut]).unwrap();
        assert_fails_cleanly(case.path(), std::slice::from_ref(&bad), &bad, keyword);
        // Merged after a good file, the bad one is still named and nothing is written.
        let good = case
            .path()
            .join(format!("good.{}", from.rsplit('.').next().unwrap()));
        std::fs::write(&good, &b).unwrap();
        assert_fails_cleanly(case.path(), &[good, bad.clone()], &bad, keyword);
    }
    // The good files themselves bake (the failures above are the cuts, not the writers).
    for g in ["good.ply", "good.las", "good.laz", "good.pcd", "good.e57"] {
        let s = bake_files(&[d.join(g)], &d.join(format!("{g}.osplat")), &opts())
            .unwrap_or_else(|e| panic!("{g}: {e}"));
        assert_eq!(s.points.read, pts.len() as u64, "{g}");
    }
}

#[test]
fn skipped_merged_and_outlier_points_are_exactly_what_the_export_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let sphere: Vec<[f64; 3]> = fibonacci_sphere(3000, [1.0, 2.0, 3.0], 1.0)
        .into_iter()
        .map(|(p, _)| f32_exact(p))
        .collect();
    let mut pts = sphere.clone();
    // 40 exact duplicates, 25 NaN pixels (skipped by the reader), 3 isolated points far away.
    pts.extend((0..40).map(|i| sphere[i * 71]));
    pts.extend((0..25).map(|_| [f64::NAN; 3]));
    let far = [[30.0, 2.0, 3.0], [1.0, -40.0, 3.0], [1.0, 2.0, 55.0]];
    pts.extend(far);
    let path = dir.path().join("counts.pcd");
    write_pcd(&path, &pts, None, true);
    let b = bake_verify_export(&[path], dir.path(), "counts", &opts());
    let p = &b.summary.points;
    assert_eq!(p.read, pts.len() as u64);
    assert_eq!(p.skipped_invalid, 25);
    assert_eq!(p.duplicates_merged, 40);
    assert_eq!(p.outliers_removed, 3);
    b.assert_count("counts.pcd");
    assert_eq!(b.export.len(), sphere.len());
    // What was removed is what it should be: no exported centre near the far points.
    for v in &b.export {
        assert!(
            far.iter().all(|f| dist2(*f, v.p) > 1.0),
            "outlier {:?} exported",
            v.p
        );
    }
}

#[test]
fn at_grazing_view_every_splat_still_faces_its_viewpoint() {
    // A rough plane (±3 mm on a 25 mm grid) seen almost edge-on: the MLS gradient tilts
    // some splat normals by more than the ~0.3° between the surface and the view
    // direction, so the bake must refit those in the flipped frame.
    let dir = tempfile::tempdir().unwrap();
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut noise = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut pts = Vec::new();
    for j in 0..40 {
        for i in 0..40 {
            pts.push(f32_exact([
                i as f64 * 0.025,
                j as f64 * 0.025,
                0.006 * noise(),
            ]));
        }
    }
    let path = dir.path().join("grazing.ply");
    write_ply(&path, &pts, None, true, false);
    let v = [6.0, 0.5, 0.03];
    let o = BakeOptions {
        recipe: octasplat_bake::Recipe {
            viewpoint: Some(v),
            ..opts().recipe
        },
        ..opts()
    };
    let b = bake_verify_export(&[path], dir.path(), "grazing", &o);
    b.assert_count("grazing.ply");
    let cos: Vec<f64> = b
        .export
        .iter()
        .map(|x| facing(x.n, x.p, v) / dist2(x.p, v).sqrt())
        .collect();
    let away = cos.iter().filter(|&&c| c.is_nan() || c <= -1e-4).count();
    eprintln!(
        "grazing: {} splats, {away} facing away, {} refitted, min cos {:.2e}",
        cos.len(),
        b.summary.fit.viewpoint_flipped,
        cos.iter().copied().fold(1.0, f64::min)
    );
    assert_eq!(away, 0, "{away} splats face away from the viewpoint");
    assert!(
        b.summary.fit.viewpoint_flipped > 0,
        "the case does not exercise the refit"
    );
}
