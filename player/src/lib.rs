//! octaplay: maps an `.osplat` v2 file, streams the nodes a view needs into
//! wgpu vertex buffers and draws them, in a window ([`run_window`]) or
//! headless ([`render_file_to_png`], [`Headless`]): both are thin front ends
//! over one viewer, [`Lod`], whose selection rule is the level of detail
//! within budgets or one level's cut whole (`--level`, [`select::Policy`]).
//!
//! The splat path is WebGL2-compatible: each node's 56-byte splat records are
//! uploaded byte for byte as a per-instance vertex buffer and decoded in the
//! vertex shader; per-node data (the centre quantization box) comes from a
//! uniform buffer with dynamic offsets; no storage buffers.
//!
//! Every pipeline comes from one WGSL module, `shaders/render.wgsl`: splats
//! (`vs_splat`, `vs_splat_attrs`) and plain triangle meshes (`vs_mesh`)
//! share the fragment stage `fs_main`, so their images are comparable. The
//! vertex layouts sit in [`layout`] beside the format's Rust records.
//!
//! Which nodes to draw and load is [`select`], a pure function over plain
//! data (no GPU); [`Lod`] streams the nodes it chooses.
//!
//! Coordinates (cameras, meshes) are in the file's local frame, the frame of
//! [`octasplat_format::SplatFile::bounds`]; world = `origin()` + local.

pub mod camera;
pub mod error;
pub mod gpu;
pub mod headless;
pub mod image;
pub mod layout;
pub mod lod;
mod mask;
pub mod render;
pub mod select;
pub mod serve;
pub mod window;

pub use camera::Camera;
pub use error::{
    CutTooLarge, GpuError, ImageError, LoaderError, MeshError, OptionError, PlayerError, Warning,
    WindowError,
};
pub use gpu::{Gpu, GpuOptions};
pub use headless::{Headless, RenderOptions, render_file, render_file_to_png};
pub use image::Image;
pub use lod::{AdapterClass, Lod, LodOptions, LodStats};
pub use mask::Mask;
pub use render::{ColorMode, Shading, Style};
pub use window::run_window;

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
