//! E57 reader: several scans, each with its pose applied, Cartesian and
//! spherical coordinates, invalid points, colour, per-scan viewpoints.

use octasplat_testkit as io_common;

use std::path::Path;

use e57::{E57Writer, Record, RecordDataType, RecordName, RecordValue};
use io_common::{
    assert_positions, e57_pose as transform, quiet, read_err, rotate, truncations_never_panic,
};
use octasplat_bake::io;

struct Expected {
    world: Vec<[f64; 3]>,
    colors: Vec<[u8; 4]>,
    viewpoint_of_point: Vec<Option<[f64; 3]>>,
    invalid: u64,
}

/// Three scans: (A) Cartesian f64 + colour + invalid states, posed;
/// (B) spherical + colour, posed; (C) Cartesian with colour, no pose.
fn write_three_scans(path: &Path) -> Expected {
    let mut e = Expected {
        world: vec![],
        colors: vec![],
        viewpoint_of_point: vec![],
        invalid: 0,
    };
    let mut w = E57Writer::from_file(path, "file-guid").unwrap();
    let color = |name| Record {
        name,
        data_type: RecordDataType::U8,
    };
    // Scan A: 90 degrees about z, translated.
    let qa = [
        std::f64::consts::FRAC_1_SQRT_2,
        0.0,
        0.0,
        std::f64::consts::FRAC_1_SQRT_2,
    ];
    let ta = [10.0, -5.0, 2.0];
    {
        let proto = vec![
            Record::CARTESIAN_X_F64,
            Record::CARTESIAN_Y_F64,
            Record::CARTESIAN_Z_F64,
            Record::CARTESIAN_INVALID_STATE,
            color(RecordName::ColorRed),
            color(RecordName::ColorGreen),
            color(RecordName::ColorBlue),
        ];
        let mut pc = w.add_pointcloud("scan-a", proto).unwrap();
        pc.set_transform(Some(transform(qa, ta)));
        for i in 0..1000 {
            let p = [i as f64 * 0.01, 1.0 + (i % 10) as f64 * 0.1, -0.5];
            let state = match i % 50 {
                7 => 1,  // a direction only
                13 => 2, // invalid
                _ => 0,
            };
            let c = [(i % 256) as u8, 100, 255 - (i % 256) as u8];
            pc.add_point(vec![
                RecordValue::Double(p[0]),
                RecordValue::Double(p[1]),
                RecordValue::Double(p[2]),
                RecordValue::Integer(state),
                RecordValue::Integer(i64::from(c[0])),
                RecordValue::Integer(i64::from(c[1])),
                RecordValue::Integer(i64::from(c[2])),
            ])
            .unwrap();
            if state == 0 {
                let r = rotate(qa, p);
                e.world.push([r[0] + ta[0], r[1] + ta[1], r[2] + ta[2]]);
                e.colors.push([c[0], c[1], c[2], 255]);
                e.viewpoint_of_point.push(Some(ta));
            } else {
                e.invalid += 1;
            }
        }
        pc.finalize().unwrap();
    }
    // Scan B: spherical, rotated 180 degrees about x, translated.
    let qb = [0.0, 1.0, 0.0, 0.0];
    let tb = [-3.0, 4.0, 1.5];
    {
        let proto = vec![
            Record::SPHERICAL_RANGE_F64,
            Record::SPHERICAL_AZIMUTH_F64,
            Record::SPHERICAL_ELEVATION_F64,
            color(RecordName::ColorRed),
            color(RecordName::ColorGreen),
            color(RecordName::ColorBlue),
        ];
        let mut pc = w.add_pointcloud("scan-b", proto).unwrap();
        pc.set_transform(Some(transform(qb, tb)));
        for i in 0..700 {
            let (r, az, el) = (
                2.0 + (i % 7) as f64 * 0.25,
                i as f64 * 0.01,
                (i % 30) as f64 * 0.02 - 0.3,
            );
            pc.add_point(vec![
                RecordValue::Double(r),
                RecordValue::Double(az),
                RecordValue::Double(el),
                RecordValue::Integer(1),
                RecordValue::Integer(2),
                RecordValue::Integer(3),
            ])
            .unwrap();
            let local = [
                r * el.cos() * az.cos(),
                r * el.cos() * az.sin(),
                r * el.sin(),
            ];
            let g = rotate(qb, local);
            e.world.push([g[0] + tb[0], g[1] + tb[1], g[2] + tb[2]]);
            e.colors.push([1, 2, 3, 255]);
            e.viewpoint_of_point.push(Some(tb));
        }
        pc.finalize().unwrap();
    }
    // Scan C: no pose, Cartesian f32: no known scanner position.
    {
        let proto = vec![
            Record::CARTESIAN_X_F32,
            Record::CARTESIAN_Y_F32,
            Record::CARTESIAN_Z_F32,
            color(RecordName::ColorRed),
            color(RecordName::ColorGreen),
            color(RecordName::ColorBlue),
        ];
        let mut pc = w.add_pointcloud("scan-c", proto).unwrap();
        for i in 0..300 {
            let p = [i as f32 * 0.5, 2.0, 3.0];
            pc.add_point(vec![
                RecordValue::Single(p[0]),
                RecordValue::Single(p[1]),
                RecordValue::Single(p[2]),
                RecordValue::Integer(255),
                RecordValue::Integer(0),
                RecordValue::Integer(128),
            ])
            .unwrap();
            e.world.push(p.map(f64::from));
            e.colors.push([255, 0, 128, 255]);
            e.viewpoint_of_point.push(None);
        }
        pc.finalize().unwrap();
    }
    w.set_coordinate_metadata(Some("EPSG:25832".into()));
    w.finalize().unwrap();
    e
}

