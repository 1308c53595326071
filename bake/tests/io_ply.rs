//! PLY reader: ascii / binary little- and big-endian round trips with extra
//! properties, list properties and extra elements in any order; malformed and
//! truncated files.

use octasplat_testkit as io_common;

use io_common::{
    assert_positions, point_sphere as sphere, quiet, read_err, truncations_never_panic, write,
};
use octasplat_bake::io::{self, InputFormat};

#[derive(Clone, Copy, PartialEq)]
enum Enc {
    Ascii,
    Le,
    Be,
}

/// Append one value of PLY type `ty`.
fn put(buf: &mut Vec<u8>, enc: Enc, ty: &str, v: f64) {
    if enc == Enc::Ascii {
        buf.extend_from_slice(format!("{v} ").as_bytes());
        return;
    }
    macro_rules! b {
        ($t:ty) => {{
            let x = v as $t;
            if enc == Enc::Le {
                x.to_le_bytes().to_vec()
            } else {
                x.to_be_bytes().to_vec()
            }
        }};
    }
    let bytes = match ty {
        "char" => b!(i8),
        "uchar" => b!(u8),
        "short" => b!(i16),
        "ushort" => b!(u16),
        "int" => b!(i32),
        "uint" => b!(u32),
        "float" => b!(f32),
        "double" => b!(f64),
        _ => panic!("type {ty}"),
    };
    buf.extend_from_slice(&bytes);
}

fn end_instance(buf: &mut Vec<u8>, enc: Enc) {
    if enc == Enc::Ascii {
        buf.push(b'\n');
    }
}

struct Opts {
    xyz_ty: &'static str,
    /// Colour property type: None, "uchar", "float", "ushort".
    color_ty: Option<&'static str>,
    alpha: bool,
    /// A list property between y and z inside the vertex element.
    vertex_list: bool,
    /// An element before the vertex element.
    element_before: bool,
    faces: usize,
}

fn ply(enc: Enc, pts: &[[f64; 3]], cols: &[[u8; 4]], o: &Opts) -> Vec<u8> {
    let fmt = match enc {
        Enc::Ascii => "ascii",
        Enc::Le => "binary_little_endian",
        Enc::Be => "binary_big_endian",
    };
    let mut h = format!(
        "ply\nformat {fmt} 1.0\ncomment written by the io_ply test\nobj_info is_cyberware_data 0\n"
    );
    if o.element_before {
        h += "element camera 2\nproperty float view_px\nproperty list uchar int junk\n";
    }
    h += &format!("element vertex {}\n", pts.len());
    h += &format!(
        "property {0} x\nproperty float confidence\nproperty {0} y\n",
        o.xyz_ty
    );
    if o.vertex_list {
        h += "property list uchar float tags\n";
    }
    h += &format!("property {} z\n", o.xyz_ty);
    if let Some(ct) = o.color_ty {
        h += &format!("property {ct} red\nproperty {ct} green\nproperty {ct} blue\n");
        if o.alpha {
            h += &format!("property {ct} alpha\n");
        }
    }
    h += "property uchar intensity\n";
    if o.faces > 0 {
        h += &format!(
            "element face {}\nproperty list uchar int vertex_indices\n",
            o.faces
        );
    }
    h += "end_header\n";
    let mut buf = h.into_bytes();
    if o.element_before {
        for k in 0..2 {
            put(&mut buf, enc, "float", k as f64);
            put(&mut buf, enc, "uchar", 3.0);
            for j in 0..3 {
                put(&mut buf, enc, "int", j as f64);
            }
            end_instance(&mut buf, enc);
        }
    }
    for (i, (p, c)) in pts.iter().zip(cols).enumerate() {
        put(&mut buf, enc, o.xyz_ty, p[0]);
        put(&mut buf, enc, "float", 0.25);
        put(&mut buf, enc, o.xyz_ty, p[1]);
        if o.vertex_list {
            let n = i % 3;
            put(&mut buf, enc, "uchar", n as f64);
            for j in 0..n {
                put(&mut buf, enc, "float", j as f64 + 0.5);
            }
        }
        put(&mut buf, enc, o.xyz_ty, p[2]);
        if let Some(ct) = o.color_ty {
            let channels = if o.alpha { 4 } else { 3 };
            for &v in &c[..channels] {
                let v = match ct {
                    "float" => f64::from(v) / 255.0,
                    "ushort" => f64::from(v) * 257.0,
                    _ => f64::from(v),
                };
                put(&mut buf, enc, ct, v);
            }
        }
        put(&mut buf, enc, "uchar", 7.0);
        end_instance(&mut buf, enc);
    }
    for f in 0..o.faces {
        put(&mut buf, enc, "uchar", 3.0);
        for j in 0..3 {
            put(&mut buf, enc, "int", ((f + j) % pts.len().max(1)) as f64);
        }
        end_instance(&mut buf, enc);
    }
    buf
}

