//! What can go wrong in the player, one enum per operation, and the warnings
//! the library returns (it prints nothing; `octaplay` prints them).
//!
//! [`PlayerError`] is the error of every fallible call; its variants carry
//! the figures of what happened (the budget that was asked, the selections
//! made, the node that did not fit) or the typed error of the operation
//! ([`GpuError`], [`LoaderError`], [`MeshError`], [`ImageError`],
//! [`OptionError`], [`WindowError`]), never a message string.

use octasplat_format::FormatError;
use std::path::{Path, PathBuf};

/// Everything that can go wrong in the player.
#[derive(Debug, thiserror::Error)]
pub enum PlayerError {
    /// No GPU adapter at all.
    #[error("{}", crate::gpu::NO_ADAPTER_HELP)]
    NoAdapter,
    /// The adapter refused to create a device.
    #[error("could not create a GPU device: {0}")]
    Device(#[source] wgpu::RequestDeviceError),
    /// The GPU reported an error (validation, a lost device, a failed read-back).
    #[error("GPU error: {0}")]
    Gpu(#[source] GpuError),
    /// The splat file could not be opened or is malformed.
    #[error("{}", file_message(path, source))]
    File {
        /// The file.
        path: PathBuf,
        /// What the format crate found.
        #[source]
        source: FormatError,
    },
    /// The file has no splats.
    #[error("{}: the file contains no splats", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// One node alone exceeds the device's buffer limit.
    #[error(
        "{}: node {node} holds {bytes} bytes, more than the device's largest buffer ({limit} bytes)",
        file.display()
    )]
    NodeTooLarge {
        /// The file.
        file: PathBuf,
        /// Node index.
        node: usize,
        /// Bytes of the node's records.
        bytes: u64,
        /// Device limit.
        limit: u64,
    },
    /// A whole level's cut (`--level`) does not fit in the GPU memory budget.
    #[error(transparent)]
    CutTooLarge(#[from] CutTooLarge),
    /// The device ran out of memory while uploading a node, within the budget asked.
    #[error(
        "{}: the GPU ran out of memory uploading node {node} ({node_bytes} bytes) with {} MiB resident, within the {} MiB asked (--vram): use a smaller --vram or --budget: {source}",
        file.display(), resident_bytes >> 20, vram >> 20
    )]
    OutOfMemory {
        /// The file.
        file: PathBuf,
        /// The node being uploaded.
        node: usize,
        /// Its bytes, with the per-node overhead.
        node_bytes: u64,
        /// Bytes resident before it.
        resident_bytes: u64,
        /// The GPU memory budget in force.
        vram: u64,
        /// What wgpu reported.
        #[source]
        source: wgpu::Error,
    },
    /// The thread that reads and verifies nodes failed.
    #[error("{}: {source}", file.display())]
    Loader {
        /// The file.
        file: PathBuf,
        /// What happened to it.
        #[source]
        source: LoaderError,
    },
    /// Streaming did not reach a selection with every wanted node resident.
    #[error(
        "{}: the level of detail did not converge after {selections} selections ({wanted_missing} wanted nodes not resident, {in_flight} loading)",
        file.display()
    )]
    NotConverged {
        /// The file.
        file: PathBuf,
        /// Selections made.
        selections: usize,
        /// Wanted nodes still missing at the last one.
        wanted_missing: usize,
        /// Node reads in flight.
        in_flight: usize,
    },
    /// A mesh given to [`crate::Headless::render_mesh`] is inconsistent.
    #[error("bad mesh: {0}")]
    BadMesh(#[from] MeshError),
    /// Nothing loaded before rendering.
    #[error("no splat file loaded")]
    NothingLoaded,
    /// Reading or writing an image failed.
    #[error("{}: {source}", path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: ImageError,
    },
    /// An invalid option value.
    #[error(transparent)]
    BadOption(#[from] OptionError),
    /// An output file (`--dump-selection`) could not be written, or was refused.
    #[error("{0}")]
    Output(#[source] FormatError),
    /// The window system failed (no display, event loop error).
    #[error("window: {0}")]
    Window(#[from] WindowError),
}

/// A `--level` cut that needs more GPU memory than it may take: every node
/// of it is drawn or none (nothing is dropped silently).
#[derive(Debug)]
pub struct CutTooLarge {
    /// The file.
    pub file: PathBuf,
    /// The level asked for.
    pub level: u8,
    /// Nodes in its cut.
    pub nodes: usize,
    /// Splats in its cut.
    pub splats: u64,
    /// Bytes of the cut's records and attributes on the GPU.
    pub data_bytes: u64,
    /// Bytes charged per node beyond its data ([`crate::lod::node_overhead_bytes`]).
    pub node_overhead: u64,
    /// The budget, bytes.
    pub vram: u64,
    /// Whether `vram` is the default (no `--vram` given).
    pub default_vram: bool,
}

impl CutTooLarge {
    /// The bytes the cut needs: its data and every node's overhead.
    pub fn needed_bytes(&self) -> u64 {
        self.data_bytes
            .saturating_add((self.nodes as u64).saturating_mul(self.node_overhead))
    }
}

impl std::fmt::Display for CutTooLarge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let allowed = if self.default_vram {
            "the default for --level: its data and 1 GiB for the nodes' overhead; --vram sets it"
        } else {
            "--vram"
        };
        write!(
            f,
            "{}: level {} is {} nodes of {} splats; drawing them whole takes {} of GPU memory \
             ({} of splat data and {} KiB per node beyond it on this adapter), more than the {} \
             allowed ({allowed}): give a larger --vram, draw a coarser --level, or leave --level \
             out to stream the level of detail within the budgets",
            self.file.display(),
            self.level,
            self.nodes,
            self.splats,
            mib(self.needed_bytes()),
            mib(self.data_bytes),
            self.node_overhead >> 10,
            mib(self.vram),
        )
    }
}

