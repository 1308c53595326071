//! The in-memory bake (`bake_cloud_to_file`, what the Python bindings' `bake` of numpy
//! arrays runs) against the file bake of the same points: the same bytes; and a bake's
//! cancellation and progress reports (`RunOptions::cancel`, `RunOptions::report`).

use octasplat_bake::io::{LidarAttributes, PointCloud};
use octasplat_bake::{BakeError, BakeOptions, ProgressSink, bake_cloud_to_file, bake_files};
use octasplat_testkit::{inputs, opts_with_nodes, temp_path};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// A progress report as the test records it: the stage and the fraction.
type Seen = (String, Option<f64>);

/// A cloud of `pts` named `name` (what the bindings build from arrays).
fn cloud(name: &str, pts: &[[f64; 3]]) -> PointCloud {
    PointCloud {
        positions: pts.to_vec(),
        sources: vec![PathBuf::from(name)],
        ..PointCloud::default()
    }
}

#[test]
fn arrays_bake_to_the_bytes_of_the_same_points_written_to_ply() {
    let (dir, ply) = temp_path("sphere.ply");
    let (pts, colours) = inputs::point_sphere(6000, 11);
    let rgb: Vec<[u8; 3]> = colours.iter().map(|c| [c[0], c[1], c[2]]).collect();
    inputs::write_ply(&ply, &pts, Some(&rgb), true, true);
    let from_file = dir.path().join("file.osplat");
    let opts = opts_with_nodes(1024);
    bake_files(std::slice::from_ref(&ply), &from_file, &opts).unwrap();
    let mut c = cloud("sphere.ply", &pts);
    c.colors = Some(rgb.iter().map(|c| [c[0], c[1], c[2], 255]).collect());
    let from_memory = dir.path().join("memory.osplat");
    bake_cloud_to_file(&c, &from_memory, &opts).unwrap();
    let (a, b) = (
        std::fs::read(&from_file).unwrap(),
        std::fs::read(&from_memory).unwrap(),
    );
    assert!(a.len() > 10_000);
    assert!(a == b, "the in-memory bake differs from the file bake");
}

#[test]
fn a_cloud_named_like_a_lidar_file_bakes_to_the_bytes_of_that_file() {
    let (dir, las) = temp_path("tile.las");
    // On a 1 mm grid, as LAS stores them.
    let (sphere, _) = inputs::point_sphere(5000, 5);
    let pts: Vec<[f64; 3]> = sphere
        .iter()
        .map(|p| p.map(|v| (v * 1000.0).round() / 1000.0))
        .collect();
    inputs::write_las(&las, &pts, None, 0.001, [0.0; 3], false);
    let from_file = dir.path().join("file.osplat");
    let opts = opts_with_nodes(1024);
    bake_files(std::slice::from_ref(&las), &from_file, &opts).unwrap();
    // What the LAS reader gives for point format 1 without attributes set by the
    // writer: intensity 0, class 0, return number as written.
    let read = octasplat_bake::io::read(&las, None, &|_, _| {}).unwrap();
    let mut c = cloud("tile.las", &read.positions);
    let l = read.lidar.clone().unwrap();
    c.lidar = Some(LidarAttributes {
        intensity: l.intensity,
        classification: l.classification,
        return_number: l.return_number,
    });
    let from_memory = dir.path().join("memory.osplat");
    bake_cloud_to_file(&c, &from_memory, &opts).unwrap();
    let a = std::fs::read(&from_file).unwrap();
    assert!(
        a == std::fs::read(&from_memory).unwrap(),
        "the in-memory bake differs"
    );
    let map = octasplat_format::open_file(&from_memory).unwrap();
    assert_eq!(map.file().up_axis(), octasplat_format::UpAxis::PosZ);
}

#[test]
fn a_cancelled_bake_fails_and_leaves_no_file_and_reports_reach_the_sink() {
    let (dir, _) = temp_path("x");
    let (pts, _) = inputs::point_sphere(4000, 3);
    let c = cloud("s.ply", &pts);
    let out = dir.path().join("c.osplat");
    let opts: BakeOptions = opts_with_nodes(1024);
    opts.run.cancel.cancel();
    let e = bake_cloud_to_file(&c, &out, &opts).unwrap_err();
    assert!(matches!(e, BakeError::Cancelled), "{e}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing left behind"
    );

    let seen: Arc<Mutex<Vec<Seen>>> = Arc::default();
    let mut opts: BakeOptions = opts_with_nodes(1024);
    let s = Arc::clone(&seen);
    opts.run.report = Some(ProgressSink(Arc::new(move |r| {
        s.lock().unwrap().push((r.stage.to_string(), r.fraction));
    })));
    bake_cloud_to_file(&c, &out, &opts).unwrap();
    let seen = seen.lock().unwrap();
    let stages: Vec<&str> = seen.iter().map(|(s, _)| s.as_str()).collect();
    // (An in-memory cloud's plan reads no file: it reports no input bytes.)
    for want in ["tiles", "merge"] {
        assert!(stages.contains(&want), "no {want} report in {stages:?}");
    }
    let fr: Vec<f64> = seen.iter().filter_map(|r| r.1).collect();
    assert!(
        fr.windows(2).all(|w| w[1] >= w[0]),
        "fractions move back: {fr:?}"
    );
    assert!(fr.iter().all(|f| (0.0..=1.0).contains(f)));
}
