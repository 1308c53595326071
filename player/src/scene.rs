//! A splat file's GPU buffers: the nodes of one level cut, uploaded node by
//! node (file order, root first) straight from the mapped file, and the draw
//! list of the nodes that are resident.

use crate::PlayerError;
use crate::layout::ColorLayout;
use crate::render::{
    NODE_UNIFORM_BYTES, NodeUniforms, Renderer, Shared, aabb_in_frustum, frustum_planes,
};
use glam::Vec3;
use octasplat_format::{AttrType, RECORD_BYTES, SplatFile, UpAxis, attr};

/// A node of the draw list: where its splats live on the GPU.
#[derive(Clone, Copy, Debug)]
pub struct Resident {
    /// Index of the node in the file.
    pub node: usize,
    /// Splats in the node.
    pub splat_count: u32,
    /// Bounds of the node's decoded vertices (local frame), for culling.
    pub bounds: (Vec3, Vec3),
    /// Index of the node's slot in the per-node uniform buffer.
    pub(crate) slot: u32,
    /// Segment holding the node's records and colours.
    pub(crate) segment: usize,
    /// Byte offset of the node's records in the segment's record buffer.
    pub(crate) record_offset: u64,
    /// Byte offset of the node's colours in the segment's colour buffer.
    pub(crate) color_offset: u64,
}

/// One record buffer (plus its colour buffer) holding consecutive nodes.
pub(crate) struct Segment {
    pub records: wgpu::Buffer,
    pub colors: Option<wgpu::Buffer>,
}

/// Limits that decide how a file is split into GPU buffers.
#[derive(Clone, Copy, Debug)]
pub struct LoadLimits {
    /// Largest buffer (the device's `max_buffer_size`).
    pub max_buffer_bytes: u64,
    /// Stop planning nodes once their record and attribute bytes would pass
    /// this budget (a budget that cannot hold the whole cut draws what fits,
    /// with [`Scene::warning`]). `None`: until the device refuses.
    pub memory_cap: Option<u64>,
}

impl LoadLimits {
    /// The device's own limits, no cap.
    pub fn of(device: &wgpu::Device) -> Self {
        Self {
            max_buffer_bytes: device.limits().max_buffer_size,
            memory_cap: None,
        }
    }
}

/// The per-node overhead a whole level's cut may take when no `--vram` is
/// given: 1 GiB (3 276 nodes at [`crate::lod::CPU_NODE_OVERHEAD_BYTES`] on a CPU
/// adapter, 262 144 on a GPU).
pub const DEFAULT_CUT_OVERHEAD_CAP: u64 = 1 << 30;

/// Refuse, before anything is allocated, a `level_cut(level)` whose nodes cost
/// more than `cap` (default [`DEFAULT_CUT_OVERHEAD_CAP`]) in per-draw overhead
/// on an adapter of `class` ([`crate::lod::node_overhead_bytes`]): drawing a cut
/// of 10⁵ one-splat nodes on lavapipe would take tens of GiB.
pub fn check_cut_overhead(
    file: &SplatFile<'_>,
    name: &str,
    level: u8,
    class: crate::AdapterClass,
    cap: Option<u64>,
) -> Result<(), PlayerError> {
    let nodes = file.level_cut(level).len();
    let per_node = crate::lod::node_overhead_bytes(class);
    let cap = cap.unwrap_or(DEFAULT_CUT_OVERHEAD_CAP);
    let total = nodes as u64 * per_node;
    if total > cap {
        return Err(PlayerError::TooManyNodes {
            file: name.to_string(),
            level,
            nodes,
            per_node_kib: per_node >> 10,
            total_mib: total >> 20,
            cap_mib: cap >> 20,
        });
    }
    Ok(())
}

/// How the `rgba8` colours of a file reach the GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct ColorSource {
    /// Layout of the colour buffer on the GPU.
    pub layout: ColorLayout,
    /// Byte offset of the colour within the file's attribute record.
    pub file_offset: usize,
    /// Whether the file's attribute bytes are uploaded unchanged (else
    /// repacked to 4 bytes per splat).
    pub direct: bool,
}

/// How `file`'s `rgba8` colours reach the GPU, when it has them.
pub(crate) fn color_source(file: &SplatFile<'_>) -> Option<ColorSource> {
    file.attribute(attr::RGBA8)
        .filter(|a| a.ty == AttrType::U8 && a.count == 4)
        .map(|a| {
            let layout = ColorLayout {
                stride: file.attribute_stride() as u64,
                offset: a.offset as u64,
            };
            if layout.is_direct() {
                ColorSource {
                    layout,
                    file_offset: a.offset,
                    direct: true,
                }
            } else {
                ColorSource {
                    layout: ColorLayout {
                        stride: 4,
                        offset: 0,
                    },
                    file_offset: a.offset,
                    direct: false,
                }
            }
        })
}

