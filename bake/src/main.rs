//! `octabake`: bake raw point scans into `.osplat` curved-splat files, and inspect them.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use octasplat_bake::io::InputFormat;
use octasplat_bake::{Axes, BakeOptions, Orient, bake_files, inspect};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "octabake",
    version,
    about = "Raw point scans to curved octagonal splats"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum FormatArg {
    Ply,
    Xyz,
    Las,
    E57,
    Pcd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Bake one or more scans (merged into one cloud) into a splat file.
    Bake {
        /// Input files (.ply .xyz .pts .txt .las .laz .e57 .pcd).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output .osplat file.
        #[arg(short, long)]
        output: PathBuf,
        /// Neighbours per point (10..=64).
        #[arg(long, default_value_t = BakeOptions::default().k)]
        k: usize,
        /// Normal orientation (auto: viewpoint when every point has a scanner position, else mst).
        #[arg(long, value_enum, default_value_t = Orient::Auto)]
        orient: Orient,
        /// Viewpoint X,Y,Z (world coordinates) of the points whose file gives no scanner position
        /// (E57 scans keep their poses); with it every point has one, so auto orients by viewpoint.
        #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
        viewpoint: Option<[f64; 3]>,
        /// Worker threads (default: all cores). The output does not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Flat splats (no polynomial lift, one normal per splat), for comparison.
        #[arg(long)]
        flat: bool,
        /// Splat axes: the covariance's eigenvectors (the paper) or the fitted surface's
        /// principal curvature directions.
        #[arg(long, value_enum, default_value_t = BakeOptions::default().axes)]
        axes: Axes,
        /// Most splats per node of the level-of-detail hierarchy (256..=1048576).
        #[arg(long, default_value_t = BakeOptions::default().node_splats)]
        node_splats: u32,
        /// Input format (default: from each file's extension).
        #[arg(long, value_enum)]
        format: Option<FormatArg>,
        /// Print the summary as JSON on stdout.
        #[arg(long)]
        json: bool,
        /// No progress bars.
        #[arg(short, long)]
        quiet: bool,
    },
    /// Describe a splat file.
    Info {
        /// The .osplat file.
        file: PathBuf,
        /// As JSON.
        #[arg(long)]
        json: bool,
    },
    /// Check every checksum and structural invariant of a splat file.
    Verify {
        /// The .osplat file.
        file: PathBuf,
    },
    /// Export a splat file as PLY (points with normals, or the splat triangles with --mesh).
    Export {
        /// The .osplat file.
        file: PathBuf,
        /// Output PLY.
        #[arg(long)]
        ply: PathBuf,
        /// Write the 8 triangles of every splat instead of the centres.
        #[arg(long)]
        mesh: bool,
        /// Which level of detail to export (0: the finest; above the root's: the root).
        #[arg(long, default_value_t = 0)]
        level: u8,
    },
}

fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("{s:?}: expected X,Y,Z: {e}"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!("{s:?}: expected three finite numbers X,Y,Z")),
    }
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The chain, without repeating a cause that its parent already quotes
            // (the typed errors include their source in their own message).
            let mut msg = format!("error: {e}");
            let mut last = e.to_string();
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !last.contains(&c) {
                    msg += &format!("\n  caused by: {c}");
                }
                last = c;
            }
            eprintln!("{msg}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Most worker threads `--threads` accepts: far above any core count this runs on, far
/// below what would spend minutes creating threads before failing.
const MAX_THREADS: usize = 1024;

/// On SIGINT, SIGTERM or SIGHUP: delete the temporary files of unfinished outputs
/// (an interrupted bake or export leaves nothing behind), then exit with 128 + signal.
fn install_signal_cleanup() -> Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])
        .context("installing the signal handlers")?;
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            octasplat_format::atomic::remove_temp_files();
            std::process::exit(128 + sig);
        }
    });
    Ok(())
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    install_signal_cleanup()?;
    let text = match cli.cmd {
        Cmd::Bake {
            inputs,
            output,
            k,
            orient,
            viewpoint,
            threads,
            flat,
            axes,
            node_splats,
            format,
            json,
            quiet,
        } => {
            if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty())
                && !dir.is_dir()
            {
                bail!("{}: the output directory does not exist", dir.display());
            }
            if let Some(t) = threads
                && !(1..=MAX_THREADS).contains(&t)
            {
                bail!("--threads {t}: expected 1 to {MAX_THREADS} worker threads");
            }
            let ins: Vec<&std::path::Path> = inputs.iter().map(|p| p.as_path()).collect();
            octasplat_format::atomic::refuse_overwrite(&output, &ins)?;
            let opts = BakeOptions {
                k,
                orient,
                viewpoint,
                threads,
                flat,
                axes,
                quiet,
                node_splats,
                format: format.map(|f| match f {
                    FormatArg::Ply => InputFormat::Ply,
                    FormatArg::Xyz => InputFormat::Xyz,
                    FormatArg::Las => InputFormat::Las,
                    FormatArg::E57 => InputFormat::E57,
                    FormatArg::Pcd => InputFormat::Pcd,
                }),
                ..BakeOptions::default()
            };
            let summary = bake_files(&inputs, &output, &opts)
                .with_context(|| format!("baking {}", output.display()))?;
            if json {
                serde_json::to_string_pretty(&summary)?
            } else {
                summary.to_text()
            }
        }
        Cmd::Info { file, json } => inspect::info(&file, json)?,
        Cmd::Verify { file } => inspect::verify(&file)?,
        Cmd::Export {
            file,
            ply,
            mesh,
            level,
        } => {
            octasplat_format::atomic::refuse_overwrite(&ply, &[&file])?;
            inspect::export_ply(&file, &ply, mesh, level)?
        }
    };
    let text = text.trim_end();
    if !text.is_empty() {
        println!("{text}");
    }
    Ok(())
}
