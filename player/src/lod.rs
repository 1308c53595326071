//! Level of detail within budgets: each frame [`Lod::select`] chooses the
//! nodes to draw by their projected geometric error, under a splat budget and
//! a GPU memory budget, culling nodes outside the frustum (the rule is the
//! pure function [`crate::select::select`]; this module owns the streaming
//! around it: residency, the loader, uploads, eviction); a loader thread
//! reads the wanted nodes' bytes from the mapped file (off the render thread,
//! by priority) and [`Lod::pump`] uploads them where the queue is, evicting
//! the least recently used nodes that are not drawn.
//!
//! The rule is chosen by [`LodOptions::level`] ([`Policy`]): the level of
//! detail within the budgets, or one level's cut whole (`--level L`), which
//! must fit in `--vram` as a whole ([`level_vram`]); both stream, draw and
//! colour the same way, so window, headless and the quality harness share
//! one draw path.
//!
//! Refinement is by replacement: a node's visible children replace it only
//! once all of them are resident, so streaming never opens holes; the
//! resident nodes always form a tree hanging from the root (a node is
//! evicted only when none of its children is resident).

use crate::layout::{ATTR_CLASSIFICATION, ATTR_INTENSITY, ATTR_RGBA, AttrLayout};
use crate::render::{ColorMode, Globals, NodeUniforms, Shared, Style};
use crate::select::{Budgets, Policy, SelectCamera, SelectNode, Selection};
use crate::{Camera, CutTooLarge, Gpu, LoaderError, OptionError, PlayerError, Warning};
use glam::Vec3;
use octasplat_format::{
    AttrType, MappedSplatFile, NodeRecord, RECORD_BYTES, SplatFile, UpAxis, attr,
};
use std::collections::VecDeque;
use std::path::Path;
use std::sync::Arc;
use std::sync::mpsc;
use std::time::Duration;

/// Default screen-space error threshold in pixels: a node is refined while its
/// geometric error projects to more than this.
pub const DEFAULT_SSE_PX: f32 = 1.5;
/// Default bytes uploaded per window frame while streaming.
pub const DEFAULT_UPLOAD_BYTES_PER_FRAME: u64 = 32 << 20;
/// Default number of node reads queued on the loader thread at once.
pub const DEFAULT_MAX_IN_FLIGHT: usize = 16;

/// The kind of adapter, which sets the default budgets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdapterClass {
    /// A CPU rasterizer (lavapipe, llvmpipe, WARP).
    Cpu,
    /// An integrated GPU.
    Integrated,
    /// A discrete GPU.
    Discrete,
    /// Virtual or unknown.
    Other,
}

impl AdapterClass {
    /// The class of an adapter.
    pub fn of(info: &wgpu::AdapterInfo) -> Self {
        match info.device_type {
            wgpu::DeviceType::Cpu => Self::Cpu,
            wgpu::DeviceType::IntegratedGpu => Self::Integrated,
            wgpu::DeviceType::DiscreteGpu => Self::Discrete,
            _ => Self::Other,
        }
    }

    /// Default splat budget: CPU 1 M, integrated 4 M, discrete 16 M, other 1 M.
    pub fn default_budget(self) -> u64 {
        match self {
            Self::Cpu | Self::Other => 1_000_000,
            Self::Integrated => 4_000_000,
            Self::Discrete => 16_000_000,
        }
    }
}

/// Default GPU memory budget for a splat budget: three times the bytes of
/// `budget` splats (the drawn nodes, their resident ancestors, about 1/3
/// more, and room for the LRU cache), at least 64 MiB, at most half of
/// `max_buffer_size` × 16.
pub fn default_vram(budget: u64, bytes_per_splat: u64, max_buffer_size: u64) -> u64 {
    (budget.saturating_mul(bytes_per_splat).saturating_mul(3))
        .max(64 << 20)
        .min(max_buffer_size.saturating_mul(8))
}

/// Options of a [`Lod`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LodOptions {
    /// Most splats drawn per frame (`None`: [`AdapterClass::default_budget`]).
    /// The root is drawn even when it alone exceeds the budget.
    pub budget: Option<u64>,
    /// GPU memory for resident nodes, bytes (`None`: [`default_vram`]).
    pub vram: Option<u64>,
    /// Screen-space error threshold, pixels.
    pub sse_px: f32,
    /// Draw this level's cut whole ([`Policy::Level`]; `--level`) instead of
    /// the level of detail within the budgets (`None`). The cut must fit in
    /// `vram` as a whole ([`level_vram`]); `budget` must be `None` and
    /// `sse_px` is not used.
    pub level: Option<u8>,
    /// Colour mode (`None`: [`default_color_mode`]).
    pub color: Option<ColorMode>,
    /// Node reads queued on the loader thread at once.
    pub max_in_flight: usize,
    /// Testing: the loader thread sleeps this long per node (a slow disk).
    pub loader_delay: Duration,
}

impl LodOptions {
    /// The options that draw `level_cut(level)` whole, otherwise the defaults.
    pub fn level(level: u8) -> Self {
        Self {
            level: Some(level),
            ..Self::default()
        }
    }

