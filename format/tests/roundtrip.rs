//! Write → parse → verify → decode round trips, error bounds, determinism.

use common::*;
use octasplat_format::{AlignedBytes, Splat, SplatFile, UpAxis, attr};
use octasplat_testkit as common;
use proptest::prelude::*;

fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d: f64 = (0..3).map(|i| f64::from(a[i]) * f64::from(b[i])).sum();
    let la: f64 = (0..3).map(|i| f64::from(a[i]).powi(2)).sum::<f64>().sqrt();
    let lb: f64 = (0..3).map(|i| f64::from(b[i]).powi(2)).sum::<f64>().sqrt();
    (d / la / lb).clamp(-1.0, 1.0).acos().to_degrees()
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3)
        .map(|i| (f64::from(a[i]) - f64::from(b[i])).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Worst errors of the decoded file against the written splats:
/// (vertex error / model diagonal, vertex error / splat radius, normal degrees).
/// The splat indices of file node `i`, found by level and first centre.
fn node_indices<'h>(
    file: &SplatFile,
    i: usize,
    splats: &[Splat],
    held: &'h [(u8, Vec<usize>)],
) -> &'h [usize] {
    let n = file.nodes()[i];
    let first = file.node_splats(i).next().unwrap();
    &held
        .iter()
        .find(|(l, h)| {
            *l == n.level
                && h.len() == n.splat_count as usize
                && dist(splats[h[0]].centre, first.centre) < 1e-3
        })
        .expect("node found")
        .1
}

fn errors(file: &SplatFile, splats: &[Splat], held: &[(u8, Vec<usize>)]) -> (f64, f64, f64) {
    let (lo, hi) = file.bounds();
    let diag = dist(lo, hi);
    // Writer order → file order: match nodes by their first splat's bytes.
    let mut worst = (0f64, 0f64, 0f64);
    let mut seen = 0;
    for i in 0..file.node_count() {
        let decoded: Vec<Splat> = file.node_splats(i).collect();
        let idx = node_indices(file, i, splats, held);
        for (d, &k) in decoded.iter().zip(idx) {
            let s = &splats[k];
            let r = f64::from(s.radius());
            for (a, b) in s.vertices().iter().zip(d.vertices()) {
                let e = dist(*a, b);
                worst.0 = worst.0.max(e / diag);
                worst.1 = worst.1.max(e / r);
            }
            for (a, b) in s.normals.iter().zip(d.normals) {
                worst.2 = worst.2.max(angle_deg(*a, b));
            }
            seen += 1;
        }
    }
    assert_eq!(seen as u64, file.splat_count());
    worst
}

#[test]
fn decoded_splats_meet_the_error_bounds() {
    let (_dir, path) = octasplat_testkit::temp_path("e.osplat");
    // 20 000 splats of radius ~1/100 of a unit cube: like a 10⁴-point scan.
    let splats = random_splats(7, 20_000, 0.5, 0.005);
    let (summary, held) = write_tree(&path, &splats, 2048, true, [0.0; 3]);
    let bytes = AlignedBytes::read(&path).unwrap();
    let file = SplatFile::parse(bytes.bytes()).unwrap();
    file.verify().unwrap();
    assert_eq!(summary.splat_count, file.splat_count());
    let (vd, vr, nd) = errors(&file, &splats, &held);
    println!(
        "worst vertex error: {vd:.3e} of the diagonal, {vr:.3e} of the radius; normal {nd:.4}°"
    );
    assert!(
        vd <= 1e-5,
        "vertex error {vd:e} of the bounding-box diagonal"
    );
    assert!(vr <= 0.01, "vertex error {vr:e} of the splat radius");
    assert!(nd <= 0.5, "normal error {nd}°");
}

#[test]
fn attributes_and_header_fields_round_trip() {
    let (_dir, path) = octasplat_testkit::temp_path("a.osplat");
    let splats = random_splats(3, 700, 1.0, 0.02);
    let origin = [515_000.25, 4_200_000.5, -12.0];
    let (_, held) = write_tree(&path, &splats, 100, true, origin);
    let bytes = AlignedBytes::read(&path).unwrap();
    let file = SplatFile::parse(bytes.bytes()).unwrap();
    file.verify().unwrap();
    assert_eq!(file.origin(), origin);
    assert_eq!(file.up_axis(), UpAxis::PosZ);
    assert_eq!(file.version(), (2, 0));
    assert_eq!(file.attribute_stride(), 8);
    let names: Vec<&str> = file.attributes().iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        ["rgba8", "intensity", "classification", "return_number"]
    );
    assert!(file.metadata().contains("format tests"));
    let rgba = file.attribute(attr::RGBA8).unwrap().clone();
    let int = file.attribute(attr::INTENSITY).unwrap().clone();
    for i in 0..file.node_count() {
        let idx = node_indices(&file, i, &splats, &held);
        for (j, &k) in idx.iter().enumerate() {
            let rec = lidar_record(k);
            assert_eq!(file.splat_attribute(i, j, &rgba).unwrap(), &rec[0..4]);
            assert_eq!(file.splat_attribute(i, j, &int).unwrap(), &rec[4..6]);
        }
    }
}

