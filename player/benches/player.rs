//! octaplay benchmark (not a test). Run:
//!
//! ```text
//! cargo bench -p octasplat-player --bench player            # CPU adapter (lavapipe) if present
//! cargo bench -p octasplat-player --bench player -- --gpu   # the real GPU
//! cargo bench -p octasplat-player --bench player -- --quick # 20 MB and 200 MB files
//! cargo bench -p octasplat-player --bench player -- --big   # also a 10 GB file
//! ```
//!
//! Measures, in one run, on level-of-detail hierarchies of an analytic
//! sphere (leaves of 16 384 splats, each coarser level a quarter of the
//! splats, up to one root of 4096 splats in every file) of about 100 MB and
//! 1 GB (10 GB with `--big`):
//! time to first frame (file open to pixels, device and pipelines ready)
//! against file size; frame time against the splat budget and against file
//! size at the same view and budget; upload throughput of the streaming
//! loader and of the whole-cut loader beside a bare `queue.write_buffer`
//! loop over the same bytes and a plain memcpy; resident GPU memory against
//! the budgets. Files are generated under `$OCTASPLAT_BENCH_DIR` or the
//! system temp dir and deleted afterwards (`OCTASPLAT_BENCH_KEEP=1` keeps them).

use glam::Vec3;
use octasplat_format::{SplatFile, mmap::MappedFile};
use octasplat_player::{Camera, GpuOptions, Headless, LodOptions, Style};
use std::path::{Path, PathBuf};
use std::time::Instant;

