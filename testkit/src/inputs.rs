//! Writers for every input format the baker reads (PLY ascii/binary, LAS/LAZ, PCD,
//! E57 with scanner poses), for well-formed test inputs; and small deterministic
//! point sets to write with them.

use crate::geom::rotate;
use crate::rng::Rng;
use std::path::Path;

/// Round to f32 and back, so text and float encodings carry the value exactly.
pub fn f32_exact(p: [f64; 3]) -> [f64; 3] {
    p.map(|v| f64::from(v as f32))
}

/// A distinct, position-independent colour per index.
pub fn color_of(i: usize) -> [u8; 3] {
    [(i % 251) as u8, (i / 251 % 256) as u8, (i * 37 % 253) as u8]
}

/// Write a PLY: ascii (`%.17g`-exact doubles) or binary little-endian, coordinates
/// `double` or `float`, optional `red green blue` uchar.
pub fn write_ply(
    path: &Path,
    pts: &[[f64; 3]],
    rgb: Option<&[[u8; 3]]>,
    binary: bool,
    double: bool,
) {
    let t = if double { "double" } else { "float" };
    let mut out = format!(
        "ply\nformat {} 1.0\ncomment octasplat test\nelement vertex {}\nproperty {t} x\nproperty {t} y\nproperty {t} z\n",
        if binary {
            "binary_little_endian"
        } else {
            "ascii"
        },
        pts.len()
    );
    if rgb.is_some() {
        out.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    out.push_str("end_header\n");
    let mut b = out.into_bytes();
    for (i, p) in pts.iter().enumerate() {
        if binary {
            for v in p {
                if double {
                    b.extend_from_slice(&v.to_le_bytes());
                } else {
                    b.extend_from_slice(&(*v as f32).to_le_bytes());
                }
            }
            if let Some(c) = rgb {
                b.extend_from_slice(&c[i]);
            }
        } else {
            let mut line = if double {
                format!("{:?} {:?} {:?}", p[0], p[1], p[2])
            } else {
                format!("{:?} {:?} {:?}", p[0] as f32, p[1] as f32, p[2] as f32)
            };
            if let Some(c) = rgb {
                line += &format!(" {} {} {}", c[i][0], c[i][1], c[i][2]);
            }
            line.push('\n');
            b.extend_from_slice(line.as_bytes());
        }
    }
    std::fs::write(path, b).unwrap();
}

/// Write a LAS (or, with `compressed`, LAZ) 1.2 file, point format 3 (GPS time + RGB)
/// when `rgb` is given, else 1; `scale` on every axis, `offset` per axis. The points
/// must lie on the scale grid.
pub fn write_las(
    path: &Path,
    pts: &[[f64; 3]],
    rgb: Option<&[[u16; 3]]>,
    scale: f64,
    offset: [f64; 3],
    compressed: bool,
) {
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(if rgb.is_some() { 3 } else { 1 }).unwrap();
    b.point_format.is_compressed = compressed;
    let t = |offset| las::Transform { scale, offset };
    b.transforms = las::Vector {
        x: t(offset[0]),
        y: t(offset[1]),
        z: t(offset[2]),
    };
    write_las_with(path, b, pts, rgb);
}

/// Write `pts` (on the builder's scale grid) under the header of `b`: point `i` gets
/// the colour `rgb[i]` when given, and GPS time `i` when the point format has one.
pub fn write_las_with(path: &Path, b: las::Builder, pts: &[[f64; 3]], rgb: Option<&[[u16; 3]]>) {
    let header = b.into_header().unwrap();
    let gps = header.point_format().has_gps_time;
    let mut w = las::Writer::from_path(path, header).unwrap();
    for (i, p) in pts.iter().enumerate() {
        w.write_point(las::Point {
            x: p[0],
            y: p[1],
            z: p[2],
            gps_time: gps.then_some(i as f64),
            color: rgb.map(|c| las::Color::new(c[i][0], c[i][1], c[i][2])),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
}

/// The packed PCL colour word `0x00RRGGBB` (alpha is not used by `rgb`).
pub fn pcd_pack(c: [u8; 3]) -> u32 {
    u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2])
}

/// Write a PCD 0.7 with fields `x y z` (F4) and, when given, `rgb` (a packed F4, as PCL
/// writes it), `DATA ascii` or `binary`.
pub fn write_pcd(path: &Path, pts: &[[f64; 3]], rgb: Option<&[[u8; 3]]>, binary: bool) {
    let (fields, size, ty, count) = if rgb.is_some() {
        ("x y z rgb", "4 4 4 4", "F F F F", "1 1 1 1")
    } else {
        ("x y z", "4 4 4", "F F F", "1 1 1")
    };
    let n = pts.len();
    let mut b = format!(
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {fields}\nSIZE {size}\nTYPE {ty}\nCOUNT {count}\n\
         WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {}\n",
        if binary { "binary" } else { "ascii" }
    )
    .into_bytes();
    for (i, p) in pts.iter().enumerate() {
        if binary {
            for v in p {
                b.extend_from_slice(&(*v as f32).to_le_bytes());
            }
            if let Some(c) = rgb {
                b.extend_from_slice(&pcd_pack(c[i]).to_le_bytes());
            }
        } else {
            let mut line = format!("{:?} {:?} {:?}", p[0] as f32, p[1] as f32, p[2] as f32);
            if let Some(c) = rgb {
                // PCL writes a packed float colour as its integer bit pattern.
                line += &format!(" {}", pcd_pack(c[i]));
            }
            line.push('\n');
            b.extend_from_slice(line.as_bytes());
        }
    }
    std::fs::write(path, b).unwrap();
}

/// One E57 scan to write: world points, the scanner pose (rotation, translation =
/// scanner position), optional colour.
pub struct E57Scan {
    /// World positions.
    pub world: Vec<[f64; 3]>,
    /// Pose rotation `(w, x, y, z)`.
    pub rotation: [f64; 4],
    /// Pose translation: the scanner position in world coordinates.
    pub scanner: [f64; 3],
    /// Per-point colour.
    pub rgb: Option<Vec<[u8; 3]>>,
}

/// Write `scans` to one E57 file: each scan's points in its own scanner frame
/// (`local = Rᵀ (world − t)`, f64 Cartesian) with its pose, so the reader must apply it.
pub fn write_e57(path: &Path, scans: &[E57Scan]) {
    use e57::{E57Writer, Record, RecordValue};
    let mut w = E57Writer::from_file(path, "octasplat-e2e").unwrap();
    for (si, s) in scans.iter().enumerate() {
        let mut proto = vec![
            Record::CARTESIAN_X_F64,
            Record::CARTESIAN_Y_F64,
            Record::CARTESIAN_Z_F64,
        ];
        if s.rgb.is_some() {
            proto.extend([
                Record::COLOR_RED_U8,
                Record::COLOR_GREEN_U8,
                Record::COLOR_BLUE_U8,
            ]);
        }
        let mut pc = w.add_pointcloud(&format!("scan-{si}"), proto).unwrap();
        let [qw, qx, qy, qz] = s.rotation;
        pc.set_transform(Some(e57_pose([qw, qx, qy, qz], s.scanner)));
        let inverse = [qw, -qx, -qy, -qz];
        for (i, p) in s.world.iter().enumerate() {
            let d = [0, 1, 2].map(|k| p[k] - s.scanner[k]);
            let l = rotate(inverse, d);
            let mut v = vec![
                RecordValue::Double(l[0]),
                RecordValue::Double(l[1]),
                RecordValue::Double(l[2]),
            ];
            if let Some(c) = &s.rgb {
                v.extend(c[i].map(|x| RecordValue::Integer(i64::from(x))));
            }
            pc.add_point(v).unwrap();
        }
        pc.finalize().unwrap();
    }
    w.finalize().unwrap();
}

/// `n` points on a unit sphere around (1, -2, 3), with colours; positions are
/// f32-representable so any float encoding round-trips them exactly.
pub fn point_sphere(n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<[u8; 4]>) {
    let mut rng = Rng(seed | 1);
    let mut p = Vec::with_capacity(n);
    let mut c = Vec::with_capacity(n);
    for i in 0..n {
        let z = rng.uniform() * 2.0 - 1.0;
        let a = rng.uniform() * std::f64::consts::TAU;
        let r = (1.0 - z * z).sqrt();
        let q = [1.0 + r * a.cos(), -2.0 + r * a.sin(), 3.0 + z];
        p.push(q.map(|v| f64::from(v as f32)));
        c.push([
            (i % 256) as u8,
            (i * 7 % 256) as u8,
            (i * 13 % 256) as u8,
            255,
        ]);
    }
    (p, c)
}

/// An E57 scan pose: rotation `q` = `(w, x, y, z)`, translation `t` (the scanner position).
pub fn e57_pose(q: [f64; 4], t: [f64; 3]) -> e57::Transform {
    e57::Transform {
        rotation: e57::Quaternion {
            w: q[0],
            x: q[1],
            y: q[2],
            z: q[3],
        },
        translation: e57::Translation {
            x: t[0],
            y: t[1],
            z: t[2],
        },
    }
}

/// LAS coordinate transforms: `scale` on every axis, `offset` per axis.
pub fn las_transforms(scale: f64, offset: [f64; 3]) -> las::Vector<las::Transform> {
    let t = |offset| las::Transform { scale, offset };
    las::Vector {
        x: t(offset[0]),
        y: t(offset[1]),
        z: t(offset[2]),
    }
}

/// Write `positions` as XYZ text, one `x y z` line each (Rust's shortest round-trip
/// formatting, so the reader gets the very values back).
pub fn write_xyz(path: &Path, positions: &[[f64; 3]]) {
    let mut s = String::with_capacity(positions.len() * 40);
    for p in positions {
        s.push_str(&format!("{} {} {}\n", p[0], p[1], p[2]));
    }
    std::fs::write(path, s).unwrap();
}

/// XYZ text (one `x y z` line a point) of the torus of major radius 1 and minor
/// radius 0.35 at the angles `(u, v)`: around its axis, around its tube.
pub fn torus_xyz_text(angles: impl IntoIterator<Item = (f64, f64)>) -> String {
    let mut s = String::new();
    for (u, v) in angles {
        let r = 1.0 + 0.35 * v.cos();
        s.push_str(&format!(
            "{} {} {}\n",
            r * u.cos(),
            r * u.sin(),
            0.35 * v.sin()
        ));
    }
    s
}