    /// The selection rule of these options.
    pub fn policy(&self) -> Policy {
        match self.level {
            Some(level) => Policy::Level { level },
            None => Policy::Budgets,
        }
    }
}

/// The per-node overhead a whole level's cut may take when no `--vram` is
/// given: 1 GiB (3 276 nodes at [`CPU_NODE_OVERHEAD_BYTES`] on a CPU
/// adapter, 262 144 on a GPU).
pub const DEFAULT_CUT_OVERHEAD_CAP: u64 = 1 << 30;

/// The GPU memory budget for drawing `cut` (level `level`'s, from
/// [`crate::select::level_cut`]) whole with `node_overhead` bytes charged per
/// node: what it needs ([`crate::select::level_fit`]). Refused, naming the
/// figures, when that is more than `vram` or, without `vram`, when its
/// per-node overhead alone passes [`DEFAULT_CUT_OVERHEAD_CAP`] (a cut of 10⁵
/// one-splat nodes would take tens of GiB on lavapipe). Nothing of a cut is
/// ever dropped to fit.
pub fn level_vram(
    nodes: &[SelectNode],
    cut: &[u32],
    level: u8,
    node_overhead: u64,
    vram: Option<u64>,
    file: &Path,
) -> Result<u64, CutTooLarge> {
    let cost = crate::select::level_fit(nodes, cut, node_overhead);
    let need = cost.total_bytes();
    let overhead = need - cost.data_bytes;
    let refused = match vram {
        Some(v) => need > v,
        None => overhead > DEFAULT_CUT_OVERHEAD_CAP,
    };
    if refused {
        return Err(CutTooLarge {
            file: file.to_path_buf(),
            level,
            nodes: cost.nodes,
            splats: cost.splats,
            data_bytes: cost.data_bytes,
            node_overhead,
            vram: vram.unwrap_or(cost.data_bytes.saturating_add(DEFAULT_CUT_OVERHEAD_CAP)),
            default_vram: vram.is_none(),
        });
    }
    Ok(vram.unwrap_or(need))
}

impl Default for LodOptions {
    fn default() -> Self {
        Self {
            budget: None,
            vram: None,
            sse_px: DEFAULT_SSE_PX,
            level: None,
            color: None,
            max_in_flight: DEFAULT_MAX_IN_FLIGHT,
            loader_delay: Duration::ZERO,
        }
    }
}

/// What the last [`Lod::select`] and the uploads so far did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LodStats {
    /// Nodes drawn.
    pub drawn_nodes: usize,
    /// Splats drawn.
    pub drawn_splats: u64,
    /// Nodes skipped because they lie outside the frustum (children of
    /// refined nodes, or the root).
    pub culled_nodes: usize,
    /// Nodes the selection wants that are not resident yet.
    pub wanted_missing: usize,
    /// Resident nodes.
    pub resident_nodes: usize,
    /// Bytes of the resident nodes' GPU buffers.
    pub resident_bytes: u64,
    /// Bytes of the nodes the selection wants (drawn, ancestors, loading).
    pub working_set_bytes: u64,
    /// Node reads queued on the loader thread or waiting for upload.
    pub in_flight: usize,
    /// Bytes uploaded since the start.
    pub uploaded_bytes: u64,
    /// Nodes uploaded since the start.
    pub uploaded_nodes: u64,
    /// Nodes evicted since the start.
    pub evicted_nodes: u64,
}

struct GpuNode {
    records: wgpu::Buffer,
    colors: Option<wgpu::Buffer>,
    bind_group: wgpu::BindGroup,
    bytes: u64,
    last_used: u64,
    resident_children: u32,
}

/// A file streamed within budgets; see the module docs.
pub struct Lod {
    mapped: Arc<MappedSplatFile>,
    table: Vec<SelectNode>,
    parent: Vec<u32>,
    attrs: Option<AttrSource>,
    shared: Arc<Shared>,
    /// How splats are coloured (the C key cycles; default [`default_color_mode`]).
    pub color_mode: ColorMode,
    /// Splat budget in force.
    pub budget: u64,
    /// GPU memory budget in force, bytes.
    pub vram: u64,
    /// Screen-space error threshold in force, pixels.
    pub sse_px: f32,
    /// The selection rule ([`LodOptions::level`]).
    pub policy: Policy,
    /// Under [`Policy::Level`], its cut (ascending); else empty.
    cut: Vec<u32>,
    /// Bytes charged per node beyond its data ([`node_overhead_bytes`]).
    pub overhead: u64,
    max_in_flight: usize,
    gpu_nodes: Vec<Option<GpuNode>>,
    /// `resident[i]`: `gpu_nodes[i]` is some (what the selection reads).
    resident: Vec<bool>,
    requested: Vec<bool>,
    wanted_frame: Vec<u64>,
    resident_list: Vec<u32>,
    frame: u64,
    selection: Selection,
    to_loader: Option<mpsc::Sender<u32>>,
    from_loader: mpsc::Receiver<Loaded>,
    /// Nodes whose data failed [`SplatFile::check_node`]: never uploaded nor
    /// requested again; their parents are drawn instead.
    damaged: Vec<bool>,
    damaged_list: Vec<usize>,
    warnings: Vec<Warning>,
    loader: Option<std::thread::JoinHandle<()>>,
    loading: usize,
    ready: VecDeque<(u32, Option<Decoded>)>,
    stats: LodStats,
    repacked: Vec<u8>,
    /// Bounds of all nodes (local frame).
    pub bounds: (Vec3, Vec3),
    /// The file's up axis.
    pub up_axis: UpAxis,
    /// World = origin + local.
    pub origin: [f64; 3],
    /// Top of the `intensity` ramp ([`intensity_max`]).
    pub intensity_max: f32,
}

