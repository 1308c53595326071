//! `octaplay FILE`: show a baked `.osplat` file in a window, or render it to a PNG.

use anyhow::{Context, Result, bail};
use clap::Parser;
use octasplat_player::{
    Camera, RenderOptions, Shading, Style, headless, render_file_to_png, window,
};
use std::path::PathBuf;
use std::process::ExitCode;

/// Show a baked .osplat file (window), or render one frame to a PNG (--png).
#[derive(Parser, Debug)]
#[command(name = "octaplay", version)]
struct Args {
    /// The .osplat file.
    file: PathBuf,
    /// Render one frame to this PNG instead of opening a window.
    #[arg(long, value_name = "OUT.png")]
    png: Option<PathBuf>,
    /// Image size, WxH.
    #[arg(long, value_name = "WxH", default_value = "1024x768")]
    size: String,
    /// Eye position X,Y,Z in WORLD coordinates (the scan's own coordinates:
    /// the file's origin + local; converted in f64). Default: a fitted view
    /// of the bounding sphere, from the side with the file's up axis up.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    eye: Option<String>,
    /// Point looked at X,Y,Z in WORLD coordinates (default: the centre of the bounds).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    target: Option<String>,
    /// Up direction X,Y,Z (default: the file's up axis, +Y when unknown).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    up: Option<String>,
    /// Draw this level of detail: the nodes of `level_cut(L)` (0, the default, is the finest).
    #[arg(long, value_name = "L", default_value_t = 0)]
    level: u8,
    /// Vertical field of view in degrees.
    #[arg(long, value_name = "DEG")]
    fov: Option<f32>,
    /// Background colour R,G,B (0-255), written exactly.
    #[arg(long, value_name = "R,G,B", default_value = "255,255,255")]
    background: String,
    /// Draw every splat halved about its centre.
    #[arg(long)]
    half: bool,
    /// Disable multisampling.
    #[arg(long)]
    no_msaa: bool,
    /// Write normals as RGB instead of shading: `world` or `view`.
    #[arg(long, value_name = "SPACE")]
    normals: Option<String>,
    /// Testing: in window mode, save a screenshot after N frames and exit.
    #[arg(long, hide = true, num_args = 2, value_names = ["N", "OUT.png"])]
    screenshot_after_frames: Option<Vec<String>>,
}

fn floats<const N: usize>(what: &str, s: &str) -> Result<[f64; N]> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != N {
        bail!("--{what} wants {N} comma-separated numbers, got `{s}`");
    }
    let mut out = [0.0; N];
    for (o, p) in out.iter_mut().zip(parts) {
        *o = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .with_context(|| format!("--{what}: `{p}` is not a finite number"))?;
    }
    Ok(out)
}

fn run(args: Args) -> Result<()> {
    let (width, height) = args
        .size
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.parse::<u32>().ok()?, h.parse::<u32>().ok()?)))
        .filter(|&(w, h)| w > 0 && h > 0)
        .with_context(|| {
            format!(
                "--size wants WxH with positive integers, got `{}`",
                args.size
            )
        })?;
    let background = {
        let parts: Vec<&str> = args.background.split(',').map(str::trim).collect();
        let vals: Option<Vec<u8>> = parts.iter().map(|p| p.parse::<u8>().ok()).collect();
        match vals.as_deref() {
            Some(&[r, g, b]) => [r, g, b],
            _ => bail!(
                "--background wants R,G,B with integers 0-255, got `{}`",
                args.background
            ),
        }
    };
    let shading = match args.normals.as_deref() {
        None => Shading::Lit,
        Some("world") => Shading::WorldNormals,
        Some("view") => Shading::ViewNormals,
        Some(o) => bail!("--normals wants `world` or `view`, got `{o}`"),
    };
    let style = Style {
        background,
        half_splats: args.half,
        msaa: !args.no_msaa,
        shading,
    };
    let any_camera =
        args.eye.is_some() || args.target.is_some() || args.up.is_some() || args.fov.is_some();
    let camera = if any_camera {
        // Start from the fitted view and override what was given.
        let mapped = headless::open_file(&args.file)?;
        let file = headless::parse_file(&args.file, mapped.bytes())?;
        let (lo, hi) = file.bounds();
        let mut c = Camera::fit_up(
            lo.into(),
            hi.into(),
            width as f32 / height as f32,
            file.up_axis(),
        );
        // World = origin + local: subtract in f64, then round once to f32.
        let origin = file.origin();
        let local = |w: [f64; 3]| {
            glam::Vec3::new(
                (w[0] - origin[0]) as f32,
                (w[1] - origin[1]) as f32,
                (w[2] - origin[2]) as f32,
            )
        };
        if let Some(e) = &args.eye {
            c.eye = local(floats::<3>("eye", e)?);
        }
        if let Some(t) = &args.target {
            c.target = local(floats::<3>("target", t)?);
        }
        if let Some(u) = &args.up {
            c.up = floats::<3>("up", u)?.map(|v| v as f32).into();
        }
        if let Some(f) = args.fov {
            if !(f > 0.0 && f < 180.0) {
                bail!("--fov wants degrees strictly between 0 and 180, got {f}");
            }
            c.fov_y_deg = f;
        }
        let dir = c.target - c.eye;
        if dir.length() < 1e-12 || dir.cross(c.up).length() < 1e-12 * dir.length() {
            bail!(
                "--eye, --target and --up: the eye must differ from the target and --up must not be parallel to the view direction"
            );
        }
        Some(c)
    } else {
        None
    };
    match &args.png {
        Some(out) => {
            octasplat_format::atomic::refuse_overwrite(out, &[&args.file])?;
            let opts = RenderOptions {
                width,
                height,
                camera,
                style,
                level: args.level,
            };
            render_file_to_png(&args.file, out, &opts).with_context(|| {
                format!("rendering {} to {}", args.file.display(), out.display())
            })?;
            println!("{}", out.display());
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
                    width,
                    height,
                    camera,
                    style,
                    level: args.level,
                    screenshot_after_frames: screenshot,
                },
            )
            .with_context(|| format!("showing {}", args.file.display()))?;
        }
    }
    Ok(())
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
    let args = Args::parse();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("octaplay: error: {}", error_chain(&e));
            ExitCode::FAILURE
        }
    }
}
