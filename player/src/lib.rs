//! octaplay: maps an `.osplat` v2 file, streams the nodes of one level cut
//! into wgpu vertex buffers and draws them, in a window ([`run_window`]) or
//! headless ([`render_file_to_png`], [`Headless`]).
//!
//! The splat path is WebGL2-compatible: each node's 56-byte splat records are
//! uploaded byte for byte as a per-instance vertex buffer and decoded in the
//! vertex shader; per-node data (the centre quantization box) comes from a
//! uniform buffer with dynamic offsets; no storage buffers.
//!
//! Every pipeline comes from one WGSL module, `shaders/render.wgsl`: splats
//! (`vs_splat`, `vs_splat_color`) and plain triangle meshes (`vs_mesh`)
//! share the fragment stage `fs_main`, so their images are comparable. The
//! vertex layouts sit in [`layout`] beside the format's Rust records.
//!
//! Which nodes to draw and load is [`select`], a pure function over plain
//! data (no GPU); [`Lod`] streams the nodes it chooses.
//!
//! Coordinates (cameras, meshes) are in the file's local frame, the frame of
//! [`octasplat_format::SplatFile::bounds`]; world = `origin()` + local.

pub mod camera;
pub mod gpu;
pub mod headless;
pub mod image;
pub mod layout;
pub mod lod;
mod mask;
pub mod render;
pub mod scene;
pub mod select;
pub mod serve;
pub mod window;

pub use camera::Camera;
pub use gpu::{Gpu, GpuOptions};
pub use headless::{Headless, LoadReport, RenderOptions, render_file_to_png};
pub use image::Image;
pub use lod::{AdapterClass, Lod, LodOptions, LodStats};
pub use mask::Mask;
pub use render::{ColorMode, Shading, Style};
pub use window::run_window;

use std::path::PathBuf;

/// Everything that can go wrong in the player.
#[derive(Debug, thiserror::Error)]
pub enum PlayerError {
    /// No GPU adapter at all.
    #[error("{}", gpu::NO_ADAPTER_HELP)]
    NoAdapter,
    /// The adapter refused to create a device.
    #[error("could not create a GPU device: {0}")]
    Device(String),
    /// A GPU error (validation, out of memory) reported by wgpu.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// The splat file could not be opened or is malformed.
    #[error("{}", file_message(path, source))]
    File {
        /// The file.
        path: PathBuf,
        /// What the format crate found.
        #[source]
        source: octasplat_format::FormatError,
    },
    /// The file has no splats.
    #[error("{0}: the file contains no splats")]
    Empty(String),
    /// One node alone exceeds the device's buffer limit.
    #[error(
        "{file}: node {node} holds {bytes} bytes, more than the device's largest buffer ({limit} bytes)"
    )]
    NodeTooLarge {
        /// The file.
        file: String,
        /// Node index.
        node: usize,
        /// Bytes of the node's records (or attributes).
        bytes: u64,
        /// Device limit.
        limit: u64,
    },
    /// A whole level's cut (`--level`) has more nodes than the adapter can draw
    /// within the memory budget: each draw costs the driver memory of its own
    /// ([`lod::node_overhead_bytes`]).
    #[error(
        "{file}: level {level} is {nodes} nodes; drawing them on this adapter takes about {per_node_kib} KiB each beyond their data ({total_mib} MiB), more than the {cap_mib} MiB allowed (--vram): draw a coarser --level, or leave --level out to stream the level of detail within the budgets"
    )]
    TooManyNodes {
        /// The file.
        file: String,
        /// The level asked for.
        level: u8,
        /// Nodes in its cut.
        nodes: usize,
        /// KiB charged per node.
        per_node_kib: u64,
        /// MiB charged for the cut.
        total_mib: u64,
        /// The budget, MiB.
        cap_mib: u64,
    },
    /// A mesh given to [`Headless::render_mesh`] is inconsistent.
    #[error("bad mesh: {0}")]
    BadMesh(String),
    /// Nothing loaded before rendering.
    #[error("no splat file loaded")]
    NothingLoaded,
    /// Reading or writing an image failed.
    #[error("{}: {message}", path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// An invalid option value.
    #[error("{0}")]
    BadOption(String),
    /// An output file (`--dump-selection`) could not be written, or was refused.
    #[error("{0}")]
    Output(#[source] octasplat_format::FormatError),
    /// The window system failed (no display, event loop error).
    #[error("window: {0}")]
    Window(String),
}

/// Print `line` and a newline on stdout. When stdout is a closed pipe
/// (`octaplay … | true`), end the process quietly with status 141 (128 +
/// SIGPIPE, what a program killed by SIGPIPE reports) instead of panicking as
/// `println!` does; any other write error is reported on stderr.
pub fn print_line(line: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = writeln!(out, "{line}").and_then(|()| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        eprintln!("octaplay: cannot write to stdout: {e}");
    }
}

fn file_message(path: &std::path::Path, source: &octasplat_format::FormatError) -> String {
    match source {
        // I/O errors already name the path.
        octasplat_format::FormatError::Io { .. } => source.to_string(),
        _ => format!("{}: {source}", path.display()),
    }
}

/// Headless renders probe no display. Mesa's Vulkan device-select layer (an implicit
/// layer every Mesa install enables) connects to the Wayland compositor (and the X
/// server) to find the GPU driving the display whenever an application enables the
/// Wayland surface extension, which wgpu's Vulkan backend always does; without
/// `XDG_RUNTIME_DIR` libwayland prints `error: XDG_RUNTIME_DIR is invalid or not set
/// in the environment.` once per adapter enumeration. A headless render picks its
/// adapter itself ([`gpu`] ranks them), so the layer has nothing to
/// do there: `NODEVICE_SELECT=1`, its documented off switch, disables it (unless the
/// caller set the variable).
///
/// # Safety
///
/// It sets an environment variable: call it before any other thread exists (first
/// thing in `main`), as `std::env::set_var` requires.
#[allow(unsafe_code)]
pub unsafe fn quiet_headless_vulkan() {
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: the caller guarantees no other thread exists.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}
