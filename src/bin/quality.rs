//! The quality harness: bake the real scans of `../shared/data`, render the
//! mesh, curved, flat and halved splats with the same cameras and shader,
//! and print `QUALITY.md`'s tables (markdown); write the figures.
//!
//! `cargo run --release --bin quality -- [--out docs/] [--markdown FILE] [--json FILE]`

use anyhow::{Context, Result, bail};
use clap::Parser;
use octasplat::quality::{self, Case, CaseScores, HarnessOptions, Variant, harness};
use octasplat_bake::{Axes, BakeOptions};
use octasplat_player::{GpuOptions, Headless};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Measure curved octagons against flat splats and the reference mesh.
#[derive(Parser, Debug)]
#[command(about)]
struct Args {
    /// The shared data directory.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"))]
    data: PathBuf,
    /// Write the figures (`quality_CASE.png`) into this directory.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the markdown here instead of stdout.
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// Also write every score as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Cases to run (bunny, igea, bun000).
    #[arg(long, value_delimiter = ',', default_value = "bunny,igea,bun000")]
    cases: Vec<String>,
    /// Side of the square metric renders, pixels.
    #[arg(long, default_value_t = 256)]
    size: u32,
    /// Side of a figure panel before cropping, pixels.
    #[arg(long, default_value_t = 300)]
    figure_size: u32,
    /// Use the CPU adapter (lavapipe), as the test does.
    #[arg(long)]
    cpu: bool,
    /// Also sweep bake parameters (k, ω bounds, covariance centre) on the bunny.
    #[arg(long)]
    sweep: bool,
}

fn pct(x: f64) -> String {
    format!("{:.3}", x * 100.0)
}

fn case_tables(md: &mut String, c: &CaseScores, title: &str) {
    let _ = writeln!(md, "### {title}\n");
    let _ = writeln!(
        md,
        "{} splats, baked in {:.2} s; {} views at {}×{} px.\n",
        c.splats,
        c.bake_seconds,
        c.views.len(),
        c.size,
        c.size
    );
    let _ = writeln!(
        md,
        "| variant | holes % (max) | blobs % (mean) | PSNR dB (mean / min) | PSNR dB, covered pixels (mean) | SSIM (mean / min) | normal error ° (mean / p95) |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|");
    for v in Variant::SPLATS {
        let min = |f: fn(&quality::Scores) -> f64| -c.max(v, |s| -f(s));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} / {:.2} | {:.2} | {:.4} / {:.4} | {:.2} / {:.2} |",
            v.name(),
            pct(c.max(v, |s| s.hole_fraction)),
            pct(c.mean(v, |s| s.blob_fraction)),
            c.mean(v, |s| s.psnr_db),
            min(|s| s.psnr_db),
            c.mean(v, |s| s.psnr_covered_db),
            c.mean(v, |s| s.ssim),
            min(|s| s.ssim),
            c.mean(v, |s| s.normal_mean_deg),
            c.mean(v, |s| s.normal_p95_deg),
        );
    }
    let _ = writeln!(md, "\nPer view:\n");
    let _ = writeln!(
        md,
        "| view | variant | holes % | blobs % | PSNR dB | SSIM | normal ° mean | normal ° p95 |"
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|");
    for w in &c.views {
        for (v, s) in &w.scores {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {:.2} | {:.4} | {:.2} | {:.2} |",
                w.view,
                v.name(),
                pct(s.hole_fraction),
                pct(s.blob_fraction),
                s.psnr_db,
                s.ssim,
                s.normal_mean_deg,
                s.normal_p95_deg
            );
        }
    }
    let _ = writeln!(md);
}

fn load_case(name: &str, data: &std::path::Path, bake: &BakeOptions) -> Result<Case> {
    Ok(match name {
        "bunny" => harness::bunny(data, bake)?,
        "igea" => harness::igea(data, bake)?,
        "bun000" => harness::raw_bunny(data, bake)?,
        other => bail!("unknown case {other:?}: expected bunny, igea or bun000"),
    })
}

