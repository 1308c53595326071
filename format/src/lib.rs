//! The `.osplat` file format, version 2: curved octagonal splats in a
//! level-of-detail hierarchy, GPU-ready.
//!
//! See `format/SPEC.md` for the byte-level specification. This crate has no
//! GPU and no threads: it parses `&[u8]` (see [`mmap`] for the one place that
//! maps files) and writes files atomically, deterministically and in memory
//! bounded by the node count.
//!
//! # Reading: validate, then view
//! - [`Layout::validate`] checks the structure of a file's bytes once (header,
//!   section table, attribute table, node table and tree, metadata; time
//!   proportional to the node count) and returns an owned [`Layout`]: the
//!   [`Header`], the sections, the attributes, the node table's and every node
//!   block's byte range, the metadata text.
//! - [`SplatFile`] is a view over the bytes and a layout: [`SplatFile::view`]
//!   makes one in O(1), [`SplatFile::parse`] validates and views in one call.
//!   Node data is checked per node ([`SplatFile::check_node`] at memory speed,
//!   [`SplatFile::verify_node`] in full).
//! - [`MappedSplatFile`] owns a mapping ([`mmap::MappedFile`]) and the layout
//!   validated from it, so an opened file is validated once by construction;
//!   it is `Send + Sync`, to share in an `Arc` between threads.
//!
//! # Contract used by `octasplat-bake` and `octasplat-player`
//! - A splat ([`Splat`]) is a centre, a tangent frame, four octagon extents ω,
//!   eight ring lifts and nine vertex normals; its 9 vertices
//!   ([`Splat::vertices`]) and 8 triangles ([`SPLAT_INDICES`]) follow from
//!   them. It is stored as one 56-byte [`SplatRecord`], which the player
//!   uploads unchanged as a per-instance vertex buffer and decodes in the
//!   vertex shader.
//! - Splats live in nodes ([`NodeRecord`]) of a tree with **replacement**
//!   refinement: a node's splats cover the same surface as all its children's
//!   together, at a coarser spacing (its `geometric_error`). The root is node 0
//!   and the file stores nodes root first, so a prefix of the file is the
//!   whole model, coarse.
//! - Optional per-splat attributes ([`AttributeRecord`]: colour, lidar
//!   intensity, classification, return number, …) are declared in a table of
//!   name, type and count and stored per node after its splat records.

pub mod atomic;
mod codec;
mod error;
mod layout;
mod mapped;
pub mod mmap;
pub mod morton;
pub mod packed;
mod reader;
pub mod size;
pub mod spec;
mod world;
mod writer;

pub use codec::{
    BIT_LIFT, BIT_LIFT_RANGE, BIT_NORMAL, BIT_OMEGA, BIT_POSITION, BIT_QUAT, BIT_QUAT_IDX,
    BIT_SCALE, FIELDS, Field, LIFT_BITS, LIFT_MAX, LIFT_RANGE, LIFT_RANGE_BITS, NORMAL_BITS,
    NORMAL_MAX, OMEGA_BITS, OMEGA_MAX, POSITION_BITS, POSITION_MAX, QUAT_BITS, QUAT_IDX_BITS,
    QUAT_MAX, QUAT_SCALE, RECORD_BYTES, RECORD_WORDS, S, SCALE_BITS, SCALE_SHIFT, SPLAT_INDICES,
    Splat, SplatRecord, VERTS_PER_SPLAT, dequantize_axis, quantize_axis, ring, scale_of,
};
pub use error::FormatError;
pub use layout::{Attribute, Header, Layout, SectionIndex, SectionInfo};
pub use mapped::MappedSplatFile;
pub use packed::PackedError;
pub use reader::{AlignedBytes, DecodedNode, LevelSummary, SplatFile};
pub use world::{FileError, WorldColumns, error_chain, open_file};
pub use writer::{
    AttributeDesc, EncodedNode, NodeId, SplatWriter, WriteSummary, WriterOptions, encode_node,
    pack_encoded,
};

use bytemuck::{Pod, Zeroable};

/// One entry of the node table (96 bytes), exactly as stored in the file.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct NodeRecord {
    /// Minimum over all decoded vertices of the node's splats (local frame).
    pub bounds_min: [f32; 3],
    /// The spacing the node's splats are sized for (local units, > 0).
    pub geometric_error: f32,
    /// Maximum over all decoded vertices.
    pub bounds_max: [f32; 3],
    /// Splats in the node (≥ 1).
    pub splat_count: u32,
    /// Minimum corner of the box the centres are quantized in.
    pub quant_min: [f32; 3],
    /// Level: 0 is the finest; a child's level is below its parent's.
    pub level: u8,
    /// Flags: zero in v2; in v3 bit 1 ([`spec::NODE_FLAG_PACKED`]) marks a packed
    /// node (bit 0 is set aside for a paged hierarchy).
    pub flags: u8,
    /// Number of children (0 for a leaf).
    pub child_count: u16,
    /// Maximum corner of the centre quantization box.
    pub quant_max: [f32; 3],
    /// Index of the first child; children are contiguous. 0 when there are none.
    pub first_child: u32,
    /// Index of the node's first splat in file order.
    pub first_splat: u64,
    /// Absolute byte offset of the node's splat records.
    pub data_offset: u64,
    /// xxh3-64 of the node's splat records followed by its attribute records.
    pub checksum: u64,
    /// v2: reserved, zero. v3: a packed node's block length in bytes (zero for
    /// a raw node).
    pub reserved: u64,
}
const _: () = assert!(std::mem::size_of::<NodeRecord>() == spec::NODE_BYTES);