fn full_opts() -> Opts {
    Opts {
        xyz_ty: "float",
        color_ty: Some("uchar"),
        alpha: true,
        vertex_list: true,
        element_before: true,
        faces: 17,
    }
}

#[test]
fn round_trip_all_encodings_with_extras() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, mut cols) = sphere(5000, 1);
    for (i, c) in cols.iter_mut().enumerate() {
        c[3] = (i % 200) as u8;
    }
    for (enc, name) in [
        (Enc::Ascii, "a.ply"),
        (Enc::Le, "le.ply"),
        (Enc::Be, "be.ply"),
    ] {
        let path = write(dir.path(), name, &ply(enc, &pts, &cols, &full_opts()));
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_positions(&c.positions, &pts, 0.0);
        assert_eq!(c.colors.as_deref(), Some(&cols[..]), "{name}: colours");
        assert_eq!(c.skipped_invalid, 0);
        assert!(c.viewpoint_index.is_none() && c.viewpoints.is_empty());
        assert_eq!(c.sources, vec![path.clone()]);
    }
}

#[test]
fn double_coordinates_keep_f64_precision() {
    let dir = tempfile::tempdir().unwrap();
    // Georeferenced-like values that f32 cannot hold.
    let pts: Vec<[f64; 3]> = (0..100)
        .map(|i| {
            [
                1_234_567.123_456_7 + i as f64 * 1e-6,
                7_654_321.000_001,
                -0.1 * i as f64,
            ]
        })
        .collect();
    let cols = vec![[0u8; 4]; pts.len()];
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let o = Opts {
            xyz_ty: "double",
            color_ty: None,
            alpha: false,
            vertex_list: false,
            element_before: false,
            faces: 0,
        };
        let path = write(dir.path(), "d.ply", &ply(enc, &pts, &cols, &o));
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_positions(&c.positions, &pts, 0.0);
        assert!(c.colors.is_none());
    }
}

#[test]
fn float_and_ushort_colours_and_integer_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let pts: Vec<[f64; 3]> = (0..300)
        .map(|i| [i as f64, -(i as f64), (i * 3) as f64])
        .collect();
    let cols: Vec<[u8; 4]> = (0..300)
        .map(|i| [(i % 256) as u8, 255 - (i % 256) as u8, 9, 255])
        .collect();
    for ct in ["float", "ushort"] {
        for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
            let o = Opts {
                xyz_ty: "int",
                color_ty: Some(ct),
                alpha: false,
                vertex_list: false,
                element_before: false,
                faces: 3,
            };
            let path = write(dir.path(), "c.ply", &ply(enc, &pts, &cols, &o));
            let c = io::read(&path, None, &quiet()).unwrap();
            assert_positions(&c.positions, &pts, 0.0);
            assert_eq!(c.colors.as_deref(), Some(&cols[..]), "{ct} colours");
        }
    }
}

#[test]
fn nan_and_inf_vertices_are_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let (mut pts, cols) = sphere(50, 3);
    pts[3][0] = f64::NAN;
    pts[10][2] = f64::INFINITY;
    pts[49][1] = f64::NEG_INFINITY;
    let want: Vec<[f64; 3]> = pts
        .iter()
        .copied()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    let want_cols: Vec<[u8; 4]> = pts
        .iter()
        .zip(&cols)
        .filter(|(p, _)| p.iter().all(|v| v.is_finite()))
        .map(|(_, c)| *c)
        .collect();
    for enc in [Enc::Ascii, Enc::Le, Enc::Be] {
        let path = write(dir.path(), "n.ply", &ply(enc, &pts, &cols, &full_opts()));
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_eq!(c.skipped_invalid, 3);
        assert_positions(&c.positions, &want, 0.0);
        assert_eq!(c.colors.unwrap(), want_cols);
    }
}

#[test]
fn many_blocks_keep_order() {
    // > 4 MiB of ASCII and binary: several parallel blocks, order preserved.
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(300_000, 9);
    for enc in [Enc::Ascii, Enc::Le] {
        let o = Opts {
            faces: 0,
            element_before: false,
            vertex_list: false,
            ..full_opts()
        };
        let bytes = ply(enc, &pts, &cols, &o);
        let path = write(dir.path(), "big.ply", &bytes);
        let c = io::read(&path, None, &quiet()).unwrap();
        assert_positions(&c.positions, &pts, 0.0);
        assert_eq!(c.colors.unwrap(), cols);
    }
}

#[test]
fn crlf_ascii_and_blank_lines() {
    let dir = tempfile::tempdir().unwrap();
    let text = "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\n\
                property float z\r\nend_header\r\n1 2 3\r\n\r\n4 5 6\r\n7 8 9\r\n";
    let path = write(dir.path(), "crlf.ply", text.as_bytes());
    let c = io::read(&path, None, &quiet()).unwrap();
    assert_eq!(
        c.positions,
        vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]
    );
}