/// Curved octagons of `case` baked with other parameters: one table row each.
fn sweep(
    md: &mut String,
    case: &Case,
    defaults: &BakeOptions,
    metric: &mut Headless,
) -> Result<()> {
    let _ = writeln!(md, "### Parameter sweep ({}, curved octagons)\n", case.name);
    let _ = writeln!(
        md,
        "| k | ω min | ω max | covariance centre | axes | holes % (max) | blobs % (mean) | PSNR dB (mean) | PSNR dB, covered (mean) | SSIM (mean) | normal ° (mean) | bake s |"
    );
    let _ = writeln!(
        md,
        "|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    let mut variants = Vec::new();
    for k in [10, 12, 16, 24, 32] {
        variants.push(BakeOptions {
            recipe: octasplat_bake::Recipe {
                k,
                ..defaults.recipe.clone()
            },
            ..defaults.clone()
        });
    }
    for (lo, hi) in [(0.25, 1.5), (0.5, 3.0), (0.1, 3.0), (0.25, 5.0)] {
        variants.push(BakeOptions {
            recipe: octasplat_bake::Recipe {
                omega_min: lo,
                omega_max: hi,
                ..defaults.recipe.clone()
            },
            ..defaults.clone()
        });
    }
    variants.push(BakeOptions {
        recipe: octasplat_bake::Recipe {
            centroid: !defaults.recipe.centroid,
            ..defaults.recipe.clone()
        },
        ..defaults.clone()
    });
    variants.push(BakeOptions {
        recipe: octasplat_bake::Recipe {
            axes: match defaults.recipe.axes {
                Axes::Covariance => Axes::Curvature,
                Axes::Curvature => Axes::Covariance,
            },
            ..defaults.recipe.clone()
        },
        ..defaults.clone()
    });
    for b in variants {
        let c = Case {
            bake: b.clone(),
            ..case.clone()
        };
        eprintln!(
            "sweep {}: k {} ω {}..{} centroid {} axes {:?}",
            case.name,
            b.recipe.k,
            b.recipe.omega_min,
            b.recipe.omega_max,
            b.recipe.centroid,
            b.recipe.axes
        );
        let p = harness::prepare(&c)?;
        let s = harness::measure_prepared(&p, &c, metric)?;
        let v = Variant::Curved;
        let default = b.recipe.k == defaults.recipe.k
            && b.recipe.omega_min == defaults.recipe.omega_min
            && b.recipe.omega_max == defaults.recipe.omega_max
            && b.recipe.centroid == defaults.recipe.centroid
            && b.recipe.axes == defaults.recipe.axes;
        let _ = writeln!(
            md,
            "| {}{} | {} | {} | {} | {:?} | {} | {} | {:.2} | {:.2} | {:.4} | {:.2} | {:.2} |",
            b.recipe.k,
            if default { " (default)" } else { "" },
            b.recipe.omega_min,
            b.recipe.omega_max,
            if b.recipe.centroid {
                "weighted centroid"
            } else {
                "the point"
            },
            b.recipe.axes,
            pct(s.max(v, |s| s.hole_fraction)),
            pct(s.mean(v, |s| s.blob_fraction)),
            s.mean(v, |s| s.psnr_db),
            s.mean(v, |s| s.psnr_covered_db),
            s.mean(v, |s| s.ssim),
            s.mean(v, |s| s.normal_mean_deg),
            s.bake_seconds,
        );
    }
    let _ = writeln!(md);
    Ok(())
}

fn main() -> Result<()> {
    let args = Args::parse();
    let gpu = GpuOptions {
        prefer_cpu: args.cpu || GpuOptions::default().prefer_cpu,
        validation: false,
    };
    let opts = HarnessOptions {
        size: args.size,
        gpu,
    };
    let defaults = BakeOptions::default();
    let mut md = String::new();
    let mut all = Vec::new();
    let mut metric =
        Headless::with_options(opts.size, opts.size, gpu).context("creating the renderer")?;
    let mut fig = match &args.out {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            Some(
                Headless::with_options(args.figure_size, args.figure_size, gpu)
                    .context("creating the figure renderer")?,
            )
        }
        None => None,
    };
    let _ = writeln!(
        md,
        "<!-- generated by `cargo run --release --bin quality`; adapter: {} -->\n",
        metric.gpu().adapter.get_info().name
    );
    for name in &args.cases {
        let case = load_case(name, &args.data, &defaults)?;
        eprintln!("{name}: baking and rendering ...");
        let prepared = harness::prepare(&case).with_context(|| format!("baking {name}"))?;
        let scores = harness::measure_prepared(&prepared, &case, &mut metric)
            .with_context(|| format!("measuring {name}"))?;
        let title = match name.as_str() {
            "bunny" => "Stanford bunny (34,834 points) against `bun_zipper.ply`",
            "igea" => "Igea (134,345 points) against the mesh of its own triangle strips",
            _ => "Raw range scan `bun000.ply` (40,256 noisy points) against `bun_zipper.ply`",
        };
        case_tables(&mut md, &scores, title);
        if let (Some(dir), Some(h)) = (&args.out, fig.as_mut()) {
            // The front view (azimuth 0) and its close-up.
            let front = quality::ViewSet {
                count: 1,
                ..case.views
            };
            let cams: Vec<_> = prepared
                .cameras(&front)
                .into_iter()
                .map(|(_, c)| c)
                .collect();
            let img = quality::figure_of(&prepared, h, &cams, &Variant::ALL)?;
            let path = dir.join(format!("quality_{name}.png"));
            quality::figure::save_grey_png(&img, &path)?;
            eprintln!("wrote {}", path.display());
        }
        all.push(scores);
    }
    if args.sweep {
        for name in &args.cases {
            sweep(
                &mut md,
                &load_case(name, &args.data, &defaults)?,
                &defaults,
                &mut metric,
            )?;
        }
    }
    match &args.markdown {
        Some(p) => std::fs::write(p, &md).with_context(|| format!("writing {}", p.display()))?,
        None => print!("{md}"),
    }
    if let Some(p) = &args.json {
        let j = serde_json::to_string_pretty(&all).context("serializing scores")?;
        std::fs::write(p, j).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