#[test]
fn tree_is_root_first_breadth_first_with_levels_and_cuts() {
    let bytes = tree_bytes(1000, 64, false, 11);
    let aligned = AlignedBytes::from_slice(&bytes);
    let file = SplatFile::parse(aligned.bytes()).unwrap();
    // 16 leaves → 4 → 1: three levels, 21 nodes.
    assert_eq!(file.node_count(), 21);
    assert_eq!(file.level_count(), 3);
    let nodes = file.nodes();
    assert_eq!(nodes[0].level, 2);
    assert!(
        nodes.windows(2).all(|w| w[0].level >= w[1].level),
        "breadth first"
    );
    assert!(
        nodes
            .windows(2)
            .all(|w| w[0].data_offset < w[1].data_offset)
    );
    let levels = file.levels();
    assert_eq!(
        levels.iter().map(|l| l.nodes).collect::<Vec<_>>(),
        [16, 4, 1]
    );
    assert_eq!(levels[0].splats, 1000);
    assert_eq!(file.level_cut(0).len(), 16);
    assert_eq!(file.level_cut(1).len(), 4);
    assert_eq!(file.level_cut(2), [0]);
    assert_eq!(file.level_cut(9), [0]);
    // Every cut covers each leaf exactly once.
    let parents = file.parents();
    for l in 0..3 {
        let cut = file.level_cut(l);
        for leaf in file.level_cut(0) {
            let mut n = Some(leaf as u32);
            let mut hits = 0;
            while let Some(i) = n {
                hits += cut.contains(&(i as usize)) as usize;
                n = parents[i as usize];
            }
            assert_eq!(hits, 1, "level {l}, leaf {leaf}");
        }
    }
    // The root's data come right after the node table: a prefix is the coarse model.
    let root_end = nodes[0].data_offset as usize + nodes[0].splat_count as usize * 56;
    assert!(root_end < bytes.len() / 2);
}

#[test]
fn identical_input_gives_identical_bytes() {
    assert_eq!(tree_bytes(500, 50, true, 5), tree_bytes(500, 50, true, 5));
    assert_ne!(tree_bytes(500, 50, true, 5), tree_bytes(500, 50, true, 6));
}

#[test]
fn flat_splat_decodes_exactly_flat() {
    let s = Splat {
        centre: [0.1, 0.2, 0.3],
        frame: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        omega: [0.01; 4],
        lift: [0.0; 8],
        normals: [[0.0, 0.0, 1.0]; 9],
    };
    let r = octasplat_format::SplatRecord::encode(&s, [0.0; 3], [1.0; 3]);
    let d = r.decode([0.0; 3], [1.0; 3]);
    assert_eq!(d.lift, [0.0; 8]);
    assert_eq!(d.normals, [[0.0, 0.0, 1.0]; 9]);
    assert_eq!(d.frame, s.frame);
}

#[test]
fn writer_refuses_what_it_cannot_encode() {
    use octasplat_format::{FormatError, SplatWriter, WriterOptions};
    let (dir, path) = octasplat_testkit::temp_path("x.osplat");
    let mut rng = Rng(1);
    let good = random_splat(&mut rng, 1.0, 0.02);
    let mut w = SplatWriter::create(&path, WriterOptions::default()).unwrap();
    let mut nan = good;
    nan.centre[1] = f32::NAN;
    assert!(matches!(
        w.add_node(0, 1.0, &[nan], &[], &[]),
        Err(FormatError::InvalidSplat { .. })
    ));
    let mut away = good;
    away.normals[3] = away.frame[2].map(|c| -c);
    assert!(matches!(
        w.add_node(0, 1.0, &[away], &[], &[]),
        Err(FormatError::InvalidSplat { .. })
    ));
    assert!(w.add_node(0, 1.0, &[], &[], &[]).is_err(), "empty node");
    let a = w.add_node(0, 1.0, &[good], &[], &[]).unwrap();
    assert!(
        w.add_node(0, 2.0, &[good], &[], &[a]).is_err(),
        "child level not below"
    );
    let b = w.add_node(0, 1.0, &[good], &[], &[]).unwrap();
    // Two roots.
    let err = w.finish().unwrap_err();
    assert!(
        err.to_string().contains("2 nodes without a parent"),
        "{err}"
    );
    assert!(!path.exists(), "no output after a failed write");
    let _ = b;
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no temporary files left"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn round_trip(n in 1usize..400, leaf in 1usize..120, attrs: bool, seed: u64) {
        let (_dir, path) = octasplat_testkit::temp_path("p.osplat");
        let splats = random_splats(seed, n, 10.0, 0.3);
        let (summary, held) = write_tree(&path, &splats, leaf, attrs, [0.5, 0.25, 0.125]);
        let bytes = AlignedBytes::read(&path).unwrap();
        let file = SplatFile::parse(bytes.bytes()).unwrap();
        file.verify().unwrap();
        prop_assert_eq!(file.file_len(), summary.file_len);
        prop_assert_eq!(file.node_count() as u32, summary.node_count);
        let (_, vr, nd) = errors(&file, &splats, &held);
        prop_assert!(vr <= 0.01, "vertex error {} of the radius", vr);
        prop_assert!(nd <= 0.5, "normal error {}", nd);
    }
}
