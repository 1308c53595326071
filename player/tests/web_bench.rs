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
