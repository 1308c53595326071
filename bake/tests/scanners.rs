//! Scanner poses (issue 20): a PCD `VIEWPOINT` and E57 scan poses reach the
//! reader's `scanners` and the baked file's metadata in the scan's world
//! coordinates; a malformed `VIEWPOINT` is an error naming the file and line;
//! inputs without a pose write no `scanners` field.

use octasplat_bake::io::{self, ScannerPose};
use octasplat_format::{AlignedBytes, SplatFile};
use octasplat_testkit::{E57Scan, point_sphere, quiet, read_err, write_e57, write_pcd};
use std::path::{Path, PathBuf};

/// A PCD of a point sphere (`binary`) with `viewpoint` as its VIEWPOINT line
/// (`None`: no such line).
fn pcd(dir: &Path, name: &str, viewpoint: Option<&str>) -> PathBuf {
    let (pts, _) = point_sphere(3000, 7);
    let path = dir.join(name);
    write_pcd(&path, &pts, None, true);
    let bytes = std::fs::read(&path).unwrap();
    let head = b"VIEWPOINT 0 0 0 1 0 0 0\n";
    let at = bytes
        .windows(head.len())
        .position(|w| w == head)
        .expect("write_pcd writes a VIEWPOINT line");
    let mut out = bytes[..at].to_vec();
    if let Some(v) = viewpoint {
        out.extend_from_slice(format!("VIEWPOINT {v}\n").as_bytes());
    }
    out.extend_from_slice(&bytes[at + head.len()..]);
    std::fs::write(&path, out).unwrap();
    path
}

/// Bake `inputs` (small nodes) and return the file's metadata.
fn baked_metadata(inputs: &[PathBuf], out: &Path) -> serde_json::Value {
    let opts = octasplat_bake::BakeOptions {
        recipe: octasplat_bake::Recipe {
            node_splats: 512,
            ..Default::default()
        },
        run: octasplat_bake::RunOptions {
            quiet: true,
            ..Default::default()
        },
    };
    octasplat_bake::bake_files(inputs, out, &opts).unwrap();
    let bytes = AlignedBytes::read(out).unwrap();
    let f = SplatFile::parse(bytes.bytes()).unwrap();
    serde_json::from_str(f.metadata()).unwrap()
}

fn close(got: &serde_json::Value, want: &[f64], tol: f64) -> bool {
    let got: Vec<f64> = got
        .as_array()
        .expect("an array")
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() <= tol)
}

#[test]
fn pcd_viewpoint_is_the_files_scanner_pose_with_its_quaternion_normalized() {
    let dir = tempfile::tempdir().unwrap();
    // A quarter turn about z, written with length 2 (PCL does not normalize).
    let h = std::f64::consts::FRAC_1_SQRT_2 * 2.0;
    let path = pcd(
        dir.path(),
        "posed.pcd",
        Some(&format!("1.5 -2 3.25 {h} 0 0 {h}")),
    );
    let c = io::read(&path, None, &quiet()).unwrap();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert_eq!(c.scanners.len(), 1);
    let p = &c.scanners[0];
    assert_eq!(p.source, path);
    assert_eq!(p.position, [1.5, -2.0, 3.25]);
    for (g, w) in p.rotation.iter().zip([s, 0.0, 0.0, s]) {
        assert!((g - w).abs() < 1e-15, "{:?}", p.rotation);
    }
    // A VIEWPOINT other than the default is also the orientation viewpoint.
    assert_eq!(c.viewpoints, vec![[1.5, -2.0, 3.25]]);

    let meta = baked_metadata(&[path], &dir.path().join("posed.osplat"));
    let sc = meta["scanners"]
        .as_array()
        .expect("metadata lists scanners");
    assert_eq!(sc.len(), 1);
    assert_eq!(sc[0]["source"], "posed.pcd");
    assert!(close(&sc[0]["position"], &[1.5, -2.0, 3.25], 0.0));
    assert!(close(&sc[0]["rotation"], &[s, 0.0, 0.0, s], 1e-15));
}

