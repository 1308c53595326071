//! The compact splat record of `.osplat` v2: 56 bytes per curved octagon.
//!
//! A splat is stored in its own tangent frame (SPEC.md, *Splat record*):
//! the centre quantized inside its node's box, the frame as a smallest-three
//! quaternion, the octagon's four extents ω relative to one per-splat scale,
//! the eight ring lifts relative to a power-of-two fraction of that scale, and
//! the nine vertex normals hemi-octahedron encoded in the frame (the fitted
//! surface's normals always face the frame's `+n`). Every field is a run of
//! bits in one little-endian 448-bit word ([`FIELDS`]), read the same way by
//! [`SplatRecord::decode`] and by the WGSL decoder in `shaders/render.wgsl`,
//! whose constants of the same names (`BIT_*`, `*_BITS`, `*_MAX`,
//! [`LIFT_RANGE`], [`S`], [`QUAT_SCALE`]) `player/tests/gpu_contract.rs`
//! compares with these.

use bytemuck::{Pod, Zeroable};

/// Vertices per splat: the centre and the eight octagon vertices.
pub const VERTS_PER_SPLAT: usize = 9;
/// Bytes of one splat record, on disk and in the GPU instance buffer.
pub const RECORD_BYTES: usize = 56;
/// 32-bit words in one splat record.
pub const RECORD_WORDS: usize = RECORD_BYTES / 4;
/// Index pattern of one splat's 8 triangles over its 9 vertices.
pub const SPLAT_INDICES: [u16; 24] = [
    0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 7, 0, 7, 8, 0, 8, 1,
];
/// `tan 22.5° = √2 − 1`: ω is the distance from the centre to the middle of an edge.
pub const S: f32 = std::f32::consts::SQRT_2 - 1.0;
/// Quantization bits of the centre per axis (x, y, z).
pub const POSITION_BITS: [u32; 3] = [21, 21, 22];
/// Largest quantized centre coordinate per axis, `2^bits − 1`.
pub const POSITION_MAX: [u32; 3] = [(1 << 21) - 1, (1 << 21) - 1, (1 << 22) - 1];
/// Bits of each of the three stored quaternion components.
pub const QUAT_BITS: u32 = 16;
/// Bits of the splat scale: the upper 12 bits of a non-negative f32 (8
/// exponent bits, 4 mantissa bits).
pub const SCALE_BITS: u32 = 12;
/// Bits of each ω, a fraction of the splat scale.
pub const OMEGA_BITS: u32 = 13;
/// Bits of the lift range code.
pub const LIFT_RANGE_BITS: u32 = 4;
/// Bits of each ring lift (two's complement snorm).
pub const LIFT_BITS: u32 = 13;
/// Bits of each hemi-octahedral normal coordinate (two's complement snorm).
pub const NORMAL_BITS: u32 = 9;
/// Lift range per code `m`, as a multiple of the scale: `2 · 2^(−m/3)`,
/// rounded to f32 (the same constants in the shader).
pub const LIFT_RANGE: [f32; 16] = [
    2.0,
    1.587_401_1,
    1.259_921,
    1.0,
    0.793_700_5,
    0.629_960_5,
    0.5,
    0.396_850_26,
    0.314_980_26,
    0.25,
    0.198_425_13,
    0.157_490_13,
    0.125,
    0.099_212_565,
    0.078_745_06,
    0.0625,
];

