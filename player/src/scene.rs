//! A splat file's GPU buffers, filled chunk by chunk from the mapped file.

use crate::PlayerError;
use crate::render::Shared;
use glam::Vec3;
use octasplat_format::{ColorMode, SPLAT_BYTES, SplatFile, VERTS_PER_SPLAT};

/// Where a chunk lives on the GPU.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Placement {
    pub segment: usize,
    /// Index of the chunk's first vertex within its segment buffer.
    pub base_vertex: u32,
    pub splat_count: u32,
    /// Byte offset of the chunk's vertices within the segment buffer.
    pub byte_offset: u64,
}

/// One vertex buffer (plus its colour buffer) holding consecutive chunks.
pub(crate) struct Segment {
    pub vertex: wgpu::Buffer,
    /// Per-vertex colours (slot 2), for [`ColorMode::PerVertex`].
    pub vertex_colors: Option<wgpu::Buffer>,
    /// Per-splat colours (storage binding 1), for [`ColorMode::PerSplat`].
    pub splat_colors: Option<wgpu::Buffer>,
    /// Bind group: uniforms + per-splat colours (or a dummy buffer).
    pub bind_group: wgpu::BindGroup,
    /// Bytes of `vertex` already written (a prefix; only it is bound).
    pub loaded_vertex_bytes: u64,
}

/// Limits that decide how a file is split into GPU buffers.
#[derive(Clone, Copy, Debug)]
pub struct LoadLimits {
    /// Largest buffer (the device's `max_buffer_size`).
    pub max_buffer_bytes: u64,
    /// Largest storage binding (per-splat colours).
    pub max_storage_binding_bytes: u64,
    /// Stop allocating after this many bytes of GPU buffers (testing the
    /// "does not fit" path on a small budget). `None`: until the device refuses.
    pub memory_cap: Option<u64>,
}

impl LoadLimits {
    /// The device's own limits, no cap.
    pub fn of(device: &wgpu::Device) -> Self {
        let l = device.limits();
        Self {
            max_buffer_bytes: l.max_buffer_size,
            max_storage_binding_bytes: l.max_storage_buffer_binding_size,
            memory_cap: None,
        }
    }
}

/// A file's geometry on the GPU; [`Scene::upload`] fills it progressively and
/// only the uploaded prefix of chunks is drawn.
pub struct Scene {
    pub(crate) chunk_table: wgpu::Buffer,
    pub(crate) placements: Vec<Placement>,
    pub(crate) segments: Vec<Segment>,
    /// Chunks uploaded so far (a prefix).
    pub(crate) chunks_loaded: usize,
    /// Colour stream of the file.
    pub color_mode: ColorMode,
    /// Bounds of all vertices (local frame).
    pub bounds: (Vec3, Vec3),
    /// Splats in the file.
    pub total_splats: u64,
    /// Splats that got GPU memory (all of them unless the device ran out).
    pub fitting_splats: u64,
    /// Splats uploaded so far.
    pub loaded_splats: u64,
    /// Set when the file does not fit: what was refused and what is drawn.
    pub warning: Option<String>,
}

