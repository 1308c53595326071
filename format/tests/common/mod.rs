//! Shared helpers of the format integration tests.
#![allow(dead_code)]

use octasplat_format::spec::{HEADER_BYTES, SECTION_ENTRY_BYTES, header_checksum};
use octasplat_format::{ColorMode, Splat, SplatWriter, WriterOptions};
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

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|c| c / l)
}

/// A plausible curved octagon: centre in `[-half, half]^3`, radius `r`,
/// ring bent along the normal, normals tilted outwards.
pub fn random_splat(rng: &mut Rng, half: f64, r: f64) -> Splat {
    let c = [0; 3].map(|_| rng.range(-half, half));
    let n = rng.unit();
    let helper = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = normalize(cross(n, helper));
    let v = cross(n, u);
    let mut s = Splat::default();
    let bend = rng.range(-0.3, 0.3);
    s.positions[0] = c.map(|x| x as f32);
    s.normals[0] = n.map(|x| x as f32);
    for k in 0..8 {
        let t = k as f64 * std::f64::consts::TAU / 8.0;
        let (ct, st) = (t.cos(), t.sin());
        let d = [0, 1, 2].map(|a| ct * u[a] + st * v[a]);
        let p = [0, 1, 2].map(|a| c[a] + r * d[a] + bend * r * n[a]);
        let nn = normalize([0, 1, 2].map(|a| n[a] - 2.0 * bend * d[a]));
        s.positions[k + 1] = p.map(|x| x as f32);
        s.normals[k + 1] = nn.map(|x| x as f32);
    }
    s
}

pub fn colors_for(rng: &mut Rng, mode: ColorMode) -> Vec<[u8; 4]> {
    (0..mode.colors_per_splat())
        .map(|_| rng.next_u64().to_le_bytes()[..4].try_into().unwrap())
        .collect()
}

/// Write `n` random splats to `path`; returns the splats and colours pushed.
pub fn write_random(
    path: &Path,
    seed: u64,
    n: usize,
    options: WriterOptions,
    metadata: &str,
) -> (Vec<Splat>, Vec<Vec<[u8; 4]>>) {
    let mut rng = Rng(seed);
    let mode = options.color_mode;
    let mut w = SplatWriter::create(path, options).unwrap();
    let mut splats = Vec::new();
    let mut colors = Vec::new();
    for _ in 0..n {
        let s = random_splat(&mut rng, 1.0, 0.01);
        let c = colors_for(&mut rng, mode);
        w.push(&s, &c).unwrap();
        splats.push(s);
        colors.push(c);
    }
    w.finish(metadata).unwrap();
    (splats, colors)
}

/// A small valid file (a few chunks, per-vertex colour) as bytes.
pub fn small_file(dir: &Path, mode: ColorMode, n: usize, chunk_size: u32) -> Vec<u8> {
    let path = dir.join("small.osplat");
    let options = WriterOptions {
        chunk_size,
        origin: [1000.5, -20.25, 3.0],
        color_mode: mode,
    };
    write_random(&path, 7, n, options, r#"{"tool":"test","n":3}"#);
    std::fs::read(&path).unwrap()
}

pub fn section_count(b: &[u8]) -> usize {
    u32::from_le_bytes(b[20..24].try_into().unwrap()) as usize
}

/// Byte offset of section entry `i`'s field at `field` (0 kind, 8 offset, 16 length, 24 checksum).
pub fn entry(i: usize, field: usize) -> usize {
    HEADER_BYTES + i * SECTION_ENTRY_BYTES + field
}

pub fn get_u64(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}
pub fn put_u64(b: &mut [u8], o: usize, v: u64) {
    b[o..o + 8].copy_from_slice(&v.to_le_bytes());
}
pub fn put_u32(b: &mut [u8], o: usize, v: u32) {
    b[o..o + 4].copy_from_slice(&v.to_le_bytes());
}

/// Recompute the checksums that cover structure (chunk table, metadata, header)
/// after a deliberate edit, so a test reaches the check behind them. Chunk data
/// checksums are left alone. Does nothing if the table does not fit.
pub fn reseal(b: &mut [u8]) {
    if b.len() < HEADER_BYTES {
        return;
    }
    let n = section_count(b).min(256);
    let hb = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    let table_end = hb.saturating_add(n * SECTION_ENTRY_BYTES);
    if hb < HEADER_BYTES || table_end > b.len() {
        return;
    }
    for i in 0..n {
        let o = hb + i * SECTION_ENTRY_BYTES;
        let kind = u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        if kind == 3 || kind == 4 {
            let off = get_u64(b, o + 8) as usize;
            let len = get_u64(b, o + 16) as usize;
            if let Some(end) = off.checked_add(len).filter(|&e| e <= b.len()) {
                let sum = xxhash_rust::xxh3::xxh3_64(&b[off..end]);
                put_u64(b, o + 24, sum);
            }
        }
    }
    let sum = header_checksum(b, table_end);
    put_u64(b, 120, sum);
}

pub fn angle_deg(a: [f32; 3], b: [f64; 3]) -> f64 {
    let la = a.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>().sqrt();
    let lb = b.iter().map(|x| x * x).sum::<f64>().sqrt();
    let d = (0..3).map(|i| f64::from(a[i]) * b[i]).sum::<f64>() / (la * lb);
    // acos is ill-conditioned near 1: use atan2(|a×b|, a·b).
    let c = cross(a.map(f64::from), b);
    let cl = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt() / (la * lb);
    cl.atan2(d).to_degrees()
}
