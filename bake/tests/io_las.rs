//! LAS/LAZ reader: scaled f64 coordinates with large offsets, 16-bit and
//! 8-bit-in-16-bit colour, formats without colour, LAS 1.2 and 1.4, LAZ,
//! truncated files.

use octasplat_testkit as io_common;

use std::path::Path;

use io_common::{quiet, read_err, truncations_never_panic};
use octasplat_bake::io;

/// A LAS builder of `version` and point `format` with millimetre scales and a
/// georeferenced offset (x 1e6, y 5e6), as the tests' files use.
fn builder(version: (u8, u8), format: u8) -> las::Builder {
    let mut b = las::Builder::from(version);
    b.point_format = las::point::Format::new(format).unwrap();
    b.transforms = octasplat_testkit::las_transforms(0.001, [1_000_000.0, 5_000_000.0, 0.0]);
    b
}

/// Write `pts` (already multiples of the 1 mm scale) with the given point
/// format and colours (16-bit values).
fn write_las(
    path: &Path,
    version: (u8, u8),
    format: u8,
    pts: &[[f64; 3]],
    rgb: Option<&[[u16; 3]]>,
) {
    io_common::write_las_with(path, builder(version, format), pts, rgb);
}

/// Read `path` back: its positions must be exactly `pts`.
fn read_exact(path: &Path, pts: &[[f64; 3]]) -> io::PointCloud {
    let c = io::read(path, None, &quiet()).unwrap();
    assert_mm_exact(&c.positions, pts);
    c
}

/// Georeferenced points around (1e6 + 123.456, 5e6 + 789.012, 45.6), 1 mm apart.
fn georef(n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|i| {
            let k = i as f64;
            [
                1_000_123.456 + 0.001 * k,
                5_000_789.012 - 0.001 * (k * 7.0 % 1000.0),
                45.6 + 0.001 * (k % 13.0),
            ]
        })
        .collect()
}

fn assert_mm_exact(got: &[[f64; 3]], want: &[[f64; 3]]) {
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        for k in 0..3 {
            // The 1 mm grid must survive in f64 to far below its spacing.
            assert!((g[k] - w[k]).abs() < 1e-7, "{} vs {}", g[k], w[k]);
        }
    }
    // And the test is meaningful: f32 at 5e6 has a 0.5 m step, which would merge them.
    assert!(((want[0][1] as f32) as f64 - want[0][1]).abs() > 1e-3);
}

#[test]
fn las12_format3_sixteen_bit_colour_and_large_offsets() {
    let (_dir, path) = octasplat_testkit::temp_path("a.las");
    let pts = georef(5000);
    let rgb: Vec<[u16; 3]> = (0..5000u32)
        .map(|i| {
            [
                (i % 256) as u16 * 257,
                ((i * 3) % 256) as u16 * 257 + 200,
                65535,
            ]
        })
        .collect();
    write_las(&path, (1, 2), 3, &pts, Some(&rgb));
    let c = read_exact(&path, &pts);
    let cols = c.colors.unwrap();
    for (i, col) in cols.iter().enumerate() {
        let want = [(rgb[i][0] >> 8) as u8, (rgb[i][1] >> 8) as u8, 255, 255];
        assert_eq!(*col, want, "point {i}");
    }
    assert_eq!(c.skipped_invalid, 0);
}

#[test]
fn laz14_format7_and_eight_bit_colour_in_sixteen_bit_fields() {
    let (_dir, path) = octasplat_testkit::temp_path("b.laz");
    let pts = georef(120_000); // > 2 LAZ chunks of 50 000
    let rgb: Vec<[u16; 3]> = (0..pts.len() as u32)
        .map(|i| [(i % 256) as u16, 7, 255])
        .collect();
    write_las(&path, (1, 4), 7, &pts, Some(&rgb));
    let c = read_exact(&path, &pts);
    let cols = c.colors.unwrap();
    for (i, col) in cols.iter().enumerate() {
        assert_eq!(
            *col,
            [(i % 256) as u8, 7, 255, 255],
            "8-bit data kept as is"
        );
    }
}

#[test]
fn formats_without_colour() {
    let dir = tempfile::tempdir().unwrap();
    let pts = georef(300);
    for (v, f) in [((1, 0), 1u8), ((1, 2), 0), ((1, 4), 6)] {
        let path = dir.path().join(format!("nc{f}.las"));
        write_las(&path, v, f, &pts, None);
        let c = read_exact(&path, &pts);
        assert!(c.colors.is_none(), "format {f}");
    }
}

#[test]
fn truncated_and_garbage_files_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let pts = georef(200);
    let rgb = vec![[1u16, 2, 3]; pts.len()];
    for name in ["t.las", "t.laz"] {
        let path = dir.path().join(name);
        write_las(&path, (1, 2), 3, &pts, Some(&rgb));
        let bytes = std::fs::read(&path).unwrap();
        let cut = dir.path().join(format!("cut_{name}"));
        std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
        let msg = read_err(&cut);
        assert!(msg.contains("LAS"), "{msg}");
        truncations_never_panic(dir.path(), name, &bytes, 97, pts.len());
    }
    let path = dir.path().join("g.las");
    std::fs::write(&path, b"LASFgarbage").unwrap();
    assert!(read_err(&path).contains("not a valid LAS/LAZ file"));
}