impl Scene {
    /// Plan buffers for `file` and allocate them (nothing is uploaded yet
    /// except the chunk table). A device that refuses memory ends the plan:
    /// the chunks before it are drawn and [`Scene::warning`] says so.
    pub fn new(
        device: &wgpu::Device,
        shared: &Shared,
        file: &SplatFile<'_>,
        name: &str,
        limits: LoadLimits,
    ) -> Result<Self, PlayerError> {
        let chunks = file.chunks();
        let color_mode = file.color_mode();
        let (bmin, bmax) = file.bounds();
        let table = file.chunk_table_bytes();
        if chunks.is_empty() || table.is_empty() {
            return Err(PlayerError::Empty(name.to_string()));
        }
        // A segment holds at most this many splats (vertex buffer, and the
        // per-splat colours as one storage binding).
        let mut max_splats = limits.max_buffer_bytes / SPLAT_BYTES as u64;
        if color_mode == ColorMode::PerSplat {
            max_splats = max_splats.min(limits.max_storage_binding_bytes / 4);
        }
        // base_vertex is an i32.
        max_splats = max_splats.min(i32::MAX as u64 / VERTS_PER_SPLAT as u64);
        let mut placements = Vec::with_capacity(chunks.len());
        let mut segment_splats: Vec<u64> = Vec::new();
        for (i, c) in chunks.iter().enumerate() {
            let n = u64::from(c.splat_count);
            if n > max_splats {
                return Err(PlayerError::ChunkTooLarge {
                    file: name.to_string(),
                    chunk: i,
                    bytes: n * SPLAT_BYTES as u64,
                    limit: limits.max_buffer_bytes,
                });
            }
            let segs = segment_splats.len();
            match segment_splats.last_mut() {
                Some(s) if *s + n <= max_splats => {
                    placements.push(Placement {
                        segment: segs - 1,
                        base_vertex: (*s * VERTS_PER_SPLAT as u64) as u32,
                        splat_count: c.splat_count,
                        byte_offset: *s * SPLAT_BYTES as u64,
                    });
                    *s += n;
                }
                _ => {
                    placements.push(Placement {
                        segment: segment_splats.len(),
                        base_vertex: 0,
                        splat_count: c.splat_count,
                        byte_offset: 0,
                    });
                    segment_splats.push(n);
                }
            }
        }
        let chunk_table = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("chunk table"),
            size: table.len() as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: true,
        });
        chunk_table
            .slice(..)
            .get_mapped_range_mut()
            .map_err(|e| PlayerError::Gpu(e.to_string()))?
            .copy_from_slice(table);
        chunk_table.unmap();

        let total_splats: u64 = segment_splats.iter().sum();
        let color_bytes_per_splat = match color_mode {
            ColorMode::None => 0,
            ColorMode::PerSplat => 4,
            ColorMode::PerVertex => 4 * VERTS_PER_SPLAT as u64,
        };
        let needed_mib = (total_splats * (SPLAT_BYTES as u64 + color_bytes_per_splat)) >> 20;
        let mut segments = Vec::with_capacity(segment_splats.len());
        let mut allocated = 0u64;
        let mut warning = None;
        for (si, &splats) in segment_splats.iter().enumerate() {
            let vbytes = splats * SPLAT_BYTES as u64;
            let cbytes = splats * color_bytes_per_splat;
            let refused = |why: String| {
                let fitting: u64 = segment_splats[..si].iter().sum();
                format!(
                    "{name}: the file needs {needed_mib} MiB of GPU memory but {why} after {} MiB; \
                     drawing {fitting} of {total_splats} splats",
                    allocated >> 20,
                )
            };
            if let Some(cap) = limits.memory_cap
                && allocated + vbytes + cbytes > cap
            {
                warning = Some(refused(format!("the memory cap is {} MiB", cap >> 20)));
                break;
            }
            let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
            let vertex = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("splat vertices"),
                size: vbytes,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let colors = (cbytes > 0).then(|| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("splat colours"),
                    size: cbytes,
                    usage: if color_mode == ColorMode::PerSplat {
                        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST
                    } else {
                        wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST
                    },
                    mapped_at_creation: false,
                })
            });
            if let Some(e) = pollster::block_on(scope.pop()) {
                warning = Some(refused(format!("the device refused more ({e})")));
                break;
            }
            allocated += vbytes + cbytes;
            let (bind_group, vertex_colors, splat_colors) = match (color_mode, colors) {
                (ColorMode::PerSplat, Some(c)) => (shared.bind_group(device, &c), None, Some(c)),
                (_, c) => (shared.plain_bind_group.clone(), c, None),
            };
            segments.push(Segment {
                vertex,
                vertex_colors,
                splat_colors,
                bind_group,
                loaded_vertex_bytes: 0,
            });
        }
        let fitting_splats = segment_splats[..segments.len()].iter().sum();
        placements.retain(|p| p.segment < segments.len());
        Ok(Self {
            chunk_table,
            placements,
            segments,
            chunks_loaded: 0,
            color_mode,
            bounds: (Vec3::from(bmin), Vec3::from(bmax)),
            total_splats,
            fitting_splats,
            loaded_splats: 0,
            warning,
        })
    }

    /// Whether every chunk that fits is on the GPU.
    pub fn is_complete(&self) -> bool {
        self.chunks_loaded == self.placements.len()
    }

    /// Chunks uploaded so far.
    pub fn chunks_loaded(&self) -> usize {
        self.chunks_loaded
    }

    /// Queue the next chunks for upload, straight from the file's (mapped)
    /// bytes, until at least `budget_bytes` are queued or all are; returns the
    /// bytes queued. The caller submits (any submit flushes them).
    /// `file` must be the file the scene was created from.
    pub fn upload(&mut self, queue: &wgpu::Queue, file: &SplatFile<'_>, budget_bytes: u64) -> u64 {
        let mut queued = 0u64;
        while self.chunks_loaded < self.placements.len() && queued < budget_bytes.max(1) {
            let i = self.chunks_loaded;
            let p = self.placements[i];
            let seg = &mut self.segments[p.segment];
            let bytes = file.chunk_vertex_bytes(i);
            queue.write_buffer(&seg.vertex, p.byte_offset, bytes);
            queued += bytes.len() as u64;
            if let Some(colors) = file.chunk_colors(i) {
                let colors: &[u8] = bytemuck::cast_slice(colors);
                match self.color_mode {
                    ColorMode::PerVertex => {
                        if let Some(buf) = &seg.vertex_colors {
                            queue.write_buffer(buf, p.byte_offset / 3, colors);
                        }
                    }
                    ColorMode::PerSplat => {
                        if let Some(buf) = &seg.splat_colors {
                            queue.write_buffer(buf, p.byte_offset / SPLAT_BYTES as u64 * 4, colors);
                        }
                    }
                    ColorMode::None => {}
                }
                queued += colors.len() as u64;
            }
            seg.loaded_vertex_bytes = p.byte_offset + bytes.len() as u64;
            self.loaded_splats += u64::from(p.splat_count);
            self.chunks_loaded += 1;
        }
        queued
    }
}
