//! `octaplay FILE`: show a baked `.osplat` file in a window, or render it to a PNG.

use anyhow::{Context, Result, bail};
use clap::Parser;
use octasplat_player::{
    ColorMode, LodOptions, RenderOptions, Shading, Style,
    camera::CameraSpec,
    render_file_to_png,
    select::{DumpOptions, dump_selection},
    window,
};
use std::path::PathBuf;
use std::process::ExitCode;

/// Show a baked .osplat file (window), or render one frame to a PNG (--png).
///
/// Level of detail: each frame draws the nodes whose geometric error projects
/// to more than --sse pixels refined, within --budget splats and --vram bytes
/// of GPU memory, streaming nodes from the file as the view needs them.
/// Default budgets by adapter class: CPU (lavapipe) 1M splats, integrated
/// GPU 4M, discrete GPU 16M; --vram defaults to 3 x the budget's bytes
/// (at least 64 MiB).
///
/// Also `octaplay serve FILE...` (the web player and the files over HTTP) and
/// `octaplay export-web DIR` (the web player for a static host); see their --help.
#[derive(Parser, Debug)]
#[command(name = "octaplay", version)]
struct Args {
    /// The .osplat file.
    file: PathBuf,
    /// Render one frame to this PNG instead of opening a window (after
    /// streaming converges, so the image is deterministic).
    #[arg(long, value_name = "OUT.png")]
    png: Option<PathBuf>,
    /// Write the level-of-detail selection for the camera, budgets and --size
    /// as JSON (the node table, the camera, the budgets, the nodes drawn once
    /// every wanted node is resident) and exit, without opening a GPU; the
    /// default budgets are a CPU adapter's. With --level, the cut's selection.
    #[arg(long, value_name = "OUT.json", conflicts_with_all = ["png", "screenshot_after_frames"])]
    dump_selection: Option<PathBuf>,
    /// Image size, WxH.
    #[arg(long, value_name = "WxH", default_value = "1024x768", value_parser = parse_size)]
    size: (u32, u32),
    /// Eye position X,Y,Z in WORLD coordinates (the scan's own coordinates:
    /// the file's origin + local; converted in f64). Default (neither --eye
    /// nor --target): the projected bounding box fills the frame, seen
    /// obliquely from above with the file's up axis up; either one alone
    /// amends the view in which the bounding sphere fills the frame.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vec3)]
    eye: Option<[f64; 3]>,
    /// Point looked at X,Y,Z in WORLD coordinates (default: the centre of the bounds).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vec3)]
    target: Option<[f64; 3]>,
    /// The initial view: `default`, or `scanner` / `scanner:N` (0-based) for
    /// the view from a scanner position the file records (an E57 scan's pose
    /// or a PCD VIEWPOINT, kept by the bake): the eye at the scanner, looking
    /// at the centre of the bounds, the file's up axis up (where unknown, the
    /// sensor's -y, PCL's camera convention). V cycles these views in the window.
    #[arg(long, value_name = "VIEW", value_parser = parse_view, conflicts_with_all = ["eye", "target"])]
    view: Option<View>,
    /// Up direction X,Y,Z (default: the file's up axis, +Y when unknown).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = parse_vec3)]
    up: Option<[f64; 3]>,
    /// Draw this level's cut (`level_cut(L)`, 0 is the finest) whole,
    /// instead of the per-node level of detail: streamed like it, coloured by
    /// --color, and refused, with the figures, when it does not fit in --vram
    /// (default: what it needs, with at most 1 GiB of per-node overhead).
    /// --budget and --sse choose the per-node level of detail and are refused with it.
    #[arg(long, value_name = "L", conflicts_with_all = ["budget", "sse"])]
    level: Option<u8>,
    /// Most splats drawn per frame (default by adapter class: CPU 1M,
    /// integrated 4M, discrete 16M). The root is drawn even if it alone exceeds it.
    #[arg(long, value_name = "N", value_parser = parse_count)]
    budget: Option<u64>,
    /// GPU memory for resident nodes, e.g. 512M or 2G (default: 3 x the bytes
    /// of the splat budget, at least 64 MiB).
    #[arg(long, value_name = "SIZE", value_parser = octasplat_format::size::parse_bytes)]
    vram: Option<u64>,
    /// Refine nodes whose geometric error projects to more than PX pixels.
    #[arg(long, value_name = "PX", default_value_t = octasplat_player::lod::DEFAULT_SSE_PX,
          allow_hyphen_values = true, value_parser = parse_positive)]
    sse: f32,
    /// Colour: rgb, intensity, classification, elevation, normal or none
    /// (C cycles in the window). Default: rgb when the file has rgba8, else
    /// elevation for georeferenced lidar (z-up with a far origin or a crs),
    /// else none (lit grey).
    #[arg(long, value_name = "MODE", value_parser = parse_color)]
    color: Option<ColorMode>,
    /// Vertical field of view in degrees.
    #[arg(long, value_name = "DEG", value_parser = parse_fov)]
    fov: Option<f32>,
    /// Background colour R,G,B (0-255), written exactly.
    #[arg(long, value_name = "R,G,B", default_value = "255,255,255", value_parser = parse_rgb)]
    background: [u8; 3],
    /// Draw every splat halved about its centre.
    #[arg(long)]
    half: bool,
    /// Disable multisampling.
    #[arg(long)]
    no_msaa: bool,
    /// Write normals as RGB instead of shading: `world` or `view`.
    #[arg(long, value_name = "SPACE", value_parser = ["world", "view"])]
    normals: Option<String>,
    /// Testing: in window mode, save a screenshot after N frames and exit.
    #[arg(long, hide = true, num_args = 2, value_names = ["N", "OUT.png"])]
    screenshot_after_frames: Option<Vec<String>>,
}

