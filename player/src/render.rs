//! Pipelines, uniforms and the draw loop shared by window and headless modes.
//!
//! # GPU data
//!
//! The Rust side of the shader contract with `shaders/render.wgsl` (after
//! rerun's `re_renderer` `gpu_data` modules):
//!
//! - [`Globals`] mirrors WGSL `struct Globals` (group 0, binding 0), 208
//!   bytes: two `mat4x4<f32>`, two `vec4<f32>`, four `u32` filling one
//!   16-byte row, two `vec4<f32>`. Every member sits at its WGSL uniform
//!   offset without implicit padding; unused `w` components are the only
//!   slack.
//! - [`NodeUniforms`] mirrors WGSL `struct Node` (group 1, binding 0, one
//!   slot per node at a dynamic offset), 32 bytes: two `vec4<f32>`.
//! - [`SHADING_LIT`].. and [`COLOR_MODE_RGB`].. are the codes of
//!   `Globals::mode` and `Globals::color_mode`, the WGSL constants of the
//!   same names; the `attr_mask` bits are [`layout::ATTR_RGBA`]..; the
//!   record's bit layout is `octasplat_format`'s `BIT_*` constants.
//!
//! `player/tests/gpu_contract.rs` compares all of them with the WGSL on the
//! CPU (naga): offsets, sizes, alignments and every constant by name.

use crate::layout::{self, AttrLayout};
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};
use std::collections::HashMap;

/// The WGSL source of every pipeline (`shaders/render.wgsl`).
pub const SHADER_SOURCE: &str = include_str!("../../shaders/render.wgsl");
/// Depth buffer format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Colour format of headless images (non-sRGB: the shader encodes sRGB itself,
/// so the background is written exactly).
pub const HEADLESS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// A single-sample [`HEADLESS_FORMAT`] texture to render into (or resolve to) and copy
/// back to the CPU: the headless output and the window's screenshot target.
pub fn readback_texture(
    device: &wgpu::Device,
    width: u32,
    height: u32,
    label: &str,
) -> wgpu::Texture {
    attachment(
        device,
        label,
        (width, height),
        HEADLESS_FORMAT,
        1,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
    )
}

/// A 2D render attachment of `size` (width, height), `format` × `samples`, one mip level.
fn attachment(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    samples: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}
/// Bytes of one node's slot in the per-node uniform buffer before alignment
/// (`Node` in `shaders/render.wgsl`).
pub const NODE_UNIFORM_BYTES: u64 = std::mem::size_of::<NodeUniforms>() as u64;
/// Linear RGB of the neutral (clay) material.
pub const NEUTRAL_MATERIAL: [f32; 3] = [0.62, 0.60, 0.56];

/// What the fragment stage writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Shading {
    /// Headlight Blinn-Phong, colour when the file has it.
    #[default]
    Lit,
    /// Facing-corrected world (local-frame) unit normal `n` as `RGB = (n + 1) / 2`.
    WorldNormals,
    /// Same, in view space (x right, y up, z towards the eye).
    ViewNormals,
}

/// Per-frame drawing options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Style {
    /// Background colour, written exactly.
    pub background: [u8; 3],
    /// Draw every splat halved about its centre (shows shapes and alignment).
    pub half_splats: bool,
    /// Multisample (4×) when the adapter supports it.
    pub msaa: bool,
    /// Lit or a normal pass.
    pub shading: Shading,
}

impl Default for Style {
    fn default() -> Self {
        Self {
            background: [255, 255, 255],
            half_splats: false,
            msaa: true,
            shading: Shading::Lit,
        }
    }
}

/// `Globals::mode` of [`Shading::Lit`] (WGSL `SHADING_LIT`).
pub const SHADING_LIT: u32 = 0;
/// `Globals::mode` of [`Shading::WorldNormals`] (WGSL `SHADING_WORLD_NORMALS`).
pub const SHADING_WORLD_NORMALS: u32 = 1;
/// `Globals::mode` of [`Shading::ViewNormals`] (WGSL `SHADING_VIEW_NORMALS`).
pub const SHADING_VIEW_NORMALS: u32 = 2;

