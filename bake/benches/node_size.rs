//! `cargo bench -p octasplat-bake --bench node_size`: what the node size of the v2
//! hierarchy costs and buys, on a 1 M-point torus and on Igea and the Autzen lidar
//! tile when `../shared/data` is there.
//!
//! For each `--node-splats` value: nodes, levels, bytes per level-0 splat and the
//! hierarchy's share of the file (node table and padding), parse time, the parallel
//! `verify` time, and the **culling waste** of a close-up: the camera sees a box of
//! 1/64 of the model's volume (16 boxes spread over the model), a player draws every
//! level-0 node whose bounds meet the box, and the waste is the splats it draws
//! divided by the splats whose centre is in the box (1 = perfect culling). Small
//! nodes cull well but cost draw calls, checksums and node-table bytes; the
//! per-node costs are independent of the size, so the table shows the trade.

use octasplat_bake::{bake_cloud_to_file, bake_files};
use octasplat_format::SplatFile;
use octasplat_format::mmap::MappedFile;
use octasplat_testkit::synth::{Sampling, Surface, sample};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn boxes(lo: [f32; 3], hi: [f32; 3]) -> Vec<([f32; 3], [f32; 3])> {
    // A quarter of the extent per axis (1/64 of the volume), at 16 places.
    let mut out = Vec::new();
    for i in 0..16u32 {
        let t = [
            (i % 4) as f32 / 4.0 + 0.05,
            ((i / 4) % 4) as f32 / 4.0 + 0.05,
            0.375,
        ];
        let a: [f32; 3] = [0, 1, 2].map(|k| lo[k] + (hi[k] - lo[k]) * t[k]);
        let b: [f32; 3] = [0, 1, 2].map(|k| a[k] + (hi[k] - lo[k]) * 0.25);
        out.push((a, b));
    }
    out
}

fn measure(name: &str, file: &Path, node: u32, level0: u64) {
    let map = MappedFile::open(file).unwrap();
    let t = Instant::now();
    let f = SplatFile::parse(map.bytes()).unwrap();
    let parse = t.elapsed().as_secs_f64();
    let t = Instant::now();
    {
        use rayon::prelude::*;
        f.verify_sections().unwrap();
        (0..f.node_count())
            .into_par_iter()
            .for_each(|i| f.verify_node(i).unwrap());
    }
    let verify = t.elapsed().as_secs_f64();
    let leaves = f.level_cut(0);
    let centres: Vec<Vec<[f32; 3]>> = leaves
        .iter()
        .map(|&i| f.node_splats(i).map(|s| s.centre).collect())
        .collect();
    let (lo, hi) = f.bounds();
    let (mut drawn, mut inside) = (0u64, 0u64);
    for (a, b) in boxes(lo, hi) {
        for (k, &i) in leaves.iter().enumerate() {
            let n = f.nodes()[i];
            let meets = (0..3).all(|d| n.bounds_min[d] <= b[d] && n.bounds_max[d] >= a[d]);
            if meets {
                drawn += u64::from(n.splat_count);
            }
            inside += centres[k]
                .iter()
                .filter(|c| (0..3).all(|d| c[d] >= a[d] && c[d] <= b[d]))
                .count() as u64;
        }
    }
    let table = (f.node_count() * 96) as f64;
    let payload = f.splat_count() as f64 * (56 + f.attribute_stride()) as f64;
    let overhead = (f.file_len() as f64 - payload) / f.file_len() as f64;
    println!(
        "| {name} | {node} | {} | {} | {:.1} | {:.2}% ({:.1} KiB table) | {:.3} | {:.1} | {:.2} |",
        f.node_count(),
        f.level_count(),
        f.file_len() as f64 / level0 as f64,
        overhead * 100.0,
        table / 1024.0,
        parse * 1e3,
        verify * 1e3,
        drawn as f64 / inside.max(1) as f64,
    );
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let sizes = [1024u32, 4096, 8192, 16384, 65536];
    println!(
        "| case | node splats | nodes | levels | bytes / level-0 splat | hierarchy overhead | parse ms | verify ms | culling waste |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    let torus = sample(
        Surface::Torus {
            major: 1.0,
            minor: 0.35,
        },
        Sampling {
            n: 1_000_000,
            noise: 0.1,
            density_ratio: 1.0,
            seed: 42,
        },
    );
    for &node in &sizes {
        let out = dir.path().join(format!("torus-{node}.osplat"));
        let o = octasplat_testkit::opts_with_nodes(node);
        let s = bake_cloud_to_file(&torus.cloud, &out, &o).unwrap();
        measure("torus 1M", &out, node, s.points.used);
    }
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    for (name, rel) in [
        ("Igea", "igea/igea.ply"),
        ("Autzen lidar", "lidar/autzen_trim.laz"),
    ] {
        let input = data.join(rel);
        if !input.exists() {
            println!("({name}: {} not found, skipped)", input.display());
            continue;
        }
        for &node in &sizes {
            let out = dir.path().join(format!("{name}-{node}.osplat"));
            let o = octasplat_testkit::opts_with_nodes(node);
            let s = bake_files(std::slice::from_ref(&input), &out, &o).unwrap();
            measure(name, &out, node, s.points.used);
        }
    }
}
