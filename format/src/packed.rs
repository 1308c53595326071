//! Packed nodes (SPEC.md, *Packed nodes*): a node's 56-byte records with the low
//! bits of every field dropped, as far as the node's geometric error allows,
//! stored as columns and entropy-coded with meshoptimizer's vertex codec.
//!
//! A packed node decodes to ordinary [`SplatRecord`]s: each stored value is a
//! record field shifted right by the node's shift for that field, so decoding
//! is a shift and a bit append per field ([`decode_packed`]), and the GPU path
//! is the one of raw nodes. The encoder ([`pack_records`]) chooses the shifts
//! from the node's geometric error `g`, re-fits the lifts and normals to the
//! coarser centre and frame, decodes what it wrote and checks the bound: every
//! decoded vertex within [`PACKED_VERTEX_FRACTION`] × `g` of the unpacked
//! record's, every normal within [`PACKED_NORMAL_DEGREES`]. Where a node misses
//! it, the shifts are lowered one step at a time; a node that cannot meet it
//! even unshifted stays raw.

use crate::codec::{LIFT_RANGE, decode_hemi, hemi_project};
use crate::{
    BIT_LIFT, BIT_LIFT_RANGE, BIT_NORMAL, BIT_OMEGA, BIT_POSITION, BIT_QUAT, BIT_QUAT_IDX,
    BIT_SCALE, LIFT_BITS, LIFT_MAX, LIFT_RANGE_BITS, NORMAL_BITS, NORMAL_MAX, OMEGA_BITS,
    OMEGA_MAX, POSITION_BITS, POSITION_MAX, QUAT_BITS, QUAT_IDX_BITS, QUAT_MAX, QUAT_SCALE,
    RECORD_WORDS, SCALE_BITS, SplatRecord, VERTS_PER_SPLAT, scale_of,
};
use bytemuck::{Pod, Zeroable};

/// The first 4 bytes of a packed node's block.
pub const PACKED_MAGIC: [u8; 4] = *b"OSPK";
/// Bytes of a packed block's fixed header (magic, splat count, shifts, stream count).
pub const PACKED_HEADER_BYTES: usize = 20;
/// The bound of packing: every decoded vertex of a packed node is within this
/// fraction of the node's geometric error of the unpacked record's vertex (at the
/// distance a player draws the node, `--sse` 1.5 px, 0.1 px).
pub const PACKED_VERTEX_FRACTION: f32 = 1.0 / 16.0;
/// The bound of packing on normals: every decoded normal of a packed node is
/// within this angle (degrees) of the unpacked record's.
pub const PACKED_NORMAL_DEGREES: f64 = 2.0;
/// The meshoptimizer vertex codec version packed streams are written with.
pub const PACKED_CODEC_VERSION: i32 = 1;
/// Bytes of one splat in the geometry stream ([`Lanes`]).
pub const PACKED_LANE_BYTES: usize = std::mem::size_of::<Lanes>();

/// Worst hemi-octahedral normal error of the unshifted 9-bit code, degrees (SPEC.md).
const NORMAL_UNIT_DEGREES: f64 = 0.2734;

/// One splat of the geometry stream: every record field, shifted right by its
/// node's shift, in a byte lane of its own (meshoptimizer codes each byte lane
/// as deltas from the previous splat).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Lanes {
    /// Centre `qx, qy, qz` >> the centre shifts.
    pub centre: [u32; 3],
    /// Quaternion `qa, qb, qc` (signed) >> the quaternion shift.
    pub quat: [i16; 3],
    /// The 12-bit scale, unshifted.
    pub scale: u16,
    /// `ω1..ω4` >> the ω shift.
    pub omega: [u16; 4],
    /// Ring lifts `z1..z8` (signed) >> the lift shift.
    pub lift: [i16; 8],
    /// Normals `u0, v0, …, u8, v8` (signed) >> the normal shift.
    pub normal: [i16; 18],
    /// Index of the quaternion's largest component.
    pub quat_index: u8,
    /// Lift range code `m`.
    pub lift_range: u8,
    /// Zero.
    pub pad: [u8; 2],
}
const _: () = assert!(PACKED_LANE_BYTES == 84);

