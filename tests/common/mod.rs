//! Shared helpers of the cross-crate tests (`inputs_e2e`, `shared_data_e2e`,
//! `slurm_cluster`): the `octabake` binary, writers for every input format, and one
//! bake → `octabake verify` → `octabake export` → read-back step.

#![allow(dead_code)]

use octasplat_bake::io::{self, PointCloud};
use octasplat_bake::{BakeOptions, BakeSummary, bake_files};
use octasplat_format::{AlignedBytes, SplatFile, attr};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The `octabake` binary of this build: `$OCTABAKE` if set, else the one beside this
/// test's target directory (`target/PROFILE/octabake`), built with cargo first (once
/// per test process; a no-op when it is up to date, and `cargo test --workspace` has
/// built it already). A root test cannot name it with `CARGO_BIN_EXE_*`: it belongs
/// to another package.
pub fn octabake() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(p) = std::env::var_os("OCTABAKE") {
            return PathBuf::from(p);
        }
        // target/PROFILE/deps/TEST-HASH
        let exe = std::env::current_exe().unwrap();
        let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
        let target_dir = profile_dir.parent().unwrap();
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
        let mut build = Command::new(cargo);
        build
            .args(["build", "-p", "octasplat-bake", "--bin", "octabake"])
            .arg("--target-dir")
            .arg(target_dir)
            .current_dir(env!("CARGO_MANIFEST_DIR"));
        if release {
            build.arg("--release");
        }
        let status = build.status().expect("run cargo build for octabake");
        assert!(
            status.success(),
            "cargo build -p octasplat-bake --bin octabake failed"
        );
        let bin = profile_dir.join(format!("octabake{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.is_file(), "no octabake at {}", bin.display());
        bin
    })
}

/// Run `octabake ARGS` to completion (stdout and stderr captured).
pub fn run_octabake<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(octabake())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("run {}: {e}", octabake().display()))
}