/// One bit field of the record: `(name, first bit, width)`.
pub type Field = (&'static str, u32, u32);

/// The record's bit fields in order (bit 0 is the lowest bit of word 0).
/// `ring lift i`, `normal i u/v` repeat for i = 0..8 (lifts) and 0..9 (normals).
pub const FIELDS: [Field; 10] = [
    ("centre qx", BIT_POSITION[0], POSITION_BITS[0]),
    ("centre qy", BIT_POSITION[1], POSITION_BITS[1]),
    ("centre qz", BIT_POSITION[2], POSITION_BITS[2]),
    ("quaternion largest index", BIT_QUAT_IDX, QUAT_IDX_BITS),
    ("quaternion a, b, c", BIT_QUAT, 3 * QUAT_BITS),
    ("scale (upper f32 bits)", BIT_SCALE, SCALE_BITS),
    ("omega 0..4", BIT_OMEGA, 4 * OMEGA_BITS),
    ("lift range code", BIT_LIFT_RANGE, LIFT_RANGE_BITS),
    ("ring lifts 0..8", BIT_LIFT, 8 * LIFT_BITS),
    ("normals 0..9 (u, v)", BIT_NORMAL, 9 * 2 * NORMAL_BITS),
];

// The first bit of each field, named: the encoder, the decoder and the WGSL
// decoder (`shaders/render.wgsl`, constants of the same names, compared by
// `player/tests/gpu_contract.rs`) read these.

/// First bit of the quantized centre per axis (x, y, z), [`POSITION_BITS`] wide.
pub const BIT_POSITION: [u32; 3] = [0, 21, 42];
/// First bit of the index of the quaternion's largest component ([`QUAT_IDX_BITS`] wide).
pub const BIT_QUAT_IDX: u32 = 64;
/// First bit of the three stored quaternion components, [`QUAT_BITS`] each.
pub const BIT_QUAT: u32 = 66;
/// First bit of the splat scale ([`SCALE_BITS`] wide).
pub const BIT_SCALE: u32 = 114;
/// First bit of the four extents ω, [`OMEGA_BITS`] each.
pub const BIT_OMEGA: u32 = 126;
/// First bit of the lift range code ([`LIFT_RANGE_BITS`] wide).
pub const BIT_LIFT_RANGE: u32 = 178;
/// First bit of the eight ring lifts, [`LIFT_BITS`] each.
pub const BIT_LIFT: u32 = 182;
/// First bit of the nine normals, two [`NORMAL_BITS`] coordinates (u, v) each.
pub const BIT_NORMAL: u32 = 286;
/// Bits of the index of the quaternion's largest component.
pub const QUAT_IDX_BITS: u32 = 2;
/// Largest stored quaternion component, `2^(QUAT_BITS−1) − 1` (snorm divisor).
pub const QUAT_MAX: i32 = (1 << (QUAT_BITS - 1)) - 1;
/// Magnitude of a stored quaternion component at [`QUAT_MAX`]: `1/√2`, the
/// most any component but the largest can be.
pub const QUAT_SCALE: f32 = std::f32::consts::FRAC_1_SQRT_2;
/// Shift of the scale's [`SCALE_BITS`] to the top of a non-negative f32 (`31 − SCALE_BITS`).
pub const SCALE_SHIFT: u32 = 31 - SCALE_BITS;
/// Largest stored ω, `2^OMEGA_BITS − 1` (unorm divisor).
pub const OMEGA_MAX: u32 = (1 << OMEGA_BITS) - 1;
/// Largest stored ring lift, `2^(LIFT_BITS−1) − 1` (snorm divisor).
pub const LIFT_MAX: i32 = (1 << (LIFT_BITS - 1)) - 1;
/// Largest stored normal coordinate, `2^(NORMAL_BITS−1) − 1` (snorm divisor).
pub const NORMAL_MAX: i32 = (1 << (NORMAL_BITS - 1)) - 1;
const _: () = assert!(BIT_POSITION[1] == BIT_POSITION[0] + POSITION_BITS[0]);
const _: () = assert!(BIT_POSITION[2] == BIT_POSITION[1] + POSITION_BITS[1]);
const _: () = assert!(BIT_POSITION[2] + POSITION_BITS[2] == BIT_QUAT_IDX);
const _: () = assert!(BIT_QUAT_IDX + QUAT_IDX_BITS == BIT_QUAT);
const _: () = assert!(BIT_QUAT + 3 * QUAT_BITS == BIT_SCALE);
const _: () = assert!(BIT_SCALE + SCALE_BITS == BIT_OMEGA);
const _: () = assert!(BIT_OMEGA + 4 * OMEGA_BITS == BIT_LIFT_RANGE);
const _: () = assert!(BIT_LIFT_RANGE + LIFT_RANGE_BITS == BIT_LIFT);
const _: () = assert!(BIT_LIFT + 8 * LIFT_BITS == BIT_NORMAL);
const _: () = assert!(BIT_NORMAL + 18 * NORMAL_BITS == RECORD_BYTES as u32 * 8);

/// A curved octagonal splat in the local (f32) frame, unquantized: what the
/// baker computes and the writer encodes.
///
/// Its vertices ([`Splat::vertices`]) are `centre + x·κ1 + y·κ2 + z·n` with
/// `(x, y)` the octagon of [`ring`] and `z` the ring lift.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Splat {
    /// The centre vertex (vertex 0).
    pub centre: [f32; 3],
    /// The tangent frame `[κ1, κ2, n]`: orthonormal, right-handed (`κ1 × κ2 = n`).
    pub frame: [[f32; 3]; 3],
    /// Extents along `+κ1, +κ2, −κ1, −κ2` (non-negative).
    pub omega: [f32; 4],
    /// Height of ring vertex `i + 1` above the centre along `n`.
    pub lift: [f32; 8],
    /// Unit vertex normals (centre first, then the ring), each with `· n ≥ 0`.
    pub normals: [[f32; 3]; VERTS_PER_SPLAT],
}

