//! Every file in `../shared/data` reads with the point count of its
//! PROVENANCE.md entry (read + reported invalid), with colour exactly where the
//! format has it and coordinates in the documented ranges. Behind the
//! `shared-data` feature; fails loudly when the data is missing.

#![cfg(feature = "shared-data")]

use octasplat_testkit as io_common;

use io_common::{quiet, shared_data_dir};
use octasplat_bake::io;

/// (path under shared/data, points in PROVENANCE.md, has colour, bounds min, bounds max)
type Entry = (&'static str, usize, bool, [f64; 3], [f64; 3]);

const FILES: &[Entry] = &[
    (
        "bunny/bun_zipper.ply",
        35_947,
        false,
        [-0.1, 0.03, -0.07],
        [0.07, 0.19, 0.06],
    ),
    (
        "bunny/bunny_points_34834.ply",
        34_834,
        false,
        [-0.1, 0.03, -0.07],
        [0.07, 0.19, 0.06],
    ),
    (
        "bunny/raw/bun000.ply",
        40_256,
        false,
        [-0.2, -0.2, -0.2],
        [0.2, 0.2, 0.2],
    ),
    (
        "bunny/raw/bun045.ply",
        40_097,
        false,
        [-0.2, -0.2, -0.2],
        [0.2, 0.2, 0.2],
    ),
    (
        "bunny/raw/bun090.ply",
        30_379,
        false,
        [-0.2, -0.2, -0.2],
        [0.2, 0.2, 0.2],
    ),
    (
        "igea/igea.ply",
        134_345,
        false,
        [-1.0, -1.0, -1.0],
        [1.0, 1.0, 1.0],
    ),
    (
        "lidar/autzen_trim.laz",
        110_000,
        true,
        [630_000.0, 840_000.0, 0.0],
        [640_000.0, 860_000.0, 1_000.0],
    ),
    (
        "lidar/simple.las",
        1_065,
        true,
        [630_000.0, 840_000.0, 0.0],
        [640_000.0, 860_000.0, 1_000.0],
    ),
    (
        "lidar/autzen.copc.laz",
        107,
        true,
        [630_000.0, 840_000.0, 0.0],
        [640_000.0, 860_000.0, 1_000.0],
    ),
    (
        "e57/bunnyFloat.e57",
        30_571,
        false,
        [-0.1, -0.1, -0.1],
        [0.19, 0.19, 0.19],
    ),
    (
        "pcd/rs1.pcd",
        289_541,
        false,
        [-5.0, -5.0, 0.0],
        [5.0, 5.0, 5.0],
    ),
    (
        "pcd/milk.pcd",
        13_704,
        false,
        [-5.0, -5.0, 0.0],
        [5.0, 5.0, 5.0],
    ),
];

#[test]
fn every_shared_file_reads_with_its_documented_count() {
    let dir = shared_data_dir();
    for &(rel, count, color, lo, hi) in FILES {
        let path = dir.join(rel);
        let c = io::read(&path, None, &quiet()).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!(
            c.positions.len() as u64 + c.skipped_invalid,
            count as u64,
            "{rel}: read {} + skipped {}",
            c.positions.len(),
            c.skipped_invalid
        );
        assert!(
            c.positions.len() as f64 >= 0.9 * count as f64,
            "{rel}: too many skipped"
        );
        assert_eq!(c.colors.is_some(), color, "{rel}: colour");
        if let Some(cols) = &c.colors {
            assert_eq!(cols.len(), c.positions.len());
            let distinct: std::collections::HashSet<_> = cols.iter().collect();
            assert!(distinct.len() > 10, "{rel}: colour is not constant");
        }
        for p in &c.positions {
            for k in 0..3 {
                assert!(
                    p[k] >= lo[k] && p[k] <= hi[k],
                    "{rel}: point {p:?} outside {lo:?}..{hi:?}"
                );
            }
        }
    }
}

#[test]
fn every_listed_file_is_covered() {
    // A new file in shared/data must get an entry here (and in PROVENANCE.md).
    let dir = shared_data_dir();
    let mut found: Vec<String> = io_common::files_under(&dir)
        .into_iter()
        .filter(|p| {
            io::InputFormat::from_path(p).is_ok()
                && !p.extension().is_some_and(|e| e == "txt" || e == "csv")
        })
        .map(|p| p.strip_prefix(&dir).unwrap().to_string_lossy().into_owned())
        .collect();
    found.sort();
    let mut listed: Vec<String> = FILES.iter().map(|f| f.0.to_string()).collect();
    listed.sort();
    assert_eq!(found, listed);
}

#[test]
fn raw_bunny_scans_merge() {
    let dir = shared_data_dir().join("bunny/raw");
    let paths: Vec<_> = ["bun000.ply", "bun045.ply", "bun090.ply"]
        .iter()
        .map(|f| dir.join(f))
        .collect();
    let c = io::read_all(&paths, None, &quiet()).unwrap();
    assert_eq!(c.positions.len(), 40_256 + 40_097 + 30_379);
    assert_eq!(c.sources, paths);
    assert!(c.viewpoint_index.is_none());
}