/// Intensity, classification and return number survive the reader and the bake:
/// every level-0 splat carries its point's values, and every coarse splat the
/// values of the point it was made from (checked through the point's position).
#[test]
fn lidar_attributes_reach_every_level_of_the_bake() {
    use octasplat_format::{AlignedBytes, SplatFile, UpAxis, attr};
    let (dir, path) = octasplat_testkit::temp_path("attrs.las");
    // A gently curved 48 × 48 grid, 1 mm quantized, with a per-point signature.
    let mut pts = Vec::new();
    for i in 0..48 {
        for j in 0..48 {
            let (x, y) = (i as f64 * 0.05, j as f64 * 0.05);
            let z = ((x * x + y * y) * 0.02 * 1000.0).round() / 1000.0;
            pts.push([1_000_000.0 + x, 5_000_000.0 + y, z]);
        }
    }
    let sig = |k: usize| {
        (
            (k * 37 % 60_000) as u16,
            (k % 7 + 1) as u8,
            (k % 3 + 1) as u8,
        )
    };
    let mut b = builder((1, 2), 1);
    let wkt = r#"PROJCS["ETRS89 / UTM zone 32N",GEOGCS["ETRS89"],UNIT["metre",1]]"#;
    b.has_wkt_crs = true;
    b.vlrs.push(las::Vlr {
        user_id: "LASF_Projection".into(),
        record_id: 2112,
        description: "OGC WKT".into(),
        data: wkt.as_bytes().to_vec(),
    });
    let mut w = las::Writer::from_path(&path, b.into_header().unwrap()).unwrap();
    for (k, p) in pts.iter().enumerate() {
        let (i, c, r) = sig(k);
        w.write_point(las::Point {
            x: p[0],
            y: p[1],
            z: p[2],
            intensity: i,
            classification: las::point::Classification::new(c).unwrap(),
            return_number: r,
            number_of_returns: 3,
            gps_time: Some(k as f64),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();

    let cloud = io::read(&path, None, &quiet()).unwrap();
    let l = cloud.lidar.as_ref().expect("LAS gives lidar attributes");
    for k in 0..pts.len() {
        assert_eq!(l.get(k), sig(k), "point {k}");
    }

    let out = dir.path().join("attrs.osplat");
    let opts = octasplat_testkit::opts_with_nodes(256);
    octasplat_bake::bake_files(std::slice::from_ref(&path), &out, &opts).unwrap();
    let bytes = AlignedBytes::read(&out).unwrap();
    let f = SplatFile::parse(bytes.bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.up_axis(), UpAxis::PosZ);
    assert_eq!(cloud.crs.len(), 1);
    let meta: serde_json::Value = serde_json::from_str(f.metadata()).unwrap();
    assert_eq!(meta["up_axis"], "+z");
    assert_eq!(meta["crs"][0]["source"], "attrs.las");
    assert_eq!(meta["crs"][0]["kind"], "ogc_wkt");
    assert_eq!(meta["crs"][0]["value"], wkt);
    assert!(f.attribute(attr::RGBA8).is_none());
    let ai = f.attribute(attr::INTENSITY).unwrap().clone();
    let ac = f.attribute(attr::CLASSIFICATION).unwrap().clone();
    let ar = f.attribute(attr::RETURN_NUMBER).unwrap().clone();
    assert_eq!((ai.ty.name(), ai.count), ("u16", 1));
    assert_eq!((ac.ty.name(), ac.count), ("u8", 1));
    assert_eq!((ar.ty.name(), ar.count), ("u8", 1));
    assert!(f.level_count() >= 3, "{} levels", f.level_count());
    let origin = f.origin();
    let mut checked = vec![0usize; f.level_count() as usize];
    for i in 0..f.node_count() {
        let level = f.nodes()[i].level;
        for (j, s) in f.node_splats(i).enumerate() {
            let got = (
                u16::from_le_bytes(f.splat_attribute(i, j, &ai).unwrap().try_into().unwrap()),
                f.splat_attribute(i, j, &ac).unwrap()[0],
                f.splat_attribute(i, j, &ar).unwrap()[0],
            );
            // The point nearest the splat centre in x, y (the grid is 5 cm, the
            // centre moves onto the fitted surface by far less).
            let w = [0, 1].map(|a| origin[a] + f64::from(s.centre[a]));
            let (gi, gj) = (
                ((w[0] - 1_000_000.0) / 0.05).round() as usize,
                ((w[1] - 5_000_000.0) / 0.05).round() as usize,
            );
            assert_eq!(got, sig(gi * 48 + gj), "node {i} (level {level}) splat {j}");
            checked[level as usize] += 1;
        }
    }
    assert_eq!(checked[0], pts.len());
    assert!(checked.iter().all(|&c| c > 0), "{checked:?}");
}
