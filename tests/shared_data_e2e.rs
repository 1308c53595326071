//! Issue 6 on the real scans: EVERY point file in `../shared/data` (PLY, LAS, LAZ,
//! E57, PCD) bakes through `octasplat_bake::bake_files`, verifies, exports to PLY, and
//! the export holds exactly read − skipped − merged duplicates − removed outliers
//! points; colour reaches the export exactly when the input has it, and the LAS RGB
//! values arrive unchanged. Behind the `shared-data` feature; fails loudly when the
//! data is missing.

#![cfg(feature = "shared-data")]

use octasplat_testkit as common;

use common::*;
use octasplat_bake::BakeOptions;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Every point file under `dir`, recursively, sorted.
fn point_files(dir: &Path) -> Vec<PathBuf> {
    files_under(dir)
        .into_iter()
        .filter(|p| {
            p.extension().and_then(|e| e.to_str()).is_some_and(|ext| {
                ["ply", "las", "laz", "e57", "pcd"].contains(&ext.to_ascii_lowercase().as_str())
            })
        })
        .collect()
}

/// Colour of every splat equals that of its own input point. The default bake moves a
/// splat's centre onto the MLS surface, so this bakes the file again with the centre
/// kept on its input point (`project_center: false`; colour takes the same path) and
/// finds each splat's point within the file's quantization. Returns (splats checked,
/// splats with a single candidate point).
fn check_colours(
    path: &Path,
    input: &[[f64; 3]],
    colors: &[[u8; 4]],
    dir: &Path,
    what: &str,
) -> (usize, usize) {
    let o = BakeOptions {
        recipe: octasplat_bake::Recipe {
            project_center: false,
            ..opts().recipe
        },
        ..opts()
    };
    let b = bake_verify_export(&[path.to_path_buf()], dir, "colour", &o);
    b.assert_count(what);
    let (lo, hi) = bbox(input);
    let diag = dist2(lo, hi).sqrt();
    // Centres are quantized to 2^-21 of a node's box (at most the whole cloud's).
    let tol = 1e-6 * diag;
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    let grid = Grid::new(input, (extent / 200.0).max(tol));
    let cols = b.readback.colors.as_ref().expect("colour");
    let mut unique = 0;
    for (k, v) in b.export.iter().enumerate() {
        let cands = grid.within(v.p, tol);
        assert!(
            !cands.is_empty(),
            "{what}: splat {k} at {:?}: no input point within {tol}",
            v.p
        );
        assert!(
            cands.iter().any(|&i| colors[i] == cols[k]),
            "{what}: splat {k} at {:?} has colour {:?}; its input point(s) have {:?}",
            v.p,
            cols[k],
            cands.iter().map(|&i| colors[i]).collect::<Vec<_>>()
        );
        assert_eq!(
            b.splats[k].c,
            Some(cols[k]),
            "{what}: splat-file colour of splat {k}"
        );
        unique += (cands.len() == 1) as usize;
    }
    std::fs::remove_file(&b.splat_path).unwrap();
    std::fs::remove_file(&b.ply_path).unwrap();
    (b.export.len(), unique)
}

#[test]
fn every_shared_file_bakes_verifies_exports_and_round_trips_its_count() {
    let dir = shared_data_dir();
    let files = point_files(&dir);
    for ext in ["ply", "las", "laz", "e57", "pcd"] {
        assert!(
            files
                .iter()
                .any(|f| f.extension().is_some_and(|e| e == ext)),
            "no .{ext} file in {}",
            dir.display()
        );
    }
    let out = tempfile::tempdir().unwrap();
    let mut coloured = 0;
    for (i, path) in files.iter().enumerate() {
        let rel = path.strip_prefix(&dir).unwrap().display().to_string();
        let t = Instant::now();
        let input = read(path);
        let b = bake_verify_export(
            std::slice::from_ref(path),
            out.path(),
            &format!("f{i}"),
            &opts(),
        );
        let p = &b.summary.points;
        assert_eq!(
            p.read,
            input.positions.len() as u64 + input.skipped_invalid,
            "{rel}: read count"
        );
        b.assert_count(&rel);
        assert!(
            p.used as f64 >= 0.9 * p.read as f64,
            "{rel}: only {} of {} baked",
            p.used,
            p.read
        );
        let has = input.colors.is_some();
        assert_eq!(b.has_color, has, "{rel}: splat-file colour");
        assert_eq!(b.readback.colors.is_some(), has, "{rel}: exported colour");
        let mut note = String::new();
        if let Some(c) = &input.colors {
            let (checked, unique) = check_colours(path, &input.positions, c, out.path(), &rel);
            assert!(
                unique * 10 >= checked * 9,
                "{rel}: only {unique} of {checked} splats match one input point"
            );
            note = format!(
                ", colour checked on all {checked} splats ({unique} with one candidate point)"
            );
            coloured += 1;
        }
        eprintln!(
            "{rel}: read {} skipped {} merged {} outliers {} -> exported {} in {:.2} s{note}",
            p.read,
            p.skipped_invalid,
            p.duplicates_merged,
            p.outliers_removed,
            b.export.len(),
            t.elapsed().as_secs_f64()
        );
        // Free the temporary files as we go.
        std::fs::remove_file(&b.splat_path).unwrap();
        std::fs::remove_file(&b.ply_path).unwrap();
    }
    assert!(coloured >= 1, "no coloured input in the shared data");
}

#[test]
fn raw_bunny_scan_with_viewpoint_at_the_origin_faces_the_origin() {
    let path = shared_data_dir().join("bunny/raw/bun000.ply");
    let out = tempfile::tempdir().unwrap();
    let o = BakeOptions {
        recipe: octasplat_bake::Recipe {
            viewpoint: Some([0.0; 3]),
            ..opts().recipe
        },
        ..opts()
    };
    let b = bake_verify_export(&[path], out.path(), "bun000", &o);
    b.assert_count("bun000");
    assert_eq!(b.summary.params.orient_used, "viewpoint");
    // cos(normal, direction to the origin) of every splat. The v2 file stores normals
    // to 0.28° (hemi-octahedral 9+9 bits in the splat frame, SPEC.md), so a splat seen
    // exactly edge-on may read as cos ≈ −sin(0.28°) = −4.9e-3: the bound below is that
    // precision, not slack.
    let cos: Vec<f64> = b
        .export
        .iter()
        .map(|v| facing(v.n, v.p, [0.0; 3]) / dist2(v.p, [0.0; 3]).sqrt())
        .collect();
    let away: Vec<f64> = cos
        .iter()
        .copied()
        .filter(|&c| c.is_nan() || c <= -0.28f64.to_radians().sin())
        .collect();
    let grazing = cos.iter().filter(|&&c| c <= 0.0).count();
    eprintln!(
        "bun000 --viewpoint 0,0,0: {} splats, {} facing away, {grazing} edge-on within the normal precision, {} refitted",
        b.export.len(),
        away.len(),
        b.summary.fit.viewpoint_flipped
    );
    assert!(
        away.is_empty(),
        "{} splats face away from the origin: cos {away:?}",
        away.len()
    );
    assert!(grazing * 1000 < cos.len(), "{grazing} edge-on splats");
    // The file's own normals agree with the export.
    for (f, v) in b.splats.iter().zip(&b.export) {
        assert!((0..3).all(|k| (f.n[k] - v.n[k]).abs() < 1e-6));
    }
}