/// [`ColorMode::code`] of [`ColorMode::Rgb`] (WGSL `COLOR_MODE_RGB`).
pub const COLOR_MODE_RGB: u32 = 0;
/// [`ColorMode::code`] of [`ColorMode::Intensity`] (WGSL `COLOR_MODE_INTENSITY`).
pub const COLOR_MODE_INTENSITY: u32 = 1;
/// [`ColorMode::code`] of [`ColorMode::Classification`] (WGSL `COLOR_MODE_CLASSIFICATION`).
pub const COLOR_MODE_CLASSIFICATION: u32 = 2;
/// [`ColorMode::code`] of [`ColorMode::Elevation`] (WGSL `COLOR_MODE_ELEVATION`).
pub const COLOR_MODE_ELEVATION: u32 = 3;
/// [`ColorMode::code`] of [`ColorMode::Normal`] (WGSL `COLOR_MODE_NORMAL`).
pub const COLOR_MODE_NORMAL: u32 = 4;
/// [`ColorMode::code`] of [`ColorMode::None`] (WGSL `COLOR_MODE_NONE`).
pub const COLOR_MODE_NONE: u32 = 5;

/// The uniform block `Globals` of `shaders/render.wgsl` (group 0, binding 0),
/// member for member at the same offsets: 208 bytes, no implicit padding
/// (the module docs list the rows).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Globals {
    /// Clip-from-local matrix.
    pub view_proj: [[f32; 4]; 4],
    /// View-from-local matrix.
    pub view: [[f32; 4]; 4],
    /// Eye position (xyz).
    pub eye: [f32; 4],
    /// Neutral material, linear RGB.
    pub base_color: [f32; 4],
    /// [`SHADING_LIT`], [`SHADING_WORLD_NORMALS`] or [`SHADING_VIEW_NORMALS`].
    pub mode: u32,
    /// 1 to halve splats.
    pub half_splats: u32,
    /// Colour mode ([`ColorMode::code`]).
    pub color_mode: u32,
    /// Attributes present in slot 1 (`layout::ATTR_*` bits).
    pub attr_mask: u32,
    /// Unit up axis of the elevation ramp (xyz; w unused).
    pub up: [f32; 4],
    /// Elevation ramp range along `up` (x min, y max, local frame); z: intensity scale.
    pub ramp: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<Globals>() == 208);

/// How splats are coloured (`--color`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ColorMode {
    /// The file's `rgba8` colours (the neutral material without them).
    #[default]
    Rgb,
    /// `intensity` through the viridis ramp (0..65535).
    Intensity,
    /// `classification` in the ASPRS standard class colours.
    Classification,
    /// Height along the up axis through the viridis ramp, over the bounds.
    Elevation,
    /// The splat normal as colour, `(n + 1) / 2`, lit.
    Normal,
    /// The neutral (lit grey) material.
    None,
}

impl ColorMode {
    /// Every mode, in the order the C key cycles through them.
    pub const ALL: [ColorMode; 6] = [
        ColorMode::Rgb,
        ColorMode::Intensity,
        ColorMode::Classification,
        ColorMode::Elevation,
        ColorMode::Normal,
        ColorMode::None,
    ];

    /// The shader's code (`COLOR_MODE_*`).
    pub fn code(self) -> u32 {
        match self {
            ColorMode::Rgb => COLOR_MODE_RGB,
            ColorMode::Intensity => COLOR_MODE_INTENSITY,
            ColorMode::Classification => COLOR_MODE_CLASSIFICATION,
            ColorMode::Elevation => COLOR_MODE_ELEVATION,
            ColorMode::Normal => COLOR_MODE_NORMAL,
            ColorMode::None => COLOR_MODE_NONE,
        }
    }

    /// The `--color` name.
    pub fn name(self) -> &'static str {
        match self {
            ColorMode::Rgb => "rgb",
            ColorMode::Intensity => "intensity",
            ColorMode::Classification => "classification",
            ColorMode::Elevation => "elevation",
            ColorMode::Normal => "normal",
            ColorMode::None => "none",
        }
    }

    /// The mode named `s` (`rgb`, `intensity`, ...).
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == s)
    }

    /// The next mode (wrapping), for the C key.
    pub fn next(self) -> Self {
        let i = Self::ALL.iter().position(|&m| m == self).unwrap_or(0);
        Self::ALL[(i + 1) % Self::ALL.len()]
    }
}

/// The per-node uniform block `Node` of `shaders/render.wgsl` (group 1,
/// binding 0, one slot per node selected with a dynamic offset), member for
/// member: 32 bytes, no implicit padding.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct NodeUniforms {
    /// Minimum corner of the node's centre quantization box (xyz; w unused).
    pub quant_min: [f32; 4],
    /// Maximum corner (xyz; w unused).
    pub quant_max: [f32; 4],
}
const _: () = assert!(std::mem::size_of::<NodeUniforms>() == 32);