const NO_PARENT: u32 = u32::MAX;

/// A node the loader has read: its index and whether it verified.
type Loaded = (u32, Result<Option<Decoded>, octasplat_format::FormatError>);
/// A packed node's records and attribute records, decoded on the loader thread
/// (a raw node's are uploaded straight from the mapping: `None`).
type Decoded = (Vec<u8>, Vec<u8>);

/// GPU memory charged per resident node beyond its vertex data: its uniform
/// buffer, bind group and the driver's per-buffer overhead. It bounds the
/// number of resident nodes (a file of millions of one-splat nodes cannot
/// create millions of buffers).
pub const NODE_OVERHEAD_BYTES: u64 = 4096;

/// [`NODE_OVERHEAD_BYTES`] on a CPU adapter: Mesa's lavapipe spends about
/// 290 KiB of host memory on every draw call while a frame is rendered (and
/// about 3 ms), whatever the node's size (measured with heaptrack over 4 096
/// one-splat nodes: nine 32 KiB blocks per draw in its queue thread), so a
/// node costs that much beyond its records; charged against `--vram`, it
/// bounds the draws of a frame, and so the player's memory, for files of
/// millions of tiny nodes.
pub const CPU_NODE_OVERHEAD_BYTES: u64 = 320 << 10;

/// The memory charged per node beyond its data on an adapter of `class`
/// ([`CPU_NODE_OVERHEAD_BYTES`] on a CPU adapter, else [`NODE_OVERHEAD_BYTES`]).
pub fn node_overhead_bytes(class: AdapterClass) -> u64 {
    match class {
        AdapterClass::Cpu => CPU_NODE_OVERHEAD_BYTES,
        _ => NODE_OVERHEAD_BYTES,
    }
}

/// How a file's attributes reach the GPU.
#[derive(Clone, Copy, Debug)]
struct AttrSource {
    /// The layout of the buffer on the GPU.
    gpu: AttrLayout,
    /// The attributes' offsets in the file's records (stride = the file's).
    file: AttrLayout,
    /// Upload the file's bytes unchanged (else repack to [`AttrLayout::REPACKED`]).
    direct: bool,
}

fn attr_source(file: &SplatFile<'_>) -> Option<AttrSource> {
    let find = |name: &str, ty: AttrType, count: u8| {
        file.attribute(name)
            .filter(|a| a.ty == ty && a.count == count)
            .map(|a| a.offset as u64)
    };
    let rgba = find(attr::RGBA8, AttrType::U8, 4);
    let intensity = find(attr::INTENSITY, AttrType::U16, 1);
    let class = find(attr::CLASSIFICATION, AttrType::U8, 1);
    let mask = rgba.map_or(0, |_| ATTR_RGBA)
        | intensity.map_or(0, |_| ATTR_INTENSITY)
        | class.map_or(0, |_| ATTR_CLASSIFICATION);
    if mask == 0 {
        return None;
    }
    let file_layout = AttrLayout {
        stride: file.attribute_stride() as u64,
        rgba: rgba.unwrap_or(0),
        intensity: intensity.unwrap_or(0),
        classification: class.unwrap_or(0),
        mask,
    };
    let direct = file_layout.is_direct();
    Some(AttrSource {
        gpu: if direct {
            file_layout
        } else {
            AttrLayout {
                mask,
                ..AttrLayout::REPACKED
            }
        },
        file: file_layout,
        direct,
    })
}

/// The default colour: `rgb` when the file has `rgba8`; else `elevation` for
/// georeferenced lidar (z-up, and an origin more than 10 km from zero or a
/// `crs` in the metadata); else `none` (lit grey).
pub fn default_color_mode(file: &SplatFile<'_>) -> ColorMode {
    if file.attribute(attr::RGBA8).is_some() {
        return ColorMode::Rgb;
    }
    let o = file.origin();
    let far = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt() > 1e4;
    let crs = file.metadata().contains("\"crs\"");
    if file.up_axis() == UpAxis::PosZ && (far || crs) {
        ColorMode::Elevation
    } else {
        ColorMode::None
    }
}