#[test]
fn every_scan_posed_with_viewpoints_and_colour() {
    let (_dir, path) = octasplat_testkit::temp_path("scans.e57");
    let e = write_three_scans(&path);
    let c = io::read(&path, None, &quiet()).unwrap();
    assert_eq!(c.skipped_invalid, e.invalid);
    assert_positions(&c.positions, &e.world, 1e-9);
    assert_eq!(c.colors.as_deref(), Some(&e.colors[..]));
    let vi = c
        .viewpoint_index
        .as_ref()
        .expect("posed scans have viewpoints");
    assert_eq!(
        c.viewpoints.len(),
        2,
        "scan C has no pose and no spherical data"
    );
    for (i, want) in e.viewpoint_of_point.iter().enumerate() {
        match want {
            Some(v) => assert_eq!(c.viewpoints[vi[i] as usize], *v, "point {i}"),
            None => assert_eq!(vi[i], u32::MAX, "point {i}"),
        }
    }
    // The coordinate metadata is kept for the baked file's metadata.
    assert_eq!(c.crs.len(), 1);
    assert_eq!(c.crs[0].kind, "e57_coordinate_metadata");
    assert_eq!(c.crs[0].value, "EPSG:25832");
    assert_eq!(c.crs[0].source, path);
}

#[test]
fn nan_points_skipped_and_no_colour_without_colour_records() {
    let (_dir, path) = octasplat_testkit::temp_path("nc.e57");
    let mut w = E57Writer::from_file(&path, "g").unwrap();
    {
        let proto = vec![
            Record::CARTESIAN_X_F32,
            Record::CARTESIAN_Y_F32,
            Record::CARTESIAN_Z_F32,
        ];
        let mut pc = w.add_pointcloud("a", proto).unwrap();
        for i in 0..10 {
            pc.add_point(vec![
                RecordValue::Single(i as f32),
                RecordValue::Single(f32::NAN),
                RecordValue::Single(0.0),
            ])
            .unwrap();
            pc.add_point(vec![
                RecordValue::Single(i as f32),
                RecordValue::Single(1.0),
                RecordValue::Single(0.0),
            ])
            .unwrap();
        }
        pc.finalize().unwrap();
    }
    w.finalize().unwrap();
    let c = io::read(&path, None, &quiet()).unwrap();
    assert_eq!(c.positions.len(), 10);
    assert_eq!(
        c.skipped_invalid, 10,
        "NaN coordinates are skipped and counted"
    );
    assert!(c.colors.is_none() && c.viewpoint_index.is_none());
}

#[test]
fn corrupt_e57_is_an_error_never_a_panic() {
    let (dir, path) = octasplat_testkit::temp_path("s.e57");
    write_three_scans(&path);
    let bytes = std::fs::read(&path).unwrap();
    let bad = dir.path().join("bad.e57");
    let mut b = bytes.clone();
    b[2000] ^= 0xFF; // CRC of a page no longer matches
    std::fs::write(&bad, &b).unwrap();
    assert!(read_err(&bad).contains("E57"));
    truncations_never_panic(dir.path(), "cut.e57", &bytes, 1021, 2000);
}
