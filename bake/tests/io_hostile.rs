//! One test per hostile-input class of issue 13 that used to panic, abort on a huge
//! allocation, or give an error blaming the wrong thing: each must now be an error
//! naming the file and the field. (The seeded mutation tests in `mutation.rs` cover the
//! classes in bulk; these pin the reported cases.)

use octasplat_testkit::read_err;
use std::path::{Path, PathBuf};

fn pcd(
    dir: &Path,
    name: &str,
    fields: &str,
    size: &str,
    ty: &str,
    count: &str,
    data: &str,
) -> PathBuf {
    let mut b = format!(
        "VERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {ty}\nCOUNT {count}\nWIDTH 4\nHEIGHT 1\n\
         POINTS 4\nDATA {data}\n"
    )
    .into_bytes();
    match data {
        "ascii" => b.extend_from_slice(b"0 0 0 1\n1 0 0 1\n0 1 0 1\n0 0 1 1\n"),
        "binary" => b.extend_from_slice(&[0u8; 4 * 16]),
        _ => {
            b.extend_from_slice(&8u32.to_le_bytes());
            b.extend_from_slice(&64u32.to_le_bytes());
            b.extend_from_slice(&[0u8; 8]);
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, b).unwrap();
    p
}

#[test]
fn pcd_header_lies_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for data in ["ascii", "binary", "binary_compressed"] {
        // COUNT 2^61 (panicked), 10^9 (aborted on a 16 GB allocation).
        for count in ["2305843009213693952", "1000000000"] {
            let p = pcd(
                d,
                "c.pcd",
                "x y z h",
                "4 4 4 4",
                "F F F F",
                &format!("1 1 1 {count}"),
                data,
            );
            let e = read_err(&p);
            assert!(
                e.contains("COUNT") || e.contains("SIZE x COUNT"),
                "{data} {count}: {e}"
            );
        }
        // COUNTs summing past 2^64 (index out of bounds).
        let p = pcd(
            d,
            "s.pcd",
            "x y z a b",
            "4 4 4 1 1",
            "F F F U U",
            "1 1 1 9223372036854775807 9223372036854775807",
            data,
        );
        read_err(&p);
        // SIZE x COUNT wrapping to 0 (panicked in `chunks`), and wrapped offsets
        // (panicked with "range start index out of range").
        let p = pcd(
            d,
            "w.pcd",
            "a x y z",
            "8 4 4 4",
            "F F F F",
            "2305843009213693952 1 1 1",
            data,
        );
        let e = read_err(&p);
        assert!(e.contains("exceeds"), "{data}: {e}");
        let p = pcd(
            d,
            "o.pcd",
            "a b x y z",
            "8 8 4 4 4",
            "F F F F F",
            "1152921504606846976 1152921504606846976 1 1 1",
            data,
        );
        read_err(&p);
    }
}

#[test]
fn pcd_viewpoint_must_be_finite() {
    let (_dir, p) = octasplat_testkit::temp_path("v.pcd");
    std::fs::write(
        &p,
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n\
         VIEWPOINT 0 0 0 nan 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n",
    )
    .unwrap();
    let e = read_err(&p);
    assert!(e.contains("VIEWPOINT qw") && e.contains("finite"), "{e}");
}

