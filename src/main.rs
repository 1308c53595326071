//! The main job: bake the embedded bunny scan and show it.
//!
//! `cargo run --release` bakes `assets/bunny.ply` into `out/bunny.osplat` and
//! plays it: in a window when a display is present, otherwise it renders a PNG
//! and prints its path.

use anyhow::{Context, Result};
use clap::Parser;
use std::path::PathBuf;

/// Bake the embedded Stanford Bunny (or another scan) and show it.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Scan to bake (default: the embedded bunny, `assets/bunny.ply`).
    #[arg(long)]
    input: Option<PathBuf>,
    /// Where to write the baked splat file.
    #[arg(long, default_value = "out/bunny.osplat")]
    output: PathBuf,
    /// Render a PNG instead of opening a window, even when a display is present.
    #[arg(long)]
    headless: bool,
    /// Path of the PNG written in headless mode.
    #[arg(long, default_value = "out/bunny.png")]
    png: PathBuf,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let has_display =
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    if !has_display || args.headless {
        // SAFETY: first thing in `main`, before the bake starts any thread.
        #[allow(unsafe_code)]
        unsafe {
            octasplat_player::quiet_headless_vulkan()
        };
    }
    let input = args
        .input
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bunny.ply"));
    if let Some(dir) = args.output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let options = octasplat_bake::BakeOptions::default();
    let summary = octasplat_bake::bake_files(std::slice::from_ref(&input), &args.output, &options)
        .with_context(|| format!("baking {}", input.display()))?;
    eprintln!("{}", summary.to_text());

    if has_display && !args.headless {
        match octasplat_player::run_window(&args.output) {
            Ok(warnings) => {
                for w in warnings {
                    eprintln!("warning: {w}");
                }
                return Ok(());
            }
            // A DISPLAY that cannot be opened: fall back to a PNG rather than fail.
            Err(octasplat_player::PlayerError::Window(e)) => {
                eprintln!("no usable window ({e}); rendering a PNG instead");
            }
            Err(e) => {
                return Err(e).with_context(|| format!("playing {}", args.output.display()));
            }
        }
    }
    {
        if let Some(dir) = args.png.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let opts = octasplat_player::RenderOptions::default();
        let warnings = octasplat_player::render_file_to_png(&args.output, &args.png, &opts)
            .with_context(|| format!("rendering {}", args.output.display()))?;
        for w in warnings {
            eprintln!("warning: {w}");
        }
        println!("{}", args.png.display());
    }
    Ok(())
}
