//! The paper's Figure 6, measured and kept: curved octagons render closer to
//! the reference mesh than flat splats in every view, with (almost) no holes.
//!
//! Part of the extra suite (`--features shared-data`): it needs the real
//! scans in `../shared/data` and fails, naming the missing file, without them.
//! Renders on the CPU adapter (lavapipe) when one exists.
#![cfg(feature = "shared-data")]

use octasplat::quality::{CaseScores, HarnessOptions, Variant, harness};
use octasplat_bake::BakeOptions;
use octasplat_player::GpuOptions;
use std::path::PathBuf;

/// Largest hole fraction allowed for curved octagons at the default bake (0.05%).
const MAX_HOLES: f64 = 0.0005;

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data")
}

fn options() -> HarnessOptions {
    HarnessOptions {
        size: 256,
        gpu: GpuOptions {
            prefer_cpu: true,
            validation: false,
        },
    }
}

fn run(case: harness::Case) -> CaseScores {
    let name = case.name.clone();
    let (_prepared, scores) = harness::measure(&case, &options())
        .unwrap_or_else(|e| panic!("quality harness on {name} failed: {e}"));
    for w in &scores.views {
        for (v, s) in &w.scores {
            eprintln!(
                "{name} {} {:>6}: holes {:.4}% blobs {:.3}% PSNR {:.2} dB SSIM {:.4} normals {:.2}° (p95 {:.2}°)",
                w.view,
                v.name(),
                s.hole_fraction * 100.0,
                s.blob_fraction * 100.0,
                s.psnr_db,
                s.ssim,
                s.normal_mean_deg,
                s.normal_p95_deg
            );
        }
    }
    scores
}

fn assert_curved_beats_flat(scores: &CaseScores) {
    assert_eq!(scores.views.len(), 6, "six views");
    for w in &scores.views {
        let c = w.of(Variant::Curved).expect("curved scores");
        let f = w.of(Variant::Flat).expect("flat scores");
        assert!(
            c.object_pixels > 5_000,
            "{} {}: the object covers only {} px",
            scores.case,
            w.view,
            c.object_pixels
        );
        // Each metric: whether curved is better, and both values.
        let better = |what: &str, is_better: bool, curved: f64, flat: f64| {
            assert!(
                is_better,
                "{} {}: curved {what} {curved:.4} is not better than flat {flat:.4}",
                scores.case, w.view
            );
        };
        better("PSNR (dB)", c.psnr_db > f.psnr_db, c.psnr_db, f.psnr_db);
        better("SSIM", c.ssim > f.ssim, c.ssim, f.ssim);
        let (curved_deg, flat_deg) = (c.normal_mean_deg, f.normal_mean_deg);
        let closer = curved_deg < flat_deg;
        better(
            "mean normal error to the mesh's (°)",
            closer,
            curved_deg,
            flat_deg,
        );
    }
}

fn assert_few_holes(scores: &CaseScores) {
    for w in &scores.views {
        let c = w.of(Variant::Curved).expect("curved scores");
        assert!(
            c.hole_fraction <= MAX_HOLES,
            "{} {}: curved octagons leave {:.4}% of the silhouette uncovered (max {:.2}%)",
            scores.case,
            w.view,
            c.hole_fraction * 100.0,
            MAX_HOLES * 100.0
        );
    }
}

/// Measure `case`: curved octagons beat flat splats in every view and leave few holes.
fn assert_curved_beats_flat_with_few_holes(case: harness::Case) {
    let scores = run(case);
    assert_curved_beats_flat(&scores);
    assert_few_holes(&scores);
}

#[test]
fn bunny_curved_octagons_beat_flat_splats_in_every_view() {
    let case = harness::bunny(&data(), &BakeOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_curved_beats_flat_with_few_holes(case);
}

#[test]
fn igea_curved_octagons_beat_flat_splats_in_every_view() {
    let case = harness::igea(&data(), &BakeOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_curved_beats_flat_with_few_holes(case);
}

#[test]
fn reference_meshes_read_as_their_provenance_says() {
    use octasplat::quality::Mesh;
    let bunny =
        Mesh::read_ply(&data().join("bunny/bun_zipper.ply")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(bunny.positions.len(), 35_947);
    assert_eq!(bunny.triangles.len(), 69_451);
    assert_eq!(
        bunny.used_vertices().len(),
        34_834,
        "PROVENANCE.md: 34,834 vertices used by the faces"
    );
    // Averaged normals of a consistently wound mesh: no used vertex cancels out.
    let normals = bunny.vertex_normals();
    let zero = bunny
        .used_vertices()
        .iter()
        .filter(|&&i| normals[i as usize] == [0.0; 3])
        .count();
    assert_eq!(zero, 0, "{zero} used vertices have no normal");

    let igea = Mesh::read_ply(&data().join("igea/igea.ply")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(igea.positions.len(), 134_345);
    // A closed-ish surface of n vertices has about 2n triangles.
    let t = igea.triangles.len() as f64 / igea.positions.len() as f64;
    assert!(
        (1.8..2.1).contains(&t),
        "{} triangles for {} vertices",
        igea.triangles.len(),
        igea.positions.len()
    );
}