impl NodeUniforms {
    /// The uniforms of a node.
    pub fn of(n: &octasplat_format::NodeRecord) -> Self {
        let [a, b, c] = n.quant_min;
        let [d, e, f] = n.quant_max;
        Self {
            quant_min: [a, b, c, 0.0],
            quant_max: [d, e, f, 0.0],
        }
    }
}

impl Globals {
    /// Uniforms for a camera over a scene within `bounds`.
    pub fn new(camera: &crate::Camera, aspect: f32, bounds: (Vec3, Vec3), style: &Style) -> Self {
        let vp: Mat4 = camera.view_proj(aspect, bounds.0, bounds.1);
        let m = NEUTRAL_MATERIAL;
        Self {
            view_proj: vp.to_cols_array_2d(),
            view: camera.view().to_cols_array_2d(),
            eye: camera.eye.extend(1.0).to_array(),
            base_color: [m[0], m[1], m[2], 1.0],
            mode: match style.shading {
                Shading::Lit => SHADING_LIT,
                Shading::WorldNormals => SHADING_WORLD_NORMALS,
                Shading::ViewNormals => SHADING_VIEW_NORMALS,
            },
            half_splats: style.half_splats as u32,
            color_mode: 0,
            // Splats set the colour mode with `with_color`; meshes (vs_mesh)
            // and vs_splat use the neutral material whatever it says.
            attr_mask: layout::ATTR_RGBA,
            up: [0.0, 1.0, 0.0, 0.0],
            ramp: [0.0, 1.0, 1.0 / 65535.0, 0.0],
        }
    }

    /// Colour by `mode` with the attributes of `mask` present, elevation
    /// along `up` over the box `bounds`.
    pub fn with_color(
        mut self,
        mode: ColorMode,
        mask: u32,
        up: Vec3,
        bounds: (Vec3, Vec3),
    ) -> Self {
        let up = up.try_normalize().unwrap_or(Vec3::Y);
        // The box's extent along `up`.
        let corners = (0..8).map(|k| {
            Vec3::new(
                if k & 1 == 0 { bounds.0.x } else { bounds.1.x },
                if k & 2 == 0 { bounds.0.y } else { bounds.1.y },
                if k & 4 == 0 { bounds.0.z } else { bounds.1.z },
            )
            .dot(up)
        });
        let (lo, hi) = corners.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), e| {
            (a.min(e), b.max(e))
        });
        self.color_mode = mode.code();
        self.attr_mask = mask;
        self.up = up.extend(0.0).to_array();
        self.ramp = [lo, hi.max(lo + 1e-6), 1.0 / 65535.0, 0.0];
        self
    }

    /// Map intensities `0..=max` onto the ramp (clamped above).
    pub fn with_intensity_max(mut self, max: f32) -> Self {
        self.ramp[2] = 1.0 / max.max(1.0);
        self
    }
}

/// Resources shared by every [`Renderer`] of one device: uniforms, the
/// shared index buffer, the bind group layouts.
pub struct Shared {
    pub(crate) module: wgpu::ShaderModule,
    pub(crate) node_layout: wgpu::BindGroupLayout,
    pub(crate) pipeline_layout: wgpu::PipelineLayout,
    pub(crate) uniforms: wgpu::Buffer,
    pub(crate) index_buffer: wgpu::Buffer,
    /// Group 0: the globals.
    pub(crate) globals_bind_group: wgpu::BindGroup,
    /// Group 1 for meshes (which read no node data): a zero node.
    pub(crate) dummy_node_bind_group: wgpu::BindGroup,
}

/// Pipelines for one colour format and sample count.
pub struct Renderer {
    /// Colour target format.
    pub format: wgpu::TextureFormat,
    /// MSAA sample count of the pipelines.
    pub samples: u32,
    /// Resources shared with other renderers of the device.
    pub shared: std::sync::Arc<Shared>,
    splat: wgpu::RenderPipeline,
    /// `vs_splat_attrs` pipelines, one per attribute layout seen.
    splat_attrs: std::sync::Mutex<HashMap<AttrLayout, wgpu::RenderPipeline>>,
    mesh: wgpu::RenderPipeline,
}