impl NodeRecord {
    /// The child indices.
    pub fn children(&self) -> std::ops::Range<usize> {
        let f = self.first_child as usize;
        f..f + self.child_count as usize
    }
    /// Whether the node is packed ([`spec::NODE_FLAG_PACKED`]; only in v3 files).
    pub fn is_packed(&self) -> bool {
        self.flags & spec::NODE_FLAG_PACKED != 0
    }
}

/// One entry of the attribute table (32 bytes), exactly as stored.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct AttributeRecord {
    /// ASCII name (`[a-z0-9_]`, NUL-padded).
    pub name: [u8; 16],
    /// Component type ([`AttrType`] code).
    pub ty: u8,
    /// Components per splat (1..=64).
    pub count: u8,
    /// Byte offset within the splat's attribute record (a multiple of the type's size).
    pub offset: u16,
    /// Reserved, zero.
    pub reserved: [u8; 12],
}
const _: () = assert!(std::mem::size_of::<AttributeRecord>() == spec::ATTRIBUTE_BYTES);

/// Component type of an attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AttrType {
    /// Unsigned 8-bit.
    U8,
    /// Unsigned 16-bit.
    U16,
    /// Unsigned 32-bit.
    U32,
    /// Signed 8-bit.
    I8,
    /// Signed 16-bit.
    I16,
    /// Signed 32-bit.
    I32,
    /// IEEE-754 binary32.
    F32,
}

impl AttrType {
    /// The code stored in [`AttributeRecord::ty`].
    pub fn code(self) -> u8 {
        match self {
            Self::U8 => 1,
            Self::U16 => 2,
            Self::U32 => 3,
            Self::I8 => 4,
            Self::I16 => 5,
            Self::I32 => 6,
            Self::F32 => 7,
        }
    }
    /// The type of a stored code.
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            1 => Self::U8,
            2 => Self::U16,
            3 => Self::U32,
            4 => Self::I8,
            5 => Self::I16,
            6 => Self::I32,
            7 => Self::F32,
            _ => return None,
        })
    }
    /// Bytes per component.
    pub fn size(self) -> usize {
        match self {
            Self::U8 | Self::I8 => 1,
            Self::U16 | Self::I16 => 2,
            Self::U32 | Self::I32 | Self::F32 => 4,
        }
    }
    /// Name for messages and `info`.
    pub fn name(self) -> &'static str {
        match self {
            Self::U8 => "u8",
            Self::U16 => "u16",
            Self::U32 => "u32",
            Self::I8 => "i8",
            Self::I16 => "i16",
            Self::I32 => "i32",
            Self::F32 => "f32",
        }
    }
}

/// Well-known attribute names (SPEC.md, *Attributes*).
pub mod attr {
    /// sRGB colour with straight alpha, `u8 × 4`.
    pub const RGBA8: &str = "rgba8";
    /// Lidar return intensity, `u16 × 1`.
    pub const INTENSITY: &str = "intensity";
    /// ASPRS classification code, `u8 × 1`.
    pub const CLASSIFICATION: &str = "classification";
    /// Lidar return number (1-based), `u8 × 1`.
    pub const RETURN_NUMBER: &str = "return_number";
}

/// The model's up axis in the local (and world) frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum UpAxis {
    /// Not known.
    #[default]
    Unknown,
    /// +X.
    PosX,
    /// +Y.
    PosY,
    /// +Z (lidar, E57).
    PosZ,
    /// −X.
    NegX,
    /// −Y.
    NegY,
    /// −Z.
    NegZ,
}

impl UpAxis {
    /// The code stored in the header.
    pub fn code(self) -> u8 {
        self as u8
    }
    /// The axis of a stored code.
    pub fn from_code(c: u8) -> Option<Self> {
        Some(match c {
            0 => Self::Unknown,
            1 => Self::PosX,
            2 => Self::PosY,
            3 => Self::PosZ,
            4 => Self::NegX,
            5 => Self::NegY,
            6 => Self::NegZ,
            _ => return None,
        })
    }
    /// The unit vector, or `None` when unknown.
    pub fn vector(self) -> Option<[f32; 3]> {
        Some(match self {
            Self::Unknown => return None,
            Self::PosX => [1.0, 0.0, 0.0],
            Self::PosY => [0.0, 1.0, 0.0],
            Self::PosZ => [0.0, 0.0, 1.0],
            Self::NegX => [-1.0, 0.0, 0.0],
            Self::NegY => [0.0, -1.0, 0.0],
            Self::NegZ => [0.0, 0.0, -1.0],
        })
    }
    /// `+z`, `-y`, …, or `unknown`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Unknown => "unknown",
            Self::PosX => "+x",
            Self::PosY => "+y",
            Self::PosZ => "+z",
            Self::NegX => "-x",
            Self::NegY => "-y",
            Self::NegZ => "-z",
        }
    }
}

#[cfg(target_endian = "big")]
compile_error!(
    "octasplat-format casts little-endian file bytes in place; big-endian hosts are not supported"
);
