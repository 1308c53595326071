//! LAS/LAZ reader: scaled f64 coordinates with large offsets, 16-bit and
//! 8-bit-in-16-bit colour, formats without colour, LAS 1.2 and 1.4, LAZ,
//! truncated files.

mod io_common;

use std::path::Path;

use io_common::{quiet, read_err, truncations_never_panic};
use octasplat_bake::io;

/// Write `pts` (already multiples of the 1 mm scale) with the given point
/// format and colours (16-bit values).
fn write_las(
    path: &Path,
    version: (u8, u8),
    format: u8,
    pts: &[[f64; 3]],
    rgb: Option<&[[u16; 3]]>,
) {
    let mut b = las::Builder::from(version);
    b.point_format = las::point::Format::new(format).unwrap();
    b.transforms = las::Vector {
        x: las::Transform {
            scale: 0.001,
            offset: 1_000_000.0,
        },
        y: las::Transform {
            scale: 0.001,
            offset: 5_000_000.0,
        },
        z: las::Transform {
            scale: 0.001,
            offset: 0.0,
        },
    };
    let header = b.into_header().unwrap();
    let mut w = las::Writer::from_path(path, header).unwrap();
    for (i, p) in pts.iter().enumerate() {
        let mut q = las::Point {
            x: p[0],
            y: p[1],
            z: p[2],
            ..Default::default()
        };
        if let Some(rgb) = rgb {
            q.color = Some(las::Color::new(rgb[i][0], rgb[i][1], rgb[i][2]));
        }
        if b_has_gps(format) {
            q.gps_time = Some(i as f64);
        }
        w.write_point(q).unwrap();
    }
    w.close().unwrap();
}

fn b_has_gps(format: u8) -> bool {
    matches!(format, 1 | 3 | 4 | 5 | 6..=10)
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
    let dir = tempfile::tempdir().unwrap();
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
    let path = dir.path().join("a.las");
    write_las(&path, (1, 2), 3, &pts, Some(&rgb));
    let c = io::read(&path, None, &quiet()).unwrap();
    assert_mm_exact(&c.positions, &pts);
    let cols = c.colors.unwrap();
    for (i, col) in cols.iter().enumerate() {
        let want = [(rgb[i][0] >> 8) as u8, (rgb[i][1] >> 8) as u8, 255, 255];
        assert_eq!(*col, want, "point {i}");
    }
    assert_eq!(c.skipped_invalid, 0);
}

#[test]
fn laz14_format7_and_eight_bit_colour_in_sixteen_bit_fields() {
    let dir = tempfile::tempdir().unwrap();
    let pts = georef(120_000); // > 2 LAZ chunks of 50 000
    let rgb: Vec<[u16; 3]> = (0..pts.len() as u32)
        .map(|i| [(i % 256) as u16, 7, 255])
        .collect();
    let path = dir.path().join("b.laz");
    write_las(&path, (1, 4), 7, &pts, Some(&rgb));
    let c = io::read(&path, None, &quiet()).unwrap();
    assert_mm_exact(&c.positions, &pts);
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
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_mm_exact(&c.positions, &pts);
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