impl Shared {
    /// Create the shared resources.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let uniform_entry = |dynamic: bool, size: u64| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: wgpu::BufferSize::new(size),
            },
            count: None,
        };
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[uniform_entry(false, std::mem::size_of::<Globals>() as u64)],
        });
        let node_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("node"),
            entries: &[uniform_entry(true, NODE_UNIFORM_BYTES)],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("octaplay"),
            bind_group_layouts: &[Some(&globals_layout), Some(&node_layout)],
            immediate_size: 0,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        use wgpu::util::DeviceExt;
        let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("splat indices"),
            contents: bytemuck::cast_slice(&octasplat_format::SPLAT_INDICES),
            usage: wgpu::BufferUsages::INDEX,
        });
        let globals_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &globals_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let dummy = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("no node"),
            size: NODE_UNIFORM_BYTES,
            usage: wgpu::BufferUsages::UNIFORM,
            mapped_at_creation: false,
        });
        let dummy_node_bind_group = Self::node_bind_group_with(device, &node_layout, &dummy);
        Self {
            module,
            node_layout,
            pipeline_layout,
            uniforms,
            index_buffer,
            globals_bind_group,
            dummy_node_bind_group,
        }
    }

    fn node_bind_group_with(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        buffer: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("node"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(NODE_UNIFORM_BYTES),
                }),
            }],
        })
    }

    /// Group 1 over a per-node uniform buffer (one slot per node, selected
    /// with a dynamic offset).
    pub(crate) fn node_bind_group(
        &self,
        device: &wgpu::Device,
        buffer: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        Self::node_bind_group_with(device, &self.node_layout, buffer)
    }
}

impl Renderer {
    /// Build the pipelines for `format` × `samples`, sharing `shared`.
    pub fn new(
        device: &wgpu::Device,
        shared: std::sync::Arc<Shared>,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Self {
        let splat = Self::pipeline(
            device,
            &shared,
            format,
            samples,
            "vs_splat",
            &[Some(layout::SPLAT_LAYOUT)],
        );
        let mesh = Self::pipeline(
            device,
            &shared,
            format,
            samples,
            "vs_mesh",
            &[
                Some(layout::MESH_POSITION_LAYOUT),
                Some(layout::MESH_NORMAL_LAYOUT),
            ],
        );
        Self {
            format,
            samples,
            shared,
            splat,
            splat_attrs: Default::default(),
            mesh,
        }
    }

    fn pipeline(
        device: &wgpu::Device,
        shared: &Shared,
        format: wgpu::TextureFormat,
        samples: u32,
        entry: &str,
        buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
    ) -> wgpu::RenderPipeline {
        let module = &shared.module;
        let pipeline_layout = &shared.pipeline_layout;
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(entry),
            layout: Some(pipeline_layout),
            vertex: wgpu::VertexState {
                module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                buffers,
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: samples,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        })
    }

    /// Set the `vs_splat` pipeline (splats without attributes), group 0
    /// and the index buffer.
    pub(crate) fn begin_splats(&self, pass: &mut wgpu::RenderPass<'_>) {
        self.begin_splats_with(pass, &self.splat);
    }

    fn begin_splats_with(&self, pass: &mut wgpu::RenderPass<'_>, pipeline: &wgpu::RenderPipeline) {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.shared.globals_bind_group, &[]);
        pass.set_index_buffer(
            self.shared.index_buffer.slice(..),
            wgpu::IndexFormat::Uint16,
        );
    }

    /// Set the `vs_splat_attrs` pipeline for attribute layout `a` (built
    /// the first time it is seen), group 0 and the index buffer.
    pub(crate) fn begin_splats_attrs(
        &self,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        a: AttrLayout,
    ) {
        let pipeline = {
            let mut map = self.splat_attrs.lock().unwrap_or_else(|e| e.into_inner());
            map.entry(a)
                .or_insert_with(|| {
                    let attrs = a.attributes();
                    Self::pipeline(
                        device,
                        &self.shared,
                        self.format,
                        self.samples,
                        "vs_splat_attrs",
                        &[Some(layout::SPLAT_LAYOUT), Some(a.buffer_layout(&attrs))],
                    )
                })
                .clone()
        };
        self.begin_splats_with(pass, &pipeline);
    }

    /// Draw a mesh; the caller has written the uniforms.
    pub fn draw_mesh(&self, pass: &mut wgpu::RenderPass<'_>, mesh: &MeshBuffers) {
        pass.set_pipeline(&self.mesh);
        pass.set_bind_group(0, &self.shared.globals_bind_group, &[]);
        pass.set_bind_group(1, &self.shared.dummy_node_bind_group, &[0]);
        pass.set_vertex_buffer(0, mesh.positions.slice(..));
        pass.set_vertex_buffer(1, mesh.normals.slice(..));
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.index_count, 0, 0..1);
    }
}