/// What a session needs of a file, validated once: the mapped file with its
/// layout (node table, block ranges: [`MappedSplatFile`]), the parents and
/// the attribute layout.
pub struct FileIndex {
    mapped: Arc<MappedSplatFile>,
    parent: Vec<u32>,
    attrs: Option<AttrSource>,
    /// Bounds of all nodes (local frame).
    pub bounds: (Vec3, Vec3),
    /// The file's up axis.
    pub up_axis: UpAxis,
    /// World = origin + local.
    pub origin: [f64; 3],
    /// The default colour mode ([`default_color_mode`]).
    pub color_mode: ColorMode,
    /// Top of the `intensity` ramp ([`intensity_max`]).
    pub intensity_max: f32,
    /// The file's name in messages.
    pub name: String,
    /// The scanner positions its metadata records ([`crate::camera::scanners_of`];
    /// the error when its list is damaged).
    pub scanners: Result<Vec<crate::camera::Scanner>, String>,
}

/// The top of the intensity ramp: the 99th percentile of the root node's
/// `intensity` values (the root is a spread sample of the whole model), at
/// least 1; 65 535 without intensities. Lidar intensities rarely use the
/// u16 range (Autzen: 0..~700), so a fixed 0..65 535 ramp shows black.
pub fn intensity_max(file: &SplatFile<'_>) -> f32 {
    let Some(a) = file
        .attribute(attr::INTENSITY)
        .filter(|a| a.ty == AttrType::U16 && a.count == 1)
    else {
        return 65535.0;
    };
    // Raw or packed (decoded); a root that does not decode is reported by the
    // loader when it is checked, and the ramp falls back to the full range.
    let Ok(root) = file.node_decoded(0) else {
        return 65535.0;
    };
    let stride = file.attribute_stride();
    let mut v: Vec<u16> = root
        .attributes
        .chunks_exact(stride)
        .map(|r| u16::from_le_bytes([r[a.offset], r[a.offset + 1]]))
        .collect();
    let n = v.len();
    if n == 0 {
        return 65535.0;
    }
    v.sort_unstable();
    f32::from(v[(n - 1) * 99 / 100]).max(1.0)
}

impl FileIndex {
    /// The node table as the selection sees it ([`crate::select::node_table`],
    /// with the attribute stride on the GPU).
    pub fn select_nodes(&self) -> Vec<SelectNode> {
        crate::select::node_table(self.mapped.nodes(), self.attrs.map(|a| a.gpu.stride))
    }

    /// Bytes per splat on the GPU: the record and its attributes.
    pub fn bytes_per_splat(&self) -> u64 {
        RECORD_BYTES as u64 + self.attrs.map_or(0, |a| a.gpu.stride)
    }

    /// The mapped file.
    pub fn mapping(&self) -> Arc<MappedSplatFile> {
        self.mapped.clone()
    }