/// The octagon ring in plane coordinates `(x along κ1, y along κ2)`, counter-
/// clockwise seen from `+n` (ALGORITHM.md §6).
pub fn ring(w: [f32; 4]) -> [[f32; 2]; 8] {
    let [w1, w2, w3, w4] = w;
    [
        [w1, -S * w4],
        [w1, S * w2],
        [S * w1, w2],
        [-S * w3, w2],
        [-w3, S * w2],
        [-w3, -S * w4],
        [-S * w3, -w4],
        [S * w1, -w4],
    ]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Splat {
    /// The 9 vertex positions: the centre, then the ring. Computed in f64 and
    /// rounded once, so this is the exact (unquantized) octagon.
    pub fn vertices(&self) -> [[f32; 3]; VERTS_PER_SPLAT] {
        let mut v = [self.centre; VERTS_PER_SPLAT];
        let [k1, k2, n] = self.frame;
        for (i, x) in ring(self.omega).iter().enumerate() {
            for a in 0..3 {
                v[i + 1][a] = (f64::from(self.centre[a])
                    + f64::from(x[0]) * f64::from(k1[a])
                    + f64::from(x[1]) * f64::from(k2[a])
                    + f64::from(self.lift[i]) * f64::from(n[a]))
                    as f32;
            }
        }
        v
    }

    /// The splat's radius: its largest centre-to-ring distance.
    pub fn radius(&self) -> f32 {
        let v = self.vertices();
        v[1..]
            .iter()
            .map(|p| {
                let d = [p[0] - v[0][0], p[1] - v[0][1], p[2] - v[0][2]];
                dot(d, d).sqrt()
            })
            .fold(0.0, f32::max)
    }

    /// Why this splat cannot be encoded, if it cannot: non-finite or negative
    /// values, a frame that is not orthonormal and right-handed (tolerance
    /// 1e-3), a normal that is not unit or faces away from `n`, or a lift
    /// larger than twice the largest ω.
    pub fn invalid(&self) -> Option<&'static str> {
        let all = self
            .centre
            .iter()
            .chain(self.frame.iter().flatten())
            .chain(&self.omega)
            .chain(&self.lift)
            .chain(self.normals.iter().flatten());
        if !all.clone().all(|c| c.is_finite()) {
            return Some("a non-finite value");
        }
        if self.omega.iter().any(|&w| w < 0.0) {
            return Some("a negative extent ω");
        }
        let [k1, k2, n] = self.frame;
        let unit = |v: [f32; 3]| (dot(v, v) - 1.0).abs() < 1e-3;
        if !(unit(k1) && unit(k2) && unit(n)) {
            return Some("a frame axis that is not unit length");
        }
        let c = [
            k1[1] * k2[2] - k1[2] * k2[1],
            k1[2] * k2[0] - k1[0] * k2[2],
            k1[0] * k2[1] - k1[1] * k2[0],
        ];
        if dot(k1, k2).abs() > 1e-3 || dot(c, n) < 1.0 - 1e-3 {
            return Some("a frame that is not orthonormal and right-handed");
        }
        for m in &self.normals {
            if !unit(*m) {
                return Some("a vertex normal that is not unit length");
            }
            if dot(*m, n) < -1e-4 {
                return Some("a vertex normal facing away from the frame normal");
            }
        }
        let wmax = self.omega.iter().fold(0f32, |a, &b| a.max(b));
        if self.lift.iter().any(|z| z.abs() > 2.0 * wmax) {
            return Some("a ring lift larger than twice the largest extent ω");
        }
        None
    }
}

