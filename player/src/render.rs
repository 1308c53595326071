//! Pipelines, uniforms and the draw loop shared by window and headless modes.

use crate::layout;
use crate::scene::Scene;
use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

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
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: HEADLESS_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}
/// Splats per run of the shared index buffer: each draw covers at most this
/// many splats of one chunk, reusing the buffer with a base vertex.
pub const RUN_SPLATS: u32 = 4096;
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

/// The uniform block `Globals` of `shaders/render.wgsl`.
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
    /// 0 lit, 1 world normals, 2 view normals.
    pub mode: u32,
    /// 1 to halve splats.
    pub half_splats: u32,
    /// 0 none, 1 per splat, 2 per vertex.
    pub color_mode: u32,
    /// Padding.
    pub pad: u32,
}

impl Globals {
    /// Uniforms for a camera over a scene within `bounds`.
    pub fn new(
        camera: &crate::Camera,
        aspect: f32,
        bounds: (Vec3, Vec3),
        style: &Style,
        color_mode: u32,
    ) -> Self {
        let vp: Mat4 = camera.view_proj(aspect, bounds.0, bounds.1);
        let m = NEUTRAL_MATERIAL;
        Self {
            view_proj: vp.to_cols_array_2d(),
            view: camera.view().to_cols_array_2d(),
            eye: camera.eye.extend(1.0).to_array(),
            base_color: [m[0], m[1], m[2], 1.0],
            mode: match style.shading {
                Shading::Lit => 0,
                Shading::WorldNormals => 1,
                Shading::ViewNormals => 2,
            },
            half_splats: style.half_splats as u32,
            color_mode,
            pad: 0,
        }
    }
}

/// Resources shared by every [`Renderer`] of one device: uniforms, the
/// shared index buffer, the bind group layout.
pub struct Shared {
    pub(crate) module: wgpu::ShaderModule,
    pub(crate) bind_group_layout: wgpu::BindGroupLayout,
    pub(crate) pipeline_layout: wgpu::PipelineLayout,
    pub(crate) uniforms: wgpu::Buffer,
    pub(crate) index_buffer: wgpu::Buffer,
    /// A bind group with a dummy colour buffer (meshes, files without per-splat colour).
    pub(crate) plain_bind_group: wgpu::BindGroup,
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
    splat_vcolor: wgpu::RenderPipeline,
    mesh: wgpu::RenderPipeline,
}

/// The shared index buffer: [`octasplat_format::SPLAT_INDICES`] for
/// [`RUN_SPLATS`] consecutive splats (vertex offsets `9 * s`).
pub fn run_indices() -> Vec<u32> {
    (0..RUN_SPLATS)
        .flat_map(|s| {
            octasplat_format::SPLAT_INDICES
                .iter()
                .map(move |&i| u32::from(i) + s * octasplat_format::VERTS_PER_SPLAT as u32)
        })
        .collect()
}

impl Shared {
    /// Create the shared resources.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("octaplay"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let indices = run_indices();
        let index_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("splat run indices"),
            size: (indices.len() * 4) as u64,
            usage: wgpu::BufferUsages::INDEX,
            mapped_at_creation: true,
        });
        index_buffer
            .slice(..)
            .get_mapped_range_mut()
            .expect("freshly created mapped buffer")
            .copy_from_slice(bytemuck::cast_slice(&indices));
        index_buffer.unmap();
        let dummy = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("no per-splat colour"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let plain_bind_group = Self::bind_group_with(device, &bind_group_layout, &uniforms, &dummy);
        Self {
            module,
            bind_group_layout,
            pipeline_layout,
            uniforms,
            index_buffer,
            plain_bind_group,
        }
    }

    fn bind_group_with(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        uniforms: &wgpu::Buffer,
        colors: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: colors.as_entire_binding(),
                },
            ],
        })
    }

    /// A bind group whose per-splat colour buffer is `colors`.
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        colors: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        Self::bind_group_with(device, &self.bind_group_layout, &self.uniforms, colors)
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
        let module = &shared.module;
        let pipeline_layout = &shared.pipeline_layout;
        let make = |entry: &str, buffers: &[Option<wgpu::VertexBufferLayout<'_>>]| {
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
        };
        let splat = make(
            "vs_splat",
            &[Some(layout::VERTEX_LAYOUT), Some(layout::CHUNK_LAYOUT)],
        );
        let splat_vcolor = make(
            "vs_splat_vcolor",
            &[
                Some(layout::VERTEX_LAYOUT),
                Some(layout::CHUNK_LAYOUT),
                Some(layout::COLOR_LAYOUT),
            ],
        );
        let mesh = make(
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
            splat_vcolor,
            mesh,
        }
    }

    /// Draw the loaded part of `scene`; the caller has written the uniforms.
    pub fn draw_scene(&self, pass: &mut wgpu::RenderPass<'_>, scene: &Scene) {
        let vcolor = scene.color_mode == octasplat_format::ColorMode::PerVertex;
        pass.set_pipeline(if vcolor {
            &self.splat_vcolor
        } else {
            &self.splat
        });
        pass.set_index_buffer(
            self.shared.index_buffer.slice(..),
            wgpu::IndexFormat::Uint32,
        );
        pass.set_vertex_buffer(1, scene.chunk_table.slice(..));
        let mut current_segment = usize::MAX;
        for (i, c) in scene.placements[..scene.chunks_loaded].iter().enumerate() {
            if c.segment != current_segment {
                current_segment = c.segment;
                let seg = &scene.segments[c.segment];
                pass.set_vertex_buffer(0, seg.vertex.slice(..seg.loaded_vertex_bytes));
                if let Some(colors) = &seg.vertex_colors {
                    pass.set_vertex_buffer(2, colors.slice(..seg.loaded_vertex_bytes / 3));
                }
                pass.set_bind_group(0, &seg.bind_group, &[]);
            }
            let mut start = 0u32;
            while start < c.splat_count {
                let n = (c.splat_count - start).min(RUN_SPLATS);
                let base = c.base_vertex + start * octasplat_format::VERTS_PER_SPLAT as u32;
                let i = i as u32;
                pass.draw_indexed(0..n * 24, base as i32, i..i + 1);
                start += n;
            }
        }
    }

    /// Draw a mesh; the caller has written the uniforms.
    pub fn draw_mesh(&self, pass: &mut wgpu::RenderPass<'_>, mesh: &MeshBuffers) {
        pass.set_pipeline(&self.mesh);
        pass.set_bind_group(0, &self.shared.plain_bind_group, &[]);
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
        use wgpu::util::DeviceExt;
        let bad = |m: String| Err(crate::PlayerError::BadMesh(m));
        if positions.len() != normals.len() {
            return bad(format!(
                "{} positions but {} normals",
                positions.len(),
                normals.len()
            ));
        }
        if positions.is_empty() || indices.is_empty() || !indices.len().is_multiple_of(3) {
            return bad(format!(
                "{} vertices and {} indices (need a non-empty multiple of 3)",
                positions.len(),
                indices.len()
            ));
        }
        if let Some(&i) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return bad(format!(
                "index {i} out of range ({} vertices)",
                positions.len()
            ));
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
            device
                .create_texture(&wgpu::TextureDescriptor {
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
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                })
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
