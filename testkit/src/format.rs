//! Random curved octagons, the lidar attribute records and small hierarchies
//! written with the format crate's writer (the format tests' fixtures), and the
//! section-table helpers that the hostile-file tests edit files with.

use crate::geom::{cross, normalize};
use crate::rng::Rng;
use octasplat_format::{
    AttrType, AttributeDesc, NodeId, Splat, SplatWriter, UpAxis, WriteSummary, WriterOptions, attr,
};
use std::path::Path;

/// A plausible curved octagon: centre in `[-half, half]^3`, extents around
/// `r` (0.25r..3r, uneven as at scan borders), ring bent along the normal by a
/// random quadratic, vertex normals the quadratic's normals.
pub fn random_splat(rng: &mut Rng, half: f64, r: f64) -> Splat {
    let c = [0; 3].map(|_| rng.range(-half, half));
    let n = rng.unit();
    let helper = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let k1 = normalize(cross(helper, n));
    let k2 = cross(n, k1);
    let omega = [0; 4].map(|_| (r * rng.range(0.25, 3.0)) as f32);
    // Height field z = a x² + b xy + c y² (curvatures up to ~1/r).
    let (a, b, cc) = (
        rng.range(-0.4, 0.4) / r,
        rng.range(-0.4, 0.4) / r,
        rng.range(-0.4, 0.4) / r,
    );
    let ring = octasplat_format::ring(omega);
    let wmax = omega.iter().fold(0f32, |m, &w| m.max(w)) as f64;
    let mut lift = [0f32; 8];
    let mut normals = [[0f32; 3]; 9];
    let normal_at = |x: f64, y: f64| {
        let (gx, gy) = (2.0 * a * x + b * y, b * x + 2.0 * cc * y);
        normalize([0, 1, 2].map(|i| -gx * k1[i] - gy * k2[i] + n[i])).map(|v| v as f32)
    };
    normals[0] = normal_at(0.0, 0.0);
    for (i, p) in ring.iter().enumerate() {
        let (x, y) = (f64::from(p[0]), f64::from(p[1]));
        let z = (a * x * x + b * x * y + cc * y * y).clamp(-1.7 * wmax, 1.7 * wmax);
        lift[i] = z as f32;
        normals[i + 1] = normal_at(x, y);
    }
    Splat {
        centre: c.map(|x| x as f32),
        frame: [k1, k2, n].map(|v| v.map(|x| x as f32)),
        omega,
        lift,
        normals,
    }
}

/// `n` random splats ([`random_splat`] with `half` and `r`) from the generator seeded `seed`.
pub fn random_splats(seed: u64, n: usize, half: f64, r: f64) -> Vec<Splat> {
    let mut rng = Rng(seed);
    (0..n).map(|_| random_splat(&mut rng, half, r)).collect()
}

/// An attribute declaration: `count` components of `ty` named `name`.
pub fn attr_desc(name: &str, ty: AttrType, count: u8) -> AttributeDesc {
    AttributeDesc {
        name: name.into(),
        ty,
        count,
    }
}

/// The attributes the tests write: colour and the three lidar attributes.
pub fn lidar_attributes() -> Vec<AttributeDesc> {
    vec![
        attr_desc(attr::RGBA8, AttrType::U8, 4),
        attr_desc(attr::INTENSITY, AttrType::U16, 1),
        attr_desc(attr::CLASSIFICATION, AttrType::U8, 1),
        attr_desc(attr::RETURN_NUMBER, AttrType::U8, 1),
    ]
}

/// Attribute record of splat `i` for [`lidar_attributes`] (stride 8):
/// rgba8 at 0, intensity at 4, classification at 6, return number at 7.
pub fn lidar_record(i: usize) -> [u8; 8] {
    let int = (i as u16).wrapping_mul(977);
    [
        (i * 7) as u8,
        (i * 13) as u8,
        (i * 29) as u8,
        255,
        int.to_le_bytes()[0],
        int.to_le_bytes()[1],
        (i % 19) as u8,
        1 + (i % 5) as u8,
    ]
}

/// A test hierarchy over `splats`: leaves of `leaf` consecutive splats
/// (level 0), parents of up to 4 children holding every 4th splat of their
/// children (level + 1), up to one root. Returns, per written node in the
/// writer's order, its level and the splat indices it holds.
pub fn write_tree(
    path: &Path,
    splats: &[Splat],
    leaf: usize,
    attributes: bool,
    origin: [f64; 3],
) -> (WriteSummary, Vec<(u8, Vec<usize>)>) {
    let options = WriterOptions {
        origin,
        up_axis: UpAxis::PosZ,
        attributes: if attributes {
            lidar_attributes()
        } else {
            vec![]
        },
        metadata: r#"{"tool":"format tests"}"#.into(),
    };
    let mut w = SplatWriter::create(path, options).unwrap();
    let mut held = Vec::new();
    let mut add = |w: &mut SplatWriter, level: u8, idx: Vec<usize>, children: &[NodeId]| {
        let s: Vec<Splat> = idx.iter().map(|&i| splats[i]).collect();
        let a: Vec<u8> = if attributes {
            idx.iter().flat_map(|&i| lidar_record(i)).collect()
        } else {
            vec![]
        };
        let id = w
            .add_node(level, 0.01 * (1 << level) as f32, &s, &a, children)
            .unwrap();
        held.push((level, idx));
        id
    };
    let mut current: Vec<(NodeId, Vec<usize>)> = Vec::new();
    for start in (0..splats.len()).step_by(leaf) {
        let idx: Vec<usize> = (start..(start + leaf).min(splats.len())).collect();
        let id = add(&mut w, 0, idx.clone(), &[]);
        current.push((id, idx));
    }
    let mut level = 0u8;
    while current.len() > 1 {
        level += 1;
        let mut next = Vec::new();
        for group in current.chunks(4) {
            let ids: Vec<NodeId> = group.iter().map(|g| g.0).collect();
            let idx: Vec<usize> = group
                .iter()
                .flat_map(|g| g.1.iter().copied())
                .step_by(4)
                .collect();
            let id = add(&mut w, level, idx.clone(), &ids);
            next.push((id, idx));
        }
        current = next;
    }
    (w.finish().unwrap(), held)
}