/// One splat record: 56 bytes, exactly as stored and uploaded.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct SplatRecord {
    /// The 448-bit record as 14 little-endian words.
    pub words: [u32; RECORD_WORDS],
}
const _: () = assert!(std::mem::size_of::<SplatRecord>() == RECORD_BYTES);

impl SplatRecord {
    pub(crate) fn get(&self, bit: u32, width: u32) -> u32 {
        debug_assert!((1..=32).contains(&width));
        let (i, s) = ((bit / 32) as usize, bit % 32);
        let mut v = u64::from(self.words[i]) >> s;
        if s + width > 32 {
            v |= u64::from(self.words[i + 1]) << (32 - s);
        }
        (v & ((1u64 << width) - 1)) as u32
    }
    pub(crate) fn set(&mut self, bit: u32, width: u32, value: u32) {
        let value = u64::from(value) & ((1u64 << width) - 1);
        let (i, s) = ((bit / 32) as usize, bit % 32);
        let lo = (value << s) as u32;
        let mask_lo = ((((1u64 << width) - 1) << s) & 0xFFFF_FFFF) as u32;
        self.words[i] = (self.words[i] & !mask_lo) | lo;
        if s + width > 32 {
            let hi = (value >> (32 - s)) as u32;
            let mask_hi = (((1u64 << width) - 1) >> (32 - s)) as u32;
            self.words[i + 1] = (self.words[i + 1] & !mask_hi) | hi;
        }
    }
    pub(crate) fn get_signed(&self, bit: u32, width: u32) -> i32 {
        let v = self.get(bit, width);
        ((v << (32 - width)) as i32) >> (32 - width)
    }

    /// Encode `s` with its centre quantized inside the box `[qmin, qmax]`
    /// (which must contain it). `s` must be valid ([`Splat::invalid`]).
    pub fn encode(s: &Splat, qmin: [f32; 3], qmax: [f32; 3]) -> Self {
        let mut r = Self::zeroed();
        // Centre.
        let q = [0, 1, 2].map(|a| quantize_axis(s.centre[a], qmin[a], qmax[a], a));
        for ((&bit, &width), &v) in BIT_POSITION.iter().zip(&POSITION_BITS).zip(&q) {
            r.set(bit, width, v);
        }
        let centre = [0, 1, 2].map(|a| dequantize_axis(q[a], qmin[a], qmax[a], a));
        // Frame.
        let (idx, abc) = encode_quat(frame_to_quat(s.frame));
        r.set(BIT_QUAT_IDX, QUAT_IDX_BITS, idx);
        for (j, c) in abc.iter().enumerate() {
            r.set(BIT_QUAT + j as u32 * QUAT_BITS, QUAT_BITS, *c as u32);
        }
        let frame = quat_to_frame(decode_quat(idx, abc));
        // Scale and ω.
        let wmax = s.omega.iter().fold(0f32, |a, &b| a.max(b));
        let scale_bits = scale_ceil(wmax);
        r.set(BIT_SCALE, SCALE_BITS, scale_bits);
        let scale = scale_of(scale_bits);
        let omax = OMEGA_MAX;
        for (j, &w) in s.omega.iter().enumerate() {
            let q = if scale > 0.0 {
                (f64::from(w) / f64::from(scale) * f64::from(omax))
                    .round()
                    .clamp(0.0, f64::from(omax)) as u32
            } else {
                0
            };
            r.set(BIT_OMEGA + j as u32 * OMEGA_BITS, OMEGA_BITS, q);
        }
        // Lifts: the heights of the true ring vertices above the *decoded*
        // centre along the *decoded* normal, so that the frame's tilt error
        // and the centre's error along n cost nothing. The range is the
        // smallest tabled multiple of the scale that holds them all.
        let verts = s.vertices();
        let n = frame[2];
        let lifts: [f64; 8] = [0, 1, 2, 3, 4, 5, 6, 7].map(|i| {
            (0..3)
                .map(|a| (f64::from(verts[i + 1][a]) - f64::from(centre[a])) * f64::from(n[a]))
                .sum::<f64>()
        });
        let zmax = lifts.iter().fold(0f64, |a, &b| a.max(b.abs()));
        let mut m = 0usize;
        while m + 1 < LIFT_RANGE.len() && f64::from(LIFT_RANGE[m + 1] * scale) >= zmax {
            m += 1;
        }
        r.set(BIT_LIFT_RANGE, LIFT_RANGE_BITS, m as u32);
        let range = f64::from(LIFT_RANGE[m] * scale);
        let lmax = LIFT_MAX;
        for (j, &z) in lifts.iter().enumerate() {
            let q = if range > 0.0 {
                (z / range * f64::from(lmax))
                    .round()
                    .clamp(-f64::from(lmax), f64::from(lmax)) as i32
            } else {
                0
            };
            r.set(BIT_LIFT + j as u32 * LIFT_BITS, LIFT_BITS, q as u32);
        }
        // Normals, in the decoded frame.
        for (j, m) in s.normals.iter().enumerate() {
            let local = [dot(*m, frame[0]), dot(*m, frame[1]), dot(*m, frame[2])];
            let [u, v] = encode_hemi(local);
            let bit = BIT_NORMAL + 2 * j as u32 * NORMAL_BITS;
            r.set(bit, NORMAL_BITS, u as u32);
            r.set(bit + NORMAL_BITS, NORMAL_BITS, v as u32);
        }
        r
    }