impl std::error::Error for CutTooLarge {}

/// `bytes` in MiB with one decimal.
fn mib(bytes: u64) -> String {
    format!("{:.1} MiB", bytes as f64 / (1u64 << 20) as f64)
}

/// An error the GPU reported.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// An uncaptured device error (validation, out of memory).
    #[error("{}", uncaptured_message(.0))]
    Uncaptured(wgpu::Error),
    /// The device was lost.
    #[error(
        "the GPU device was lost ({reason:?}: {message}); the driver may have run out of memory or reset: try a smaller --vram or --budget"
    )]
    Lost {
        /// Why.
        reason: wgpu::DeviceLostReason,
        /// The driver's words.
        message: String,
    },
    /// Waiting for the device failed.
    #[error("{0}")]
    Poll(#[from] wgpu::PollError),
    /// Mapping the read-back buffer failed.
    #[error("{0}")]
    Map(#[from] wgpu::BufferAsyncError),
    /// The mapped read-back buffer could not be read.
    #[error("{0}")]
    MapRange(#[from] wgpu::MapRangeError),
    /// The read-back callback never ran.
    #[error("the read-back of the image was dropped")]
    MapDropped,
}

/// What happened to the loader thread.
#[derive(Debug, thiserror::Error)]
pub enum LoaderError {
    /// It could not be started.
    #[error("cannot start the loader thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// It ended (or stopped answering) while reads were pending.
    #[error(
        "the loader thread stopped with {pending} node reads pending ({waited_s} s without an answer)"
    )]
    Stopped {
        /// Reads pending.
        pending: usize,
        /// Seconds waited for it.
        waited_s: u64,
    },
}

/// Why a mesh is refused.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// Positions and normals differ in number.
    #[error("{positions} positions but {normals} normals")]
    Lengths {
        /// Positions given.
        positions: usize,
        /// Normals given.
        normals: usize,
    },
    /// No triangles.
    #[error("{vertices} vertices and {indices} indices (need a non-empty multiple of 3)")]
    NoTriangles {
        /// Vertices given.
        vertices: usize,
        /// Indices given.
        indices: usize,
    },
    /// An index beyond the vertices.
    #[error("index {index} out of range ({vertices} vertices)")]
    IndexOutOfRange {
        /// The index.
        index: u32,
        /// Vertices given.
        vertices: usize,
    },
}

