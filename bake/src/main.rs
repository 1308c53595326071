//! `octabake`: bake raw point scans into `.osplat` curved-splat files, and inspect them.

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use cli::inspect;
use octasplat_bake::io::InputFormat;
use octasplat_bake::progress::{Progress, Scope};
use octasplat_bake::{
    Axes, BakeOptions, BakeSummary, MemoryBudget, Orient, Recipe, RunOptions, bake_files,
};
use std::path::{Path, PathBuf};

mod cli;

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

/// `--orient` (the library's [`Orient`], kept free of clap).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum OrientArg {
    /// Viewpoint when every point has a scanner position, otherwise mst.
    Auto,
    /// Minimal spanning tree over the k-NN graph.
    Mst,
    /// Towards each point's scanner position (or --viewpoint).
    Viewpoint,
    /// Leave the eigenvector signs as they come.
    None,
}

/// `--axes` (the library's [`Axes`]).
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum AxesArg {
    /// The covariance's two largest eigenvectors (the paper).
    Covariance,
    /// The principal curvature directions of a quadratic fit.
    Curvature,
}

/// The options of a bake (shared by `bake` and `plan`).
#[derive(clap::Args)]
struct BakeArgs {
    /// Neighbours per point (10..=64).
    #[arg(long, default_value_t = Recipe::default().k)]
    k: usize,
    /// Normal orientation (auto: viewpoint when every point has a scanner position, else mst).
    #[arg(long, value_enum, default_value_t = OrientArg::Auto)]
    orient: OrientArg,
    /// Viewpoint X,Y,Z (world coordinates) of the points whose file gives no scanner position
    /// (E57 scans keep their poses); with it every point has one, so auto orients by viewpoint.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    viewpoint: Option<[f64; 3]>,
    /// Flat splats (no polynomial lift, one normal per splat), for comparison.
    #[arg(long)]
    flat: bool,
    /// Splat axes: the covariance's eigenvectors (the paper) or the fitted surface's
    /// principal curvature directions.
    #[arg(long, value_enum, default_value_t = AxesArg::Covariance)]
    axes: AxesArg,
    /// Most splats per node of the level-of-detail hierarchy (256..=1048576).
    #[arg(long, default_value_t = Recipe::default().node_splats)]
    node_splats: u32,
    /// Input format (default: from each file's extension).
    #[arg(long, value_enum)]
    format: Option<FormatArg>,
    /// Pack the nodes (as `octabake pack` does): every vertex within 1/16 of its node's
    /// geometric error, normals within 2°, attributes exact; about half the bytes.
    #[arg(long)]
    pack: bool,
    /// Memory the bake may use (e.g. 8G, 512M; default: a quarter of the RAM). It sets
    /// the tile size: the peak stays under it for any input size.
    #[arg(long, value_parser = MemoryBudget::parse)]
    memory: Option<MemoryBudget>,
}

impl BakeArgs {
    /// The bake's options: this recipe, `run` with this memory budget and `work`.
    fn options(&self, run: RunOptions, work: Option<PathBuf>) -> BakeOptions {
        let recipe = Recipe {
            k: self.k,
            orient: match self.orient {
                OrientArg::Auto => Orient::Auto,
                OrientArg::Mst => Orient::Mst,
                OrientArg::Viewpoint => Orient::Viewpoint,
                OrientArg::None => Orient::None,
            },
            viewpoint: self.viewpoint,
            flat: self.flat,
            axes: match self.axes {
                AxesArg::Covariance => Axes::Covariance,
                AxesArg::Curvature => Axes::Curvature,
            },
            node_splats: self.node_splats,
            format: self.format.map(|f| match f {
                FormatArg::Ply => InputFormat::Ply,
                FormatArg::Xyz => InputFormat::Xyz,
                FormatArg::Las => InputFormat::Las,
                FormatArg::E57 => InputFormat::E57,
                FormatArg::Pcd => InputFormat::Pcd,
            }),
            pack: self.pack,
            ..Recipe::default()
        };
        let run = RunOptions {
            // Resolved here, once: the default reads the physical memory.
            memory: self.memory.unwrap_or_default(),
            work,
            ..run
        };
        BakeOptions { recipe, run }
    }
}

/// The options of every command that runs worker threads (`bake`, `plan`, `tile`, `merge`).
#[derive(clap::Args)]
struct JobArgs {
    /// Worker threads (default: all cores). The output does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress on stderr (a bar on a terminal, else a line every 15 s).
    #[arg(short, long)]
    quiet: bool,
}

