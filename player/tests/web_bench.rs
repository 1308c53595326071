//! The web player's streaming benchmark (`web/bench/stream.mjs`) through
//! the real `octaplay serve` on loopback, over the baked bunny and generated
//! level-of-detail spheres of the sizes in `OSPLAT_WEB_BENCH_MB` (default
//! `100,1000`; MB), written under `OSPLAT_WEB_BENCH_DIR` (default the system
//! temp dir; kept for reruns). A benchmark, not a test: it only runs when
//! asked, and prints its figures:
//!
//! ```text
//! OSPLAT_WEB_BENCH_MB=100,1000 cargo test --release -p octasplat-player \
//!     --test web_bench -- --ignored --nocapture
//! ```

use octasplat_bake::{BakeOptions, bake_files};
use std::path::PathBuf;
use std::process::Command;

use octasplat_testkit::write_lod_sphere;

#[test]
#[ignore = "benchmark (minutes, GBs of disk): run with --ignored --nocapture"]
fn web_stream_bench() {
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = std::env::var_os("OSPLAT_WEB_BENCH_DIR")
        .map_or_else(std::env::temp_dir, PathBuf::from)
        .join("octasplat-web-bench");
    std::fs::create_dir_all(&dir).expect("bench dir");
    let bunny = dir.join("bunny.osplat");
    if !bunny.exists() {
        let mut opts = BakeOptions::quiet();
        opts.recipe.node_splats = 2048;
        bake_files(&[repo.join("assets/bunny.ply")], &bunny, &opts).expect("bake the bunny");
    }
    let mbs = std::env::var("OSPLAT_WEB_BENCH_MB").unwrap_or_else(|_| "100,1000".into());
    // 56 B per splat, 4/3 of the leaves in all.
    let leaves_per_mb = 1e6 / 56.0 * 0.75;
    let mut files = vec![bunny.clone()];
    for mb in mbs.split(',').filter(|s| !s.is_empty()) {
        let mb: f64 = mb.trim().parse().expect("OSPLAT_WEB_BENCH_MB: MB,MB,...");
        let n = (mb * leaves_per_mb) as usize;
        files.push(write_lod_sphere(&dir, &format!("sphere-{mb}MB.osplat"), n));
    }
    let status = Command::new("node")
        .arg("bench/stream.mjs")
        .arg("--octaplay")
        .arg(env!("CARGO_BIN_EXE_octaplay"))
        .arg("--frame-file")
        .arg(&bunny)
        .args(&files)
        .current_dir(repo.join("web"))
        .status()
        .expect("run node bench/stream.mjs (needs node and npm ci --prefix web)");
    assert!(status.success(), "web/bench/stream.mjs failed: {status}");
}

/// Frame time at a fixed budget, in one run: the web player in headless
/// Chromium on SwiftShader (WebGL2 and WebGPU, `web/bench/stream.mjs
/// --frame-file`: the median of 5 `readPixels`, each a draw and a readback)
/// against native `octaplay`'s renderer on lavapipe (`Headless` with the
/// CPU adapter: the median of 5 `render` calls, each a draw and a readback),
/// the same file (the bunny, 2048-splat nodes), 512 × 512, the file's
/// default view (`fitBox` / `Camera::fit_box`), the same splat budget
/// (`OSPLAT_WEB_BENCH_BUDGET`, default 10 000) and the default sse. A
/// benchmark, not a test:
///
/// ```text
/// cargo test --release -p octasplat-player --test web_bench web_frame_time -- --ignored --nocapture
/// ```
#[test]
#[ignore = "benchmark (a minute): run with --ignored --nocapture"]
fn web_frame_time_bench() {
    use octasplat_player::{GpuOptions, Headless, LodOptions, Style, camera::CameraSpec};
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = tempfile::tempdir().expect("temp dir");
    let bunny = dir.path().join("bunny.osplat");
    let mut opts = BakeOptions::quiet();
    opts.recipe.node_splats = 2048;
    bake_files(&[repo.join("assets/bunny.ply")], &bunny, &opts).expect("bake the bunny");
    let budget: u64 = std::env::var("OSPLAT_WEB_BENCH_BUDGET")
        .map_or(Ok(10_000), |s| s.parse())
        .expect("OSPLAT_WEB_BENCH_BUDGET: a splat count");

    // Native, lavapipe.
    let size = 512;
    let gpu = GpuOptions {
        prefer_cpu: true,
        validation: false,
    };
    let mut h = Headless::with_options(size, size, gpu).expect("a headless renderer");
    let adapter = h.gpu().describe();
    let index = octasplat_player::lod::FileIndex::open(&bunny).expect("index the bake");
    let camera = CameraSpec::default()
        .resolve(&index, 1.0)
        .expect("the default view");
    h.load(
        &bunny,
        LodOptions {
            budget: Some(budget),
            ..Default::default()
        },
    )
    .expect("load the bake");
    let style = Style::default();
    // Converge (stream every wanted node), then time.
    for _ in 0..3 {
        h.render(&camera, &style).expect("render");
    }
    let mut times: Vec<f64> = (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            h.render(&camera, &style).expect("render");
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let stats = h.viewer().expect("loaded").stats();
    let native_ms = times[2];

    // Web, SwiftShader: the same file, size, view and budget.
    let out = Command::new("node")
        .arg("bench/stream.mjs")
        .arg("--octaplay")
        .arg(env!("CARGO_BIN_EXE_octaplay"))
        .arg("--budget")
        .arg(budget.to_string())
        .arg("--frame-file")
        .arg(&bunny)
        .current_dir(repo.join("web"))
        .output()
        .expect("run node bench/stream.mjs (needs node and npm ci --prefix web)");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "web/bench/stream.mjs failed: {}\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    print!("{text}");
    println!(
        "| native octaplay renderer ({adapter}; Headless::render) | {} | {native_ms:.1} |",
        stats.drawn_splats
    );
    println!(
        "native frames (ms, sorted): {times:?}; cpus: {}",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
}