/// Random splats, written as a tree; returns the file bytes.
pub fn tree_bytes(n: usize, leaf: usize, attributes: bool, seed: u64) -> Vec<u8> {
    let (_dir, path) = crate::temp_path("t.osplat");
    let splats = random_splats(seed, n, 1.0, 0.02);
    write_tree(&path, &splats, leaf, attributes, [1000.0, -2000.0, 5.0]);
    std::fs::read(&path).unwrap()
}

/// Recompute the header checksum after editing header or section-table bytes.
pub fn fix_header_checksum(b: &mut [u8]) {
    let count = u32::from_le_bytes(b[20..24].try_into().unwrap()) as usize;
    let end = 128 + 32 * count;
    let sum = octasplat_format::spec::header_checksum(b, end);
    b[120..128].copy_from_slice(&sum.to_le_bytes());
}

/// Recompute the node table's section checksum (and then the header's) after editing it.
pub fn fix_node_table_checksum(b: &mut [u8]) {
    let count = u32::from_le_bytes(b[20..24].try_into().unwrap()) as usize;
    for i in 0..count {
        let e = 128 + 32 * i;
        if u32::from_le_bytes(b[e..e + 4].try_into().unwrap()) == 1 {
            let off = u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize;
            let len = u64::from_le_bytes(b[e + 16..e + 24].try_into().unwrap()) as usize;
            let sum = xxhash_rust::xxh3::xxh3_64(&b[off..off + len]);
            b[e + 24..e + 32].copy_from_slice(&sum.to_le_bytes());
        }
    }
    fix_header_checksum(b);
}

/// Byte offset of section `kind`'s entry data: (offset, length).
pub fn section(b: &[u8], kind: u32) -> Option<(usize, usize)> {
    let count = u32::from_le_bytes(b[20..24].try_into().unwrap()) as usize;
    (0..count).find_map(|i| {
        let e = 128 + 32 * i;
        (u32::from_le_bytes(b[e..e + 4].try_into().unwrap()) == kind).then(|| {
            (
                u64::from_le_bytes(b[e + 8..e + 16].try_into().unwrap()) as usize,
                u64::from_le_bytes(b[e + 16..e + 24].try_into().unwrap()) as usize,
            )
        })
    })
}

/// A flat square-ish octagon at `c` facing +z, every extent `r`: the simplest valid splat.
pub fn flat_splat(c: [f32; 3], r: f32) -> Splat {
    Splat {
        centre: c,
        frame: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        omega: [r; 4],
        lift: [0.0; 8],
        normals: [[0.0, 0.0, 1.0]; 9],
    }
}

/// A tree of one-splat nodes: a leaf ([`flat_splat`] of extent 0.6, error 0.5) at
/// each of `centres` (level 0), then level by level parents of up to `fanout`
/// consecutive nodes, each one splat at its first child's centre with the extent
/// and the error `growth` times those of the level below, up to one root.
pub fn write_flat_tree(path: &Path, centres: &[[f32; 3]], fanout: usize, growth: f32) {
    let options = WriterOptions {
        up_axis: UpAxis::PosZ,
        metadata: "{}".into(),
        ..Default::default()
    };
    let mut w = SplatWriter::create(path, options).unwrap();
    let mut level_nodes: Vec<(NodeId, [f32; 3])> = centres
        .iter()
        .map(|&c| {
            (
                w.add_node(0, 0.5, &[flat_splat(c, 0.6)], &[], &[]).unwrap(),
                c,
            )
        })
        .collect();
    let (mut level, mut r) = (0u8, 0.6f32);
    while level_nodes.len() > 1 {
        level += 1;
        r *= growth;
        level_nodes = level_nodes
            .chunks(fanout)
            .map(|g| {
                let ids: Vec<NodeId> = g.iter().map(|x| x.0).collect();
                let c = g[0].1;
                let e = 0.5 * growth.powi(i32::from(level));
                (
                    w.add_node(level, e, &[flat_splat(c, r)], &[], &ids)
                        .unwrap(),
                    c,
                )
            })
            .collect();
    }
    w.finish().unwrap();
}