    /// The splat's scale (the f32 its scale field encodes; NaN or infinite when
    /// the field's exponent bits are all ones, which no encoder writes).
    pub fn scale(&self) -> f32 {
        scale_of(self.get(BIT_SCALE, SCALE_BITS))
    }

    /// Decode the record, given its node's quantization box: the splat the
    /// player draws (its [`Splat::vertices`] are the decoded vertices).
    pub fn decode(&self, qmin: [f32; 3], qmax: [f32; 3]) -> Splat {
        let mut s = self.decode_geometry(qmin, qmax);
        let frame = s.frame;
        s.normals = [0, 1, 2, 3, 4, 5, 6, 7, 8].map(|j| {
            let bit = BIT_NORMAL + 2 * j * NORMAL_BITS;
            let l = decode_hemi([
                self.get_signed(bit, NORMAL_BITS),
                self.get_signed(bit + NORMAL_BITS, NORMAL_BITS),
            ]);
            [0, 1, 2].map(|a| frame[0][a] * l[0] + frame[1][a] * l[1] + frame[2][a] * l[2])
        });
        s
    }

    /// Only the centre and the centre's normal (vertex 0), exactly as [`decode`](Self::decode)
    /// gives them, at a fraction of its cost (no extents, lifts or ring normals): what a
    /// reader of point clouds (the Python bindings' `read(vertices=False)`) needs.
    pub fn decode_centre_normal(&self, qmin: [f32; 3], qmax: [f32; 3]) -> ([f32; 3], [f32; 3]) {
        let q = [0, 1, 2].map(|a| self.get(BIT_POSITION[a], POSITION_BITS[a]));
        let centre = [0, 1, 2].map(|a| dequantize_axis(q[a], qmin[a], qmax[a], a));
        let idx = self.get(BIT_QUAT_IDX, QUAT_IDX_BITS);
        let abc = [0, 1, 2].map(|j| self.get_signed(BIT_QUAT + j * QUAT_BITS, QUAT_BITS));
        let frame = quat_to_frame(decode_quat(idx, abc));
        let l = decode_hemi([
            self.get_signed(BIT_NORMAL, NORMAL_BITS),
            self.get_signed(BIT_NORMAL + NORMAL_BITS, NORMAL_BITS),
        ]);
        let n = [0, 1, 2].map(|a| frame[0][a] * l[0] + frame[1][a] * l[1] + frame[2][a] * l[2]);
        (centre, n)
    }