/// Queue a node's colours (`attrs`: its attribute records of `stride`
/// bytes) into `buf` at `offset`, repacking when the layout is not direct and
/// padding the tail to 4 bytes; returns the bytes queued.
pub(crate) fn write_colors(
    queue: &wgpu::Queue,
    buf: &wgpu::Buffer,
    offset: u64,
    c: ColorSource,
    attrs: &[u8],
    stride: usize,
    repacked: &mut Vec<u8>,
) -> u64 {
    let bytes: &[u8] = if c.direct {
        attrs
    } else {
        repacked.clear();
        for rec in attrs.chunks_exact(stride) {
            repacked.extend_from_slice(&rec[c.file_offset..c.file_offset + 4]);
        }
        repacked
    };
    // write_buffer wants a multiple of 4 bytes.
    let whole = bytes.len() / 4 * 4;
    queue.write_buffer(buf, offset, &bytes[..whole]);
    if whole < bytes.len() {
        let mut tail = [0u8; 4];
        tail[..bytes.len() - whole].copy_from_slice(&bytes[whole..]);
        queue.write_buffer(buf, offset + whole as u64, &tail);
    }
    bytes.len() as u64
}

/// The cut's geometry on the GPU; [`Scene::upload`] fills it node by node
/// and only uploaded nodes are drawn.
pub struct Scene {
    pub(crate) node_bind_group: wgpu::BindGroup,
    /// Byte stride of the per-node uniform slots (dynamic offsets).
    pub(crate) uniform_stride: u64,
    pub(crate) segments: Vec<Segment>,
    /// The nodes that got GPU memory, in upload order (file order).
    pub(crate) draw_list: Vec<Resident>,
    /// Nodes of `draw_list` uploaded so far (a prefix).
    pub(crate) nodes_loaded: usize,
    pub(crate) color: Option<ColorSource>,
    /// The level whose cut is drawn (0 is the finest).
    pub level: u8,
    /// Bounds of all nodes (local frame).
    pub bounds: (Vec3, Vec3),
    /// The file's up axis.
    pub up_axis: UpAxis,
    /// Nodes in the cut.
    pub cut_nodes: usize,
    /// Splats in the cut.
    pub total_splats: u64,
    /// Splats that got GPU memory (all of the cut unless the budget or the device ran out).
    pub fitting_splats: u64,
    /// Splats uploaded so far.
    pub loaded_splats: u64,
    /// Set when the cut does not fit: what was refused and what is drawn.
    pub warning: Option<String>,
    /// The damaged nodes found (verified before planning; each was reported on
    /// stderr once and is drawn as its nearest intact ancestor).
    pub damaged: Vec<usize>,
}

/// `cut` with every damaged node ([`SplatFile::check_node`] fails: checksum,
/// a non-finite scale) replaced by its nearest intact ancestor, which
/// is drawn in place of all of its descendants in the cut (replacement
/// refinement: the ancestor covers them, so no hole and no overlap); a damaged
/// node without an intact ancestor is dropped. Each damaged node is reported
/// on stderr once, by index and level. Returns the cut (file order) and the
/// damaged nodes.
pub(crate) fn intact_cut(
    file: &SplatFile<'_>,
    cut: Vec<usize>,
    name: &str,
) -> (Vec<usize>, Vec<usize>) {
    let nodes = file.nodes();
    // 0 unchecked, 1 intact, 2 damaged; only the cut and its ancestors are checked.
    let mut state = vec![0u8; nodes.len()];
    let mut damaged = Vec::new();
    let mut intact = |i: usize, damaged: &mut Vec<usize>| {
        if state[i] == 0 {
            state[i] = match file.check_node(i) {
                Ok(()) => 1,
                Err(e) => {
                    eprintln!(
                        "warning: {name}: node {i} (level {}) is damaged, not drawn: {e}",
                        nodes[i].level
                    );
                    damaged.push(i);
                    2
                }
            };
        }
        state[i] == 1
    };
    let mut bad_cut = Vec::new();
    for &i in &cut {
        if !intact(i, &mut damaged) {
            bad_cut.push(i);
        }
    }
    if bad_cut.is_empty() {
        return (cut, damaged);
    }
    let parents = file.parents();
    let mut stand_in = vec![false; nodes.len()];
    for &i in &bad_cut {
        let mut p = parents[i];
        while let Some(a) = p.map(|a| a as usize) {
            if intact(a, &mut damaged) {
                if !stand_in[a] {
                    eprintln!(
                        "warning: {name}: drawing node {a} (level {}) in place of its damaged descendants",
                        nodes[a].level
                    );
                }
                stand_in[a] = true;
                break;
            }
            p = parents[a];
        }
    }
    let under_stand_in = |i: usize| {
        let mut p = parents[i];
        while let Some(a) = p.map(|a| a as usize) {
            if stand_in[a] {
                return true;
            }
            p = parents[a];
        }
        false
    };
    let mut out: Vec<usize> = cut
        .iter()
        .copied()
        .chain((0..nodes.len()).filter(|&a| stand_in[a]))
        .filter(|&i| state[i] == 1 && !under_stand_in(i))
        .collect();
    out.sort_unstable();
    out.dedup();
    damaged.sort_unstable();
    (out, damaged)
}