/// A triangle mesh on the GPU (f32 positions and normals, u32 indices).
pub struct MeshBuffers {
    positions: wgpu::Buffer,
    normals: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// Bounds of the positions.
    pub bounds: (Vec3, Vec3),
}

impl MeshBuffers {
    /// Upload a mesh. Errors on mismatched lengths, out-of-range indices or an empty mesh.
    pub fn new(
        device: &wgpu::Device,
        positions: &[[f32; 3]],
        normals: &[[f32; 3]],
        indices: &[u32],
    ) -> Result<Self, crate::PlayerError> {
        use crate::MeshError;
        use wgpu::util::DeviceExt;
        let bad = |e: MeshError| Err(crate::PlayerError::BadMesh(e));
        if positions.len() != normals.len() {
            return bad(MeshError::Lengths {
                positions: positions.len(),
                normals: normals.len(),
            });
        }
        if positions.is_empty() || indices.is_empty() || !indices.len().is_multiple_of(3) {
            return bad(MeshError::NoTriangles {
                vertices: positions.len(),
                indices: indices.len(),
            });
        }
        if let Some(&index) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return bad(MeshError::IndexOutOfRange {
                index,
                vertices: positions.len(),
            });
        }
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in positions {
            lo = lo.min(Vec3::from(*p));
            hi = hi.max(Vec3::from(*p));
        }
        let make = |label, bytes: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage,
            })
        };
        Ok(Self {
            positions: make(
                "mesh positions",
                bytemuck::cast_slice(positions),
                wgpu::BufferUsages::VERTEX,
            ),
            normals: make(
                "mesh normals",
                bytemuck::cast_slice(normals),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: make(
                "mesh indices",
                bytemuck::cast_slice(indices),
                wgpu::BufferUsages::INDEX,
            ),
            index_count: indices.len() as u32,
            bounds: (lo, hi),
        })
    }
}

/// Colour (multisampled when `samples > 1`) and depth attachments of one size.
pub struct Targets {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Multisampled colour, when MSAA is on.
    pub msaa: Option<wgpu::TextureView>,
    /// Depth (same sample count as the pipelines).
    pub depth: wgpu::TextureView,
}

impl Targets {
    /// Create attachments for `format` × `samples`.
    pub fn new(
        device: &wgpu::Device,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Self {
        let make = |label, format, samples| {
            attachment(
                device,
                label,
                (width, height),
                format,
                samples,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default())
        };
        Self {
            width,
            height,
            msaa: (samples > 1).then(|| make("msaa colour", format, samples)),
            depth: make("depth", DEPTH_FORMAT, samples),
        }
    }

    /// Begin a pass that clears to `background` and renders into `output`
    /// (resolving into it when multisampled).
    pub fn begin_pass<'e>(
        &'e self,
        encoder: &'e mut wgpu::CommandEncoder,
        output: &'e wgpu::TextureView,
        background: [u8; 3],
    ) -> wgpu::RenderPass<'e> {
        let [r, g, b] = background.map(|c| f64::from(c) / 255.0);
        let (view, resolve_target) = match &self.msaa {
            Some(m) => (m, Some(output)),
            None => (output, None),
        };
        encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("octaplay"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        })
    }
}

/// The six planes (`a·x + b·y + c·z + d >= 0` inside) of the clip volume of
/// `m` (wgpu clip space, depth 0..1).
pub fn frustum_planes(m: &Mat4) -> [Vec4; 6] {
    let r = [m.row(0), m.row(1), m.row(2), m.row(3)];
    [
        r[3] + r[0],
        r[3] - r[0],
        r[3] + r[1],
        r[3] - r[1],
        r[2],
        r[3] - r[2],
    ]
}

/// Whether the box `[lo, hi]` may meet the volume of `planes` (conservative:
/// false only when the box is entirely outside one plane).
pub fn aabb_in_frustum(planes: &[Vec4; 6], lo: Vec3, hi: Vec3) -> bool {
    planes.iter().all(|p| {
        // The box corner furthest along the plane normal.
        let c = Vec3::new(
            if p.x >= 0.0 { hi.x } else { lo.x },
            if p.y >= 0.0 { hi.y } else { lo.y },
            if p.z >= 0.0 { hi.z } else { lo.z },
        );
        p.truncate().dot(c) + p.w >= 0.0
    })
}