    /// Map and validate `path` (once).
    pub fn open(path: &std::path::Path) -> Result<Self, PlayerError> {
        let mapped = MappedSplatFile::open(path).map_err(|source| PlayerError::File {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_mapped(Arc::new(mapped), &path.display().to_string())
    }

    /// The index of the validated `mapped` file.
    pub fn from_mapped(mapped: Arc<MappedSplatFile>, name: &str) -> Result<Self, PlayerError> {
        let file = &mapped.file();
        if file.nodes().is_empty() || file.splat_count() == 0 {
            return Err(PlayerError::Empty {
                path: mapped.path().to_path_buf(),
            });
        }
        let parent = file
            .parents()
            .into_iter()
            .map(|p| p.unwrap_or(NO_PARENT))
            .collect();
        let (bmin, bmax) = file.bounds();
        Ok(Self {
            parent,
            attrs: attr_source(file),
            bounds: (Vec3::from(bmin), Vec3::from(bmax)),
            up_axis: file.up_axis(),
            origin: file.origin(),
            color_mode: default_color_mode(file),
            intensity_max: intensity_max(file),
            name: name.to_string(),
            scanners: crate::camera::scanners_of(file.metadata()),
            mapped: mapped.clone(),
        })
    }
}

impl Lod {
    /// Stream the validated `mapped` file on `gpu`. `name` names the file in
    /// messages.
    pub fn new(
        gpu: &Gpu,
        shared: Arc<Shared>,
        mapped: Arc<MappedSplatFile>,
        name: &str,
        opts: LodOptions,
    ) -> Result<Self, PlayerError> {
        let index = FileIndex::from_mapped(mapped, name)?;
        Self::with_index(gpu, shared, index, opts)
    }

    /// Stream the file of `index` (parsed once, see [`FileIndex`]) on `gpu`.
    pub fn with_index(
        gpu: &Gpu,
        shared: Arc<Shared>,
        index: FileIndex,
        opts: LodOptions,
    ) -> Result<Self, PlayerError> {
        let FileIndex {
            mapped,
            parent,
            attrs,
            bounds,
            up_axis,
            origin,
            color_mode,
            intensity_max,
            name: _,
            scanners: _,
        } = index;
        let path = mapped.path().to_path_buf();
        let limits = gpu.device.limits();
        let bytes_per_splat = RECORD_BYTES as u64 + attrs.map_or(0, |a| a.gpu.stride);
        for i in 0..mapped.node_count() {
            let b = (mapped.node_splats(i) * RECORD_BYTES) as u64;
            if b > limits.max_buffer_size {
                return Err(PlayerError::NodeTooLarge {
                    file: path,
                    node: i,
                    bytes: b,
                    limit: limits.max_buffer_size,
                });
            }
        }
        let class = AdapterClass::of(&gpu.adapter.get_info());
        let table = crate::select::node_table(mapped.nodes(), attrs.map(|a| a.gpu.stride));
        let overhead = node_overhead_bytes(class);
        let policy = opts.policy();
        let (budget, vram, cut) = match policy {
            Policy::Level { level } => {
                if opts.budget.is_some() {
                    return Err(OptionError::BudgetWithLevel(level).into());
                }
                let cut = crate::select::level_cut(&table, level);
                let vram = level_vram(&table, &cut, level, overhead, opts.vram, &path)?;
                let splats = crate::select::level_fit(&table, &cut, overhead).splats;
                (splats.max(1), vram, cut)
            }
            Policy::Budgets => {
                let budget = opts.budget.unwrap_or(class.default_budget()).max(1);
                let vram = opts.vram.unwrap_or_else(|| {
                    default_vram(budget, bytes_per_splat, limits.max_buffer_size)
                });
                (budget, vram, Vec::new())
            }
        };
        let (req_tx, req_rx) = mpsc::channel::<u32>();
        let (done_tx, done_rx) = mpsc::channel::<Loaded>();
        let m = mapped.clone();
        let delay = opts.loader_delay;
        let loader = std::thread::Builder::new()
            .name("octaplay-loader".into())
            .spawn(move || {
                for i in req_rx {
                    // Checking reads (faults in) every page of the node, here, not on the
                    // render thread; bytes changed since they were validated (the file
                    // shrank) fail the checksum.
                    // A packed node is decoded here too, off the render thread.
                    let packed = m.is_packed(i as usize);
                    let check = m.checked_node(i as usize).map(|d| {
                        packed.then(|| (d.record_bytes().to_vec(), d.attributes.into_owned()))
                    });
                    if !delay.is_zero() {
                        std::thread::sleep(delay);
                    }
                    if done_tx.send((i, check)).is_err() {
                        break;
                    }
                }
            })
            .map_err(|e| PlayerError::Loader {
                file: path.clone(),
                source: LoaderError::Spawn(e),
            })?;
        let n = mapped.node_count();
        Ok(Self {
            mapped,
            table,
            parent,
            attrs,
            shared,
            color_mode: opts.color.unwrap_or(color_mode),
            budget,
            vram,
            sse_px: opts.sse_px,
            policy,
            cut,
            overhead,
            max_in_flight: opts.max_in_flight.max(1),
            gpu_nodes: (0..n).map(|_| None).collect(),
            resident: vec![false; n],
            requested: vec![false; n],
            damaged: vec![false; n],
            damaged_list: Vec::new(),
            warnings: Vec::new(),
            wanted_frame: vec![0; n],
            resident_list: Vec::new(),
            frame: 0,
            selection: Selection::default(),
            to_loader: Some(req_tx),
            from_loader: done_rx,
            loader: Some(loader),
            loading: 0,
            ready: VecDeque::new(),
            stats: LodStats::default(),
            repacked: Vec::new(),
            bounds,
            up_axis,
            origin,
            intensity_max,
        })
    }

    /// Statistics of the last selection and uploads.
    pub fn stats(&self) -> LodStats {
        let mut s = self.stats;
        s.resident_nodes = self.resident_list.len();
        s.in_flight = self.loading + self.ready.len();
        s
    }

    /// Under [`Policy::Level`], the level's cut (ascending node indices),
    /// which is wanted and drawn whole; empty under [`Policy::Budgets`].
    pub fn cut(&self) -> &[u32] {
        &self.cut
    }

    /// Splats of [`Lod::cut`].
    pub fn cut_splats(&self) -> u64 {
        self.cut
            .iter()
            .map(|&i| self.mapped.node_splats(i as usize) as u64)
            .sum()
    }

    /// The nodes the last [`Lod::select`] chose to draw.
    pub fn draw_list(&self) -> &[u32] {
        &self.selection.draw
    }

    /// The last [`Lod::select`]'s whole selection (what was drawn, wanted,
    /// touched; see [`crate::select::select`]).
    pub fn selection(&self) -> &Selection {
        &self.selection
    }

    /// The node table as the selection sees it.
    pub fn select_nodes(&self) -> &[SelectNode] {
        &self.table
    }

    /// The budgets the selection keeps within.
    pub fn budgets(&self) -> Budgets {
        Budgets {
            splats: self.budget,
            bytes: self.vram,
            node_overhead: self.overhead,
            sse_px: self.sse_px,
        }
    }

    /// The file's node table.
    pub fn nodes(&self) -> &[NodeRecord] {
        self.mapped.nodes()
    }

    /// Whether node `i` is on the GPU.
    pub fn is_resident(&self, i: usize) -> bool {
        self.gpu_nodes.get(i).is_some_and(Option::is_some)
    }

    /// The attribute buffer layout on the GPU, when the file has any of
    /// `rgba8`, `intensity`, `classification`.
    pub fn attr_layout(&self) -> Option<AttrLayout> {
        self.attrs.map(|a| a.gpu)
    }

    /// The unit up vector for elevation (the file's up axis, +Y when unknown).
    pub fn up_vector(&self) -> Vec3 {
        self.up_axis.vector().map_or(Vec3::Y, Vec3::from)
    }

    /// Whether everything the last selection wanted is resident and nothing
    /// is loading: the image will not change until the camera moves.
    pub fn converged(&self) -> bool {
        self.stats.wanted_missing == 0 && self.loading == 0 && self.ready.is_empty()
    }

    fn node_bytes(&self, i: usize) -> (u64, u64) {
        let n = self.mapped.node_splats(i) as u64;
        let c = self
            .attrs
            .map_or(0, |a| (n * a.gpu.stride).next_multiple_of(4));
        (n * RECORD_BYTES as u64, c)
    }

    fn bytes(&self, i: usize) -> u64 {
        let (r, c) = self.node_bytes(i);
        r + c + self.overhead
    }

    /// Choose the nodes to draw from `camera` for a viewport `height_px`
    /// pixels high at `aspect` (width / height) ([`crate::select::select`]
    /// over the resident nodes), and queue reads of the wanted nodes that are
    /// not resident, highest screen-space error (then nearest) first.
    pub fn select(&mut self, camera: &Camera, aspect: f32, height_px: u32) {
        self.frame += 1;
        let (uploaded_bytes, uploaded_nodes, evicted_nodes) = (
            self.stats.uploaded_bytes,
            self.stats.uploaded_nodes,
            self.stats.evicted_nodes,
        );
        let view = SelectCamera::new(camera, aspect, height_px, self.bounds);
        let budgets = self.budgets();
        match self.policy {
            Policy::Budgets => crate::select::select_into(
                &self.table,
                &view,
                &budgets,
                &self.resident,
                &self.damaged,
                &mut self.selection,
            ),
            Policy::Level { .. } => crate::select::select_cut_into(
                &self.table,
                &view,
                &self.cut,
                self.overhead,
                &self.resident,
                &self.damaged,
                &mut self.selection,
            ),
        }
        let f = self.frame;
        for &i in &self.selection.touched {
            if let Some(g) = &mut self.gpu_nodes[i as usize] {
                g.last_used = f;
            }
        }
        for w in &self.selection.wanted {
            self.wanted_frame[w.node as usize] = f;
        }
        let sel = &self.selection;
        self.stats = LodStats {
            uploaded_bytes,
            uploaded_nodes,
            evicted_nodes,
            drawn_nodes: sel.draw.len(),
            drawn_splats: sel.drawn_splats,
            culled_nodes: sel.culled_nodes,
            wanted_missing: sel.wanted.len(),
            working_set_bytes: sel.working_set_bytes,
            ..Default::default()
        };
        // Queue reads in the selection's order (highest error first, then nearest).
        let free = self
            .max_in_flight
            .saturating_sub(self.loading + self.ready.len());
        let reqs: Vec<u32> = sel
            .wanted
            .iter()
            .filter(|w| !self.requested[w.node as usize])
            .take(free)
            .map(|w| w.node)
            .collect();
        for i in reqs {
            if let Some(tx) = &self.to_loader
                && tx.send(i).is_ok()
            {
                self.requested[i as usize] = true;
                self.loading += 1;
            }
        }
        self.stats.resident_bytes = self.resident_bytes();
    }

    fn resident_bytes(&self) -> u64 {
        self.resident_list
            .iter()
            .filter_map(|&i| self.gpu_nodes[i as usize].as_ref())
            .map(|g| g.bytes)
            .sum()
    }

    /// Evict least recently used resident nodes that this frame neither
    /// draws nor wants and that have no resident children, until `extra`
    /// more bytes fit in the budget (or nothing more can go).
    fn make_room(&mut self, extra: u64, resident: &mut u64) {
        while *resident + extra > self.vram {
            let victim = self
                .resident_list
                .iter()
                .enumerate()
                .filter(|&(_, &i)| i != 0)
                .filter_map(|(k, &i)| {
                    let g = self.gpu_nodes[i as usize].as_ref()?;
                    (g.resident_children == 0 && g.last_used < self.frame).then_some((
                        g.last_used,
                        std::cmp::Reverse(i),
                        k,
                    ))
                })
                .min();
            let Some((_, std::cmp::Reverse(i), k)) = victim else {
                return;
            };
            self.resident_list.swap_remove(k);
            if let Some(g) = self.gpu_nodes[i as usize].take() {
                *resident -= g.bytes;
            }
            self.resident[i as usize] = false;
            let p = self.parent[i as usize];
            if p != NO_PARENT
                && let Some(pg) = &mut self.gpu_nodes[p as usize]
            {
                pg.resident_children -= 1;
            }
            self.stats.evicted_nodes += 1;
        }
    }

    /// Take the nodes the loader has read and upload them, at most about
    /// `upload_bytes` this call (at least one node). With `wait`, block until
    /// at least one read is done when some are pending. The caller submits.
    pub fn pump(&mut self, gpu: &Gpu, upload_bytes: u64, wait: bool) -> Result<u64, PlayerError> {
        loop {
            let got = if wait && self.ready.is_empty() && self.loading > 0 {
                let waited = Duration::from_secs(30);
                self.from_loader
                    .recv_timeout(waited)
                    .map_err(|_| PlayerError::Loader {
                        file: self.mapped.path().to_path_buf(),
                        source: LoaderError::Stopped {
                            pending: self.loading,
                            waited_s: waited.as_secs(),
                        },
                    })
                    .map(Some)?
            } else {
                self.from_loader.try_recv().ok()
            };
            match got {
                Some((i, Ok(decoded))) => {
                    self.loading -= 1;
                    self.ready.push_back((i, decoded));
                }
                Some((i, Err(e))) => {
                    self.loading -= 1;
                    self.requested[i as usize] = false;
                    self.damaged_node(i as usize, e)?;
                }
                None => break,
            }
        }
        let mut uploaded = 0u64;
        let mut resident = self.resident_bytes();
        while uploaded < upload_bytes.max(1) {
            let Some((i, decoded)) = self.ready.pop_front() else {
                break;
            };
            let i = i as usize;
            self.requested[i] = false;
            let p = self.parent[i];
            // The level of detail keeps the resident nodes a tree hanging from the
            // root; a level's cut is resident without its ancestors.
            let orphan =
                self.policy == Policy::Budgets && p != NO_PARENT && !self.is_resident(p as usize);
            if self.is_resident(i) || orphan {
                continue;
            }
            let bytes = self.bytes(i);
            self.make_room(bytes, &mut resident);
            if resident + bytes > self.vram && i != 0 && self.wanted_frame[i] < self.frame {
                // Stale (not wanted now) and no room: drop it.
                continue;
            }
            let g = self.upload_node(gpu, i, decoded.as_ref())?;
            resident += g.bytes;
            uploaded += g.bytes;
            let mut g = g;
            g.resident_children = self.nodes()[i]
                .children()
                .filter(|&c| self.is_resident(c))
                .count() as u32;
            self.gpu_nodes[i] = Some(g);
            self.resident[i] = true;
            self.resident_list.push(i as u32);
            if p != NO_PARENT
                && let Some(pg) = &mut self.gpu_nodes[p as usize]
            {
                pg.resident_children += 1;
            }
            self.stats.uploaded_bytes += bytes;
            self.stats.uploaded_nodes += 1;
        }
        self.stats.resident_bytes = resident;
        if uploaded > 0 {
            // What was uploaded came from the mapped file: is it still the file?
            self.intact()?;
        }
        Ok(uploaded)
    }

    /// An error naming the file if it shrank while being read.
    pub(crate) fn intact(&self) -> Result<(), PlayerError> {
        self.mapped
            .check_intact()
            .map_err(|source| PlayerError::File {
                path: self.mapped.path().to_path_buf(),
                source,
            })
    }

    /// Node `i` failed verification: report it once and never load it (its
    /// parent stays drawn). The root has no parent: that is an error, as is a
    /// file that shrank while being read (the real cause of the failure).
    fn damaged_node(
        &mut self,
        i: usize,
        e: octasplat_format::FormatError,
    ) -> Result<(), PlayerError> {
        self.intact()?;
        if i == 0 {
            return Err(PlayerError::File {
                path: self.mapped.path().to_path_buf(),
                source: e,
            });
        }
        if !self.damaged[i] {
            self.damaged[i] = true;
            self.damaged_list.push(i);
            self.warnings.push(Warning::DamagedNode {
                file: self.mapped.path().to_path_buf(),
                node: i,
                level: self.nodes()[i].level,
                error: e,
            });
        }
        Ok(())
    }

    /// The nodes found damaged so far (in the order found), each reported
    /// once in [`Lod::take_warnings`].
    pub fn damaged_nodes(&self) -> &[usize] {
        &self.damaged_list
    }

    /// The warnings since the last call (damaged nodes, each once), for the
    /// caller to show.
    pub fn take_warnings(&mut self) -> Vec<Warning> {
        std::mem::take(&mut self.warnings)
    }

    /// The file streamed.
    pub fn path(&self) -> &Path {
        self.mapped.path()
    }

    fn upload_node(
        &mut self,
        gpu: &Gpu,
        i: usize,
        decoded: Option<&Decoded>,
    ) -> Result<GpuNode, PlayerError> {
        let device = &gpu.device;
        let (r, c) = self.node_bytes(i);
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let records = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("node records"),
            size: r.max(4),
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let colors = self.attrs.map(|_| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("node colours"),
                size: c.max(4),
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        });
        use wgpu::util::DeviceExt;
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("node uniforms"),
            contents: bytemuck::bytes_of(&NodeUniforms::of(&self.nodes()[i])),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(PlayerError::OutOfMemory {
                file: self.mapped.path().to_path_buf(),
                node: i,
                node_bytes: r + c + self.overhead,
                resident_bytes: self.resident_bytes(),
                vram: self.vram,
                source: e,
            });
        }
        let bind_group = self.shared.node_bind_group(device, &uniforms);
        let count = self.mapped.node_splats(i);
        let mapped = &self.mapped;
        let (record_bytes, attribute_bytes) = match decoded {
            Some((r, a)) => (r.as_slice(), a.as_slice()),
            None => (mapped.node_record_bytes(i), mapped.node_attribute_bytes(i)),
        };
        gpu.queue.write_buffer(&records, 0, record_bytes);
        if let (Some(a), Some(buf)) = (self.attrs, &colors) {
            let src = attribute_bytes;
            let data: &[u8] = if a.direct {
                src
            } else {
                let f = a.file;
                self.repacked.clear();
                self.repacked.resize(count * 8, 0);
                for (rec, out) in src
                    .chunks_exact(self.mapped.attribute_stride())
                    .zip(self.repacked.chunks_exact_mut(8))
                {
                    if f.mask & ATTR_RGBA != 0 {
                        let o = f.rgba as usize;
                        out[0..4].copy_from_slice(&rec[o..o + 4]);
                    }
                    if f.mask & ATTR_INTENSITY != 0 {
                        let o = f.intensity as usize;
                        out[4..6].copy_from_slice(&rec[o..o + 2]);
                    }
                    if f.mask & ATTR_CLASSIFICATION != 0 {
                        out[6] = rec[f.classification as usize];
                    }
                }
                &self.repacked
            };
            // write_buffer wants a multiple of 4 bytes.
            let whole = data.len() / 4 * 4;
            gpu.queue.write_buffer(buf, 0, &data[..whole]);
            if whole < data.len() {
                let mut tail = [0u8; 4];
                tail[..data.len() - whole].copy_from_slice(&data[whole..]);
                gpu.queue.write_buffer(buf, whole as u64, &tail);
            }
        }
        Ok(GpuNode {
            records,
            colors,
            bind_group,
            bytes: r + c + self.overhead,
            last_used: self.wanted_frame[i],
            resident_children: 0,
        })
    }

