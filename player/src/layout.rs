//! GPU vertex layouts, side by side with the bytes they describe.
//!
//! Three definitions must agree and sit next to each other:
//! - the Rust records [`octasplat_format::Vertex`] (12 bytes) and
//!   [`octasplat_format::ChunkRecord`] (64 bytes), which are the file's bytes;
//! - the layouts below, which tell wgpu how to read those bytes;
//! - the WGSL input structs `SplatVertex` and `ChunkInstance` in
//!   `shaders/render.wgsl` (locations 0..=4).
//!
//! `tests/layout.rs` checks sizes, offsets and strides.

use octasplat_format::{ChunkRecord, Vertex};
use std::mem::{offset_of, size_of};

/// Shader location of the quantized position (`Vertex::pos`, `vec2<u32>`).
pub const LOC_POS: u32 = 0;
/// Shader location of the octahedral normal (`Vertex::normal`, snorm16 × 2).
pub const LOC_OCT: u32 = 1;
/// Shader location of the chunk's `bounds_min` (per instance).
pub const LOC_BOUNDS_MIN: u32 = 2;
/// Shader location of the chunk's `bounds_max` (per instance).
pub const LOC_BOUNDS_MAX: u32 = 3;
/// Shader location of the per-vertex colour (`vs_splat_vcolor` only).
pub const LOC_COLOR: u32 = 4;

const VERTEX_ATTRS: [wgpu::VertexAttribute; 2] = [
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Uint32x2,
        offset: offset_of!(Vertex, pos) as u64,
        shader_location: LOC_POS,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Snorm16x2,
        offset: offset_of!(Vertex, normal) as u64,
        shader_location: LOC_OCT,
    },
];

/// Slot 0: the file's vertex records, copied byte for byte.
pub const VERTEX_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: size_of::<Vertex>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &VERTEX_ATTRS,
};

const CHUNK_ATTRS: [wgpu::VertexAttribute; 2] = [
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x3,
        offset: offset_of!(ChunkRecord, bounds_min) as u64,
        shader_location: LOC_BOUNDS_MIN,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x3,
        offset: offset_of!(ChunkRecord, bounds_max) as u64,
        shader_location: LOC_BOUNDS_MAX,
    },
];

/// Slot 1: the file's chunk table, one record per instance (chunk `i` is instance `i`).
pub const CHUNK_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: size_of::<ChunkRecord>() as u64,
    step_mode: wgpu::VertexStepMode::Instance,
    attributes: &CHUNK_ATTRS,
};

const COLOR_ATTRS: [wgpu::VertexAttribute; 1] = [wgpu::VertexAttribute {
    format: wgpu::VertexFormat::Unorm8x4,
    offset: 0,
    shader_location: LOC_COLOR,
}];

/// Slot 2 (files with per-vertex colour): one RGBA8 (sRGB-encoded) per vertex.
pub const COLOR_LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: 4,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &COLOR_ATTRS,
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
