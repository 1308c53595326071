//! octaplay benchmark (not a test). Run:
//!
//! ```text
//! cargo bench -p octasplat-player --bench player            # CPU adapter (lavapipe) if present
//! cargo bench -p octasplat-player --bench player -- --gpu   # the real GPU
//! cargo bench -p octasplat-player --bench player -- --quick # small files only
//! ```
//!
//! Measures, in one run: upload throughput of the player's loader from the
//! mapped file beside a bare `queue.write_buffer` loop over the same bytes and
//! a plain memcpy; time to first frame for files of ~100 MiB and ~1 GiB; frame
//! time at 1M and 5M splats. Files are generated (analytic spheres) under
//! `$OCTASPLAT_BENCH_DIR` or the system temp dir and deleted afterwards.

use glam::Vec3;
use octasplat_format::{SplatFile, WriterOptions, mmap::MappedFile};
use octasplat_player::headless::UPLOAD_STEP_BYTES;
use octasplat_player::scene::{LoadLimits, Scene};
use octasplat_player::{Camera, GpuOptions, Headless, Style};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn write_sphere(dir: &Path, name: &str, n: usize) -> PathBuf {
    let path = dir.join(name);
    if path.exists() {
        return path;
    }
    let t = Instant::now();
    // octasplat_player::check::sphere_splats, streamed to bound memory:
    // leaves of LEAF consecutive (Fibonacci order, so banded) splats under a
    // root of every 16th centre with 4x the angular radius.
    const LEAF: usize = 65536;
    let mut w = octasplat_format::SplatWriter::create(&path, WriterOptions::default()).unwrap();
    let a = 3.0 / (n as f32).sqrt();
    let mut leaves = Vec::new();
    let mut coarse = Vec::new();
    let mut leaf = Vec::with_capacity(LEAF);
    for start in (0..n).step_by(LEAF) {
        leaf.clear();
        for i in start..(start + LEAF).min(n) {
            leaf.push(octasplat_player::check::sphere_splat(
                i,
                n,
                Vec3::ZERO,
                1.0,
                a,
            ));
            if i % 16 == 0 {
                coarse.push(octasplat_player::check::sphere_splat(
                    i,
                    n,
                    Vec3::ZERO,
                    1.0,
                    4.0 * a,
                ));
            }
        }
        leaves.push(w.add_node(0, a, &leaf, &[], &[]).unwrap());
    }
    if leaves.len() > 1 {
        w.add_node(1, 4.0 * a, &coarse, &[], &leaves).unwrap();
    }
    let sum = w.finish().unwrap();
    eprintln!(
        "  wrote {} ({} splats, {:.0} MiB) in {:.1} s",
        path.display(),
        sum.splat_count,
        sum.file_len as f64 / (1 << 20) as f64,
        t.elapsed().as_secs_f64()
    );
    path
}