/// Run `octabake ARGS`, panic with its stderr unless it exits 0, and return its stdout.
pub fn octabake_ok<S: AsRef<OsStr>>(args: &[S]) -> String {
    let out = run_octabake(args);
    let line: Vec<_> = args.iter().map(|a| a.as_ref().to_string_lossy()).collect();
    assert!(
        out.status.success(),
        "octabake {} failed ({}):\n{}",
        line.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("octabake writes UTF-8")
}

/// Default options, no progress bars.
pub fn opts() -> BakeOptions {
    BakeOptions::quiet()
}

/// No-op progress callback.
pub fn quiet() -> impl Fn(u64, u64) + Sync {
    |_, _| {}
}

/// Read a file with the baker's own readers (format from the extension).
pub fn read(path: &Path) -> PointCloud {
    io::read(path, None, &quiet()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// One vertex of an `octabake export` PLY (splat centres).
#[derive(Clone, Copy, Debug)]
pub struct Vtx {
    /// World position.
    pub p: [f64; 3],
    /// Unit normal.
    pub n: [f32; 3],
    /// RGBA, when the file has colour.
    pub c: Option<[u8; 4]>,
}

/// One splat of the `.osplat` file, decoded by the format crate, in world coordinates.
#[derive(Clone, Copy, Debug)]
pub struct FileSplat {
    /// Centre, world.
    pub p: [f64; 3],
    /// Centre normal.
    pub n: [f32; 3],
    /// Colour of the centre vertex.
    pub c: Option<[u8; 4]>,
}

/// Everything one bake produced.
pub struct Baked {
    /// The bake's summary.
    pub summary: BakeSummary,
    /// The `.osplat` file.
    pub splat_path: PathBuf,
    /// The exported PLY.
    pub ply_path: PathBuf,
    /// The exported PLY parsed by [`parse_export`] (positions, normals, colours).
    pub export: Vec<Vtx>,
    /// The exported PLY read back by `octasplat_bake::io::read`.
    pub readback: PointCloud,
    /// The splats decoded from the `.osplat` file by the format crate.
    pub splats: Vec<FileSplat>,
    /// Whether the file carries colour (the `rgba8` attribute).
    pub has_color: bool,
    /// The file's origin.
    pub origin: [f64; 3],
    /// The file's local bounds.
    pub bounds: ([f32; 3], [f32; 3]),
}

/// Bake `inputs` into `dir/<stem>.osplat` with `bake_files`, check it with `octabake
/// verify`, export it to `dir/<stem>.ply` with `octabake export`, and read the export
/// back twice (the baker's PLY reader and [`parse_export`]). Panics with the step and
/// the error on any failure.
pub fn bake_verify_export(inputs: &[PathBuf], dir: &Path, stem: &str, o: &BakeOptions) -> Baked {
    let splat_path = dir.join(format!("{stem}.osplat"));
    let ply_path = dir.join(format!("{stem}.ply"));
    let summary =
        bake_files(inputs, &splat_path, o).unwrap_or_else(|e| panic!("bake {inputs:?}: {e}"));
    let v = octabake_ok(&[OsStr::new("verify"), splat_path.as_os_str()]);
    assert!(v.contains("OK"), "verify {stem}: {v}");
    octabake_ok(&[
        OsStr::new("export"),
        splat_path.as_os_str(),
        OsStr::new("--ply"),
        ply_path.as_os_str(),
        OsStr::new("--level"),
        OsStr::new("0"),
    ]);
    assert!(
        ply_path.is_file(),
        "export {stem}: no {}",
        ply_path.display()
    );
    let export = parse_export(&ply_path);
    let readback = read(&ply_path);
    // The two PLY readers agree on every position and colour.
    assert_eq!(
        readback.positions.len(),
        export.len(),
        "{stem}: PLY readers disagree"
    );
    for (a, b) in readback.positions.iter().zip(&export) {
        assert_eq!(*a, b.p, "{stem}: PLY readers disagree on a position");
    }
    match &readback.colors {
        Some(cs) => {
            for (c, v) in cs.iter().zip(&export) {
                assert_eq!(Some(*c), v.c, "{stem}: PLY readers disagree on a colour");
            }
        }
        None => assert!(export.iter().all(|v| v.c.is_none())),
    }
    let bytes = AlignedBytes::read(&splat_path).unwrap();
    let f = SplatFile::parse(bytes.bytes()).unwrap();
    let origin = f.origin();
    // Level 0 alone: one splat per input point, in file order.
    let rgba = f.attribute(attr::RGBA8).cloned();
    let splats = f
        .level_cut(0)
        .into_iter()
        .flat_map(|i| {
            let f = &f;
            let rgba = rgba.clone();
            f.node_splats(i).enumerate().map(move |(j, s)| FileSplat {
                p: [0, 1, 2].map(|a| origin[a] + f64::from(s.centre[a])),
                n: s.normals[0],
                c: rgba.as_ref().map(|a| {
                    f.splat_attribute(i, j, a)
                        .try_into()
                        .expect("rgba8 is 4 bytes")
                }),
            })
        })
        .collect();
    Baked {
        summary,
        splat_path,
        ply_path,
        export,
        readback,
        splats,
        has_color: f.attribute(attr::RGBA8).is_some(),
        origin,
        bounds: f.bounds(),
    }
}

impl Baked {
    /// Points read − skipped − merged duplicates − removed outliers, from the summary.
    pub fn expected_count(&self) -> u64 {
        let p = &self.summary.points;
        p.read - p.skipped_invalid - p.duplicates_merged - p.outliers_removed
    }

    /// The exported PLY holds exactly [`Self::expected_count`] points, as do the file and
    /// the summary's `used`.
    pub fn assert_count(&self, what: &str) {
        let want = self.expected_count();
        let p = &self.summary.points;
        assert_eq!(
            self.readback.positions.len() as u64,
            want,
            "{what}: exported {} points; read {} − skipped {} − merged {} − outliers {} = {want}",
            self.readback.positions.len(),
            p.read,
            p.skipped_invalid,
            p.duplicates_merged,
            p.outliers_removed
        );
        assert_eq!(p.used, want, "{what}: summary.used");
        assert_eq!(self.splats.len() as u64, want, "{what}: splats in the file");
    }
}

/// Parse an `octabake export` PLY (binary little-endian; `x y z` double or float,
/// `nx ny nz` float, optional `red green blue alpha` uchar).
pub fn parse_export(path: &Path) -> Vec<Vtx> {
    let b = std::fs::read(path).unwrap();
    let end = b
        .windows(11)
        .position(|w| w == b"end_header\n")
        .expect("end_header")
        + 11;
    let header = std::str::from_utf8(&b[..end]).unwrap();
    assert!(
        header.starts_with("ply\nformat binary_little_endian 1.0\n"),
        "{header}"
    );
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .expect("vertex element")
        .parse()
        .unwrap();
    let double = header.contains("property double x");
    let color = header.contains("property uchar red");
    let cw = if double { 8 } else { 4 };
    let stride = 3 * cw + 12 + if color { 4 } else { 0 };
    let body = &b[end..];
    assert_eq!(body.len(), n * stride, "{}: body size", path.display());
    (0..n)
        .map(|i| {
            let r = &body[i * stride..(i + 1) * stride];
            let p = [0, 1, 2].map(|a| {
                if double {
                    f64::from_le_bytes(r[a * 8..a * 8 + 8].try_into().unwrap())
                } else {
                    f64::from(f32::from_le_bytes(r[a * 4..a * 4 + 4].try_into().unwrap()))
                }
            });
            let o = 3 * cw;
            let n = [0, 1, 2]
                .map(|a| f32::from_le_bytes(r[o + a * 4..o + a * 4 + 4].try_into().unwrap()));
            let c = color.then(|| [r[o + 12], r[o + 13], r[o + 14], r[o + 15]]);
            Vtx { p, n, c }
        })
        .collect()
}

/// Squared distance.
pub fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

/// `n · (v − p)`.
pub fn facing(n: [f32; 3], p: [f64; 3], v: [f64; 3]) -> f64 {
    (0..3).map(|k| f64::from(n[k]) * (v[k] - p[k])).sum()
}

/// Index of and distance to the nearest of `pts` to `q` (brute force: test sizes only).
pub fn nearest(pts: &[[f64; 3]], q: [f64; 3]) -> (usize, f64) {
    let (i, d2) = pts
        .iter()
        .enumerate()
        .map(|(i, p)| (i, dist2(*p, q)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("non-empty");
    (i, d2.sqrt())
}

/// A uniform bucket grid over `pts` for nearest-point queries on larger clouds.
pub struct Grid<'a> {
    pts: &'a [[f64; 3]],
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl<'a> Grid<'a> {
    /// Buckets of edge `cell`.
    pub fn new(pts: &'a [[f64; 3]], cell: f64) -> Self {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in pts {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let dims = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / cell) as usize + 1);
        let cells = dims[0] * dims[1] * dims[2];
        assert!(cells < 1 << 26, "grid too fine: {dims:?}");
        let mut g = Grid {
            pts,
            lo,
            cell,
            dims,
            start: vec![0; cells + 1],
            items: vec![0; pts.len()],
        };
        let ids: Vec<usize> = pts.iter().map(|p| g.cell_of(*p)).collect();
        for &c in &ids {
            g.start[c + 1] += 1;
        }
        for c in 0..cells {
            g.start[c + 1] += g.start[c];
        }
        let mut fill = g.start.clone();
        for (i, &c) in ids.iter().enumerate() {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g
    }

    fn coords(&self, p: [f64; 3]) -> [i64; 3] {
        [0, 1, 2].map(|a| ((p[a] - self.lo[a]) / self.cell).floor() as i64)
    }

    fn cell_of(&self, p: [f64; 3]) -> usize {
        let c = self.coords(p);
        let c = [0, 1, 2].map(|a| c[a].clamp(0, self.dims[a] as i64 - 1) as usize);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Indices of every point within `r` of `q` (`r` at most one cell).
    pub fn within(&self, q: [f64; 3], r: f64) -> Vec<usize> {
        assert!(r <= self.cell);
        let c = self.coords(q);
        let mut out = Vec::new();
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let cc = [c[0] + dx, c[1] + dy, c[2] + dz];
                    if (0..3).any(|a| cc[a] < 0 || cc[a] >= self.dims[a] as i64) {
                        continue;
                    }
                    let id = ((cc[2] as usize * self.dims[1]) + cc[1] as usize) * self.dims[0]
                        + cc[0] as usize;
                    for &i in &self.items[self.start[id] as usize..self.start[id + 1] as usize] {
                        if dist2(self.pts[i as usize], q) <= r * r {
                            out.push(i as usize);
                        }
                    }
                }
            }
        }
        out
    }
}

/// `n` points of a Fibonacci lattice on the sphere `centre`, `radius` (quasi-uniform,
/// deterministic), with their outward unit normals.
pub fn fibonacci_sphere(n: usize, centre: [f64; 3], radius: f64) -> Vec<([f64; 3], [f64; 3])> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            let d = [r * a.cos(), r * a.sin(), z];
            ([0, 1, 2].map(|k| centre[k] + radius * d[k]), d)
        })
        .collect()
}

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
    let header = b.into_header().unwrap();
    let mut w = las::Writer::from_path(path, header).unwrap();
    for (i, p) in pts.iter().enumerate() {
        let mut q = las::Point {
            x: p[0],
            y: p[1],
            z: p[2],
            gps_time: Some(i as f64),
            ..Default::default()
        };
        if let Some(rgb) = rgb {
            q.color = Some(las::Color::new(rgb[i][0], rgb[i][1], rgb[i][2]));
        }
        w.write_point(q).unwrap();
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

/// Rotate `p` by the unit quaternion `(w, x, y, z)`.
pub fn rotate(q: [f64; 4], p: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
}

/// A unit quaternion `(w, x, y, z)` for `angle` radians about `axis`.
pub fn quat(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let l = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let s = (0.5 * angle).sin() / l;
    [(0.5 * angle).cos(), axis[0] * s, axis[1] * s, axis[2] * s]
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
    use e57::{E57Writer, Quaternion, Record, RecordValue, Transform, Translation};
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
        pc.set_transform(Some(Transform {
            rotation: Quaternion {
                w: qw,
                x: qx,
                y: qy,
                z: qz,
            },
            translation: Translation {
                x: s.scanner[0],
                y: s.scanner[1],
                z: s.scanner[2],
            },
        }));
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

/// The names in `dir`, sorted.
pub fn dir_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