fn parse_color(s: &str) -> Result<ColorMode, String> {
    ColorMode::from_name(s).ok_or_else(|| {
        format!("wants rgb, intensity, classification, elevation, normal or none, got `{s}`")
    })
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    s.split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .filter(|&(w, h)| w > 0 && h > 0)
        .ok_or_else(|| format!("wants WxH with positive integers, got `{s}`"))
}

fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("wants 3 comma-separated numbers, got `{s}`"));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{p}` is not a finite number"))?;
    }
    Ok(out)
}

/// `--view`: the default view or the view from scanner N.
#[derive(Clone, Copy, Debug)]
enum View {
    Default,
    Scanner(usize),
}

/// `default`, `scanner` (scanner 0) or `scanner:N`.
fn parse_view(s: &str) -> Result<View, String> {
    match s.split_once(':') {
        None if s == "default" => Ok(View::Default),
        None if s == "scanner" => Ok(View::Scanner(0)),
        Some(("scanner", n)) => n
            .parse::<usize>()
            .map(View::Scanner)
            .map_err(|_| format!("scanner:N wants a scanner index 0, 1, ..., got `{n}`")),
        _ => Err(format!("wants default, scanner or scanner:N, got `{s}`")),
    }
}

fn parse_rgb(s: &str) -> Result<[u8; 3], String> {
    let vals: Option<Vec<u8>> = s.split(',').map(|p| p.trim().parse::<u8>().ok()).collect();
    match vals.as_deref() {
        Some(&[r, g, b]) => Ok([r, g, b]),
        _ => Err(format!("wants R,G,B with integers 0-255, got `{s}`")),
    }
}

fn parse_fov(s: &str) -> Result<f32, String> {
    s.parse::<f32>()
        .ok()
        .filter(|f| *f > 0.0 && *f < 180.0)
        .ok_or_else(|| format!("wants degrees strictly between 0 and 180, got `{s}`"))
}

fn parse_positive(s: &str) -> Result<f32, String> {
    s.parse::<f32>()
        .ok()
        .filter(|f| f.is_finite() && *f > 0.0)
        .ok_or_else(|| format!("wants a positive number, got `{s}`"))
}

/// A count with an optional k/M/G suffix (powers of 1000).
fn parse_count(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (num, mul) = match t.char_indices().last() {
        Some((i, 'k' | 'K')) => (&t[..i], 1e3),
        Some((i, 'm' | 'M')) => (&t[..i], 1e6),
        Some((i, 'g' | 'G')) => (&t[..i], 1e9),
        _ => (t, 1.0),
    };
    num.parse::<f64>()
        .ok()
        .map(|v| v * mul)
        .filter(|v| v.is_finite() && *v >= 1.0)
        .map(|v| v as u64)
        .ok_or_else(|| format!("wants a positive count like 500000 or 2M, got `{s}`"))
}

fn run(args: Args) -> Result<()> {
    let (width, height) = args.size;
    let shading = match args.normals.as_deref() {
        Some("world") => Shading::WorldNormals,
        Some("view") => Shading::ViewNormals,
        _ => Shading::Lit,
    };
    let style = Style {
        background: args.background,
        half_splats: args.half,
        msaa: !args.no_msaa,
        shading,
    };
    if let Some(out) = &args.png
        && same_file(out, &args.file)
    {
        bail!(
            "--png {} is the input file; refusing to overwrite it",
            out.display()
        );
    }
    let world_camera = CameraSpec {
        eye: args.eye,
        target: args.target,
        up: args.up,
        fov_y_deg: args.fov,
        scanner: match args.view {
            Some(View::Scanner(n)) => Some(n),
            Some(View::Default) | None => None,
        },
    };
    if let Some(out) = &args.dump_selection {
        let opts = DumpOptions {
            width,
            height,
            world_camera,
            budget: args.budget,
            vram: args.vram,
            sse_px: args.sse,
            level: args.level,
        };
        dump_selection(&args.file, out, &opts).with_context(|| {
            format!(
                "dumping the selection of {} to {}",
                args.file.display(),
                out.display()
            )
        })?;
        octasplat_player::print_line(&out.display().to_string());
        return Ok(());
    }
    let lod = LodOptions {
        budget: args.budget,
        vram: args.vram,
        sse_px: args.sse,
        level: args.level,
        color: args.color,
        ..Default::default()
    };
    let view = RenderOptions {
        width,
        height,
        camera: None,
        world_camera,
        style,
        lod,
    };
    match &args.png {
        Some(out) => {
            octasplat_format::atomic::refuse_overwrite(out, &[&args.file])?;
            let warnings = render_file_to_png(&args.file, out, &view).with_context(|| {
                format!("rendering {} to {}", args.file.display(), out.display())
            })?;
            warnings.iter().for_each(print_warning);
            octasplat_player::print_line(&out.display().to_string());
        }
        None => {
            let screenshot = match &args.screenshot_after_frames {
                Some(v) => Some((
                    v[0].parse::<u32>().context("--screenshot-after-frames N")?,
                    PathBuf::from(&v[1]),
                )),
                None => None,
            };
            window::run_window_with(
                &args.file,
                window::WindowOptions {
                    screenshot_after_frames: screenshot,
                    on_warning: Some(print_warning),
                    ..view.into()
                },
            )
            .with_context(|| format!("showing {}", args.file.display()))?
            .iter()
            .for_each(print_warning);
        }
    }
    Ok(())
}

/// A warning the player returned, on stderr.
fn print_warning(w: &octasplat_player::Warning) {
    eprintln!("warning: {w}");
}

/// Whether `a` and `b` name the same existing file.
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// The error and its causes joined by `: `, each message once: a cause whose
/// text its parent already contains (the player's file errors embed the
/// format error, e.g. the v1 "re-bake" hint) is not repeated.
fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    let mut last = String::new();
    for cause in e.chain() {
        let msg = cause.to_string();
        if !last.is_empty() && last.contains(&msg) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&msg);
        last = msg;
    }
    out
}

fn main() -> ExitCode {
    // `octaplay serve ...` / `octaplay export-web ...` (no GPU); anything else is
    // the player's own command line.
    if let Some(code) =
        octasplat_player::serve::cli::subcommand(&std::env::args_os().collect::<Vec<_>>())
    {
        return code;
    }
    let args = Args::parse();
    if args.png.is_some() {
        // SAFETY: first thing in `main`, before any other thread exists (argument
        // parsing is single-threaded).
        #[allow(unsafe_code)]
        unsafe {
            octasplat_player::quiet_headless_vulkan()
        };
    }
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("octaplay: error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}