/// Per-node shifts: how many low bits of each field a packed node drops.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Shifts {
    /// Centre x, y, z.
    pub centre: [u8; 3],
    /// The three quaternion components.
    pub quat: u8,
    /// The four extents ω.
    pub omega: u8,
    /// The eight ring lifts.
    pub lift: u8,
    /// The 18 normal coordinates.
    pub normal: u8,
}

impl Shifts {
    /// The 7 stored bytes, in block order.
    pub fn bytes(&self) -> [u8; 7] {
        let c = self.centre;
        [
            c[0],
            c[1],
            c[2],
            self.quat,
            self.omega,
            self.lift,
            self.normal,
        ]
    }
    /// Most each shift may be, in the same order: the field's width (unsigned)
    /// or width − 1 (signed).
    pub const MAX: [u8; 7] = [
        POSITION_BITS[0] as u8,
        POSITION_BITS[1] as u8,
        POSITION_BITS[2] as u8,
        (QUAT_BITS - 1) as u8,
        OMEGA_BITS as u8,
        (LIFT_BITS - 1) as u8,
        (NORMAL_BITS - 1) as u8,
    ];
    /// The names of the shifts, in the same order (for messages).
    pub const NAMES: [&'static str; 7] = [
        "centre x",
        "centre y",
        "centre z",
        "quaternion",
        "omega",
        "lift",
        "normal",
    ];
    fn from_bytes(b: [u8; 7]) -> Self {
        Self {
            centre: [b[0], b[1], b[2]],
            quat: b[3],
            omega: b[4],
            lift: b[5],
            normal: b[6],
        }
    }
    /// One step finer: every shift but those at 0 lowered by one (`vertices`:
    /// the geometry shifts; `normals`: the normal shift). `None` when nothing
    /// changes.
    fn finer(self, vertices: bool, normals: bool) -> Option<Self> {
        let mut b = self.bytes();
        let before = b;
        for (k, v) in b.iter_mut().enumerate() {
            if (k < 6 && vertices) || (k == 6 && normals) {
                *v = v.saturating_sub(1);
            }
        }
        (b != before).then(|| Self::from_bytes(b))
    }
}

/// The field groups the encoder coarsens after its first fit, in this order:
/// indices into [`Shifts::bytes`] (lift, ω, quaternion, centre x y z).
const COARSEN_ORDER: [&[usize]; 4] = [&[5], &[4], &[3], &[0, 1, 2]];
/// Most steps one group is coarsened by.
const COARSEN_STEPS: usize = 2;

impl Shifts {
    /// One step coarser on the shifts `group` (indices into [`Shifts::bytes`]);
    /// `None` when all are at their most.
    fn coarser(self, group: &[usize]) -> Option<Self> {
        let mut b = self.bytes();
        let before = b;
        for &k in group {
            b[k] = (b[k] + 1).min(Self::MAX[k]);
        }
        (b != before).then(|| Self::from_bytes(b))
    }
}