    /// Select, then load until converged ([`Lod::converged`]), waiting for
    /// the loader: what a deterministic still image needs.
    pub fn converge(
        &mut self,
        gpu: &Gpu,
        camera: &Camera,
        aspect: f32,
        height_px: u32,
    ) -> Result<(), PlayerError> {
        const MOST_SELECTIONS: usize = 1_000_000;
        for _ in 0..MOST_SELECTIONS {
            self.select(camera, aspect, height_px);
            if self.converged() {
                return Ok(());
            }
            self.pump(gpu, u64::MAX, true)?;
            gpu.queue.submit([]);
        }
        Err(PlayerError::NotConverged {
            file: self.mapped.path().to_path_buf(),
            selections: MOST_SELECTIONS,
            wanted_missing: self.stats.wanted_missing,
            in_flight: self.loading + self.ready.len(),
        })
    }

    /// The uniforms of a frame of this file for `camera` at `aspect` in
    /// `style`: the colour mode, the attributes present, the elevation ramp
    /// over the bounds and the intensity ramp (what window and headless
    /// both draw with).
    pub fn globals(&self, camera: &Camera, aspect: f32, style: &Style) -> Globals {
        let mask = self.attr_layout().map_or(0, |a| a.mask);
        Globals::new(camera, aspect, self.bounds, style)
            .with_color(self.color_mode, mask, self.up_vector(), self.bounds)
            .with_intensity_max(self.intensity_max)
    }