impl JobArgs {
    /// The run's options (the default memory budget and no work directory), after
    /// checking `--threads`.
    fn run_options(&self) -> Result<RunOptions> {
        if let Some(t) = self.threads
            && !(1..=MAX_THREADS).contains(&t)
        {
            bail!("--threads {t}: expected 1 to {MAX_THREADS} worker threads");
        }
        Ok(RunOptions {
            threads: self.threads,
            quiet: self.quiet,
            ..RunOptions::default()
        })
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Bake one or more scans (merged into one cloud) into a splat file: plan, every
    /// tile and merge in one process.
    Bake {
        /// Input files (.ply .xyz .pts .txt .las .laz .e57 .pcd).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output .osplat file.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        bake: BakeArgs,
        /// Keep the tiles in DIR (default: `.OUTPUT.work` beside the output, removed at
        /// the end; a killed bake leaves it and the same command resumes from it).
        #[arg(long)]
        work: Option<PathBuf>,
        #[command(flatten)]
        job: JobArgs,
        /// Print the summary as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// The counting pass of a split bake: spool the inputs into tiles under --work and
    /// write its manifest; prints `tiles N`.
    Plan {
        /// Input files.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The work directory (on a file system every tile job sees).
        #[arg(long)]
        work: PathBuf,
        #[command(flatten)]
        bake: BakeArgs,
        #[command(flatten)]
        job: JobArgs,
    },
    /// Bake tile I of the plan in --work (idempotent: a finished tile is skipped).
    Tile {
        /// The work directory of `octabake plan`.
        #[arg(long)]
        work: PathBuf,
        /// The tile (0-based).
        #[arg(long)]
        index: usize,
        #[command(flatten)]
        job: JobArgs,
    },
    /// Merge the baked tiles in --work into the splat file (refuses while any is missing).
    Merge {
        /// The work directory.
        #[arg(long)]
        work: PathBuf,
        /// Output .osplat file.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        job: JobArgs,
        /// Print the summary as JSON on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Pack a splat file: every node lossy-compressed within the format's bound
    /// (every vertex within 1/16 of its node's geometric error, normals within 2°;
    /// attributes exact), decoded to the same 56-byte records by every reader.
    Pack {
        /// The .osplat file.
        input: PathBuf,
        /// Output .osplat file.
        #[arg(short, long)]
        output: PathBuf,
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

/// The status of a command whose standard output was closed before it finished
/// writing (`octabake info F | head`): 128 + SIGPIPE, as a shell tool killed by the
/// signal reports, without a message.
const CLOSED_STDOUT: u8 = 128 + 13;

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            std::process::ExitCode::from(CLOSED_STDOUT)
        }
        Err(_) if SIGNALLED.load(std::sync::atomic::Ordering::SeqCst) => loop {
            // The signal handler exits the process.
            std::thread::park();
        },
        Err(e) => {
            // The chain, without repeating a cause that its parent already quotes
            // (the typed errors include their source in their own message).
            eprintln!("error: {}", octasplat_format::error_chain(e.as_ref()));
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
            SIGNALLED.store(true, std::sync::atomic::Ordering::SeqCst);
            octasplat_format::atomic::remove_temp_files();
            octasplat_bake::tiled::on_signal();
            if let Some(w) = KEPT_WORK.get() {
                eprintln!(
                    "octabake: stopped; the work directory {} is kept: run the same command again to resume",
                    w.display()
                );
            }
            std::process::exit(128 + sig);
        }
    });
    Ok(())
}

/// Set when a signal arrived: the handler thread is cleaning up and will exit with
/// 128 + the signal; the main thread, which may fail meanwhile because its files are
/// being removed, must not exit first with its own error.
static SIGNALLED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// A `--work` directory the user asked for: kept (and named) when a signal stops the bake.
static KEPT_WORK: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

fn check_output_dir(output: &Path) -> Result<()> {
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        bail!("{}: the output directory does not exist", dir.display());
    }
    Ok(())
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    install_signal_cleanup()?;
    let text = match cli.cmd {
        Cmd::Bake {
            inputs,
            output,
            bake,
            work,
            job,
            json,
        } => cmd_bake(&inputs, &output, &bake, work, &job, json)?,
        Cmd::Plan {
            inputs,
            work,
            bake,
            job,
        } => cmd_plan(&inputs, work, &bake, &job)?,
        Cmd::Tile { work, index, job } => cmd_tile(&work, index, &job)?,
        Cmd::Merge {
            work,
            output,
            job,
            json,
        } => {
            check_output_dir(&output)?;
            let run = job.run_options()?;
            let summary = octasplat_bake::merge_to_file(&work, &output, &run)
                .with_context(|| format!("merging {} into {}", work.display(), output.display()))?;
            summary_text(&summary, json)?
        }
        Cmd::Pack { input, output } => {
            check_output_dir(&output)?;
            octasplat_format::atomic::refuse_overwrite(&output, &[&input])?;
            cli::pack::pack(&input, &output)?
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
        use std::io::Write;
        // Not println!, which panics when stdout is a closed pipe.
        let mut out = std::io::stdout().lock();
        writeln!(out, "{text}").and_then(|()| out.flush())?;
    }
    Ok(())
}

/// What `bake` and `merge` print: the summary as text, or as JSON with `--json`.
fn summary_text(summary: &BakeSummary, json: bool) -> Result<String> {
    Ok(if json {
        serde_json::to_string_pretty(summary)?
    } else {
        summary.to_text()
    })
}

/// `octabake bake`: plan, every tile and merge in one process.
fn cmd_bake(
    inputs: &[PathBuf],
    output: &Path,
    bake: &BakeArgs,
    work: Option<PathBuf>,
    job: &JobArgs,
    json: bool,
) -> Result<String> {
    check_output_dir(output)?;
    let run = job.run_options()?;
    let ins: Vec<&Path> = inputs.iter().map(|p| p.as_path()).collect();
    octasplat_format::atomic::refuse_overwrite(output, &ins)?;
    if let Some(w) = &work {
        let _ = KEPT_WORK.set(w.clone());
    }
    let opts = bake.options(run, work);
    let summary = bake_files(inputs, output, &opts)
        .with_context(|| format!("baking {}", output.display()))?;
    summary_text(&summary, json)
}

/// `octabake plan`: spool the inputs into the tiles under `work`; says how many.
fn cmd_plan(inputs: &[PathBuf], work: PathBuf, bake: &BakeArgs, job: &JobArgs) -> Result<String> {
    let run = job.run_options()?;
    let _ = KEPT_WORK.set(work.clone());
    let opts = bake.options(run, Some(work.clone()));
    let source = octasplat_bake::tiled::Source::Files(inputs, opts.recipe.format);
    let progress = Progress::new(Scope::Plan, &opts.run);
    let (m, reused) =
        octasplat_bake::tiled::plan(source, &work, &opts, &|d, t| progress.plan(d, t))
            .with_context(|| format!("planning in {}", work.display()))?;
    progress.finish();
    if let Some(note) = m.over_capacity_note().filter(|_| !job.quiet) {
        eprintln!("{note}");
    }
    Ok(format!(
        "{} {} points in {} tiles of at most {} (memory {:.2} GiB), levels below {} in the tiles\ntiles {}",
        if reused {
            "plan already there:"
        } else {
            "planned:"
        },
        m.points,
        m.tiles.len(),
        m.tile_capacity,
        m.memory as f64 / (1u64 << 30) as f64,
        m.merge_level,
        m.tiles.len()
    ))
}

/// `octabake tile`: bake tile `index` of the plan in `work` (a finished one is skipped).
fn cmd_tile(work: &Path, index: usize, job: &JobArgs) -> Result<String> {
    let run = job.run_options()?;
    // The tile's size for the progress; none (and no progress) when the
    // manifest is unreadable or has no such tile: bake_tile names the problem.
    let points = octasplat_bake::tiled::WorkDir::new(work)
        .load()
        .ok()
        .and_then(|m| m.tiles.get(index).map(|t| t.points));
    let progress = Progress::new(
        Scope::Tile,
        &RunOptions {
            quiet: job.quiet || points.is_none(),
            ..run.clone()
        },
    );
    progress.tile_begin(index, points.unwrap_or(0));
    let outcome = octasplat_bake::tiled::bake_tile(work, index, &run, &|d| progress.tile_fitted(d))
        .with_context(|| format!("baking tile {index} of {}", work.display()));
    progress.finish();
    Ok(match outcome? {
        octasplat_bake::tiled::TileOutcome::Skipped => {
            format!("tile {index}: already baked")
        }
        octasplat_bake::tiled::TileOutcome::Baked {
            points,
            halo,
            halo_width,
            seconds,
        } => format!(
            "tile {index}: {points} points, halo {halo} points ({:.2} % of the tile's size), {seconds:.2} s",
            100.0 * halo_width
        ),
    })
}
