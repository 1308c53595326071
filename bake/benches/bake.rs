//! `cargo bench -p octasplat-bake`: full bakes (to a file) of noisy tori of 100k and 1M
//! points (10M with `OCTABAKE_BENCH_10M=1`), the bunny and Igea; per-stage times,
//! points per second, peak memory; Open3D beside the 1M torus when it is installed
//! (`OCTABAKE_BENCH_OPEN3D=0` skips it).

use octasplat_bake::{BakeOptions, BakeSummary, bake_cloud_to_file, bake_files};
use octasplat_testkit::synth::{Sampling, Surface, sample};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn mib(b: Option<u64>) -> String {
    b.map(|b| format!("{:.0} MiB", b as f64 / 1048576.0))
        .unwrap_or("n/a".into())
}

/// CPU time (user + system) of this process in seconds, from /proc/self/stat: less
/// sensitive than wall time to other processes sharing the machine.
fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = s.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn report(name: &str, s: &BakeSummary, cpu: f64) {
    println!(
        "\n== {name}: {} points -> {} level-0 splats ({} over {} levels in {} nodes), {:.3} s total ({cpu:.2} CPU s, load {}), {:.0} points/s, peak {}, {:.1} B/splat",
        s.points.read,
        s.points.used,
        s.splats_written.unwrap_or(0),
        s.levels.unwrap_or(0),
        s.nodes.unwrap_or(0),
        s.total_seconds,
        load_average(),
        s.points.read as f64 / s.total_seconds,
        mib(s.peak_bytes),
        s.bytes_per_splat.unwrap_or(0.0)
    );
    for st in &s.stages {
        println!(
            "   {:<12} {:>8.3} s {:>14.0} items/s   peak {}",
            st.name,
            st.seconds,
            st.items_per_second,
            mib(st.peak_bytes)
        );
    }
    println!(
        "   fit: {} cubic {} quadratic {} linear {} flat; {} components; {} outliers",
        s.fit.cubic,
        s.fit.quadratic,
        s.fit.linear,
        s.fit.flat,
        s.components,
        s.points.outliers_removed
    );
}

fn torus(n: usize) -> octasplat_testkit::synth::Synthetic {
    sample(
        Surface::Torus {
            major: 1.0,
            minor: 0.35,
        },
        Sampling {
            n,
            noise: 0.1,
            density_ratio: 1.0,
            seed: 42,
        },
    )
}

fn open3d(points: &[[f64; 3]], dir: &Path) -> Option<serde_json::Value> {
    let raw = dir.join("points.f64");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&raw).ok()?);
    for p in points {
        for c in p {
            f.write_all(&c.to_le_bytes()).ok()?;
        }
    }
    drop(f);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/open3d_normals.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(&raw)
        .arg("16")
        .output();
    let _ = std::fs::remove_file(&raw);
    match out {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            serde_json::from_str(text.lines().last()?).ok()
        }
        Ok(o) => {
            println!(
                "   Open3D skipped: {}",
                String::from_utf8_lossy(&o.stderr)
                    .lines()
                    .last()
                    .unwrap_or("failed")
            );
            None
        }
        Err(e) => {
            println!("   Open3D skipped: python3: {e}");
            None
        }
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument selects cases by name.
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let want = |name: &str| filter.is_empty() || filter.iter().any(|f| name.contains(f.as_str()));
    let (dir, out) = octasplat_testkit::temp_path("bench.osplat");
    let opts = BakeOptions::quiet();
    println!(
        "octabake bench: {} threads, k = {}",
        rayon::current_num_threads(),
        opts.recipe.k
    );
    let mut sizes = vec![100_000usize, 1_000_000];
    if std::env::var("OCTABAKE_BENCH_10M").is_ok_and(|v| v == "1") {
        sizes.push(10_000_000);
    }
    for n in sizes {
        let name = format!("torus-{n}");
        if !want(&name) {
            continue;
        }
        let syn = torus(n);
        let c0 = cpu_seconds();
        let s = bake_cloud_to_file(&syn.cloud, &out, &opts).expect("bake");
        report(&format!("noisy torus {n}"), &s, cpu_seconds() - c0);
        let _ = std::fs::remove_file(&out);
        if n == 1_000_000 && std::env::var("OCTABAKE_BENCH_OPEN3D").map_or(true, |v| v != "0") {
            match open3d(&syn.cloud.positions, dir.path()) {
                Some(v) => {
                    let t = v["total_s"].as_f64().unwrap_or(f64::NAN);
                    println!(
                        "   Open3D {}: estimate_normals(KNN 16) {:.3} s + orient_normals_consistent_tangent_plane(16) {:.3} s = {:.3} s ({:.1} CPU s for the whole script, load {}), peak {}",
                        v["open3d"].as_str().unwrap_or("?"),
                        v["estimate_normals_s"].as_f64().unwrap_or(f64::NAN),
                        v["orient_s"].as_f64().unwrap_or(f64::NAN),
                        t,
                        v["cpu_s_process"].as_f64().unwrap_or(f64::NAN),
                        load_average(),
                        mib(v["peak_bytes"].as_u64())
                    );
                    println!(
                        "   ratio: Open3D normals+orientation / octabake full bake = {:.1}x",
                        t / s.total_seconds
                    );
                }
                None => println!(
                    "   Open3D not available (pip install open3d; apt-get install libusb-1.0-0): skipped"
                ),
            }
        }
    }
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    for (name, rel) in [
        ("bunny", "bunny/bunny_points_34834.ply"),
        ("bunny-raw", "bunny/raw/bun000.ply"),
        ("igea", "igea/igea.ply"),
    ] {
        if !want(name) {
            continue;
        }
        let p: PathBuf = data.join(rel);
        if !p.exists() {
            println!("\n== {name}: {} not found, skipped", p.display());
            continue;
        }
        let c0 = cpu_seconds();
        let s = bake_files(&[p], &out, &opts).expect("bake");
        report(name, &s, cpu_seconds() - c0);
    }
}
