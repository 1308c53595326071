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

use glam::Vec3;
use octasplat_bake::{BakeOptions, bake_files};
use octasplat_format::WriterOptions;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Splats of every file's root node.
const ROOT_SPLATS: usize = 4096;

/// A level-of-detail sphere of `n` leaf splats (16 384 per leaf, each level a
/// quarter, one root of [`ROOT_SPLATS`]): `player/benches/player.rs`'s file.
fn write_lod_sphere(dir: &Path, name: &str, n: usize) -> PathBuf {
    const LEAF: usize = 16_384;
    let path = dir.join(name);
    if path.exists() {
        return path;
    }
    let t = Instant::now();
    let mut w = octasplat_format::SplatWriter::create(&path, WriterOptions::default()).unwrap();
    let a0 = 3.0 / (n as f32).sqrt();
    let z_of = |i: usize, m: usize| 1.0 - (2.0 * i as f64 + 1.0) / m as f64;
    // (id, z max, z min) per node of the previous level.
    let mut prev = Vec::new();
    let mut buf = Vec::with_capacity(LEAF);
    for start in (0..n).step_by(LEAF) {
        let end = (start + LEAF).min(n);
        buf.clear();
        buf.extend(
            (start..end).map(|i| octasplat_testkit::sphere_splat(i, n, Vec3::ZERO, 1.0, a0)),
        );
        let id = w.add_node(0, a0, &buf, &[], &[]).unwrap();
        prev.push((id, z_of(start, n), z_of(end - 1, n)));
    }
    let mut level = 0u8;
    let mut top = n;
    while prev.len() > 1 || top > ROOT_SPLATS {
        level += 1;
        let m = (n >> (2 * u32::from(level))).max(ROOT_SPLATS);
        top = m;
        let a = (3.0 / (m as f32).sqrt()).min(1.0);
        let mut next = Vec::new();
        for g in prev.chunks(4) {
            let zhi = (g[0].1 + f64::from(a)).min(1.0);
            let zlo = (g[g.len() - 1].2 - f64::from(a)).max(-1.0);
            // z_i = 1 - (2i + 1) / m  =>  i = ((1 - z) m - 1) / 2
            let i0 = (((1.0 - zhi) * m as f64 - 1.0) / 2.0).floor().max(0.0) as usize;
            let i1 = ((((1.0 - zlo) * m as f64 - 1.0) / 2.0).ceil() as usize).min(m - 1);
            buf.clear();
            buf.extend(
                (i0..=i1.max(i0))
                    .map(|i| octasplat_testkit::sphere_splat(i, m, Vec3::ZERO, 1.0, a)),
            );
            let kids: Vec<_> = g.iter().map(|x| x.0).collect();
            let id = w.add_node(level, a, &buf, &[], &kids).unwrap();
            next.push((id, g[0].1, g[g.len() - 1].2));
        }
        prev = next;
    }
    let sum = w.finish().unwrap();
    assert_eq!(top, ROOT_SPLATS.min(n), "root of {}", path.display());
    eprintln!(
        "  wrote {} ({} splats, {} nodes, {} levels, {:.0} MiB) in {:.1} s",
        path.display(),
        sum.splat_count,
        sum.node_count,
        sum.level_count,
        sum.file_len as f64 / (1 << 20) as f64,
        t.elapsed().as_secs_f64()
    );
    path
}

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
