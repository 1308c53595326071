//! Shared helpers of the format integration tests.
#![allow(dead_code)]

use octasplat_format::{
    AttrType, AttributeDesc, NodeId, Splat, SplatWriter, UpAxis, WriteSummary, WriterOptions, attr,
};
use std::path::Path;

/// SplitMix64: a small deterministic generator for test data.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
    /// Uniform unit vector.
    pub fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            ];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if l > 1e-3 && l <= 1.0 {
                return v.map(|c| c / l);
            }
        }
    }
}

pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|c| c / l)
}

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

/// The attributes the tests write: colour and the three lidar attributes.
pub fn lidar_attributes() -> Vec<AttributeDesc> {
    vec![
        AttributeDesc {
            name: attr::RGBA8.into(),
            ty: AttrType::U8,
            count: 4,
        },
        AttributeDesc {
            name: attr::INTENSITY.into(),
            ty: AttrType::U16,
            count: 1,
        },
        AttributeDesc {
            name: attr::CLASSIFICATION.into(),
            ty: AttrType::U8,
            count: 1,
        },
        AttributeDesc {
            name: attr::RETURN_NUMBER.into(),
            ty: AttrType::U8,
            count: 1,
        },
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
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.osplat");
    let mut rng = Rng(seed);
    let splats: Vec<Splat> = (0..n).map(|_| random_splat(&mut rng, 1.0, 0.02)).collect();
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
