//! The end-to-end bake step of the cross-crate tests (`inputs_e2e`, `shared_data_e2e`,
//! `slurm_cluster`): bake → `octabake verify` → `octabake export` → read-back, and
//! the parsed export.

use crate::cli::octabake_ok;
use crate::io::quiet;
use octasplat_bake::io::{self, PointCloud};
use octasplat_bake::{BakeOptions, BakeSummary, bake_files};
use octasplat_format::{AlignedBytes, SplatFile, attr};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// Default options, no progress bars.
pub fn opts() -> BakeOptions {
    BakeOptions::quiet()
}

/// Default options, no progress bars, nodes of at most `node_splats` splats.
pub fn opts_with_nodes(node_splats: u32) -> BakeOptions {
    let mut o = BakeOptions::quiet();
    o.recipe.node_splats = node_splats;
    o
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
                        .expect("a raw node's splat")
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