/// A LAS 1.4 file (LAZ when `compressed`) of 2000 points with one 40-byte EVLR.
fn las14(dir: &Path, name: &str, compressed: bool) -> (PathBuf, Vec<u8>) {
    let mut hb = las::Builder::from((1, 4));
    hb.point_format = las::point::Format::new(1).unwrap();
    hb.point_format.is_compressed = compressed;
    hb.evlrs.push(las::Vlr {
        user_id: "octasplat".into(),
        record_id: 1,
        description: "test".into(),
        data: vec![7; 40],
    });
    let p = dir.join(name);
    let mut w = las::Writer::from_path(&p, hb.into_header().unwrap()).unwrap();
    for i in 0..2000 {
        let t = f64::from(i) * 0.01;
        w.write_point(las::Point {
            x: t.cos(),
            y: t.sin(),
            z: t,
            gps_time: Some(t),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
    let b = std::fs::read(&p).unwrap();
    octasplat_bake::io::read(&p, None, &|_, _| {}).expect("the unpatched file reads");
    (p, b)
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}
fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}
fn patch(p: &Path, b: &[u8], at: usize, v: &[u8]) {
    let mut b = b.to_vec();
    b[at..at + v.len()].copy_from_slice(v);
    std::fs::write(p, b).unwrap();
}

#[test]
fn laz_chunk_table_count_beyond_the_file_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let (p, b) = las14(dir.path(), "c.laz", true);
    let start = u32_at(&b, 96) as usize;
    let table = u64_at(&b, start) as usize;
    patch(&p, &b, table + 4, &u32::MAX.to_le_bytes());
    let e = read_err(&p);
    assert!(e.contains("4294967295 chunks"), "{e}");
}

#[test]
fn evlr_lengths_and_offsets_beyond_the_file_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    for compressed in [false, true] {
        let (p, b) = las14(
            dir.path(),
            if compressed { "e.laz" } else { "e.las" },
            compressed,
        );
        let evlr = u64_at(&b, 235) as usize;
        // 2^63 panicked ("capacity overflow"), 2^36 aborted on a 64 GiB allocation.
        for len in [1u64 << 63, 1 << 36] {
            patch(&p, &b, evlr + 20, &len.to_le_bytes());
            let e = read_err(&p);
            assert!(e.contains("EVLR") && e.contains(&len.to_string()), "{e}");
        }
        // An absurd offset gave "Invalid argument (os error 22)".
        patch(&p, &b, 235, &((1u64 << 63) + 5).to_le_bytes());
        let e = read_err(&p);
        assert!(e.contains("start_of_first_evlr"), "{e}");
    }
}

#[test]
fn a_lying_laz_point_count_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (p, b) = las14(dir.path(), "n.laz", true);
    let mut m = b.clone();
    m[107..111].copy_from_slice(&200_000u32.to_le_bytes());
    m[247..255].copy_from_slice(&200_000u64.to_le_bytes());
    std::fs::write(&p, &m).unwrap();
    let e = read_err(&p);
    assert!(e.contains("declares 200000 points"), "{e}");
    assert!(!e.contains("failed to fill whole buffer"), "{e}");
}

#[test]
fn a_laszip_vlr_disagreeing_with_the_record_length_is_an_error() {
    // Made the parallel decoder panic on `assert_eq!(out.len() % point_size, 0)`.
    let dir = tempfile::tempdir().unwrap();
    let (p, b) = las14(dir.path(), "v.laz", true);
    let vlr = b
        .windows(14)
        .position(|w| w == b"laszip encoded")
        .expect("laszip VLR")
        - 2;
    let data = vlr + 54;
    let first_item_size = data + 34 + 2;
    let size = u16::from_le_bytes([b[first_item_size], b[first_item_size + 1]]);
    patch(&p, &b, first_item_size, &(size + 3).to_le_bytes());
    let e = read_err(&p);
    assert!(e.contains("point_data_record_length"), "{e}");
}

#[test]
fn e57_pose_nan_is_an_error_naming_the_field() {
    use e57::{E57Writer, Record, RecordValue};
    let (_dir, p) = octasplat_testkit::temp_path("pose.e57");
    let mut w = E57Writer::from_file(&p, "octasplat-test").unwrap();
    let proto = vec![
        Record::CARTESIAN_X_F64,
        Record::CARTESIAN_Y_F64,
        Record::CARTESIAN_Z_F64,
    ];
    let mut pc = w.add_pointcloud("station", proto).unwrap();
    pc.set_transform(Some(octasplat_testkit::e57_pose(
        [1.0, 0.0, 0.0, 0.0],
        [f64::NAN, 0.0, 0.0],
    )));
    for i in 0..100 {
        let t = f64::from(i);
        pc.add_point(vec![
            RecordValue::Double(t.cos()),
            RecordValue::Double(t.sin()),
            RecordValue::Double(t * 0.01),
        ])
        .unwrap();
    }
    pc.finalize().unwrap();
    w.finalize().unwrap();
    let e = read_err(&p);
    assert!(e.contains("translation.x") && e.contains("finite"), "{e}");
}