#[test]
fn the_default_viewpoint_is_a_scanner_at_the_origin_but_no_orientation_viewpoint() {
    let dir = tempfile::tempdir().unwrap();
    let path = pcd(dir.path(), "default.pcd", Some("0 0 0 1 0 0 0"));
    let c = io::read(&path, None, &quiet()).unwrap();
    assert_eq!(
        c.scanners,
        vec![ScannerPose {
            source: path.clone(),
            position: [0.0; 3],
            rotation: [1.0, 0.0, 0.0, 0.0],
        }]
    );
    assert!(c.viewpoint_index.is_none() && c.viewpoints.is_empty());
}

#[test]
fn inputs_without_a_pose_write_no_scanners_field() {
    let dir = tempfile::tempdir().unwrap();
    let path = pcd(dir.path(), "bare.pcd", None);
    let c = io::read(&path, None, &quiet()).unwrap();
    assert!(c.scanners.is_empty());
    let meta = baked_metadata(&[path], &dir.path().join("bare.osplat"));
    assert!(meta.get("scanners").is_none(), "{meta}");
    assert!(
        meta.get("params").is_some(),
        "the metadata is the bake's: {meta}"
    );
}

#[test]
fn e57_poses_are_the_scanners_in_world_coordinates_one_per_scan() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.e57");
    let (a, _) = point_sphere(2500, 3);
    let b: Vec<[f64; 3]> = a.iter().map(|p| [p[0] + 3.0, p[1], p[2]]).collect();
    // Quarter turn about z; a third of a turn about (1, 1, 1).
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let poses = [
        ([s, 0.0, 0.0, s], [10.0, -4.0, 2.5]),
        ([0.5, 0.5, 0.5, 0.5], [-7.0, 1.0, 0.25]),
    ];
    let scans: Vec<E57Scan> = [a, b]
        .into_iter()
        .zip(poses)
        .map(|(world, (rotation, scanner))| E57Scan {
            world,
            rotation,
            scanner,
            rgb: None,
        })
        .collect();
    write_e57(&path, &scans);
    let c = io::read(&path, None, &quiet()).unwrap();
    assert_eq!(c.scanners.len(), 2);
    for (got, (q, t)) in c.scanners.iter().zip(poses) {
        assert_eq!(got.source, path);
        assert_eq!(got.position, t);
        for (g, w) in got.rotation.iter().zip(q) {
            assert!((g - w).abs() < 1e-15, "{:?} vs {q:?}", got.rotation);
        }
    }
    let meta = baked_metadata(&[path], &dir.path().join("two.osplat"));
    let sc = meta["scanners"]
        .as_array()
        .expect("metadata lists scanners");
    assert_eq!(sc.len(), 2);
    for (m, (q, t)) in sc.iter().zip(poses) {
        assert_eq!(m["source"], "two.e57");
        assert!(close(&m["position"], &t, 0.0), "{m}");
        assert!(close(&m["rotation"], &q, 1e-15), "{m}");
    }
}

#[test]
fn malformed_viewpoints_are_errors_naming_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    for (name, v, want) in [
        ("six.pcd", "0 0 0 1 0 0", "expected 7 numbers"),
        ("eight.pcd", "0 0 0 1 0 0 0 0", "expected 7 numbers"),
        ("word.pcd", "0 0 x 1 0 0 0", "expected 7 numbers"),
        ("nan.pcd", "0 0 0 nan 0 0 0", "VIEWPOINT qw is NaN"),
        ("zero.pcd", "1 2 3 0 0 0 0", "cannot be normalized"),
        ("huge.pcd", "1 2 3 1e200 1e200 0 0", "cannot be normalized"),
    ] {
        let path = pcd(dir.path(), name, Some(v));
        let msg = read_err(&path);
        assert!(msg.contains("line 9"), "{name}: {msg}");
        assert!(msg.contains(want), "{name}: {msg}");
    }
    // An empty VIEWPOINT line too.
    let msg = read_err(&pcd(dir.path(), "empty.pcd", Some("")));
    assert!(
        msg.contains("line 9") && msg.contains("expected 7 numbers"),
        "{msg}"
    );
}
