//! `read` and `read_all`: format by extension or override, mislabelled files,
//! unknown extensions, missing files, merging with per-point viewpoints and
//! the colour rule.

use octasplat_testkit as io_common;

use std::path::PathBuf;

use io_common::{quiet, read_err, read_err_as, write};
use octasplat_bake::io::{self, InputError, InputFormat};

const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                   property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
                   end_header\n1 2 3 10 20 30\n4 5 6 40 50 60\n";

fn pcd_with_viewpoint(vp: &str) -> String {
    format!(
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n\
         VIEWPOINT {vp}\nPOINTS 3\nDATA ascii\n0 0 1\n0 1 1\nnan 0 0\n"
    )
}

#[test]
fn mislabelled_files_get_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["scan.las", "scan.e57", "scan.pcd", "scan.xyz"] {
        let path = write(dir.path(), name, PLY.as_bytes());
        let msg = read_err(&path);
        assert!(
            msg.contains("content is ply") && msg.contains("--format ply"),
            "{name}: {msg}"
        );
    }
    let path = write(
        dir.path(),
        "scan.ply",
        pcd_with_viewpoint("0 0 0 1 0 0 0").as_bytes(),
    );
    let msg = read_err(&path);
    assert!(msg.contains("content is pcd"), "{msg}");
    // Garbage with a binary extension: the reader itself says what is wrong.
    let path = write(dir.path(), "noise.las", b"hello world, not a point cloud");
    assert!(read_err(&path).contains("LAS"));
    let path = write(dir.path(), "noise.e57", b"hello world, not a point cloud");
    assert!(read_err(&path).contains("E57"));
    let path = write(dir.path(), "noise.ply", b"hello world");
    assert!(read_err(&path).contains("not a PLY file"));
    let path = write(dir.path(), "noise.pcd", b"hello world");
    assert!(read_err(&path).contains("PCD"));
}

#[test]
fn override_wins_over_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "scan.las", PLY.as_bytes());
    let c = io::read(&path, Some(InputFormat::Ply), &quiet()).unwrap();
    assert_eq!(c.positions, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
    // An override that is wrong: the chosen reader reports it.
    let msg = read_err_as(&path, Some(InputFormat::Las));
    assert!(msg.contains("not a valid LAS/LAZ file"), "{msg}");
    let path = write(dir.path(), "pts.bin", b"1 2 3\n4 5 6\n");
    assert_eq!(
        io::read(&path, Some(InputFormat::Xyz), &quiet())
            .unwrap()
            .positions
            .len(),
        2
    );
}