/// Why a packed node's block cannot be decoded: every way its stored bytes can
/// lie. Its checksum covers the stored bytes, so a block with a good checksum
/// and one of these errors was written so (a hostile or broken writer).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PackedError {
    /// The block is shorter than its header says.
    #[error("the packed block is {len} bytes, shorter than its {need}-byte header")]
    Short {
        /// Bytes of the block.
        len: usize,
        /// Bytes its header needs.
        need: usize,
    },
    /// The block does not start with [`PACKED_MAGIC`].
    #[error("the packed block starts with {found:02x?}, not `OSPK`")]
    Magic {
        /// The first 4 bytes.
        found: [u8; 4],
    },
    /// The splat count in the block is not the node's.
    #[error("the packed block holds {stored} splats, the node table says {node}")]
    SplatCount {
        /// The block's count.
        stored: u32,
        /// The node table's.
        node: usize,
    },
    /// A shift beyond its field's width, or the reserved byte not zero.
    #[error("the packed block's {field} shift is {value}, more than {max}")]
    Shift {
        /// Which shift.
        field: &'static str,
        /// Its value.
        value: u8,
        /// The most it may be.
        max: u8,
    },
    /// The stream count is not one geometry stream plus one per 4 attribute bytes.
    #[error("the packed block declares {stored} streams, expected {expected}")]
    StreamCount {
        /// The block's count.
        stored: u32,
        /// One + attribute stride / 4.
        expected: u32,
    },
    /// The stream lengths do not add up to the block.
    #[error(
        "the packed block's streams add up to {declared} bytes, the block has {actual} after its header"
    )]
    Lengths {
        /// Bytes the stream lengths declare.
        declared: u64,
        /// Bytes the block has for them.
        actual: u64,
    },
    /// meshoptimizer refused a stream (truncated, bad header or symbols, trailing bytes).
    #[error("packed stream {stream} ({what}) does not decode: {reason}")]
    Stream {
        /// Stream index (0 geometry, 1.. attribute columns).
        stream: usize,
        /// "geometry" or "attribute bytes 4k..4k+4".
        what: String,
        /// meshoptimizer's error.
        reason: String,
    },
    /// A decoded value that does not fit its record field once shifted back.
    #[error(
        "packed splat {splat}: {field} {value} is outside ±{max} (its field's range at its shift)"
    )]
    Value {
        /// Splat index within the node.
        splat: usize,
        /// The field.
        field: &'static str,
        /// The stored value.
        value: i64,
        /// The most it may be.
        max: i64,
    },
    /// The decoded scale is not finite (its exponent bits all ones).
    #[error("packed splat {splat}: scale field {bits:#x} is not a finite f32")]
    Scale {
        /// Splat index within the node.
        splat: usize,
        /// The 12 stored bits.
        bits: u16,
    },
}