    /// Draw the nodes the last [`Lod::select`] chose with `renderer`
    /// (preparing the attribute pipeline the file needs); the caller has
    /// written the uniforms. Returns the nodes drawn.
    pub fn draw(
        &self,
        renderer: &crate::render::Renderer,
        device: &wgpu::Device,
        pass: &mut wgpu::RenderPass<'_>,
    ) -> usize {
        let colored = match self.attr_layout() {
            Some(a) => {
                renderer.begin_splats_attrs(device, pass, a);
                true
            }
            None => {
                renderer.begin_splats(pass);
                false
            }
        };
        let mut drawn = 0;
        for &i in &self.selection.draw {
            let Some(g) = &self.gpu_nodes[i as usize] else {
                continue;
            };
            pass.set_vertex_buffer(0, g.records.slice(..));
            if colored && let Some(c) = &g.colors {
                pass.set_vertex_buffer(1, c.slice(..));
            }
            pass.set_bind_group(1, &g.bind_group, &[0]);
            pass.draw_indexed(
                0..octasplat_format::SPLAT_INDICES.len() as u32,
                0,
                0..self.mapped.node_splats(i as usize) as u32,
            );
            drawn += 1;
        }
        drawn
    }
}

impl Drop for Lod {
    fn drop(&mut self) {
        self.to_loader = None;
        if let Some(t) = self.loader.take() {
            let _ = t.join();
        }
    }
}