    /// Decode everything but the normals (left as `n`): enough for
    /// [`Splat::vertices`], at a fraction of the cost.
    pub fn decode_geometry(&self, qmin: [f32; 3], qmax: [f32; 3]) -> Splat {
        let q = [0, 1, 2].map(|a| self.get(BIT_POSITION[a], POSITION_BITS[a]));
        let centre = [0, 1, 2].map(|a| dequantize_axis(q[a], qmin[a], qmax[a], a));
        let idx = self.get(BIT_QUAT_IDX, QUAT_IDX_BITS);
        let abc = [0, 1, 2].map(|j| self.get_signed(BIT_QUAT + j * QUAT_BITS, QUAT_BITS));
        let frame = quat_to_frame(decode_quat(idx, abc));
        let scale = scale_of(self.get(BIT_SCALE, SCALE_BITS));
        let omax = OMEGA_MAX as f32;
        let omega = [0, 1, 2, 3]
            .map(|j| self.get(BIT_OMEGA + j * OMEGA_BITS, OMEGA_BITS) as f32 / omax * scale);
        let range = LIFT_RANGE[self.get(BIT_LIFT_RANGE, LIFT_RANGE_BITS) as usize] * scale;
        let lmax = LIFT_MAX as f32;
        let lift = [0, 1, 2, 3, 4, 5, 6, 7].map(|j| {
            let q = self.get_signed(BIT_LIFT + j * LIFT_BITS, LIFT_BITS) as f32;
            (q / lmax).max(-1.0) * range
        });
        Splat {
            centre,
            frame,
            omega,
            lift,
            normals: [frame[2]; VERTS_PER_SPLAT],
        }
    }
}

/// The scale encoded by `bits`: the f32 whose upper 12 bits (below the sign) they are.
pub fn scale_of(bits: u32) -> f32 {
    f32::from_bits((bits & ((1 << SCALE_BITS) - 1)) << SCALE_SHIFT)
}

/// The smallest encodable scale `>= x` (`x` finite, `>= 0`).
fn scale_ceil(x: f32) -> u32 {
    let shift = SCALE_SHIFT;
    let b = x.max(0.0).to_bits();
    let hi = b >> shift;
    if b & ((1 << shift) - 1) == 0 {
        hi
    } else {
        hi + 1
    }
}

/// Dequantize one centre axis, in f32 exactly as the shader does:
/// `min + f32(q) * (max − min) / f32(2^bits − 1)`, evaluated left to right.
pub fn dequantize_axis(q: u32, min: f32, max: f32, axis: usize) -> f32 {
    min + (q as f32) * (max - min) / (POSITION_MAX[axis] as f32)
}

/// Quantize one centre axis inside `[min, max]`: round in f64, then keep
/// whichever of `q − 1, q, q + 1` [`dequantize_axis`] brings closest.
pub fn quantize_axis(p: f32, min: f32, max: f32, axis: usize) -> u32 {
    let qmax = POSITION_MAX[axis];
    let ext = max - min;
    if ext.is_nan() || ext <= 0.0 || !p.is_finite() {
        return 0;
    }
    let t = (f64::from(p) - f64::from(min)) / f64::from(ext) * f64::from(qmax);
    let q = t.round().clamp(0.0, f64::from(qmax)) as u32;
    let err = |q: u32| (f64::from(dequantize_axis(q, min, max, axis)) - f64::from(p)).abs();
    let mut best = q;
    let mut best_err = err(q);
    for c in [q.saturating_sub(1), (q + 1).min(qmax)] {
        let e = err(c);
        if e < best_err {
            best = c;
            best_err = e;
        }
    }
    best
}

/// Rotation matrix with columns `[κ1, κ2, n]` to a unit quaternion `[x, y, z, w]`
/// (Shepperd's method, in f64; the frame is re-orthonormalized first).
fn frame_to_quat(f: [[f32; 3]; 3]) -> [f64; 4] {
    let n = normalize64(f[2].map(f64::from));
    let k1 = f[0].map(f64::from);
    let d = k1[0] * n[0] + k1[1] * n[1] + k1[2] * n[2];
    let k1 = normalize64([k1[0] - d * n[0], k1[1] - d * n[1], k1[2] - d * n[2]]);
    let k2 = [
        n[1] * k1[2] - n[2] * k1[1],
        n[2] * k1[0] - n[0] * k1[2],
        n[0] * k1[1] - n[1] * k1[0],
    ];
    // m[row][col], columns k1, k2, n.
    let m = [
        [k1[0], k2[0], n[0]],
        [k1[1], k2[1], n[1]],
        [k1[2], k2[2], n[2]],
    ];
    let tr = m[0][0] + m[1][1] + m[2][2];
    let q = if tr > 0.0 {
        let s = (tr + 1.0).sqrt() * 2.0;
        [
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
            0.25 * s,
        ]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
        [
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[2][1] - m[1][2]) / s,
        ]
    } else if m[1][1] > m[2][2] {
        let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
        [
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
            (m[0][2] - m[2][0]) / s,
        ]
    } else {
        let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
        [
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
            (m[1][0] - m[0][1]) / s,
        ]
    };
    let l = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|c| c / l)
}

