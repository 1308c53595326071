//! `octabake info | verify | export`: look into `.osplat` files.
//!
//! Every error names the file. `verify` returns `Err` (so the binary exits
//! non-zero) naming the first bad section or chunk.

use anyhow::{Context, bail};
use octasplat_format::atomic::AtomicFile;
use octasplat_format::mmap::MappedFile;
use octasplat_format::{ColorMode, SPLAT_BYTES, SPLAT_INDICES, SplatFile, VERTS_PER_SPLAT};
use serde_json::json;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

fn open(path: &Path) -> anyhow::Result<MappedFile> {
    MappedFile::open(path).with_context(|| format!("opening {}", path.display()))
}

fn parse<'a>(path: &Path, map: &'a MappedFile) -> anyhow::Result<SplatFile<'a>> {
    SplatFile::parse(map.bytes())
        .with_context(|| format!("{}: not a valid .osplat file", path.display()))
}

fn mode_name(m: ColorMode) -> &'static str {
    match m {
        ColorMode::None => "none",
        ColorMode::PerSplat => "per-splat",
        ColorMode::PerVertex => "per-vertex",
    }
}

fn world(origin: [f64; 3], p: [f32; 3]) -> [f64; 3] {
    [0, 1, 2].map(|a| origin[a] + f64::from(p[a]))
}

fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < UNITS.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.2} {} ({n} bytes)", UNITS[u])
    }
}

/// Describe a splat file: version, splat and chunk counts, bounds (local and
/// world = origin + local), bytes per splat, file size, colour mode, sections
/// and metadata; as text, or as a JSON object when `json`.
pub fn info(path: &Path, json: bool) -> anyhow::Result<String> {
    let map = open(path)?;
    let f = parse(path, &map)?;
    let (major, minor) = f.version();
    let (lo, hi) = f.bounds();
    let origin = f.origin();
    let splats = f.splat_count();
    let geometry = SPLAT_BYTES;
    let color = f.color_mode().bytes_per_splat();
    let per_splat = if splats > 0 {
        f.file_len() as f64 / splats as f64
    } else {
        0.0
    };
    let metadata: serde_json::Value = serde_json::from_str(f.metadata())
        .unwrap_or_else(|_| serde_json::Value::String(f.metadata().to_owned()));
    if json {
        let sections: Vec<_> = f
            .sections()
            .iter()
            .map(|s| json!({"kind": s.kind, "name": s.name(), "offset": s.offset, "length": s.length}))
            .collect();
        let v = json!({
            "file": path.display().to_string(),
            "file_bytes": f.file_len(),
            "version": format!("{major}.{minor}"),
            "splats": splats,
            "chunks": f.chunk_count(),
            "max_chunk_splats": f.max_chunk_splats(),
            "color_mode": mode_name(f.color_mode()),
            "bytes_per_splat": per_splat,
            "geometry_bytes_per_splat": geometry,
            "color_bytes_per_splat": color,
            "origin": origin,
            "bounds_local": {"min": lo, "max": hi},
            "bounds_world": {"min": world(origin, lo), "max": world(origin, hi)},
            "sections": sections,
            "metadata": metadata,
        });
        return Ok(serde_json::to_string_pretty(&v)?);
    }
    let mut s = String::new();
    let mut line = |l: String| {
        s.push_str(&l);
        s.push('\n');
    };
    line(format!("file:            {}", path.display()));
    line(format!("format:          .osplat v{major}.{minor}"));
    line(format!("size:            {}", human_bytes(f.file_len())));
    line(format!("splats:          {splats}"));
    line(format!(
        "chunks:          {} (at most {} splats each)",
        f.chunk_count(),
        f.max_chunk_splats()
    ));
    line(format!("colour:          {}", mode_name(f.color_mode())));
    line(format!(
        "bytes per splat: {per_splat:.2} in the file ({geometry} geometry + {color} colour)"
    ));
    line(format!("origin:          {origin:?}"));
    line(format!("bounds (local):  {lo:?} .. {hi:?}"));
    line(format!(
        "bounds (world):  {:?} .. {:?}",
        world(origin, lo),
        world(origin, hi)
    ));
    line("sections:".into());
    for (i, x) in f.sections().iter().enumerate() {
        line(format!(
            "  {i}: {:<12} offset {:>12}  length {:>12}",
            x.name(),
            x.offset,
            x.length
        ));
    }
    let pretty = serde_json::to_string_pretty(&metadata)?;
    line(format!("metadata:\n{pretty}"));
    Ok(s)
}