fn gib_s(bytes: u64, secs: f64) -> f64 {
    bytes as f64 / secs / (1u64 << 30) as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn upload_throughput(h: &Headless, path: &Path) {
    let m = MappedFile::open(path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let cut = f.level_cut(0);
    let total: u64 = cut
        .iter()
        .map(|&i| f.node_record_bytes(i).len() as u64)
        .sum();
    let gpu = h.gpu();
    // Warm the page cache so every variant reads resident pages.
    let mut sink = vec![0u8; total as usize];
    let mut memcpy = Vec::new();
    for _ in 0..4 {
        let t = Instant::now();
        let mut o = 0;
        for &i in &cut {
            let b = f.node_record_bytes(i);
            sink[o..o + b.len()].copy_from_slice(b);
            o += b.len();
        }
        std::hint::black_box(&sink);
        memcpy.push(t.elapsed().as_secs_f64());
    }
    memcpy.remove(0);
    drop(sink);
    let wait = || {
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .unwrap()
    };
    let mut bare = Vec::new();
    let mut player = Vec::new();
    let shared = octasplat_player::render::Shared::new(&gpu.device);
    for _ in 0..3 {
        // Bare loop: one buffer, write_buffer per node, submit every UPLOAD_STEP_BYTES.
        let buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: total,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        wait();
        let t = Instant::now();
        let (mut o, mut since) = (0u64, 0u64);
        for &i in &cut {
            let b = f.node_record_bytes(i);
            gpu.queue.write_buffer(&buf, o, b);
            o += b.len() as u64;
            since += b.len() as u64;
            if since >= UPLOAD_STEP_BYTES {
                gpu.queue.submit([]);
                wait();
                since = 0;
            }
        }
        gpu.queue.submit([]);
        wait();
        bare.push(t.elapsed().as_secs_f64());
        drop(buf);
        wait();
        // The player's loader (buffer planning and creation included).
        let t = Instant::now();
        let mut s = Scene::new(
            &gpu.device,
            &shared,
            &f,
            "bench",
            LoadLimits::of(&gpu.device),
            0,
        )
        .unwrap();
        while !s.is_complete() {
            s.upload(&gpu.queue, &f, UPLOAD_STEP_BYTES);
            gpu.queue.submit([]);
            wait();
        }
        player.push(t.elapsed().as_secs_f64());
        drop(s);
        wait();
    }
    let (mc, br, pl) = (median(memcpy), median(bare), median(player));
    println!(
        "upload {:.0} MiB: memcpy {:.2} GiB/s | bare write_buffer loop {:.2} GiB/s | player loader {:.2} GiB/s ({:+.0}% vs bare)",
        total as f64 / (1 << 20) as f64,
        gib_s(total, mc),
        gib_s(total, br),
        gib_s(total, pl),
        (br / pl - 1.0) * 100.0,
    );
}

fn first_frame(opts: GpuOptions, path: &Path, size: (u32, u32)) -> f64 {
    // Time from "open the file" to the first frame's pixels in memory, on a
    // warm device (adapter creation is not part of it).
    let mut h = Headless::with_options(size.0, size.1, opts).unwrap();
    // Compile the pipelines first (an application does so before it opens a file).
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let cam = Camera::fit(Vec3::ZERO, Vec3::ONE, 1.0);
    h.render_mesh(
        &tri,
        &[[0.0, 0.0, 1.0]; 3],
        &[0, 1, 2],
        &cam,
        &Style::default(),
    )
    .unwrap();
    let t = Instant::now();
    let m = MappedFile::open(path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    h.begin_load(&f, "bench").unwrap();
    // One frame's upload budget, as the window does.
    h.upload_step(&f, 16 << 20).unwrap();
    let (lo, hi) = f.bounds();
    let cam = Camera::fit(
        Vec3::from(lo),
        Vec3::from(hi),
        size.0 as f32 / size.1 as f32,
    );
    let img = h.render(&cam, &Style::default()).unwrap();
    std::hint::black_box(img);
    t.elapsed().as_secs_f64()
}

fn frame_time(h: &mut Headless, path: &Path, label: &str) {
    let m = MappedFile::open(path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let r = h.load(&f).unwrap();
    let (w, hh) = h.size();
    let (lo, hi) = f.bounds();
    let cam = Camera::fit_from(
        Vec3::from(lo),
        Vec3::from(hi),
        w as f32 / hh as f32,
        Vec3::new(0.3, 0.4, 1.0),
        Vec3::Y,
    );
    let mut times = Vec::new();
    for msaa in [true, false] {
        let style = Style {
            msaa,
            ..Style::default()
        };
        h.render(&cam, &style).unwrap();
        times.clear();
        for _ in 0..2 {
            let t = Instant::now();
            h.render(&cam, &style).unwrap();
            times.push(t.elapsed().as_secs_f64());
        }
        println!(
            "frame {label} ({} splats) at {w}x{hh}, msaa {msaa}: median {:.1} ms (incl. readback)",
            r.loaded_splats,
            median(times.clone()) * 1e3
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let opts = GpuOptions {
        prefer_cpu: !args.iter().any(|a| a == "--gpu"),
        validation: false,
    };
    let quick = args.iter().any(|a| a == "--quick");
    let dir = std::env::var_os("OCTASPLAT_BENCH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir)
        .join("octasplat-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let size = (1280, 720);
    let mut h = Headless::with_options(size.0, size.1, opts).unwrap();
    println!("adapter: {}", h.gpu().describe());
    println!(
        "cpus: {}",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    let f1m = write_sphere(&dir, "sphere-v2-1m.osplat", 1_000_000);
    let big_n = if quick { 2_000_000 } else { 10_000_000 }; // 10M splats ≈ 0.56 GiB (56 B/splat + a 1/16 root)
    let f5m = (!quick).then(|| write_sphere(&dir, "sphere-v2-5m.osplat", 5_000_000));
    let fbig = write_sphere(&dir, &format!("sphere-v2-{big_n}.osplat"), big_n);

    upload_throughput(&h, &f1m);
    upload_throughput(&h, &fbig);
    for (p, label) in [(&f1m, "1M"), (&fbig, "big")] {
        let bytes = std::fs::metadata(p).unwrap().len();
        let t = median((0..3).map(|_| first_frame(opts, p, size)).collect());
        println!(
            "time to first frame, {} file ({:.0} MiB): {:.1} ms",
            label,
            bytes as f64 / (1 << 20) as f64,
            t * 1e3
        );
    }
    frame_time(&mut h, &f1m, "1M");
    if let Some(f5m) = &f5m {
        frame_time(&mut h, f5m, "5M");
    }
    if std::env::var_os("OCTASPLAT_BENCH_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