fn gib_s(bytes: u64, secs: f64) -> f64 {
    bytes as f64 / secs / (1u64 << 30) as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Bytes the bare loop queues before a submit (bounds staging memory).
const UPLOAD_STEP_BYTES: u64 = 64 << 20;

fn upload_throughput(h: &mut Headless, path: &Path) {
    let m = MappedFile::open(path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let cut = f.level_cut(0);
    let total: u64 = cut
        .iter()
        .map(|&i| f.node_record_bytes(i).len() as u64)
        .sum();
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
    let wait = |h: &Headless| {
        h.gpu()
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .unwrap()
    };
    let mut bare = Vec::new();
    let mut player = Vec::new();
    let (lo, hi) = f.bounds();
    let cam = Camera::fit_from(lo.into(), hi.into(), 1.0, Vec3::new(0.3, 0.5, 1.0), Vec3::Y);
    for _ in 0..3 {
        let gpu = h.gpu();
        // Bare loop: one buffer, write_buffer per node, submit every UPLOAD_STEP_BYTES.
        let buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: total,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        wait(h);
        let t = Instant::now();
        let (mut o, mut since) = (0u64, 0u64);
        for &i in &cut {
            let b = f.node_record_bytes(i);
            gpu.queue.write_buffer(&buf, o, b);
            o += b.len() as u64;
            since += b.len() as u64;
            if since >= UPLOAD_STEP_BYTES {
                gpu.queue.submit([]);
                wait(h);
                since = 0;
            }
        }
        gpu.queue.submit([]);
        wait(h);
        bare.push(t.elapsed().as_secs_f64());
        drop(buf);
        wait(h);
        // The player's loader for a whole cut (`--level 0`: the viewer's loader
        // thread verifying each node, buffer creation included).
        let t = Instant::now();
        if let Err(e) = h.load(path, LodOptions::level(0)) {
            println!("upload: the player's whole-cut loader refused level 0: {e}");
            return;
        }
        h.converge(&cam).unwrap();
        player.push(t.elapsed().as_secs_f64());
        h.load(path, LodOptions::default()).unwrap();
        wait(h);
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

use octasplat_testkit::write_lod_sphere;

/// The bench's view: the sphere fitted, from an oblique direction.
fn bench_camera(size: (u32, u32)) -> Camera {
    Camera::fit_from(
        Vec3::splat(-1.0),
        Vec3::splat(1.0),
        size.0 as f32 / size.1 as f32,
        Vec3::new(0.3, 0.4, 1.0),
        Vec3::Y,
    )
}

/// Time from opening the file to the root being resident, and to the first
/// frame's pixels in memory (the root drawn), on a warm device with compiled
/// pipelines; and the root's splats.
fn lod_first_frame(h: &mut Headless, path: &Path) -> (f64, f64, u64) {
    let cam = bench_camera(h.size());
    let t = Instant::now();
    h.load(path, LodOptions::default()).unwrap();
    // Frames before the root arrives would be blank; wait for the loader.
    while h.step(&cam, u64::MAX).unwrap().resident_nodes == 0 {
        std::thread::sleep(std::time::Duration::from_micros(100));
    }
    let ready = t.elapsed().as_secs_f64();
    let img = h.render_frame(&cam, &Style::default(), u64::MAX).unwrap();
    std::hint::black_box(img);
    (
        ready,
        t.elapsed().as_secs_f64(),
        h.viewer().unwrap().stats().drawn_splats,
    )
}

/// Converge at `budget` and time frames (draw + readback), median of 3.
fn lod_frame_time(
    h: &mut Headless,
    path: &Path,
    budget: u64,
) -> (f64, octasplat_player::LodStats, f64) {
    let cam = bench_camera(h.size());
    h.load(
        path,
        LodOptions {
            budget: Some(budget),
            sse_px: 0.25,
            ..Default::default()
        },
    )
    .unwrap();
    let t = Instant::now();
    h.render(&cam, &Style::default()).unwrap();
    let converge = t.elapsed().as_secs_f64();
    let times = (0..3)
        .map(|_| {
            let t = Instant::now();
            h.render(&cam, &Style::default()).unwrap();
            t.elapsed().as_secs_f64()
        })
        .collect();
    (median(times), h.viewer().unwrap().stats(), converge)
}

fn mib(b: u64) -> f64 {
    b as f64 / (1 << 20) as f64
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let opts = GpuOptions {
        prefer_cpu: !args.iter().any(|a| a == "--gpu"),
        validation: false,
    };
    let quick = args.iter().any(|a| a == "--quick");
    let big = args.iter().any(|a| a == "--big");
    let dir = std::env::var_os("OCTASPLAT_BENCH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir)
        .join("octasplat-bench");
    std::fs::create_dir_all(&dir).unwrap();
    // 640x360: on a 2-core CPU adapter a 1280x720 frame of 100k splats takes ~0.9 s.
    let size = (640, 360);
    let mut h = Headless::with_options(size.0, size.1, opts).unwrap();
    println!("adapter: {}", h.gpu().describe());
    println!(
        "cpus: {}",
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    // 56 B per splat, 4/3 of the leaves in all: 100 MB ≈ 1.34M leaf splats.
    let leaves_per_mb = 1e6 / 56.0 * 0.75;
    let mut sizes: Vec<(f64, &str)> = if quick {
        vec![(20.0, "20MB"), (200.0, "200MB")]
    } else {
        vec![(100.0, "100MB"), (1000.0, "1GB")]
    };
    if big {
        sizes.push((10_000.0, "10GB"));
    }
    let files: Vec<(PathBuf, &str, u64, usize)> = sizes
        .iter()
        .map(|&(mb, label)| {
            let n = (mb * leaves_per_mb) as usize;
            let p = write_lod_sphere(&dir, &format!("sphere-lod-{label}.osplat"), n);
            let bytes = std::fs::metadata(&p).unwrap().len();
            (p, label, bytes, n)
        })
        .collect();
    // Compile the pipelines first (an application does so before it opens a file).
    let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    h.render_mesh(
        &tri,
        &[[0.0, 0.0, 1.0]; 3],
        &[0, 1, 2],
        &Camera::fit(Vec3::ZERO, Vec3::ONE, 1.0),
        &Style::default(),
    )
    .unwrap();
    lod_first_frame(&mut h, &files[0].0);

    println!("\n## time to first frame (open to pixels; root drawn)");
    let mut ttff = Vec::new();
    for (p, label, bytes, _) in &files {
        let nodes = SplatFile::parse(MappedFile::open(p).unwrap().bytes())
            .unwrap()
            .nodes()
            .len();
        let runs: Vec<(f64, f64, u64)> = (0..3).map(|_| lod_first_frame(&mut h, p)).collect();
        // Apart: mapping, parsing and indexing the file (no device work).
        let open = median(
            (0..3)
                .map(|_| {
                    let t = Instant::now();
                    std::hint::black_box(octasplat_player::lod::FileIndex::open(p).unwrap());
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        );
        let ready = median(runs.iter().map(|r| r.0).collect());
        let t = median(runs.iter().map(|r| r.1).collect());
        ttff.push((ready, t));
        println!(
            "first frame {label} ({:.0} MiB, {nodes} nodes): open + parse + index {:.1} ms; root resident after {:.1} ms ({:.2}x the smallest file), \
             first frame {:.1} ms ({:.2}x; drawing the {} root splats dominates on a CPU adapter)",
            mib(*bytes),
            open * 1e3,
            ready * 1e3,
            ready / ttff[0].0,
            t * 1e3,
            t / ttff[0].1,
            runs[0].2,
        );
    }

    println!(
        "\n## frame time against the splat budget ({}x{}, sse 0.25 px)",
        size.0, size.1
    );
    let (largest, llabel, _, _) = files.last().unwrap();
    let budgets: &[u64] = if quick {
        &[50_000, 100_000, 200_000]
    } else {
        &[100_000, 250_000, 500_000, 1_000_000]
    };
    let same_budget = if quick { 100_000 } else { 500_000 };
    let mut base = None;
    for &b in budgets {
        let (t, s, conv) = lod_frame_time(&mut h, largest, b);
        let t0 = *base.get_or_insert(t);
        println!(
            "frame {llabel} budget {b}: {:.1} ms, {} splats in {} nodes, {:.2}x budget {}; \
             resident {:.0} MiB (vram budget {:.0} MiB), converged in {:.2} s",
            t * 1e3,
            s.drawn_splats,
            s.drawn_nodes,
            t / t0,
            budgets[0],
            mib(s.resident_bytes),
            mib(h.viewer().unwrap().vram),
            conv
        );
    }

    println!("\n## frame time against file size (same view, budget {same_budget})");
    let mut first = None;
    let mut previous = None;
    for (p, label, bytes, n) in &files {
        let (t, s, _) = lod_frame_time(&mut h, p, same_budget);
        let t0 = *first.get_or_insert(t);
        let tp = previous.replace(t).unwrap_or(t);
        println!(
            "frame {label} ({:.0} MiB, {:.1} M leaf splats) budget {same_budget}: {:.1} ms, {} splats drawn in {} nodes ({:.3} ms per 1k), {:.2}x the smallest file, {:.2}x the previous (10x smaller) file",
            mib(*bytes),
            *n as f64 / 1e6,
            t * 1e3,
            s.drawn_splats,
            s.drawn_nodes,
            t * 1e6 / s.drawn_splats.max(1) as f64,
            t / t0,
            t / tp
        );
    }

    println!("\n## GPU memory against the vram budget (largest file, 4 close-ups, twice)");
    for vram in [16u64 << 20, 64 << 20] {
        h.load(
            largest,
            LodOptions {
                vram: Some(vram),
                budget: Some(same_budget),
                sse_px: 0.25,
                ..Default::default()
            },
        )
        .unwrap();
        let mut worst = 0;
        for k in 0..8 {
            // Close-ups of the north pole, the equator and the south pole:
            // each wants its own nodes.
            let d = [Vec3::Z, Vec3::X, -Vec3::Z, -Vec3::X][k % 4];
            let up = Vec3::X.cross(d).try_normalize().unwrap_or(Vec3::Y);
            let mut cam = Camera::fit_from(Vec3::splat(-1.0), Vec3::splat(1.0), 16.0 / 9.0, d, up);
            cam.zoom(0.45);
            h.render(&cam, &Style::default()).unwrap();
            worst = worst.max(h.viewer().unwrap().stats().resident_bytes);
        }
        let s = h.viewer().unwrap().stats();
        println!(
            "vram {:.0} MiB: max resident {:.1} MiB, {} nodes uploaded ({:.0} MiB), {} evicted",
            mib(vram),
            mib(worst),
            s.uploaded_nodes,
            mib(s.uploaded_bytes),
            s.evicted_nodes
        );
    }

    println!("\n## upload throughput (smallest file)");
    upload_throughput(&mut h, &files[0].0);
    // The streaming loader: everything at level 0 (huge budget, tiny threshold).
    {
        let p = &files[0].0;
        let cam = Camera::fit_from(
            Vec3::splat(-1.0),
            Vec3::splat(1.0),
            16.0 / 9.0,
            Vec3::Z,
            Vec3::Y,
        );
        let mut rates = Vec::new();
        let mut bytes = 0;
        for _ in 0..3 {
            h.load(
                p,
                LodOptions {
                    budget: Some(u64::MAX / 2),
                    vram: Some(u64::MAX / 2),
                    sse_px: 1e-6,
                    ..Default::default()
                },
            )
            .unwrap();
            let t = Instant::now();
            h.converge(&cam).unwrap();
            let secs = t.elapsed().as_secs_f64();
            bytes = h.viewer().unwrap().stats().uploaded_bytes;
            rates.push(gib_s(bytes, secs));
        }
        println!(
            "streaming loader (selection, loader thread, per-node buffers): {:.0} MiB at {:.2} GiB/s",
            mib(bytes),
            median(rates)
        );
    }
    if std::env::var_os("OCTASPLAT_BENCH_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