/// Check every checksum of a splat file: `Ok(message)` if intact, an error
/// naming the file and the first bad section or chunk otherwise.
pub fn verify(path: &Path) -> anyhow::Result<String> {
    let map = open(path)?;
    let t = Instant::now();
    let f = parse(path, &map)?;
    f.verify()
        .with_context(|| format!("{}: corrupted", path.display()))?;
    let secs = t.elapsed().as_secs_f64();
    let checks = f.chunk_count() + f.sections().iter().filter(|s| s.has_own_checksum()).count() + 1;
    Ok(format!(
        "{}: OK: {} splats in {} chunks, {checks} checksums match ({} in {secs:.3} s, {:.2} GB/s)",
        path.display(),
        f.splat_count(),
        f.chunk_count(),
        human_bytes(f.file_len()),
        f.file_len() as f64 / secs.max(1e-9) / 1e9
    ))
}

/// Export a splat file as a binary little-endian PLY, atomically.
///
/// Without `mesh`: one vertex per splat centre, properties `x y z nx ny nz`
/// (+ `red green blue alpha` when the file has colour; per-vertex colour
/// takes the centre's). With `mesh`: every vertex of every octagon and 8
/// triangles per splat (`face` element, `vertex_indices` as uchar count +
/// uint indices). Coordinates are world coordinates, `double` when the
/// file's origin is non-zero, `float` otherwise.
pub fn export_ply(path: &Path, out: &Path, mesh: bool) -> anyhow::Result<String> {
    let map = open(path)?;
    let f = parse(path, &map)?;
    let origin = f.origin();
    let double = origin != [0.0; 3];
    let has_color = f.color_mode() != ColorMode::None;
    let splats = f.splat_count();
    let vertices = if mesh {
        splats * VERTS_PER_SPLAT as u64
    } else {
        splats
    };
    let faces = if mesh { splats * 8 } else { 0 };
    if mesh && vertices > u64::from(u32::MAX) {
        bail!(
            "{}: {splats} splats make {vertices} mesh vertices, more than PLY's uint indices address",
            path.display()
        );
    }
    let mut w = AtomicFile::create(out).with_context(|| format!("creating {}", out.display()))?;
    let werr =
        |e: std::io::Error| anyhow::Error::new(e).context(format!("writing {}", out.display()));
    let mut header = String::from("ply\nformat binary_little_endian 1.0\n");
    let source = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    header.push_str(&format!("comment octabake export of {source}\n"));
    if double {
        header.push_str(&format!("comment world = local + origin {origin:?}\n"));
    }
    header.push_str(&format!("element vertex {vertices}\n"));
    let t = if double { "double" } else { "float" };
    for p in ["x", "y", "z"] {
        header.push_str(&format!("property {t} {p}\n"));
    }
    for p in ["nx", "ny", "nz"] {
        header.push_str(&format!("property float {p}\n"));
    }
    if has_color {
        for p in ["red", "green", "blue", "alpha"] {
            header.push_str(&format!("property uchar {p}\n"));
        }
    }
    if mesh {
        header.push_str(&format!(
            "element face {faces}\nproperty list uchar uint vertex_indices\n"
        ));
    }
    header.push_str("end_header\n");
    w.write_all(header.as_bytes()).map_err(werr)?;

    let mut buf = Vec::with_capacity(1 << 20);
    let put_vertex = |buf: &mut Vec<u8>, p: [f32; 3], n: [f32; 3], c: Option<[u8; 4]>| {
        if double {
            for x in world(origin, p) {
                buf.extend_from_slice(&x.to_le_bytes());
            }
        } else {
            for x in p {
                buf.extend_from_slice(&x.to_le_bytes());
            }
        }
        for x in n {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        if let Some(c) = c {
            buf.extend_from_slice(&c);
        }
    };
    for i in 0..f.chunk_count() {
        for j in 0..f.chunks()[i].splat_count as usize {
            let s = f.chunk_splat(i, j);
            if mesh {
                for v in 0..VERTS_PER_SPLAT {
                    put_vertex(
                        &mut buf,
                        s.positions[v],
                        s.normals[v],
                        s.colors.map(|c| c[v]),
                    );
                }
            } else {
                put_vertex(
                    &mut buf,
                    s.positions[0],
                    s.normals[0],
                    s.colors.map(|c| c[0]),
                );
            }
        }
        if buf.len() >= 1 << 20 {
            w.write_all(&buf).map_err(werr)?;
            buf.clear();
        }
    }
    if mesh {
        for s in 0..splats {
            let base = (s * VERTS_PER_SPLAT as u64) as u32;
            for tri in SPLAT_INDICES.chunks_exact(3) {
                buf.push(3);
                for &k in tri {
                    buf.extend_from_slice(&(base + u32::from(k)).to_le_bytes());
                }
            }
            if buf.len() >= 1 << 20 {
                w.write_all(&buf).map_err(werr)?;
                buf.clear();
            }
        }
    }
    w.write_all(&buf).map_err(werr)?;
    let bytes = w
        .commit()
        .with_context(|| format!("finishing {}", out.display()))?;
    Ok(format!(
        "{}: wrote {vertices} vertices{} ({}, {} coordinates{})",
        out.display(),
        if mesh {
            format!(" and {faces} triangles")
        } else {
            String::new()
        },
        human_bytes(bytes),
        t,
        if has_color { ", with colour" } else { "" }
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use octasplat_format::{Splat, SplatWriter, WriterOptions};

    /// `n` flat octagons of radius 0.1 on a grid in z = local height `k`.
    fn write(path: &Path, n: usize, origin: [f64; 3], mode: ColorMode) -> Vec<Splat> {
        let options = WriterOptions {
            chunk_size: 4,
            origin,
            color_mode: mode,
        };
        let mut w = SplatWriter::create(path, options).unwrap();
        let mut out = Vec::new();
        for k in 0..n {
            let c = [k as f32, (k % 3) as f32, 0.5 * k as f32];
            let mut s = Splat::default();
            s.positions[0] = c;
            for v in 1..9 {
                let a = (v - 1) as f32 * std::f32::consts::TAU / 8.0;
                s.positions[v] = [c[0] + 0.1 * a.cos(), c[1] + 0.1 * a.sin(), c[2]];
            }
            s.normals = [[0.0, 0.0, 1.0]; 9];
            let colors: Vec<[u8; 4]> = (0..mode.colors_per_splat())
                .map(|v| [k as u8, v as u8, 7, 255])
                .collect();
            w.push(&s, &colors).unwrap();
            out.push(s);
        }
        w.finish(r#"{"tool":"inspect-test","params":{"k":12}}"#)
            .unwrap();
        out
    }

    /// Minimal binary PLY reader for the test: header lines and body bytes.
    fn read_ply(path: &Path) -> (Vec<String>, Vec<u8>) {
        let b = std::fs::read(path).unwrap();
        let end = b.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
        let header = String::from_utf8(b[..end].to_vec()).unwrap();
        (
            header.lines().map(str::to_owned).collect(),
            b[end..].to_vec(),
        )
    }

    #[test]
    fn info_reports_counts_bounds_and_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.osplat");
        write(&p, 10, [1000.0, 2000.0, -5.0], ColorMode::PerSplat);
        let v: serde_json::Value = serde_json::from_str(&info(&p, true).unwrap()).unwrap();
        assert_eq!(v["version"], "1.0");
        assert_eq!(v["splats"], 10);
        assert_eq!(v["chunks"], 3);
        assert_eq!(v["color_mode"], "per-splat");
        assert_eq!(v["file_bytes"], std::fs::metadata(&p).unwrap().len());
        assert_eq!(v["geometry_bytes_per_splat"], 108);
        assert_eq!(v["color_bytes_per_splat"], 4);
        assert_eq!(v["metadata"]["params"]["k"], 12);
        // Local bounds: x from -0.1 to 9.1, world = origin + local.
        let lmin = v["bounds_local"]["min"][0].as_f64().unwrap();
        let wmin = v["bounds_world"]["min"][0].as_f64().unwrap();
        assert!((lmin + 0.1).abs() < 1e-6, "{lmin}");
        assert!((wmin - (1000.0 + lmin)).abs() < 1e-9, "{wmin}");
        let wmax_z = v["bounds_world"]["max"][2].as_f64().unwrap();
        assert!((wmax_z - (-5.0 + 4.5)).abs() < 1e-6, "{wmax_z}");
        let text = info(&p, false).unwrap();
        assert!(text.contains("splats:          10"), "{text}");
        assert!(
            text.contains("per-splat") && text.contains("inspect-test"),
            "{text}"
        );
    }

    #[test]
    fn verify_passes_intact_and_names_the_bad_chunk() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("v.osplat");
        write(&p, 10, [0.0; 3], ColorMode::None);
        let msg = verify(&p).unwrap();
        assert!(msg.contains("OK") && msg.contains("3 chunks"), "{msg}");
        // Corrupt a vertex byte of splat 5 (chunk 1).
        let mut b = std::fs::read(&p).unwrap();
        let map = MappedFile::open(&p).unwrap();
        let off = SplatFile::parse(map.bytes()).unwrap().chunks()[1].vertex_offset as usize;
        drop(map);
        b[off + SPLAT_BYTES + 3] ^= 0x40;
        std::fs::write(&p, &b).unwrap();
        let err = format!("{:#}", verify(&p).unwrap_err());
        assert!(err.contains("chunk 1") && err.contains("v.osplat"), "{err}");
        // Truncated: the parse error names the file.
        std::fs::write(&p, &b[..100]).unwrap();
        let err = format!("{:#}", verify(&p).unwrap_err());
        assert!(
            err.contains("v.osplat") && err.contains("truncated"),
            "{err}"
        );
        let err = format!(
            "{:#}",
            verify(&dir.path().join("missing.osplat")).unwrap_err()
        );
        assert!(err.contains("missing.osplat"), "{err}");
    }

    #[test]
    fn export_centres_with_world_doubles_and_colour() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.osplat");
        let origin = [500000.0, 4000000.0, 100.0];
        let splats = write(&p, 6, origin, ColorMode::PerVertex);
        let out = dir.path().join("e.ply");
        export_ply(&p, &out, false).unwrap();
        let (h, body) = read_ply(&out);
        assert!(h.contains(&"element vertex 6".to_owned()), "{h:?}");
        assert!(h.contains(&"property double x".to_owned()));
        assert!(h.contains(&"property uchar alpha".to_owned()));
        assert!(!h.iter().any(|l| l.starts_with("element face")));
        let stride = 3 * 8 + 3 * 4 + 4;
        assert_eq!(body.len(), 6 * stride);
        for (k, s) in splats.iter().enumerate() {
            let r = &body[k * stride..];
            for a in 0..3 {
                let x = f64::from_le_bytes(r[a * 8..a * 8 + 8].try_into().unwrap());
                let want = origin[a] + f64::from(s.positions[0][a]);
                assert!((x - want).abs() < 1e-5, "splat {k} axis {a}: {x} vs {want}");
            }
            let nz = f32::from_le_bytes(r[32..36].try_into().unwrap());
            assert!((nz - 1.0).abs() < 1e-6);
            assert_eq!(&r[36..40], &[k as u8, 0, 7, 255]);
        }
        // No temporary file is left beside the output.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }

    #[test]
    fn export_mesh_writes_valid_triangles_in_float() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.osplat");
        let splats = write(&p, 5, [0.0; 3], ColorMode::None);
        let out = dir.path().join("m.ply");
        let msg = export_ply(&p, &out, true).unwrap();
        assert!(
            msg.contains("45 vertices") && msg.contains("40 triangles"),
            "{msg}"
        );
        let (h, body) = read_ply(&out);
        assert!(h.contains(&"element vertex 45".to_owned()));
        assert!(h.contains(&"property float x".to_owned()));
        assert!(h.contains(&"element face 40".to_owned()));
        assert!(h.contains(&"property list uchar uint vertex_indices".to_owned()));
        let vstride = 6 * 4;
        let vbytes = 45 * vstride;
        assert_eq!(body.len(), vbytes + 40 * 13);
        // Ring vertex 3 of splat 2.
        let r = &body[(2 * 9 + 3) * vstride..];
        for a in 0..3 {
            let x = f32::from_le_bytes(r[a * 4..a * 4 + 4].try_into().unwrap());
            assert!((x - splats[2].positions[3][a]).abs() < 1e-5);
        }
        // Faces: fan (0, i, i%8+1) of each splat, every index in range.
        let faces = &body[vbytes..];
        for (t, face) in faces.chunks_exact(13).enumerate() {
            assert_eq!(face[0], 3);
            let idx: Vec<u32> = (0..3)
                .map(|k| u32::from_le_bytes(face[1 + 4 * k..5 + 4 * k].try_into().unwrap()))
                .collect();
            let (s, i) = (t / 8, t % 8 + 1);
            let base = 9 * s as u32;
            assert_eq!(idx, [base, base + i as u32, base + (i % 8 + 1) as u32]);
        }
    }

    #[test]
    fn export_of_a_bad_file_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.osplat");
        std::fs::write(&p, b"not a splat file").unwrap();
        let out = dir.path().join("bad.ply");
        let err = format!("{:#}", export_ply(&p, &out, false).unwrap_err());
        assert!(err.contains("bad.osplat") && err.contains("magic"), "{err}");
        assert!(!out.exists());
    }
}
