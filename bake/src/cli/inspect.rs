//! `octabake info | verify | export`: look into `.osplat` v2 files (a module of the
//! binary, on `octasplat_format` alone; the cross-crate tests run these commands).
//!
//! Every error names the file. `verify` returns `Err` (so the binary exits
//! non-zero) naming the first bad section, or the first bad node (lowest index)
//! with its level and splat range.

use anyhow::{Context, bail};
use octasplat_format::atomic::AtomicFile;
use octasplat_format::mmap::MappedFile;
use octasplat_format::{
    FileError, RECORD_BYTES, SPLAT_INDICES, SplatFile, VERTS_PER_SPLAT, attr, spec::NODE_BYTES,
};
use rayon::prelude::*;
use serde_json::json;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

fn open(path: &Path) -> anyhow::Result<MappedFile> {
    MappedFile::open(path).map_err(|source| {
        FileError::Open {
            path: path.to_path_buf(),
            source,
        }
        .into()
    })
}

/// Parse, and check the small sections every command reads (metadata, tables)
/// against their checksums: `info` prints the metadata, `export` names the source.
fn parse<'a>(path: &Path, map: &'a MappedFile) -> anyhow::Result<SplatFile<'a>> {
    let f = SplatFile::parse(map.bytes()).map_err(|source| FileError::Invalid {
        path: path.to_path_buf(),
        source,
    })?;
    f.verify_sections().map_err(|source| FileError::Sections {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(f)
}

/// Whether what was read from `map` is the file: an error naming it when it
/// shrank while being read (its pages past the new end read as zeros, so that
/// error, not a checksum mismatch, is the cause of anything found after it).
fn intact(map: &MappedFile) -> anyhow::Result<()> {
    map.check_intact().map_err(anyhow::Error::new)
}

/// `result`, unless the file shrank while being read: then that error.
fn unless_shrunk<T>(map: &MappedFile, result: anyhow::Result<T>) -> anyhow::Result<T> {
    match (intact(map), result) {
        (Err(e), _) => Err(e),
        (Ok(()), r) => r,
    }
}

/// Verify `nodes` of `f` in parallel, fully ([`SplatFile::verify_node`]: checksum,
/// finite fields, bounds) or, without `full`, at memory speed
/// ([`SplatFile::check_node`]: checksum and scales): an error naming the file and
/// the first bad node (lowest index) with its level and splat range.
fn verify_nodes(path: &Path, f: &SplatFile<'_>, nodes: &[usize], full: bool) -> anyhow::Result<()> {
    let check = |i: usize| {
        if full {
            f.verify_node(i)
        } else {
            f.check_node(i)
        }
    };
    let bad = nodes
        .par_iter()
        .find_map_first(|&i| check(i).err().map(|e| (i, e)));
    if let Some((i, e)) = bad {
        return Err(FileError::node(path, f, i, e).into());
    }
    Ok(())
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

/// Describe a splat file: version; levels with their nodes, splats and geometric
/// error; bytes per splat (the whole file over all splats, and the record: 56
/// geometry + the attribute stride); the node table's size and share of the
/// file; attributes; up axis; origin; bounds in local and world coordinates
/// (world = origin + local); sections and metadata. As text, or as a JSON object
/// when `json`.
///
/// Every node's data is checked first, at memory speed ([`SplatFile::check_node`]:
/// its checksum and splat scales; `verify` also decodes every splat): a damaged
/// file is an error naming the file and the first bad node and its level, not
/// statistics of a file that is not what was baked.
pub fn info(path: &Path, json: bool) -> anyhow::Result<String> {
    let map = open(path)?;
    let r = info_of(path, &map, json);
    unless_shrunk(&map, r)
}

fn info_of(path: &Path, map: &MappedFile, json: bool) -> anyhow::Result<String> {
    let f = parse(path, map)?;
    let all: Vec<usize> = (0..f.node_count()).collect();
    verify_nodes(path, &f, &all, false)?;
    let (major, minor) = f.version();
    let (lo, hi) = f.bounds();
    let origin = f.origin();
    let splats = f.splat_count();
    let stride = f.attribute_stride();
    let record = RECORD_BYTES + stride;
    let per_splat = if splats > 0 {
        f.file_len() as f64 / splats as f64
    } else {
        0.0
    };
    let node_table = (NODE_BYTES * f.node_count()) as u64;
    let node_share = 100.0 * node_table as f64 / f.file_len().max(1) as f64;
    let levels = f.levels();
    // Stored bytes (blocks, as stored) and packed nodes per level.
    let mut stored = vec![(0u64, 0usize); levels.len()];
    for i in 0..f.node_count() {
        let l = &mut stored[f.nodes()[i].level as usize];
        l.0 += f.node_block_range(i).len() as u64;
        l.1 += usize::from(f.is_packed(i));
    }
    let packed_nodes: usize = stored.iter().map(|l| l.1).sum();
    let encoding = match packed_nodes {
        0 => "raw".to_string(),
        p if p == f.node_count() => "packed".to_string(),
        p => format!("packed ({p} of {} nodes; the others raw)", f.node_count()),
    };
    let metadata: serde_json::Value = serde_json::from_str(f.metadata())
        .unwrap_or_else(|_| serde_json::Value::String(f.metadata().to_owned()));
    if json {
        let sections: Vec<_> = f
            .sections()
            .iter()
            .map(|s| json!({"kind": s.kind, "name": s.name(), "offset": s.offset, "length": s.length}))
            .collect();
        let lv: Vec<_> = levels
            .iter()
            .map(|l| {
                json!({
                    "level": l.level,
                    "nodes": l.nodes,
                    "splats": l.splats,
                    "geometric_error_min": l.error_min,
                    "geometric_error_max": l.error_max,
                    "packed_nodes": stored[l.level as usize].1,
                    "stored_bytes": stored[l.level as usize].0,
                    "stored_bytes_per_splat": stored[l.level as usize].0 as f64 / l.splats.max(1) as f64,
                })
            })
            .collect();
        let attrs: Vec<_> = f
            .attributes()
            .iter()
            .map(|a| json!({"name": a.name, "type": a.ty.name(), "count": a.count, "offset": a.offset}))
            .collect();
        let v = json!({
            "file": path.display().to_string(),
            "file_bytes": f.file_len(),
            "version": format!("{major}.{minor}"),
            "encoding": encoding,
            "splats": splats,
            "nodes": f.node_count(),
            "max_node_splats": f.max_node_splats(),
            "level_count": f.level_count(),
            "levels": lv,
            "bytes_per_splat": per_splat,
            "geometry_bytes_per_splat": RECORD_BYTES,
            "attribute_bytes_per_splat": stride,
            "record_bytes_per_splat": record,
            "node_table_bytes": node_table,
            "node_table_percent": node_share,
            "attributes": attrs,
            "up_axis": f.up_axis().name(),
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
    line(format!("encoding:        {encoding}"));
    line(format!("size:            {}", human_bytes(f.file_len())));
    line(format!("splats:          {splats} (all levels)"));
    line(format!(
        "nodes:           {} (at most {} splats each)",
        f.node_count(),
        f.max_node_splats()
    ));
    line(format!("levels:          {}", f.level_count()));
    for l in &levels {
        line(format!(
            "  level {:>2}: {:>7} nodes {:>12} splats  geometric error {:.6} .. {:.6}  {:.2} bytes/splat stored{}",
            l.level,
            l.nodes,
            l.splats,
            l.error_min,
            l.error_max,
            stored[l.level as usize].0 as f64 / l.splats.max(1) as f64,
            match stored[l.level as usize].1 {
                0 => String::new(),
                p => format!(" ({p} packed)"),
            }
        ));
    }
    line(format!(
        "bytes per splat: {per_splat:.2} in the file ({RECORD_BYTES} geometry + {stride} attributes = {record} per record)"
    ));
    line(format!(
        "node table:      {} ({node_share:.3}% of the file)",
        human_bytes(node_table)
    ));
    if f.attributes().is_empty() {
        line("attributes:      none".into());
    } else {
        line("attributes:".into());
        for a in f.attributes() {
            line(format!(
                "  {:<16} {} x {} (offset {})",
                a.name,
                a.ty.name(),
                a.count,
                a.offset
            ));
        }
    }
    line(format!("up axis:         {}", f.up_axis().name()));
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

/// Check every checksum and node of a splat file (nodes in parallel):
/// `Ok(message)` if intact, an error naming the file and the first bad section,
/// or the first bad node (lowest index) with its level and splat range.
///
/// A file that shrinks while it is read is an error naming it ("the file shrank
/// while being read"), never a crash.
pub fn verify(path: &Path) -> anyhow::Result<String> {
    let map = open(path)?;
    let r = verify_of(path, &map);
    unless_shrunk(&map, r)
}

fn verify_of(path: &Path, map: &MappedFile) -> anyhow::Result<String> {
    let t = Instant::now();
    // `parse` checks the sections too.
    let f = parse(path, map)?;
    let all: Vec<usize> = (0..f.node_count()).collect();
    verify_nodes(path, &f, &all, true)?;
    let secs = t.elapsed().as_secs_f64();
    let checks = f.node_count() + f.sections().iter().filter(|s| s.has_own_checksum()).count() + 1;
    Ok(format!(
        "{}: OK: {} splats in {} nodes over {} levels, {checks} checksums match ({} in {secs:.3} s, {:.2} GB/s)",
        path.display(),
        f.splat_count(),
        f.node_count(),
        f.level_count(),
        human_bytes(f.file_len()),
        f.file_len() as f64 / secs.max(1e-9) / 1e9
    ))
}

/// Export the level-`level` cut of a splat file ([`SplatFile::level_cut`]: 0 is
/// the finest; a level above the root's gives the root) as a binary
/// little-endian PLY, atomically.
///
/// Without `mesh`: one vertex per splat centre, properties `x y z nx ny nz`
/// (+ `red green blue alpha` when the file has the `rgba8` attribute). With
/// `mesh`: the 9 vertices of every octagon and its 8 triangles (`face`
/// element, `vertex_indices` as uchar count + uint indices). Coordinates are
/// world coordinates (origin + local in f64), `double` when the file's origin is
/// non-zero, `float` otherwise.
///
/// The cut's nodes are verified before anything is written ([`SplatFile::verify_node`]):
/// a damaged node is an error naming the file, the node and its level, and
/// nothing is written. A file that shrinks while it is read is an error naming
/// it; the temporary output is removed.
pub fn export_ply(path: &Path, out: &Path, mesh: bool, level: u8) -> anyhow::Result<String> {
    let map = open(path)?;
    let r = export_of(path, &map, out, mesh, level);
    unless_shrunk(&map, r)
}

fn export_of(
    path: &Path,
    map: &MappedFile,
    out: &Path,
    mesh: bool,
    level: u8,
) -> anyhow::Result<String> {
    let f = parse(path, map)?;
    let origin = f.origin();
    let double = origin != [0.0; 3];
    let rgba = f.attribute(attr::RGBA8).cloned();
    if let Some(a) = &rgba
        && a.size() != 4
    {
        bail!(
            "{}: attribute rgba8 is {} x {}, expected u8 x 4",
            path.display(),
            a.ty.name(),
            a.count
        );
    }
    let has_color = rgba.is_some();
    let cut = f.level_cut(level);
    verify_nodes(path, &f, &cut, true)?;
    let splats: u64 = cut
        .iter()
        .map(|&i| u64::from(f.nodes()[i].splat_count))
        .sum();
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
    header.push_str(&format!(
        "comment octabake export of {source}, level {level} ({} nodes)\n",
        cut.len()
    ));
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
    let put_vertex = |buf: &mut Vec<u8>, p: [f32; 3], n: [f32; 3], c: Option<&[u8]>| {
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
            buf.extend_from_slice(c);
        }
    };
    let stride = f.attribute_stride();
    for &i in &cut {
        // Raw or packed: the one accessor (verified above).
        let node = f
            .node_decoded(i)
            .with_context(|| format!("{}: node {i}", path.display()))?;
        let n = f.nodes()[i];
        for (j, r) in node.records.iter().enumerate() {
            let s = r.decode(n.quant_min, n.quant_max);
            let c = rgba
                .as_ref()
                .map(|a| &node.attributes[j * stride + a.offset..j * stride + a.offset + a.size()]);
            if mesh {
                for (&v, &n) in s.vertices().iter().zip(&s.normals) {
                    put_vertex(&mut buf, v, n, c);
                }
            } else {
                put_vertex(&mut buf, s.centre, s.normals[0], c);
            }
            if buf.len() >= 1 << 20 {
                w.write_all(&buf).map_err(werr)?;
                buf.clear();
            }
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
    // What was written came from the mapped file: commit only if it is the file's.
    intact(map)?;
    let bytes = w
        .commit()
        .with_context(|| format!("finishing {}", out.display()))?;
    Ok(format!(
        "{}: wrote level {level} ({} nodes): {vertices} vertices{} ({}, {} coordinates{})",
        out.display(),
        cut.len(),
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
    use octasplat_format::{AttrType, AttributeDesc, Splat, SplatWriter, UpAxis, WriterOptions};

    /// A flat octagon of extent 0.1 at `c` facing +z.
    fn splat(c: [f32; 3]) -> Splat {
        Splat {
            centre: c,
            frame: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            omega: [0.1; 4],
            lift: [0.0; 8],
            normals: [[0.0, 0.0, 1.0]; 9],
        }
    }

    /// Three leaves of 4 splats (level 0) under a root of 3 splats (level 1);
    /// colour `[k, level, 7, 255]` for splat `k` of its level when `color`.
    /// Returns the level-0 and level-1 splats in file order.
    fn write(path: &Path, origin: [f64; 3], color: bool) -> (Vec<Splat>, Vec<Splat>) {
        let options = WriterOptions {
            origin,
            up_axis: UpAxis::PosZ,
            attributes: if color {
                vec![AttributeDesc {
                    name: attr::RGBA8.into(),
                    ty: AttrType::U8,
                    count: 4,
                }]
            } else {
                Vec::new()
            },
            metadata: r#"{"tool":"inspect-test","params":{"k":12}}"#.into(),
        };
        let mut w = SplatWriter::create(path, options).unwrap();
        let mut fine = Vec::new();
        let mut ids = Vec::new();
        for leaf in 0..3 {
            let splats: Vec<Splat> = (0..4)
                .map(|j| {
                    let k = leaf * 4 + j;
                    splat([k as f32, (k % 3) as f32, 0.5 * k as f32])
                })
                .collect();
            let attrs: Vec<u8> = if color {
                (0..4)
                    .flat_map(|j| [(leaf * 4 + j) as u8, 0, 7, 255])
                    .collect()
            } else {
                Vec::new()
            };
            ids.push(w.add_node(0, 0.1, &splats, &attrs, &[]).unwrap());
            fine.extend(splats);
        }
        let coarse: Vec<Splat> = (0..3)
            .map(|k| splat([4.0 * k as f32, 1.0, 2.0 * k as f32]))
            .collect();
        let attrs: Vec<u8> = if color {
            (0..3).flat_map(|k| [k as u8, 1, 7, 255]).collect()
        } else {
            Vec::new()
        };
        w.add_node(1, 0.2, &coarse, &attrs, &ids).unwrap();
        w.finish().unwrap();
        (fine, coarse)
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
    fn info_reports_levels_sizes_attributes_bounds_and_metadata() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.osplat");
        write(&p, [1000.0, 2000.0, -5.0], true);
        let v: serde_json::Value = serde_json::from_str(&info(&p, true).unwrap()).unwrap();
        let len = std::fs::metadata(&p).unwrap().len();
        assert_eq!(v["version"], "2.0");
        assert_eq!(v["splats"], 15);
        assert_eq!(v["nodes"], 4);
        assert_eq!(v["level_count"], 2);
        assert_eq!(v["levels"][0]["nodes"], 3);
        assert_eq!(v["levels"][0]["splats"], 12);
        assert_eq!(v["levels"][1]["nodes"], 1);
        assert_eq!(v["levels"][1]["splats"], 3);
        let e1 = v["levels"][1]["geometric_error_max"].as_f64().unwrap();
        assert!((e1 - 0.2).abs() < 1e-6, "{e1}");
        assert_eq!(v["file_bytes"], len);
        let bps = v["bytes_per_splat"].as_f64().unwrap();
        assert!((bps - len as f64 / 15.0).abs() < 1e-9, "{bps}");
        assert_eq!(v["geometry_bytes_per_splat"], 56);
        assert_eq!(v["attribute_bytes_per_splat"], 4);
        assert_eq!(v["record_bytes_per_splat"], 60);
        assert_eq!(v["node_table_bytes"], 4 * 96);
        assert_eq!(v["attributes"][0]["name"], "rgba8");
        assert_eq!(v["attributes"][0]["type"], "u8");
        assert_eq!(v["attributes"][0]["count"], 4);
        assert_eq!(v["up_axis"], "+z");
        assert_eq!(v["metadata"]["params"]["k"], 12);
        // Local bounds: x from -0.1 to 11.1, world = origin + local.
        let lmin = v["bounds_local"]["min"][0].as_f64().unwrap();
        let wmin = v["bounds_world"]["min"][0].as_f64().unwrap();
        assert!((lmin + 0.1).abs() < 1e-4, "{lmin}");
        assert!((wmin - (1000.0 + lmin)).abs() < 1e-9, "{wmin}");
        let wmax_z = v["bounds_world"]["max"][2].as_f64().unwrap();
        assert!((wmax_z - (-5.0 + 5.5)).abs() < 1e-4, "{wmax_z}");
        let text = info(&p, false).unwrap();
        assert!(text.contains("splats:          15"), "{text}");
        assert!(text.contains("level  1:       1 nodes"), "{text}");
        assert!(
            text.contains("rgba8") && text.contains("inspect-test") && text.contains("+z"),
            "{text}"
        );
    }

    #[test]
    fn verify_passes_intact_and_names_the_first_bad_node() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("v.osplat");
        write(&p, [0.0; 3], false);
        let msg = verify(&p).unwrap();
        assert!(msg.contains("OK") && msg.contains("4 nodes"), "{msg}");
        // Corrupt a byte of nodes 2 and 3 (file order: root 0, leaves 1..4).
        let mut b = std::fs::read(&p).unwrap();
        let map = MappedFile::open(&p).unwrap();
        let f = SplatFile::parse(map.bytes()).unwrap();
        let (o2, o3) = (f.nodes()[2].data_offset, f.nodes()[3].data_offset);
        let first = f.nodes()[2].first_splat;
        drop(map);
        b[o3 as usize + 60] ^= 0x40;
        b[o2 as usize + RECORD_BYTES + 3] ^= 0x40;
        std::fs::write(&p, &b).unwrap();
        let err = format!("{:#}", verify(&p).unwrap_err());
        let range = format!("splats {first}..{}", first + 4);
        assert!(
            err.contains("node 2 (level 0") && err.contains(&range) && err.contains("v.osplat"),
            "{err}"
        );
        // Truncated: the parse error names the file.
        std::fs::write(&p, &b[..100]).unwrap();
        let err = format!("{:#}", verify(&p).unwrap_err());
        assert!(err.contains("v.osplat"), "{err}");
        let err = format!(
            "{:#}",
            verify(&dir.path().join("missing.osplat")).unwrap_err()
        );
        assert!(err.contains("missing.osplat"), "{err}");
    }

    #[test]
    fn export_centres_with_world_doubles_and_colour_per_level() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e.osplat");
        let origin = [500000.0, 4000000.0, 100.0];
        let (fine, coarse) = write(&p, origin, true);
        let stride = 3 * 8 + 3 * 4 + 4;
        for (level, want, g) in [(0u8, &fine, 0u8), (1, &coarse, 1), (7, &coarse, 1)] {
            let out = dir.path().join(format!("e{level}.ply"));
            export_ply(&p, &out, false, level).unwrap();
            let (h, body) = read_ply(&out);
            let n = want.len();
            assert!(h.contains(&format!("element vertex {n}")), "{h:?}");
            assert!(h.contains(&"property double x".to_owned()));
            assert!(h.contains(&"property uchar alpha".to_owned()));
            assert!(!h.iter().any(|l| l.starts_with("element face")));
            assert_eq!(body.len(), n * stride);
            for (k, s) in want.iter().enumerate() {
                let r = &body[k * stride..];
                for a in 0..3 {
                    let x = f64::from_le_bytes(r[a * 8..a * 8 + 8].try_into().unwrap());
                    let want = origin[a] + f64::from(s.centre[a]);
                    assert!((x - want).abs() < 1e-5, "splat {k} axis {a}: {x} vs {want}");
                }
                let nz = f32::from_le_bytes(r[32..36].try_into().unwrap());
                assert!((nz - 1.0).abs() < 1e-5);
                assert_eq!(&r[36..40], &[k as u8, g, 7, 255]);
            }
        }
        // No temporary file is left beside the outputs.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 4, "{names:?}");
    }

    #[test]
    fn export_mesh_writes_valid_triangles_in_float() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.osplat");
        let (fine, _) = write(&p, [0.0; 3], false);
        let out = dir.path().join("m.ply");
        let msg = export_ply(&p, &out, true, 0).unwrap();
        assert!(
            msg.contains("108 vertices") && msg.contains("96 triangles"),
            "{msg}"
        );
        let (h, body) = read_ply(&out);
        assert!(h.contains(&"element vertex 108".to_owned()));
        assert!(h.contains(&"property float x".to_owned()));
        assert!(h.contains(&"element face 96".to_owned()));
        assert!(h.contains(&"property list uchar uint vertex_indices".to_owned()));
        let vstride = 6 * 4;
        let vbytes = 108 * vstride;
        assert_eq!(body.len(), vbytes + 96 * 13);
        // Ring vertex 3 of splat 2.
        let r = &body[(2 * 9 + 3) * vstride..];
        let want = fine[2].vertices()[3];
        for a in 0..3 {
            let x = f32::from_le_bytes(r[a * 4..a * 4 + 4].try_into().unwrap());
            assert!((x - want[a]).abs() < 1e-4, "{x} vs {}", want[a]);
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
        let err = format!("{:#}", export_ply(&p, &out, false, 0).unwrap_err());
        assert!(err.contains("bad.osplat") && err.contains("magic"), "{err}");
        assert!(!out.exists());
    }
}