#[test]
fn truncated_binary_names_element_and_index() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(1000, 4);
    let o = Opts {
        vertex_list: false,
        element_before: false,
        ..full_opts()
    };
    let bytes = ply(Enc::Le, &pts, &cols, &o);
    let header_len = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    // x f32, confidence f32, y f32, z f32, rgba 4 x u8, intensity u8 = 21 bytes.
    let stride = 21;
    let cut = header_len + 734 * stride + 5;
    let path = write(dir.path(), "t.ply", &bytes[..cut]);
    let msg = read_err(&path);
    assert!(
        msg.contains("truncated") && msg.contains("\"vertex\"") && msg.contains("instance 734"),
        "{msg}"
    );
    // Cut inside the faces: the vertices are complete, the faces are not.
    let cut = bytes.len() - 20;
    let path = write(dir.path(), "t.ply", &bytes[..cut]);
    let msg = read_err(&path);
    assert!(
        msg.contains("\"face\"") && msg.contains("truncated"),
        "{msg}"
    );
}

#[test]
fn truncated_ascii_names_element() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(100, 5);
    let o = Opts {
        faces: 0,
        ..full_opts()
    };
    let text = ply(Enc::Ascii, &pts, &cols, &o);
    let s = String::from_utf8(text).unwrap();
    let keep: Vec<&str> = s.lines().collect();
    // Drop the last 10 vertex lines.
    let cut = keep[..keep.len() - 10].join("\n") + "\n";
    let path = write(dir.path(), "t.ply", cut.as_bytes());
    let msg = read_err(&path);
    assert!(
        msg.contains("\"vertex\"") && msg.contains("instance 90"),
        "{msg}"
    );
}

#[test]
fn malformed_headers_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str)] = &[
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n",
            "\"z\"",
        ),
        (
            "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int v\nend_header\n0\n",
            "no `vertex`",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
            "end_header",
        ),
        (
            "ply\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n",
            "format",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty quux x\nend_header\n",
            "unknown property type",
        ),
        (
            "ply\nformat binary_middle_endian 1.0\nend_header\n",
            "unknown format",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex many\nend_header\n",
            "bad element count",
        ),
        (
            "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
            "property before any element",
        ),
        ("plyx\n", "not a PLY file"),
    ];
    for (text, want) in cases {
        let path = write(dir.path(), "m.ply", text.as_bytes());
        let msg = read_err(&path);
        assert!(msg.contains(want), "{text:?}: {msg}");
    }
    let text = "ply\nformat ascii 1.0\ncomment c\nelement vertex 3\nproperty float x\nproperty float y\n\
                property float z\nend_header\n1 2 3\n4 five 6\n7 8 9\n";
    let path = write(dir.path(), "v.ply", text.as_bytes());
    let msg = read_err(&path);
    assert!(
        msg.contains("line 10") && msg.contains("\"y\"") && msg.contains("five"),
        "{msg}"
    );
    let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n\
                property float z\nend_header\n1 2 3\n4 5\n";
    let path = write(dir.path(), "v.ply", text.as_bytes());
    let msg = read_err(&path);
    assert!(msg.contains("line 9") && msg.contains("\"z\""), "{msg}");
}

#[test]
fn huge_declared_counts_are_errors_not_allocations() {
    let dir = tempfile::tempdir().unwrap();
    let text = "ply\nformat binary_little_endian 1.0\nelement vertex 18446744073709551615\n\
                property float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0";
    let path = write(dir.path(), "h.ply", text.as_bytes());
    assert!(read_err(&path).contains("truncated"));
    let text = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n\
                property float x\nproperty list uint float l\nproperty float y\nproperty float z\nend_header\n\0\0\0\0\xff\xff\xff\xff";
    let path = write(dir.path(), "h.ply", text);
    assert!(read_err(&path).contains("truncated"));
}

#[test]
fn every_truncation_is_an_error_or_fewer_points_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(40, 6);
    for (enc, step) in [(Enc::Le, 7), (Enc::Be, 5), (Enc::Ascii, 3)] {
        let bytes = ply(enc, &pts, &cols, &full_opts());
        // ASCII can be cut inside the last number and still parse (the count is
        // right); binary cannot.
        let strict = if enc == Enc::Ascii { 0 } else { pts.len() };
        truncations_never_panic(dir.path(), "cut.ply", &bytes, step, strict);
    }
}

#[test]
fn format_override_reads_a_misnamed_file() {
    let dir = tempfile::tempdir().unwrap();
    let (pts, cols) = sphere(20, 7);
    let path = write(
        dir.path(),
        "scan.dat",
        &ply(Enc::Be, &pts, &cols, &full_opts()),
    );
    let c = io::read(&path, Some(InputFormat::Ply), &quiet()).unwrap();
    assert_positions(&c.positions, &pts, 0.0);
}
