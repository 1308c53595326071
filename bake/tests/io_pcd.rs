//! PCD reader: ascii, binary and binary_compressed (LZF, field-major) round
//! trips with packed colour and extra multi-count fields, organized clouds
//! with NaN pixels, viewpoints, and malformed / truncated files.

use octasplat_testkit as io_common;

use io_common::{
    assert_positions, point_sphere as sphere, quiet, read_err, truncations_never_panic, write,
};

use octasplat_bake::io;

#[derive(Clone, Copy, PartialEq, Debug)]
enum Enc {
    Ascii,
    Binary,
    Compressed,
}

/// A field: name, SIZE, TYPE, COUNT.
type F = (&'static str, usize, char, usize);

fn encode(v: f64, size: usize, ty: char) -> Vec<u8> {
    match (ty, size) {
        ('F', 4) => (v as f32).to_le_bytes().to_vec(),
        ('F', 8) => v.to_le_bytes().to_vec(),
        ('U', 1) => vec![v as u8],
        ('U', 2) => (v as u16).to_le_bytes().to_vec(),
        ('U', 4) => (v as u32).to_le_bytes().to_vec(),
        ('I', 2) => (v as i16).to_le_bytes().to_vec(),
        ('I', 4) => (v as i32).to_le_bytes().to_vec(),
        _ => panic!("{ty}{size}"),
    }
}

/// Write a PCD; `value(point, field, k)` gives each value; a colour field is
/// given as its packed u32 (as f64), stored as the float with those bits for
/// `TYPE F`.
fn pcd(
    enc: Enc,
    fields: &[F],
    width: usize,
    height: usize,
    viewpoint: &str,
    value: &dyn Fn(usize, &str, usize) -> f64,
) -> Vec<u8> {
    let n = width * height;
    let names: Vec<&str> = fields.iter().map(|f| f.0).collect();
    let mut out = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {}\nSIZE {}\nTYPE {}\nCOUNT {}\n\
         WIDTH {width}\nHEIGHT {height}\nVIEWPOINT {viewpoint}\nPOINTS {n}\nDATA {}\n",
        names.join(" "),
        fields.iter().map(|f| f.1.to_string()).collect::<Vec<_>>().join(" "),
        fields.iter().map(|f| f.2.to_string()).collect::<Vec<_>>().join(" "),
        fields.iter().map(|f| f.3.to_string()).collect::<Vec<_>>().join(" "),
        match enc {
            Enc::Ascii => "ascii",
            Enc::Binary => "binary",
            Enc::Compressed => "binary_compressed",
        }
    )
    .into_bytes();
    let packed = |name: &str| name == "rgb" || name == "rgba";
    let bytes_of = |i: usize, f: &F, k: usize| -> Vec<u8> {
        let v = value(i, f.0, k);
        if packed(f.0) {
            (v as u32).to_le_bytes().to_vec()
        } else {
            encode(v, f.1, f.2)
        }
    };
    match enc {
        Enc::Ascii => {
            for i in 0..n {
                let mut line = Vec::new();
                for f in fields {
                    for k in 0..f.3 {
                        let v = value(i, f.0, k);
                        // PCL writes packed colour as its integer bit pattern.
                        line.push(if packed(f.0) {
                            format!("{}", v as u32)
                        } else {
                            format!("{v}")
                        });
                    }
                }
                out.extend_from_slice(line.join(" ").as_bytes());
                out.push(b'\n');
            }
        }
        Enc::Binary => {
            for i in 0..n {
                for f in fields {
                    for k in 0..f.3 {
                        out.extend(bytes_of(i, f, k));
                    }
                }
            }
        }
        Enc::Compressed => {
            let mut raw = Vec::new();
            for f in fields {
                for i in 0..n {
                    for k in 0..f.3 {
                        raw.extend(bytes_of(i, f, k));
                    }
                }
            }
            let comp = lzf::compress(&raw).expect("compressible test data");
            out.extend((comp.len() as u32).to_le_bytes());
            out.extend((raw.len() as u32).to_le_bytes());
            out.extend(comp);
        }
    }
    out
}

