//! `cargo bench -p octasplat-bake --bench scale -- [POINTS...]` (default `1M 10M`;
//! `100M` for the big one): a torus of POINTS points is generated straight into a
//! binary PLY (streamed, never held in memory), then `octabake bake` bakes it at the
//! default `--memory` in a child process. Prints wall time, points per second, peak
//! resident memory (the bake's own VmHWM), tiles, and the ratios against the 1M bake
//! measured in the same run.

use octasplat_testkit::bake_args;
use std::io::Write;
use std::path::{Path, PathBuf};

fn parse(s: &str) -> u64 {
    let (n, m) = match s.chars().last() {
        Some('M') => (&s[..s.len() - 1], 1_000_000),
        Some('k') => (&s[..s.len() - 1], 1_000),
        Some('G') => (&s[..s.len() - 1], 1_000_000_000),
        _ => (s, 1),
    };
    n.parse::<u64>().expect("a count like 1M") * m
}

/// A torus (R = 1, r = 0.35), uniform by area, as binary little-endian PLY.
fn generate(path: &Path, n: u64) {
    let mut f = std::io::BufWriter::with_capacity(1 << 22, std::fs::File::create(path).unwrap());
    write!(
        f,
        "ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
    )
    .unwrap();
    let mut rng = octasplat_testkit::synth::Rng::new(7);
    let (rr, r) = (1.0f64, 0.35f64);
    let mut done = 0u64;
    while done < n {
        let u = rng.uniform() * std::f64::consts::TAU;
        let v = rng.uniform() * std::f64::consts::TAU;
        if rng.uniform() * (rr + r) > rr + r * v.cos() {
            continue;
        }
        let p = [
            ((rr + r * v.cos()) * u.cos()) as f32,
            ((rr + r * v.cos()) * u.sin()) as f32,
            (r * v.sin()) as f32,
        ];
        for c in p {
            f.write_all(&c.to_le_bytes()).unwrap();
        }
        done += 1;
    }
    f.flush().unwrap();
}

struct Run {
    points: u64,
    wall: f64,
    peak: f64,
    tiles: u64,
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let mut sizes: Vec<u64> = args.iter().map(|a| parse(a)).collect();
    if sizes.is_empty() {
        sizes = vec![1_000_000, 10_000_000];
    }
    if !sizes.contains(&1_000_000) {
        sizes.insert(0, 1_000_000);
    }
    let exe = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/release/octabake");
    assert!(
        exe.exists(),
        "build it first: cargo build --release -p octasplat-bake"
    );
    let dir = std::env::var_os("OCTABAKE_BENCH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir)
        .join("octabake-scale");
    std::fs::create_dir_all(&dir).unwrap();
    let mut runs = Vec::new();
    for &n in &sizes {
        let input = dir.join(format!("torus-{n}.ply"));
        let t = std::time::Instant::now();
        generate(&input, n);
        println!("generated {n} points in {:.1} s", t.elapsed().as_secs_f64());
        let out = dir.join(format!("torus-{n}.osplat"));
        let t = std::time::Instant::now();
        let o = octasplat_testkit::run(&exe, &bake_args(&input, &out, &["--json", "-q"]));
        let wall = t.elapsed().as_secs_f64();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let peak = v["peak_bytes"].as_f64().unwrap_or(f64::NAN) / (1u64 << 30) as f64;
        let tiles = v["tiles"].as_u64().unwrap_or(0);
        println!(
            "== {n} points: {wall:.1} s, {:.0} points/s, peak {peak:.2} GiB, {tiles} tiles, file {:.2} GB",
            n as f64 / wall,
            v["output_bytes"].as_f64().unwrap_or(0.0) / 1e9
        );
        for st in v["stages"].as_array().into_iter().flatten() {
            println!(
                "     {:<14} {:>9.1} s  peak {}",
                st["name"].as_str().unwrap_or(""),
                st["seconds"].as_f64().unwrap_or(0.0),
                st["peak_bytes"]
                    .as_f64()
                    .map_or("".into(), |b| format!("{:.2} GiB", b / (1u64 << 30) as f64))
            );
        }
        runs.push(Run {
            points: n,
            wall,
            peak,
            tiles,
        });
        let _ = std::fs::remove_file(&input);
        let _ = std::fs::remove_file(&out);
    }
    let base = &runs[0];
    println!(
        "\n| points | wall s | points/s | peak GiB | tiles | time / 1M-bake time | points/s vs 1M |"
    );
    println!("|---|---|---|---|---|---|---|");
    for r in &runs {
        println!(
            "| {} | {:.1} | {:.0} | {:.2} | {} | {:.1}× | {:.2}× |",
            r.points,
            r.wall,
            r.points as f64 / r.wall,
            r.peak,
            r.tiles,
            r.wall / base.wall,
            (r.points as f64 / r.wall) / (base.points as f64 / base.wall)
        );
    }
}