/// What went wrong reading or writing a PNG.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    /// The file could not be opened, written or committed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The atomic output refused or failed.
    #[error("{0}")]
    Output(#[from] FormatError),
    /// Encoding failed.
    #[error("{0}")]
    Encode(#[from] png::EncodingError),
    /// Decoding failed.
    #[error("{0}")]
    Decode(#[from] png::DecodingError),
    /// The image is larger than the decoder can hold.
    #[error("image too large")]
    TooLarge,
    /// A palette image the decoder did not expand.
    #[error("unexpanded palette image")]
    Palette,
}

/// An invalid option value.
#[derive(Debug, thiserror::Error)]
pub enum OptionError {
    /// An image size the device cannot render.
    #[error("image size {width}x{height} must be between 1x1 and {max}x{max}")]
    ImageSize {
        /// Width asked.
        width: u32,
        /// Height asked.
        height: u32,
        /// The device's largest texture side.
        max: u32,
    },
    /// An image with no pixels.
    #[error("the image size must be positive, got {width}x{height}")]
    EmptyImage {
        /// Width asked.
        width: u32,
        /// Height asked.
        height: u32,
    },
    /// A field of view outside (0, 180) degrees.
    #[error("--fov wants degrees strictly between 0 and 180, got {0}")]
    Fov(f32),
    /// A camera that looks nowhere.
    #[error(
        "--eye, --target and --up: the eye must differ from the target and --up must not be parallel to the view direction"
    )]
    DegenerateCamera,
    /// `--view scanner:N` on a file without that scanner.
    #[error("--view scanner: {file}: {reason}")]
    Scanner {
        /// The file.
        file: String,
        /// What it records instead.
        reason: String,
    },
    /// A screen-space error threshold that is not a positive number.
    #[error("--sse wants a positive number, got {0}")]
    Sse(f32),
    /// A splat budget given with `--level`, which draws the whole cut.
    #[error(
        "--budget limits the level of detail per node; --level {0} draws its whole cut: give one or the other"
    )]
    BudgetWithLevel(u8),
}

/// What went wrong with the window system.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// No event loop (no display).
    #[error(
        "cannot open a window ({0}); is a display available (DISPLAY / WAYLAND_DISPLAY)? Use --png OUT.png to render without one"
    )]
    NoDisplay(#[source] winit::error::EventLoopError),
    /// The event loop failed.
    #[error("{0}")]
    EventLoop(#[source] winit::error::EventLoopError),
    /// The window could not be created.
    #[error("{0}")]
    Create(#[source] winit::error::OsError),
    /// The surface could not be created.
    #[error("{0}")]
    Surface(#[source] wgpu::CreateSurfaceError),
    /// The adapter cannot present to the surface.
    #[error("the surface is not supported by the adapter")]
    Unsupported,
}

/// Something the player noticed and worked around: returned to the caller
/// (`octaplay` prints each on stderr as `warning: …`), never printed by the
/// library.
#[derive(Debug, thiserror::Error)]
pub enum Warning {
    /// A node failed verification ([`octasplat_format::SplatFile::check_node`]):
    /// it is never drawn; its nearest intact ancestor is drawn in its place.
    #[error(
        "{}: node {node} (level {level}) is damaged, not drawn (its nearest intact ancestor is drawn in its place): {error}",
        file.display()
    )]
    DamagedNode {
        /// The file.
        file: PathBuf,
        /// Node index.
        node: usize,
        /// Its level.
        level: u8,
        /// What verification found.
        error: FormatError,
    },
}

fn uncaptured_message(e: &wgpu::Error) -> String {
    match e {
        wgpu::Error::OutOfMemory { .. } => {
            format!("the GPU ran out of memory ({e}); try a smaller --vram or --budget")
        }
        _ => e.to_string(),
    }
}

fn file_message(path: &Path, source: &FormatError) -> String {
    match source {
        // I/O errors already name the path.
        FormatError::Io { .. } => source.to_string(),
        _ => format!("{}: {source}", path.display()),
    }
}