const ALL: [Enc; 3] = [Enc::Ascii, Enc::Binary, Enc::Compressed];
const VP0: &str = "0 0 0 1 0 0 0";

fn pack(c: [u8; 4]) -> u32 {
    u32::from(c[3]) << 24 | u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2])
}

#[test]
fn round_trip_rgb_and_extra_fields_all_encodings() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(3000, 21);
    let fields: &[F] = &[
        ("x", 4, 'F', 1),
        ("y", 4, 'F', 1),
        ("hist", 4, 'F', 3),
        ("z", 4, 'F', 1),
        ("rgb", 4, 'F', 1),
        ("label", 2, 'U', 1),
    ];
    let value = |i: usize, name: &str, k: usize| -> f64 {
        match name {
            "x" => pts[i][0],
            "y" => pts[i][1],
            "z" => pts[i][2],
            "hist" => (i + k) as f64 * 0.5,
            // Alpha byte 0 in a packed `rgb`: must still come out opaque.
            "rgb" => f64::from(pack([cols[i][0], cols[i][1], cols[i][2], 0])),
            _ => (i % 1000) as f64,
        }
    };
    for enc in ALL {
        let path = write(
            dir.path(),
            "a.pcd",
            &pcd(enc, fields, pts.len(), 1, VP0, &value),
        );
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_positions(&c.positions, &pts, 0.0);
        assert_eq!(c.colors.as_deref(), Some(&cols[..]), "{enc:?}");
        assert!(
            c.viewpoint_index.is_none(),
            "the default VIEWPOINT carries no information"
        );
    }
}

#[test]
fn rgba_u32_double_coordinates_and_viewpoint() {
    let dir = tempfile::tempdir().unwrap();
    let pts: Vec<[f64; 3]> = (0..500)
        .map(|i| [1.0e6 + i as f64 * 1e-7, 2.5, -(i as f64)])
        .collect();
    let cols: Vec<[u8; 4]> = (0..500).map(|i| [i as u8, 3, 200, (i * 3) as u8]).collect();
    let fields: &[F] = &[
        ("x", 8, 'F', 1),
        ("y", 8, 'F', 1),
        ("z", 8, 'F', 1),
        ("rgba", 4, 'U', 1),
    ];
    let value = |i: usize, name: &str, _| match name {
        "x" => pts[i][0],
        "y" => pts[i][1],
        "z" => pts[i][2],
        _ => f64::from(pack(cols[i])),
    };
    for enc in ALL {
        let path = write(
            dir.path(),
            "b.pcd",
            &pcd(enc, fields, pts.len(), 1, "1.5 -2 3 1 0 0 0", &value),
        );
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_positions(&c.positions, &pts, 0.0);
        assert_eq!(c.colors.as_deref(), Some(&cols[..]), "{enc:?}");
        assert_eq!(c.viewpoints, vec![[1.5, -2.0, 3.0]]);
        assert_eq!(
            c.viewpoint_index.as_deref(),
            Some(&vec![0u32; pts.len()][..])
        );
    }
}

#[test]
fn organized_cloud_with_nan_pixels() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64, 48);
    let hole = |i: usize| i.is_multiple_of(7) || (i / w) % 5 == 2;
    let fields: &[F] = &[("x", 4, 'F', 1), ("y", 4, 'F', 1), ("z", 4, 'F', 1)];
    let value = |i: usize, name: &str, _| {
        if hole(i) {
            return f64::NAN;
        }
        let (u, v) = ((i % w) as f64, (i / w) as f64);
        let r = match name {
            "x" => u * 0.01,
            "y" => v * 0.01,
            _ => 1.0 + 0.001 * u,
        };
        f64::from(r as f32)
    };
    let want: Vec<[f64; 3]> = (0..w * h)
        .filter(|&i| !hole(i))
        .map(|i| [value(i, "x", 0), value(i, "y", 0), value(i, "z", 0)])
        .collect();
    let holes = (0..w * h).filter(|&i| hole(i)).count() as u64;
    for enc in ALL {
        let path = write(dir.path(), "o.pcd", &pcd(enc, fields, w, h, VP0, &value));
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_eq!(c.skipped_invalid, holes, "{enc:?}");
        assert_positions(&c.positions, &want, 0.0);
        assert!(c.colors.is_none());
    }
}

