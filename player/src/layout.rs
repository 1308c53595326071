//! GPU vertex layouts, side by side with the bytes they describe.
//!
//! Three definitions must agree and sit next to each other:
//! - the format's 56-byte [`octasplat_format::SplatRecord`] (the file's bytes,
//!   bit fields in [`octasplat_format::FIELDS`]) and its attribute records;
//! - the layouts below, which tell wgpu how to read those bytes;
//! - the WGSL input struct `SplatRecord` and the attribute inputs of
//!   `vs_splat_attrs` in `shaders/render.wgsl` (locations 0..=6).
//!
//! `tests/shaders.rs` checks sizes, offsets and strides against the WGSL;
//! `tests/gpu_contract.rs` checks, on the CPU, that each member of the WGSL
//! `SplatRecord` sits where [`SPLAT_LAYOUT`] reads it and that the `ATTR_*`
//! bits equal the WGSL constants of the same names.

use octasplat_format::RECORD_BYTES;

/// Shader location of record words 0..4 (`Uint32x4` at byte 0).
pub const LOC_WORDS0: u32 = 0;
/// Shader location of record words 4..8 (`Uint32x4` at byte 16).
pub const LOC_WORDS1: u32 = 1;
/// Shader location of record words 8..12 (`Uint32x4` at byte 32).
pub const LOC_WORDS2: u32 = 2;
/// Shader location of record words 12..14 (`Uint32x2` at byte 48).
pub const LOC_WORDS3: u32 = 3;
/// Shader location of the per-splat `rgba8` colour (`Unorm8x4`, `vs_splat_attrs`).
pub const LOC_COLOR: u32 = 4;

const SPLAT_ATTRS: [wgpu::VertexAttribute; 4] = [
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Uint32x4,
        offset: 0,
        shader_location: LOC_WORDS0,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Uint32x4,
        offset: 16,
        shader_location: LOC_WORDS1,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Uint32x4,
        offset: 32,
        shader_location: LOC_WORDS2,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Uint32x2,
        offset: 48,
        shader_location: LOC_WORDS3,
    },
];

/// Slot 0: a node's splat records, copied byte for byte from the file, one
/// record per instance.
pub const SPLAT_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: RECORD_BYTES as u64,
    step_mode: wgpu::VertexStepMode::Instance,
    attributes: &SPLAT_ATTRS,
};

const MESH_POS_ATTRS: [wgpu::VertexAttribute; 1] = [wgpu::VertexAttribute {
    format: wgpu::VertexFormat::Float32x3,
    offset: 0,
    shader_location: 0,
}];
const MESH_NORMAL_ATTRS: [wgpu::VertexAttribute; 1] = [wgpu::VertexAttribute {
    format: wgpu::VertexFormat::Float32x3,
    offset: 0,
    shader_location: 1,
}];

/// Mesh slot 0: `[f32; 3]` positions (`vs_mesh`).
pub const MESH_POSITION_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: 12,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &MESH_POS_ATTRS,
};

/// Mesh slot 1: `[f32; 3]` normals (`vs_mesh`).
pub const MESH_NORMAL_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: 12,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &MESH_NORMAL_ATTRS,
};

/// Shader location of the per-splat `intensity` (`Uint16`, `vs_splat_attrs`).
pub const LOC_INTENSITY: u32 = 5;
/// Shader location of the per-splat `classification` (`Uint8`, `vs_splat_attrs`).
pub const LOC_CLASSIFICATION: u32 = 6;

/// Bit of [`AttrLayout::mask`] (and of the shader's `attr_mask`, WGSL
/// `ATTR_RGBA`): `rgba8` present.
pub const ATTR_RGBA: u32 = 1;
/// Bit: `intensity` present (WGSL `ATTR_INTENSITY`).
pub const ATTR_INTENSITY: u32 = 2;
/// Bit: `classification` present (WGSL `ATTR_CLASSIFICATION`).
pub const ATTR_CLASSIFICATION: u32 = 4;

/// The attribute buffer of `vs_splat_attrs` (slot 1): `rgba8` as
/// `Unorm8x4`, `intensity` as `Uint16`, `classification` as `Uint8`, each at
/// its offset in a record of `stride` bytes. Either the file's own attribute
/// records uploaded unchanged (when wgpu accepts their stride and offsets),
/// or [`AttrLayout::REPACKED`]. Attributes the file lacks read offset 0 and
/// are flagged absent in `mask`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AttrLayout {
    /// Bytes per splat in the attribute buffer.
    pub stride: u64,
    /// Offset of the `rgba8` colour.
    pub rgba: u64,
    /// Offset of the `u16` intensity.
    pub intensity: u64,
    /// Offset of the `u8` classification.
    pub classification: u64,
    /// Which attributes are present ([`ATTR_RGBA`] | ...).
    pub mask: u32,
}

impl AttrLayout {
    /// The repacked layout: 8 bytes per splat, colour at 0, intensity at 4,
    /// classification at 6.
    pub const REPACKED: AttrLayout = AttrLayout {
        stride: 8,
        rgba: 0,
        intensity: 4,
        classification: 6,
        mask: 0,
    };

    /// The three attributes of slot 1.
    pub fn attributes(&self) -> [wgpu::VertexAttribute; 3] {
        [
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Unorm8x4,
                offset: self.rgba,
                shader_location: LOC_COLOR,
            },
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Uint16,
                offset: self.intensity,
                shader_location: LOC_INTENSITY,
            },
            wgpu::VertexAttribute {
                format: wgpu::VertexFormat::Uint8,
                offset: self.classification,
                shader_location: LOC_CLASSIFICATION,
            },
        ]
    }

    /// Slot 1 over `attributes` (from [`AttrLayout::attributes`]).
    pub fn buffer_layout<'a>(
        &self,
        attributes: &'a [wgpu::VertexAttribute],
    ) -> wgpu::VertexBufferLayout<'a> {
        wgpu::VertexBufferLayout {
            array_stride: self.stride,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes,
        }
    }

    /// Whether wgpu accepts this layout over the file's own records: stride
    /// a multiple of 4, each attribute aligned to its size (at most 4) and
    /// inside the stride.
    pub fn is_direct(&self) -> bool {
        self.stride > 0
            && self.stride.is_multiple_of(4)
            && self.rgba.is_multiple_of(4)
            && self.rgba + 4 <= self.stride
            && self.intensity.is_multiple_of(2)
            && self.intensity + 2 <= self.stride
            && self.classification < self.stride
    }
}