/// A node packed by [`pack_records`].
#[derive(Clone, Debug, PartialEq)]
pub struct PackedNode {
    /// The block as stored.
    pub block: Vec<u8>,
    /// The shifts it was packed with.
    pub shifts: Shifts,
    /// Minimum over its decoded vertices (the node's new `bounds_min`).
    pub bounds_min: [f32; 3],
    /// Maximum over its decoded vertices.
    pub bounds_max: [f32; 3],
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

/// Appends bit fields to a record, lowest bit first (fields in record order).
struct Bits {
    words: [u32; RECORD_WORDS],
    acc: u64,
    n: u32,
    w: usize,
}

impl Bits {
    #[inline(always)]
    fn push(&mut self, v: u32, width: u32) {
        self.acc |= u64::from(v & ((1u32 << width) - 1)) << self.n;
        self.n += width;
        if self.n >= 32 {
            self.words[self.w] = self.acc as u32;
            self.w += 1;
            self.acc >>= 32;
            self.n -= 32;
        }
    }
}

/// The stream header and lengths of a block: `(shifts, stream lengths, first stream byte)`.
fn parse_header(
    block: &[u8],
    splats: usize,
    stride: usize,
) -> Result<(Shifts, Vec<usize>, usize), PackedError> {
    if block.len() < PACKED_HEADER_BYTES {
        return Err(PackedError::Short {
            len: block.len(),
            need: PACKED_HEADER_BYTES,
        });
    }
    let magic = [block[0], block[1], block[2], block[3]];
    if magic != PACKED_MAGIC {
        return Err(PackedError::Magic { found: magic });
    }
    let stored = u32_at(block, 4);
    if stored as usize != splats {
        return Err(PackedError::SplatCount {
            stored,
            node: splats,
        });
    }
    let mut sb = [0u8; 7];
    sb.copy_from_slice(&block[8..15]);
    for ((&value, &max), &field) in sb.iter().zip(&Shifts::MAX).zip(&Shifts::NAMES) {
        if value > max {
            return Err(PackedError::Shift { field, value, max });
        }
    }
    if block[15] != 0 {
        return Err(PackedError::Shift {
            field: "reserved",
            value: block[15],
            max: 0,
        });
    }
    let expected = 1 + stride as u32 / 4;
    let count = u32_at(block, 16);
    if count != expected {
        return Err(PackedError::StreamCount {
            stored: count,
            expected,
        });
    }
    let head = PACKED_HEADER_BYTES + 4 * count as usize;
    if block.len() < head {
        return Err(PackedError::Short {
            len: block.len(),
            need: head,
        });
    }
    let lengths: Vec<usize> = (0..count as usize)
        .map(|k| u32_at(block, PACKED_HEADER_BYTES + 4 * k) as usize)
        .collect();
    let declared: u64 = lengths.iter().map(|&l| l as u64).sum();
    let actual = (block.len() - head) as u64;
    if declared != actual {
        return Err(PackedError::Lengths { declared, actual });
    }
    Ok((Shifts::from_bytes(sb), lengths, head))
}

/// The shifts a packed block was written with (its header checked as by [`decode_packed`]).
pub fn packed_shifts(block: &[u8], splats: usize, stride: usize) -> Result<Shifts, PackedError> {
    parse_header(block, splats, stride).map(|(s, _, _)| s)
}

/// Decode a packed node's block (`splats` splats, attribute records of `stride`
/// bytes) into its 56-byte records and its attribute records, appended to
/// `records` and `attributes`. Every stored byte is checked: a hostile block is
/// a [`PackedError`], never a panic or a record outside its fields' ranges.
pub fn decode_packed_into(
    block: &[u8],
    splats: usize,
    stride: usize,
    records: &mut Vec<SplatRecord>,
    attributes: &mut Vec<u8>,
) -> Result<(), PackedError> {
    let (shifts, lengths, mut at) = parse_header(block, splats, stride)?;
    let stream_err = |stream: usize, e: meshopt::Error| PackedError::Stream {
        stream,
        what: if stream == 0 {
            "geometry".into()
        } else {
            format!("attribute bytes {}..{}", 4 * (stream - 1), 4 * stream)
        },
        reason: e.to_string(),
    };
    let geometry = &block[at..at + lengths[0]];
    at += lengths[0];
    let lanes: Vec<Lanes> =
        meshopt::decode_vertex_buffer(geometry, splats).map_err(|e| stream_err(0, e))?;
    records.reserve(splats);
    for (j, l) in lanes.iter().enumerate() {
        records.push(assemble(l, &shifts).map_err(|(field, value, max)| {
            if field == "scale" {
                PackedError::Scale {
                    splat: j,
                    bits: value as u16,
                }
            } else {
                PackedError::Value {
                    splat: j,
                    field,
                    value,
                    max,
                }
            }
        })?);
    }
    let base = attributes.len();
    attributes.resize(base + splats * stride, 0);
    for c in 0..stride / 4 {
        let stream = &block[at..at + lengths[1 + c]];
        at += lengths[1 + c];
        let col: Vec<[u8; 4]> =
            meshopt::decode_vertex_buffer(stream, splats).map_err(|e| stream_err(1 + c, e))?;
        for (j, v) in col.iter().enumerate() {
            let o = base + j * stride + 4 * c;
            attributes[o..o + 4].copy_from_slice(v);
        }
    }
    Ok(())
}

/// [`decode_packed_into`] into new buffers: `(records, attribute records)`.
pub fn decode_packed(
    block: &[u8],
    splats: usize,
    stride: usize,
) -> Result<(Vec<SplatRecord>, Vec<u8>), PackedError> {
    let (mut r, mut a) = (Vec::new(), Vec::new());
    decode_packed_into(block, splats, stride, &mut r, &mut a)?;
    Ok((r, a))
}

type Bad = (&'static str, i64, i64);

#[inline(always)]
fn unsigned(v: u32, shift: u8, max: u32, field: &'static str) -> Result<u32, Bad> {
    let limit = max >> shift;
    if v > limit {
        return Err((field, i64::from(v), i64::from(limit)));
    }
    Ok(v << shift)
}

#[inline(always)]
fn signed(v: i16, shift: u8, max: i32, field: &'static str) -> Result<u32, Bad> {
    let limit = max >> shift;
    let v = i32::from(v);
    if v.abs() > limit {
        return Err((field, i64::from(v), i64::from(limit)));
    }
    Ok((v << shift) as u32)
}

/// One record from its lanes: every value shifted back and range-checked.
#[inline(always)]
fn assemble(l: &Lanes, s: &Shifts) -> Result<SplatRecord, Bad> {
    let mut b = Bits {
        words: [0; RECORD_WORDS],
        acc: 0,
        n: 0,
        w: 0,
    };
    for a in 0..3 {
        let v = unsigned(l.centre[a], s.centre[a], POSITION_MAX[a], "centre")?;
        b.push(v, POSITION_BITS[a]);
    }
    if l.quat_index > 3 {
        return Err(("quaternion index", i64::from(l.quat_index), 3));
    }
    b.push(u32::from(l.quat_index), QUAT_IDX_BITS);
    for &q in &l.quat {
        b.push(signed(q, s.quat, QUAT_MAX, "quaternion")?, QUAT_BITS);
    }
    if l.scale >= 1 << SCALE_BITS || !scale_of(u32::from(l.scale)).is_finite() {
        return Err(("scale", i64::from(l.scale), 0));
    }
    b.push(u32::from(l.scale), SCALE_BITS);
    for &w in &l.omega {
        b.push(
            unsigned(u32::from(w), s.omega, OMEGA_MAX, "omega")?,
            OMEGA_BITS,
        );
    }
    if l.lift_range >= 1 << LIFT_RANGE_BITS {
        return Err(("lift range", i64::from(l.lift_range), 15));
    }
    b.push(u32::from(l.lift_range), LIFT_RANGE_BITS);
    for &z in &l.lift {
        b.push(signed(z, s.lift, LIFT_MAX, "lift")?, LIFT_BITS);
    }
    for &m in &l.normal {
        b.push(signed(m, s.normal, NORMAL_MAX, "normal")?, NORMAL_BITS);
    }
    if l.pad != [0, 0] {
        return Err(("padding", i64::from(l.pad[0] | l.pad[1]), 0));
    }
    debug_assert!(b.w == RECORD_WORDS && b.n == 0);
    Ok(SplatRecord { words: b.words })
}

/// `round(v / 2^k)` for an unsigned field, at most `max >> k`.
fn round_u(v: u32, k: u8, max: u32) -> u32 {
    let r = if k == 0 { v } else { (v + (1 << (k - 1))) >> k };
    r.min(max >> k)
}

/// `round(v / 2^k)` for a signed field, within `±(max >> k)`.
fn round_s(v: i32, k: u8, max: i32) -> i32 {
    let r = if k == 0 { v } else { (v + (1 << (k - 1))) >> k };
    r.clamp(-(max >> k), max >> k)
}

/// The largest `k` with `2^k · unit ≤ allowed` (0 when none), at most `max`.
fn shift_for(allowed: f64, unit: f64, max: u8) -> u8 {
    if !(unit > 0.0 && unit.is_finite()) {
        return max;
    }
    let r = allowed / unit;
    // NaN (and anything below one step) gives no shift.
    if r.is_nan() || r < 1.0 {
        return 0;
    }
    (r.log2().floor().min(f64::from(max))) as u8
}

/// The starting shifts of a node from its geometric error `g` (SPEC.md): the
/// vertex budget `b = g/16` split in four, one quarter each for the centre, the
/// frame's twist, ω and the lifts.
pub fn initial_shifts(
    records: &[SplatRecord],
    qmin: [f32; 3],
    qmax: [f32; 3],
    geometric_error: f32,
) -> Shifts {
    let b = f64::from(geometric_error) * f64::from(PACKED_VERTEX_FRACTION);
    let quarter = b / 4.0;
    let mut centre = [0u8; 3];
    for a in 0..3 {
        let unit = (f64::from(qmax[a]) - f64::from(qmin[a])) / f64::from(POSITION_MAX[a]);
        // Per-axis half step ≤ quarter/√3: the 3D error ≤ quarter.
        centre[a] = shift_for(2.0 * quarter / 3f64.sqrt(), unit, POSITION_BITS[a] as u8);
    }
    let (mut scale_max, mut lift_max) = (0f64, 0f64);
    for r in records {
        let scale = f64::from(r.scale());
        scale_max = scale_max.max(scale);
        let m = r.get(BIT_LIFT_RANGE, LIFT_RANGE_BITS) as usize;
        lift_max = lift_max.max(f64::from(LIFT_RANGE[m]) * scale);
    }
    let ring = 1.0824 * scale_max;
    // Rotation error ≈ 2 |Δq| ≤ √3 · 2^k · quantum (half a step on each of three components).
    let quantum = f64::from(QUAT_SCALE) / f64::from(QUAT_MAX);
    let quat = shift_for(quarter / (ring * 3f64.sqrt()), quantum, Shifts::MAX[3]);
    // ω: half a step of scale/8191, times 1.0824 in the plane.
    let omega = shift_for(
        2.0 * quarter / 1.0824,
        scale_max / f64::from(OMEGA_MAX),
        Shifts::MAX[4],
    );
    let lift = shift_for(
        2.0 * quarter,
        lift_max / f64::from(LIFT_MAX),
        Shifts::MAX[5],
    );
    let normal = shift_for(PACKED_NORMAL_DEGREES, NORMAL_UNIT_DEGREES, Shifts::MAX[6]);
    Shifts {
        centre,
        quat,
        omega,
        lift,
        normal,
    }
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3)
        .map(|k| (f64::from(a[k]) - f64::from(b[k])).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn cos_angle(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d: f64 = (0..3).map(|k| f64::from(a[k]) * f64::from(b[k])).sum();
    let la: f64 = (0..3).map(|k| f64::from(a[k]).powi(2)).sum::<f64>().sqrt();
    let lb: f64 = (0..3).map(|k| f64::from(b[k]).powi(2)).sum::<f64>().sqrt();
    d / (la * lb)
}

/// What one attempt at a set of shifts found.
enum Attempt {
    Fits(Vec<Lanes>),
    /// A vertex (`true`) and/or a normal (`true`) out of bounds.
    Misses(bool, bool),
}

fn attempt(
    records: &[SplatRecord],
    qmin: [f32; 3],
    qmax: [f32; 3],
    s: &Shifts,
    bound: f64,
    cos_bound: f64,
) -> Attempt {
    let mut out = Vec::with_capacity(records.len());
    let (mut vert_miss, mut normal_miss) = (false, false);
    for r in records {
        let orig = r.decode(qmin, qmax);
        let verts = orig.vertices();
        let mut l = Lanes::zeroed();
        let mut c = *r;
        for a in 0..3 {
            let v = round_u(
                r.get(BIT_POSITION[a], POSITION_BITS[a]),
                s.centre[a],
                POSITION_MAX[a],
            );
            l.centre[a] = v;
            c.set(BIT_POSITION[a], POSITION_BITS[a], v << s.centre[a]);
        }
        l.quat_index = r.get(BIT_QUAT_IDX, QUAT_IDX_BITS) as u8;
        for j in 0..3 {
            let bit = BIT_QUAT + j as u32 * QUAT_BITS;
            let v = round_s(r.get_signed(bit, QUAT_BITS), s.quat, QUAT_MAX);
            l.quat[j] = v as i16;
            c.set(bit, QUAT_BITS, (v << s.quat) as u32);
        }
        l.scale = r.get(BIT_SCALE, SCALE_BITS) as u16;
        for j in 0..4 {
            let bit = BIT_OMEGA + j as u32 * OMEGA_BITS;
            let v = round_u(r.get(bit, OMEGA_BITS), s.omega, OMEGA_MAX);
            l.omega[j] = v as u16;
            c.set(bit, OMEGA_BITS, v << s.omega);
        }
        // Lifts: the unpacked ring vertices' heights above the coarse centre
        // along the coarse normal (so the coarse frame's tilt costs nothing).
        let g = c.decode_geometry(qmin, qmax);
        let n = g.frame[2];
        let lifts: [f64; 8] = std::array::from_fn(|i| {
            (0..3)
                .map(|a| (f64::from(verts[i + 1][a]) - f64::from(g.centre[a])) * f64::from(n[a]))
                .sum::<f64>()
        });
        let zmax = lifts.iter().fold(0f64, |a, &b| a.max(b.abs()));
        let scale = f64::from(r.scale());
        let mut m = 0usize;
        while m + 1 < LIFT_RANGE.len() && f64::from(LIFT_RANGE[m + 1]) * scale >= zmax {
            m += 1;
        }
        l.lift_range = m as u8;
        c.set(BIT_LIFT_RANGE, LIFT_RANGE_BITS, m as u32);
        let range = f64::from(LIFT_RANGE[m]) * scale;
        let step = f64::from(1u32 << s.lift);
        let lim = LIFT_MAX >> s.lift;
        for (j, &z) in lifts.iter().enumerate() {
            let v = if range > 0.0 {
                (z / range * f64::from(LIFT_MAX) / step)
                    .round()
                    .clamp(-f64::from(lim), f64::from(lim)) as i32
            } else {
                0
            };
            l.lift[j] = v as i16;
            c.set(
                BIT_LIFT + j as u32 * LIFT_BITS,
                LIFT_BITS,
                (v << s.lift) as u32,
            );
        }
        // Normals in the coarse frame, on the coarse grid: of the floor/ceil
        // pairs, the one that decodes closest.
        let f = g.frame;
        let nstep = f64::from(1u32 << s.normal);
        let nlim = NORMAL_MAX >> s.normal;
        for (j, m) in orig.normals.iter().enumerate() {
            let local: [f32; 3] =
                std::array::from_fn(|k| m[0] * f[k][0] + m[1] * f[k][1] + m[2] * f[k][2]);
            let p = hemi_project(local);
            let cand = |x: f64| {
                let t =
                    (x * f64::from(NORMAL_MAX) / nstep).clamp(-f64::from(nlim), f64::from(nlim));
                [t.floor() as i32, t.ceil() as i32]
            };
            let (cu, cv) = (cand(p[0]), cand(p[1]));
            let mut best = [cu[0], cv[0]];
            let mut best_dot = f64::NEG_INFINITY;
            for u in cu {
                for v in cv {
                    let d = decode_hemi([u << s.normal, v << s.normal]);
                    let dp = cos_angle(d, local);
                    if dp > best_dot {
                        best_dot = dp;
                        best = [u, v];
                    }
                }
            }
            let bit = BIT_NORMAL + 2 * j as u32 * NORMAL_BITS;
            l.normal[2 * j] = best[0] as i16;
            l.normal[2 * j + 1] = best[1] as i16;
            c.set(bit, NORMAL_BITS, (best[0] << s.normal) as u32);
            c.set(bit + NORMAL_BITS, NORMAL_BITS, (best[1] << s.normal) as u32);
        }
        // Check the bound on what a decoder will produce.
        let d = c.decode(qmin, qmax);
        let dv = d.vertices();
        // A NaN distance or angle is a miss.
        let fits = |d: f64| d <= bound;
        if (0..VERTS_PER_SPLAT).any(|k| !fits(dist(dv[k], verts[k]))) {
            vert_miss = true;
        }
        let turns = |c: f64| c >= cos_bound;
        if (0..VERTS_PER_SPLAT).any(|k| !turns(cos_angle(d.normals[k], orig.normals[k]))) {
            normal_miss = true;
        }
        out.push(l);
    }
    if vert_miss || normal_miss {
        Attempt::Misses(vert_miss, normal_miss)
    } else {
        Attempt::Fits(out)
    }
}

/// Pack a node: its records, attribute records (`stride` bytes a splat, a
/// multiple of 4), quantization box and geometric error. `None` when the bound
/// cannot be met even with no bits dropped (the node stays raw). Deterministic:
/// the same input gives the same bytes on every machine.
pub fn pack_records(
    records: &[SplatRecord],
    attributes: &[u8],
    stride: usize,
    qmin: [f32; 3],
    qmax: [f32; 3],
    geometric_error: f32,
) -> Option<PackedNode> {
    if records.is_empty() || !stride.is_multiple_of(4) || attributes.len() != stride * records.len()
    {
        return None;
    }
    let bound = f64::from(geometric_error) * f64::from(PACKED_VERTEX_FRACTION);
    let cos_bound = PACKED_NORMAL_DEGREES.to_radians().cos();
    let mut shifts = initial_shifts(records, qmin, qmax, geometric_error);
    let mut lanes = loop {
        match attempt(records, qmin, qmax, &shifts, bound, cos_bound) {
            Attempt::Fits(l) => break l,
            Attempt::Misses(v, n) => shifts = shifts.finer(v, n)?,
        }
    };
    // The starting shifts assume every error at its worst at once; the check is
    // exact, so coarsen one field group at a time while the node still fits
    // (the costliest fields first).
    for group in COARSEN_ORDER {
        for _ in 0..COARSEN_STEPS {
            let Some(next) = shifts.coarser(group) else {
                break;
            };
            match attempt(records, qmin, qmax, &next, bound, cos_bound) {
                Attempt::Fits(l) => (shifts, lanes) = (next, l),
                Attempt::Misses(..) => break,
            }
        }
    }
    let encode = |bytes: &[u8], count: usize| -> Vec<u8> {
        let stride = bytes.len() / count;
        match stride {
            PACKED_LANE_BYTES => {
                let v: &[Lanes] = bytemuck::cast_slice(bytes);
                meshopt::encode_vertex_buffer_level(v, 2, Some(PACKED_CODEC_VERSION))
            }
            _ => {
                let v: &[[u8; 4]] = bytemuck::cast_slice(bytes);
                meshopt::encode_vertex_buffer_level(v, 2, Some(PACKED_CODEC_VERSION))
            }
        }
        .expect("meshopt encodes any buffer into its bound")
    };
    let mut streams = vec![encode(bytemuck::cast_slice(&lanes), lanes.len())];
    let mut col = vec![0u8; 4 * records.len()];
    for c in 0..stride / 4 {
        for j in 0..records.len() {
            col[4 * j..4 * j + 4]
                .copy_from_slice(&attributes[j * stride + 4 * c..j * stride + 4 * c + 4]);
        }
        streams.push(encode(&col, records.len()));
    }
    let mut block = Vec::new();
    block.extend_from_slice(&PACKED_MAGIC);
    block.extend_from_slice(&(records.len() as u32).to_le_bytes());
    block.extend_from_slice(&shifts.bytes());
    block.push(0);
    block.extend_from_slice(&(streams.len() as u32).to_le_bytes());
    for s in &streams {
        block.extend_from_slice(&(s.len() as u32).to_le_bytes());
    }
    for s in &streams {
        block.extend_from_slice(s);
    }
    // The bounds of what a reader decodes.
    let (decoded, _) =
        decode_packed(&block, records.len(), stride).expect("a block this encoder wrote decodes");
    let mut bmin = [f32::INFINITY; 3];
    let mut bmax = [f32::NEG_INFINITY; 3];
    for r in &decoded {
        for v in r.decode_geometry(qmin, qmax).vertices() {
            for a in 0..3 {
                bmin[a] = bmin[a].min(v[a]);
                bmax[a] = bmax[a].max(v[a]);
            }
        }
    }
    Some(PackedNode {
        block,
        shifts,
        bounds_min: bmin,
        bounds_max: bmax,
    })
}