fn normalize64(v: [f64; 3]) -> [f64; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / l)
}

/// Smallest-three encoding: the index of the largest |component| (made
/// positive), and the other three in order as snorm over `±1/√2`. Of the
/// 8 floor/ceil combinations, the one whose decoded rotation is closest wins.
fn encode_quat(q: [f64; 4]) -> (u32, [i32; 3]) {
    let mut idx = 0;
    for i in 1..4 {
        if q[i].abs() > q[idx].abs() {
            idx = i;
        }
    }
    let sign = if q[idx] < 0.0 { -1.0 } else { 1.0 };
    let mut rest = [0f64; 3];
    for (r, i) in rest.iter_mut().zip((0..4).filter(|&i| i != idx)) {
        *r = q[i] * sign;
    }
    let scale = f64::from(QUAT_MAX) / f64::from(QUAT_SCALE);
    let cand = |v: f64| {
        let t = (v * scale).clamp(-f64::from(QUAT_MAX), f64::from(QUAT_MAX));
        [t.floor() as i32, t.ceil() as i32]
    };
    let (ca, cb, cc) = (cand(rest[0]), cand(rest[1]), cand(rest[2]));
    let target = q.map(|c| c * sign);
    let mut best = [ca[0], cb[0], cc[0]];
    let mut best_dot = f64::NEG_INFINITY;
    for a in ca {
        for b in cb {
            for c in cc {
                let d = decode_quat(idx as u32, [a, b, c]);
                let dotp = (0..4)
                    .map(|i| f64::from(d[i]) * target[i])
                    .sum::<f64>()
                    .abs();
                if dotp > best_dot {
                    best_dot = dotp;
                    best = [a, b, c];
                }
            }
        }
    }
    (idx as u32, best)
}

/// Decode a smallest-three quaternion (f32, as the shader does) and normalize it.
fn decode_quat(idx: u32, abc: [i32; 3]) -> [f32; 4] {
    let v = abc.map(|c| (c as f32 / QUAT_MAX as f32).max(-1.0) * QUAT_SCALE);
    let big = (1.0 - v[0] * v[0] - v[1] * v[1] - v[2] * v[2])
        .max(0.0)
        .sqrt();
    let mut q = [0f32; 4];
    let mut j = 0;
    for (i, c) in q.iter_mut().enumerate() {
        if i as u32 == idx {
            *c = big;
        } else {
            *c = v[j];
            j += 1;
        }
    }
    let l = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|c| c / l)
}