#[test]
fn truncated_and_corrupt_payloads() {
    let dir = tempfile::tempdir().unwrap();
    // A grid: LZF-compressible, unlike random floats.
    let pts: Vec<[f64; 3]> = (0..400)
        .map(|i| [(i % 20) as f64 * 0.5, (i / 20) as f64 * 0.5, 1.0])
        .collect();
    let fields: &[F] = &[("x", 4, 'F', 1), ("y", 4, 'F', 1), ("z", 4, 'F', 1)];
    let value = |i: usize, name: &str, _| match name {
        "x" => pts[i][0],
        "y" => pts[i][1],
        _ => pts[i][2],
    };
    let bin = pcd(Enc::Binary, fields, pts.len(), 1, VP0, &value);
    let msg = read_err(&write(dir.path(), "t.pcd", &bin[..bin.len() - 13]));
    assert!(
        msg.contains("truncated") && msg.contains("point 398"),
        "{msg}"
    );
    let comp = pcd(Enc::Compressed, fields, pts.len(), 1, VP0, &value);
    let msg = read_err(&write(dir.path(), "t.pcd", &comp[..comp.len() - 10]));
    assert!(
        msg.contains("truncated") && msg.contains("compressed"),
        "{msg}"
    );
    // Flip bytes in the LZF payload: an error, never a panic or garbage count.
    let mut bad = comp.clone();
    let start = bad.len() - 40;
    for b in &mut bad[start..] {
        *b = 0xE0;
    }
    let msg = read_err(&write(dir.path(), "c.pcd", &bad));
    assert!(msg.contains("LZF") || msg.contains("decompressed"), "{msg}");
    let asc = pcd(Enc::Ascii, fields, pts.len(), 1, VP0, &value);
    let text = String::from_utf8(asc).unwrap();
    let cut: String = text
        .lines()
        .take(text.lines().count() - 5)
        .map(|l| format!("{l}\n"))
        .collect();
    let msg = read_err(&write(dir.path(), "a.pcd", cut.as_bytes()));
    assert!(msg.contains("truncated") && msg.contains("395"), "{msg}");
    for (step, bytes) in [(11, &bin), (11, &comp)] {
        truncations_never_panic(dir.path(), "cut.pcd", bytes, step, pts.len());
    }
}

#[test]
fn malformed_headers() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str)] = &[
        (
            "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n",
            "no \"z\"",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
            "SIZE has 2",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F Q\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
            "TYPE must be",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n",
            "unsupported",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n",
            "WIDTH*HEIGHT",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA zipped\n",
            "DATA must be",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n",
            "no DATA",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 zz\n",
            "line 8: field \"z\"",
        ),
        (
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2 3\n4 5 6\n",
            "declares 1 points but has 2",
        ),
    ];
    for (text, want) in cases {
        let msg = read_err(&write(dir.path(), "m.pcd", text.as_bytes()));
        assert!(msg.contains(want), "{text:?}: {msg}");
    }
}

#[test]
fn implausible_compressed_size_is_rejected_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 350000000\nHEIGHT 1\n\
                  POINTS 350000000\nDATA binary_compressed\n"
        .to_vec();
    b.extend(16u32.to_le_bytes());
    b.extend(4_200_000_000u32.to_le_bytes());
    b.extend([0u8; 16]);
    let msg = read_err(&write(dir.path(), "z.pcd", &b));
    assert!(msg.contains("cannot expand"), "{msg}");
}