#[test]
fn unknown_extension_and_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "scan.obj", b"v 1 2 3\n");
    match io::read(&path, None, &quiet()) {
        Err(InputError::UnknownFormat { ext, .. }) => assert_eq!(ext, "obj"),
        other => panic!("{other:?}"),
    }
    let missing = dir.path().join("gone.ply");
    match io::read(&missing, None, &quiet()) {
        Err(e @ InputError::Io { .. }) => assert!(e.to_string().contains("gone.ply")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn format_names_parse() {
    for f in InputFormat::ALL {
        assert_eq!(f.name().parse::<InputFormat>().unwrap(), f);
        assert_eq!(
            f.to_string().to_uppercase().parse::<InputFormat>().unwrap(),
            f
        );
    }
    assert_eq!("laz".parse::<InputFormat>().unwrap(), InputFormat::Las);
    assert_eq!("pts".parse::<InputFormat>().unwrap(), InputFormat::Xyz);
    assert!("obj".parse::<InputFormat>().unwrap_err().contains("obj"));
}

#[test]
fn read_all_merges_viewpoints_per_point_and_colour_only_if_all() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.ply", PLY.as_bytes());
    let b = write(
        dir.path(),
        "b.pcd",
        pcd_with_viewpoint("5 6 7 1 0 0 0").as_bytes(),
    );
    let c = write(
        dir.path(),
        "c.pcd",
        pcd_with_viewpoint("-1 -2 -3 1 0 0 0").as_bytes(),
    );
    let d = write(dir.path(), "d.xyz", b"9 9 9 1 2 3\n");
    let paths: Vec<PathBuf> = vec![a.clone(), b.clone(), c.clone()];
    let calls = std::sync::Mutex::new(Vec::new());
    let m = io::read_all(&paths, None, &|d, t| calls.lock().unwrap().push((d, t))).unwrap();
    assert_eq!(m.positions.len(), 2 + 2 + 2);
    assert_eq!(m.skipped_invalid, 2);
    assert!(m.colors.is_none(), "the PCDs have no colour");
    assert_eq!(m.viewpoints, vec![[5.0, 6.0, 7.0], [-1.0, -2.0, -3.0]]);
    assert_eq!(
        m.viewpoint_index.unwrap(),
        vec![u32::MAX, u32::MAX, 0, 0, 1, 1]
    );
    assert_eq!(m.sources, paths);
    let calls = calls.into_inner().unwrap();
    let total: u64 = paths
        .iter()
        .map(|p| std::fs::metadata(p).unwrap().len())
        .sum();
    assert_eq!(
        calls.last(),
        Some(&(total, total)),
        "progress ends at the total bytes"
    );
    assert!(
        calls.windows(2).all(|w| w[0].0 <= w[1].0),
        "progress is monotonic"
    );
    // Colour kept when every file has it; no viewpoints anywhere: none merged.
    let m = io::read_all(&[a.clone(), d], None, &quiet()).unwrap();
    assert_eq!(
        m.colors.unwrap(),
        vec![[10, 20, 30, 255], [40, 50, 60, 255], [1, 2, 3, 255]]
    );
    assert!(m.viewpoint_index.is_none() && m.viewpoints.is_empty());
    // An error in any file names that file.
    let bad = write(dir.path(), "bad.ply", b"ply\nformat ascii 1.0\n");
    let err = io::read_all(&[a, bad.clone()], None, &quiet()).unwrap_err();
    assert!(err.to_string().contains(&bad.display().to_string()));
}

#[test]
fn random_byte_corruption_never_panics() {
    // Headers and payloads with random bytes overwritten: every read returns
    // a cloud or an error naming the file.
    let dir = tempfile::tempdir().unwrap();
    let mut rng = io_common::Rng(0xC0FFEE);
    let mut ply_bin = b"ply\nformat binary_big_endian 1.0\nelement vertex 30\nproperty double x\n\
                        property float y\nproperty list uchar short l\nproperty float z\n\
                        property uchar red\nproperty uchar green\nproperty uchar blue\n\
                        element face 2\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    for i in 0..30u8 {
        ply_bin.extend(f64::from(i).to_be_bytes());
        ply_bin.extend(1.5f32.to_be_bytes());
        ply_bin.extend([2, 0, 1, 0, 2]);
        ply_bin.extend(2.5f32.to_be_bytes());
        ply_bin.extend([i, 2, 3]);
    }
    for _face in 0..2 {
        ply_bin.extend([3u8]);
        for v in [0i32, 1, 2] {
            ply_bin.extend(v.to_be_bytes());
        }
    }
    let mut pcd = b"VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n\
                    WIDTH 64\nHEIGHT 1\nPOINTS 64\nDATA binary_compressed\n"
        .to_vec();
    let raw: Vec<u8> = (0..64 * 16).map(|i| (i / 64) as u8).collect();
    let comp = lzf::compress(&raw).unwrap();
    pcd.extend((comp.len() as u32).to_le_bytes());
    pcd.extend((raw.len() as u32).to_le_bytes());
    pcd.extend(comp);
    let cases: [(&str, Vec<u8>); 4] = [
        ("c.ply", ply_bin),
        ("c.pcd", pcd),
        ("a.ply", PLY.as_bytes().to_vec()),
        (
            "c.xyz",
            b"# c\n12\n1 2 3 4 5 6 7\n8 9 10 11 12 13 14\n".to_vec(),
        ),
    ];
    for (name, good) in &cases {
        assert!(
            io::read(&write(dir.path(), name, good), None, &quiet()).is_ok(),
            "{name} valid"
        );
        for _ in 0..250 {
            let mut bad = good.clone();
            for _ in 0..1 + (rng.uniform() * 4.0) as usize {
                let at = (rng.uniform() * bad.len() as f64) as usize;
                bad[at] = (rng.uniform() * 256.0) as u8;
            }
            let path = write(dir.path(), name, &bad);
            if let Err(e) = io::read(&path, None, &quiet()) {
                assert!(e.to_string().contains(&path.display().to_string()), "{e}");
            }
        }
    }
}