/// The frame `[κ1, κ2, n]` (matrix columns) of a unit quaternion `[x, y, z, w]`.
fn quat_to_frame(q: [f32; 4]) -> [[f32; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + w * z),
            2.0 * (x * z - w * y),
        ],
        [
            2.0 * (x * y - w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + w * x),
        ],
        [
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// Hemi-octahedral projection of a direction with `z ≥ 0` (clamped) to `[-1, 1]²`.
pub(crate) fn hemi_project(n: [f32; 3]) -> [f64; 2] {
    let [x, y, z] = n.map(f64::from);
    let z = z.max(0.0);
    let l1 = x.abs() + y.abs() + z;
    if !(l1 > 0.0 && l1.is_finite()) {
        return [0.0, 0.0];
    }
    let (px, py) = (x / l1, y / l1);
    [px + py, px - py]
}

/// Encode a frame-local unit normal (`z ≥ 0`) as two snorm values, choosing the
/// floor/ceil combination that decodes closest.
fn encode_hemi(n: [f32; 3]) -> [i32; 2] {
    let p = hemi_project(n);
    let m = f64::from(NORMAL_MAX);
    let cand = |v: f64| {
        let t = (v * m).clamp(-m, m);
        [t.floor() as i32, t.ceil() as i32]
    };
    let (cu, cv) = (cand(p[0]), cand(p[1]));
    let z = f64::from(n[2]).max(0.0);
    let len = (f64::from(n[0]).powi(2) + f64::from(n[1]).powi(2) + z * z).sqrt();
    let unit = [f64::from(n[0]) / len, f64::from(n[1]) / len, z / len];
    let mut best = [cu[0], cv[0]];
    let mut best_dot = f64::NEG_INFINITY;
    for u in cu {
        for v in cv {
            let d = decode_hemi([u, v]);
            let dotp = (0..3).map(|a| f64::from(d[a]) * unit[a]).sum::<f64>();
            if dotp > best_dot {
                best_dot = dotp;
                best = [u, v];
            }
        }
    }
    best
}

/// Decode a hemi-octahedral snorm pair into a frame-local unit normal (`z ≥ 0`).
/// Every bit pattern decodes to a unit vector.
pub(crate) fn decode_hemi(e: [i32; 2]) -> [f32; 3] {
    let u = (e[0] as f32 / NORMAL_MAX as f32).max(-1.0);
    let v = (e[1] as f32 / NORMAL_MAX as f32).max(-1.0);
    let (px, py) = (0.5 * (u + v), 0.5 * (u - v));
    let z = 1.0 - px.abs() - py.abs();
    let l = (px * px + py * py + z * z).sqrt();
    [px / l, py / l, z / l]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle(a: [f32; 3], b: [f32; 3]) -> f64 {
        let d = (0..3)
            .map(|i| f64::from(a[i]) * f64::from(b[i]))
            .sum::<f64>();
        let la = (0..3).map(|i| f64::from(a[i]).powi(2)).sum::<f64>().sqrt();
        let lb = (0..3).map(|i| f64::from(b[i]).powi(2)).sum::<f64>().sqrt();
        (d / la / lb).clamp(-1.0, 1.0).acos().to_degrees()
    }

    #[test]
    fn bit_fields_round_trip_across_word_boundaries() {
        let mut r = SplatRecord::zeroed();
        for (k, bit) in [0u32, 21, 30, 31, 62, 100, 250, 430]
            .into_iter()
            .enumerate()
        {
            let w = 1 + (k as u32 * 5) % 17;
            let v = 0x5A5A_5A5Au32 & ((1u64 << w) - 1) as u32;
            r.set(bit, w, v);
            assert_eq!(r.get(bit, w), v, "bit {bit} width {w}");
        }
    }

    #[test]
    fn hemi_octahedral_normals_within_a_third_of_a_degree() {
        let mut worst = 0f64;
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..200_000 {
            let v = [2.0 * rnd() - 1.0, 2.0 * rnd() - 1.0, rnd()];
            let l = dot(v, v).sqrt();
            if l < 1e-3 {
                continue;
            }
            let n = v.map(|c| c / l);
            worst = worst.max(angle(n, decode_hemi(encode_hemi(n))));
        }
        println!("hemi-octahedral worst {worst}°");
        assert!(worst < 0.35, "worst {worst}°");
    }

    #[test]
    fn quaternion_frames_within_a_hundredth_degree() {
        let mut state = 99u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let mut worst = 0f64;
        for _ in 0..50_000 {
            let n = [rnd(), rnd(), rnd()];
            let l = dot(n, n).sqrt();
            if l < 0.1 {
                continue;
            }
            let n = n.map(|c| c / l);
            let t = if n[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            let d = dot(t, n);
            let k1 = [t[0] - d * n[0], t[1] - d * n[1], t[2] - d * n[2]];
            let l = dot(k1, k1).sqrt();
            let k1 = k1.map(|c| c / l);
            let k2 = [
                n[1] * k1[2] - n[2] * k1[1],
                n[2] * k1[0] - n[0] * k1[2],
                n[0] * k1[1] - n[1] * k1[0],
            ];
            let (i, abc) = encode_quat(frame_to_quat([k1, k2, n]));
            let f = quat_to_frame(decode_quat(i, abc));
            worst = worst
                .max(angle(f[0], k1))
                .max(angle(f[1], k2))
                .max(angle(f[2], n));
        }
        println!("quaternion frame worst {worst}°");
        assert!(worst < 0.01, "worst {worst}°");
    }

    #[test]
    fn scale_ceil_is_the_smallest_upper_bound() {
        for x in [0.0f32, 1e-30, 0.001, 0.0123, 1.0, 3.7, 12345.678, 1e30] {
            let c = scale_of(scale_ceil(x));
            assert!(c >= x, "{x}");
            assert!(c <= x * (1.0 + 1.0 / 16.0) || x == 0.0, "{x} -> {c}");
        }
    }
}