impl Scene {
    /// Plan buffers for the nodes of `file.level_cut(level)` and allocate
    /// them (nothing is uploaded yet except the per-node uniforms). A budget
    /// or device that refuses memory ends the plan: the nodes before it are
    /// drawn and [`Scene::warning`] says so.
    pub fn new(
        device: &wgpu::Device,
        shared: &Shared,
        file: &SplatFile<'_>,
        name: &str,
        limits: LoadLimits,
        level: u8,
    ) -> Result<Self, PlayerError> {
        let nodes = file.nodes();
        if nodes.is_empty() || file.splat_count() == 0 {
            return Err(PlayerError::Empty(name.to_string()));
        }
        let (cut, damaged) = intact_cut(file, file.level_cut(level), name);
        let color = color_source(file);
        let color_stride = color.map_or(0, |c| c.layout.stride);
        let (bmin, bmax) = file.bounds();
        let total_splats: u64 = cut.iter().map(|&i| u64::from(nodes[i].splat_count)).sum();
        let bytes_of = |n: u64| {
            (
                n * RECORD_BYTES as u64,
                (n * color_stride).next_multiple_of(4),
            )
        };
        let needed: u64 = cut
            .iter()
            .map(|&i| {
                let (r, c) = bytes_of(u64::from(nodes[i].splat_count));
                r + c
            })
            .sum();
        // Plan: nodes in file order until the budget is spent.
        let mut warning = None;
        let mut planned = Vec::with_capacity(cut.len());
        let mut spent = 0u64;
        for &i in &cut {
            let n = u64::from(nodes[i].splat_count);
            let (r, c) = bytes_of(n);
            if r.max(c) > limits.max_buffer_bytes {
                return Err(PlayerError::NodeTooLarge {
                    file: name.to_string(),
                    node: i,
                    bytes: r.max(c),
                    limit: limits.max_buffer_bytes,
                });
            }
            if let Some(cap) = limits.memory_cap
                && spent + r + c > cap
            {
                warning = Some(format!("the memory budget is {} MiB", cap >> 20));
                break;
            }
            spent += r + c;
            planned.push(i);
        }
        // Pack the planned nodes into segments.
        let mut segment_sizes: Vec<(u64, u64)> = Vec::new();
        let mut draw_list = Vec::with_capacity(planned.len());
        for (slot, &i) in planned.iter().enumerate() {
            let n = &nodes[i];
            let (r, c) = bytes_of(u64::from(n.splat_count));
            let fits = segment_sizes.last().is_some_and(|&(sr, sc)| {
                sr + r <= limits.max_buffer_bytes && sc + c <= limits.max_buffer_bytes
            });
            if !fits {
                segment_sizes.push((0, 0));
            }
            let seg = segment_sizes.len() - 1;
            let (sr, sc) = segment_sizes[seg];
            draw_list.push(Resident {
                node: i,
                splat_count: n.splat_count,
                bounds: (Vec3::from(n.bounds_min), Vec3::from(n.bounds_max)),
                slot: slot as u32,
                segment: seg,
                record_offset: sr,
                color_offset: sc,
            });
            segment_sizes[seg] = (sr + r, sc + c);
        }
        let mut segments = Vec::with_capacity(segment_sizes.len());
        for &(r, c) in &segment_sizes {
            let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
            let records = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("splat records"),
                size: r.max(4),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let colors = color.map(|_| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("splat colours"),
                    size: c.max(4),
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            });
            if let Some(e) = pollster::block_on(scope.pop()) {
                warning = Some(format!("the device refused more ({e})"));
                break;
            }
            segments.push(Segment { records, colors });
        }
        draw_list.retain(|r| r.segment < segments.len());
        let fitting_splats: u64 = draw_list.iter().map(|r| u64::from(r.splat_count)).sum();
        let warning = warning.map(|why| {
            format!(
                "{name}: level {level} needs {} MiB of GPU memory but {why}; \
                 drawing {fitting_splats} of {total_splats} splats ({} of {} nodes)",
                needed >> 20,
                draw_list.len(),
                cut.len(),
            )
        });
        // Per-node uniforms, one aligned slot per resident node.
        let align = u64::from(device.limits().min_uniform_buffer_offset_alignment);
        let uniform_stride = NODE_UNIFORM_BYTES.next_multiple_of(align.max(1));
        let mut bytes = vec![0u8; (uniform_stride * draw_list.len().max(1) as u64) as usize];
        for r in &draw_list {
            let u = NodeUniforms::of(&nodes[r.node]);
            let at = (u64::from(r.slot) * uniform_stride) as usize;
            bytes[at..at + NODE_UNIFORM_BYTES as usize].copy_from_slice(bytemuck::bytes_of(&u));
        }
        use wgpu::util::DeviceExt;
        let node_uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("node uniforms"),
            contents: &bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let node_bind_group = shared.node_bind_group(device, &node_uniforms);
        Ok(Self {
            node_bind_group,
            uniform_stride,
            segments,
            draw_list,
            nodes_loaded: 0,
            color,
            level,
            bounds: (Vec3::from(bmin), Vec3::from(bmax)),
            up_axis: file.up_axis(),
            cut_nodes: cut.len(),
            total_splats,
            fitting_splats,
            loaded_splats: 0,
            warning,
            damaged,
        })
    }

    /// Whether every node that fits is on the GPU.
    pub fn is_complete(&self) -> bool {
        self.nodes_loaded == self.draw_list.len()
    }

    /// Nodes uploaded so far.
    pub fn nodes_loaded(&self) -> usize {
        self.nodes_loaded
    }

    /// The resident nodes (uploaded or not yet), in upload order.
    pub fn draw_list(&self) -> &[Resident] {
        &self.draw_list
    }

    /// Draw the uploaded nodes whose bounds meet the view frustum of
    /// `view_proj` with `renderer` (preparing the colour pipeline); the
    /// caller has written the uniforms. Returns the nodes drawn.
    pub fn draw(
        &self,
        renderer: &Renderer,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
        view_proj: &glam::Mat4,
    ) -> usize {
        let color = self.color_layout();
        renderer.prepare_color(device, color);
        let colored = renderer.begin_splats(pass, color);
        let planes = frustum_planes(view_proj);
        let mut drawn = 0;
        for r in &self.draw_list[..self.nodes_loaded] {
            if !aabb_in_frustum(&planes, r.bounds.0, r.bounds.1) {
                continue;
            }
            let seg = &self.segments[r.segment];
            let n = u64::from(r.splat_count);
            let rec_bytes = n * RECORD_BYTES as u64;
            pass.set_vertex_buffer(
                0,
                seg.records
                    .slice(r.record_offset..r.record_offset + rec_bytes),
            );
            if colored && let (Some(c), Some(buf)) = (color, &seg.colors) {
                let col_bytes = (n * c.stride).next_multiple_of(4);
                pass.set_vertex_buffer(1, buf.slice(r.color_offset..r.color_offset + col_bytes));
            }
            let offset = (u64::from(r.slot) * self.uniform_stride) as u32;
            pass.set_bind_group(1, &self.node_bind_group, &[offset]);
            pass.draw_indexed(
                0..octasplat_format::SPLAT_INDICES.len() as u32,
                0,
                0..r.splat_count,
            );
            drawn += 1;
        }
        drawn
    }

    /// The `rgba8` colour layout on the GPU, when the file has colour.
    pub fn color_layout(&self) -> Option<ColorLayout> {
        self.color.map(|c| c.layout)
    }

    /// Queue the next nodes for upload, straight from the file's (mapped)
    /// bytes, until at least `budget_bytes` are queued or all are; returns
    /// the bytes queued. The caller submits (any submit flushes them).
    /// `file` must be the file the scene was created from.
    pub fn upload(&mut self, queue: &wgpu::Queue, file: &SplatFile<'_>, budget_bytes: u64) -> u64 {
        let mut queued = 0u64;
        let mut repacked = Vec::new();
        while self.nodes_loaded < self.draw_list.len() && queued < budget_bytes.max(1) {
            let r = self.draw_list[self.nodes_loaded];
            let seg = &self.segments[r.segment];
            let records = file.node_record_bytes(r.node);
            queue.write_buffer(&seg.records, r.record_offset, records);
            queued += records.len() as u64;
            if let (Some(c), Some(buf)) = (self.color, &seg.colors) {
                let attrs = file.node_attribute_bytes(r.node);
                queued += write_colors(
                    queue,
                    buf,
                    r.color_offset,
                    c,
                    attrs,
                    file.attribute_stride(),
                    &mut repacked,
                );
            }
            self.loaded_splats += u64::from(r.splat_count);
            self.nodes_loaded += 1;
        }
        queued
    }
}
