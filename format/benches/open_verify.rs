//! Benchmark: open + validate time and `verify` throughput of a >= 1 GiB
//! `.osplat` file, beside the raw read bandwidth of the same file, all in one run.
//!
//! `cargo bench -p octasplat-format --bench open_verify`
//! Environment: `OSPLAT_BENCH_DIR` (where the temporary file goes, default the
//! system temp dir), `OSPLAT_BENCH_MIB` (file size, default 1100 MiB),
//! `OSPLAT_BENCH_FILE` (a path to keep the file at: written only if it does not
//! exist, and not removed, so that two builds can be timed on the same file).
//! The file was just written, so all reads are from the page cache: the raw
//! read figure is the memory-bandwidth ceiling the other two are compared to.

use octasplat_format::mmap::MappedFile;
use octasplat_format::{
    AlignedBytes, AttrType, AttributeDesc, NodeId, RECORD_BYTES, Splat, SplatFile, SplatWriter,
    WriterOptions, attr,
};
use std::io::Read;
use std::time::{Duration, Instant};

/// VmHWM (peak resident set) of this process in bytes, where /proc has it.
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The median time of `runs` runs of `f` (what it returns is dropped after the clock stops).
fn timed<T>(runs: usize, mut f: impl FnMut() -> T) -> Duration {
    let mut v: Vec<Duration> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            let kept = f();
            let e = t.elapsed();
            drop(kept);
            e
        })
        .collect();
    v.sort();
    v[v.len() / 2]
}

/// A gently curved octagon of extent `w` at `c`, facing +z.
fn splat(c: [f32; 3], w: f32) -> Splat {
    let mut s = Splat {
        centre: c,
        frame: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        omega: [w; 4],
        lift: [0.05 * w; 8],
        normals: [[0.0, 0.0, 1.0]; 9],
    };
    for (i, p) in octasplat_format::ring(s.omega).iter().enumerate() {
        let l = (p[0] * p[0] + p[1] * p[1] + 1.0).sqrt();
        s.normals[i + 1] = [0.1 * p[0] / w / l, 0.1 * p[1] / w / l, 1.0 / l];
        let n = s.normals[i + 1];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        s.normals[i + 1] = n.map(|x| x / len);
    }
    s
}

fn main() {
    let mib: u64 = std::env::var("OSPLAT_BENCH_MIB")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1100);
    let dir = std::env::var_os("OSPLAT_BENCH_DIR").map_or_else(std::env::temp_dir, Into::into);
    let tmp = tempfile::tempdir_in(&dir).expect("temporary directory");
    let kept = std::env::var_os("OSPLAT_BENCH_FILE").map(std::path::PathBuf::from);
    let path = kept
        .clone()
        .unwrap_or_else(|| tmp.path().join("bench.osplat"));
    if kept.is_some() && path.exists() {
        measure(&path);
        return;
    }
    // Level 0 plus 1/3 for the coarse levels, 56 + 4 bytes per splat.
    let splats = mib * (1 << 20) * 3 / 4 / (RECORD_BYTES as u64 + 4);
    const NODE: usize = 8192;

    // Write: a plane of curved octagons (a 2-D grid, in 64×256 tiles so that
    // nodes are compact) with colour, and a coarse level per 4 nodes.
    let t = Instant::now();
    let options = WriterOptions {
        origin: [1e5, 2e5, 10.0],
        attributes: vec![AttributeDesc {
            name: attr::RGBA8.into(),
            ty: AttrType::U8,
            count: 4,
        }],
        metadata: r#"{"tool":"open_verify bench"}"#.into(),
        ..Default::default()
    };
    let mut w = SplatWriter::create(&path, options).expect("create");
    let side = (splats as f64).sqrt().ceil() as u64;
    let at = |i: u64| -> [f32; 3] {
        let tile = i / NODE as u64;
        let (tx, ty) = (tile % (side / 128).max(1), tile / (side / 128).max(1));
        let j = i % NODE as u64;
        [
            (tx * 128 + j % 128) as f32,
            (ty * 128 + j / 128) as f32,
            0.0,
        ]
    };
    // Streaming: per level, the nodes waiting for their 3 siblings (with the every-4th
    // subsample their parent is made from); a parent is written as soon as 4 wait, so
    // the bench holds at most 4 nodes' subsamples per level, not a whole level.
    let hwm_before = peak_rss();
    let mut pending: Vec<Vec<(NodeId, Vec<Splat>)>> = Vec::new();
    fn parent(
        w: &mut SplatWriter,
        l: usize,
        group: Vec<(NodeId, Vec<Splat>)>,
    ) -> (NodeId, Vec<Splat>) {
        let ids: Vec<NodeId> = group.iter().map(|g| g.0).collect();
        let s: Vec<Splat> = group
            .into_iter()
            .flat_map(|g| g.1)
            .map(|x| splat(x.centre, x.omega[0] * 2.0))
            .collect();
        let colours: Vec<u8> = (0..s.len()).flat_map(|k| [k as u8, 0, 0, 255]).collect();
        let id = w
            .add_node(l as u8, (1u32 << l) as f32, &s, &colours, &ids)
            .expect("node");
        (id, s.iter().step_by(4).copied().collect())
    }
    let mut buf = Vec::with_capacity(NODE);
    for start in (0..splats).step_by(NODE) {
        buf.clear();
        buf.extend((start..(start + NODE as u64).min(splats)).map(|i| splat(at(i), 0.6)));
        let colours: Vec<u8> = (0..buf.len()).flat_map(|k| [k as u8, 0, 0, 255]).collect();
        let id = w.add_node(0, 1.0, &buf, &colours, &[]).expect("leaf");
        let mut node = (id, buf.iter().step_by(4).copied().collect::<Vec<_>>());
        let mut l = 0;
        loop {
            if pending.len() <= l {
                pending.push(Vec::new());
            }
            pending[l].push(node);
            if pending[l].len() < 4 {
                break;
            }
            let group = std::mem::take(&mut pending[l]);
            node = parent(&mut w, l + 1, group);
            l += 1;
        }
    }
    // Flush the partial groups upwards until one root remains.
    let mut l = 0;
    while l < pending.len() {
        let group = std::mem::take(&mut pending[l]);
        let top = l + 1 == pending.len() && group.len() == 1;
        if !group.is_empty() && !top {
            let node = parent(&mut w, l + 1, group);
            if pending.len() <= l + 1 {
                pending.push(Vec::new());
            }
            pending[l + 1].push(node);
        }
        l += 1;
    }
    let summary = w.finish().expect("finish");
    let write_s = t.elapsed().as_secs_f64();
    let hwm_after = peak_rss();
    let bytes = summary.file_len;
    let gb = bytes as f64 / 1e9;
    println!(
        "file: {} splats, {} nodes, {} levels, {bytes} bytes ({:.3} GiB), {:.2} bytes per splat",
        summary.splat_count,
        summary.node_count,
        summary.level_count,
        bytes as f64 / (1u64 << 30) as f64,
        bytes as f64 / summary.splat_count as f64
    );
    println!(
        "write (generate + encode + hash + spool + assemble + fsync): {write_s:.2} s, {:.2} GB/s, {:.2} M splats/s",
        gb / write_s,
        summary.splat_count as f64 / write_s / 1e6
    );
    if let (Some(a), Some(b)) = (hwm_before, hwm_after) {
        println!(
            "writer + streaming generator: peak resident memory {:.1} MiB before writing, {:.1} MiB after ({:.1} MiB more for {} splats; the file is {:.0} MiB)",
            a as f64 / 1048576.0,
            b as f64 / 1048576.0,
            (b - a) as f64 / 1048576.0,
            summary.splat_count,
            bytes as f64 / 1048576.0
        );
    }
    measure(&path);
    // `tmp` is removed here.
}

/// Read, open, validate and verify the file at `path`, printing the figures.
fn measure(path: &std::path::Path) {
    let bytes = std::fs::metadata(path).expect("the bench file").len();
    let gb = bytes as f64 / 1e9;

    // Raw read bandwidth: the whole file into a buffer, 3 runs.
    let mut buf = vec![0u8; bytes as usize];
    let raw = timed(3, || {
        std::fs::File::open(path)
            .unwrap()
            .read_exact(&mut buf)
            .unwrap();
    });
    drop(buf);
    let raw_gbs = gb / raw.as_secs_f64();
    println!(
        "raw read into a buffer:      {:>9.3} ms  {raw_gbs:6.2} GB/s",
        raw.as_secs_f64() * 1e3
    );

    // Open (map) + parse/validate, 11 runs.
    let open = timed(11, || {
        let map = MappedFile::open(path).unwrap();
        let f = SplatFile::parse(map.bytes()).unwrap();
        std::hint::black_box(f.node_count());
        drop(f);
        map // unmapped after the clock stops
    });
    println!(
        "open + validate (mmap):      {:>9.3} ms  ({:.5} of the raw read time)",
        open.as_secs_f64() * 1e3,
        open.as_secs_f64() / raw.as_secs_f64()
    );

    // Checksums only (the integrity part of verify), over the mapped file.
    let map0 = MappedFile::open(path).unwrap();
    let f0 = SplatFile::parse(map0.bytes()).unwrap();
    let sums = timed(3, || {
        let mut acc = 0u64;
        for i in 0..f0.node_count() {
            acc ^= xxhash_rust::xxh3::xxh3_64(f0.node_block(i));
        }
        std::hint::black_box(acc);
    });
    println!(
        "node checksums only (mmap):  {:>9.3} ms  {:6.2} GB/s",
        sums.as_secs_f64() * 1e3,
        gb / sums.as_secs_f64()
    );
    verify_figures(path, &f0, gb, raw_gbs, gb / sums.as_secs_f64());
}

/// `verify` on all cores and on one over `f0` (mapped), the validation alone
/// and `verify` over an in-memory copy of `path`.
fn verify_figures(
    path: &std::path::Path,
    f0: &SplatFile<'_>,
    gb: f64,
    raw_gbs: f64,
    sums_gbs: f64,
) {
    // Full verify on all cores (what `octabake verify` does: verify_node per node in parallel).
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let par = timed(3, || {
        f0.verify_sections().unwrap();
        let next = std::sync::atomic::AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if i >= f0.node_count() {
                            break;
                        }
                        f0.verify_node(i).unwrap();
                    }
                });
            }
        });
    });
    let par_gbs = gb / par.as_secs_f64();
    println!(
        "verify, {threads} threads (mmap):    {:>9.3} ms  {par_gbs:6.2} GB/s",
        par.as_secs_f64() * 1e3
    );

    // verify (one thread: checksums + decoding every vertex for the bounds) over the mapped file, 3 runs.
    let map = MappedFile::open(path).unwrap();
    let f = SplatFile::parse(map.bytes()).unwrap();
    let ver = timed(3, || {
        f.verify().unwrap();
    });
    let ver_gbs = gb / ver.as_secs_f64();
    println!(
        "verify, 1 thread (mmap):     {:>9.3} ms  {ver_gbs:6.2} GB/s ({:.2}x raw read bandwidth)",
        ver.as_secs_f64() * 1e3,
        ver_gbs / raw_gbs
    );
    println!(
        "ratios to the raw read: checksums {:.2}x, verify {threads} threads {:.2}x",
        sums_gbs / raw_gbs,
        par_gbs / raw_gbs
    );

    // verify over an in-memory copy: hashing speed without page-fault cost.
    let mem = AlignedBytes::read(path).unwrap();
    // Validate only (no mapping, no system calls), 401 runs.
    let parse = timed(401, || {
        let f = SplatFile::parse(mem.bytes()).unwrap();
        std::hint::black_box(f.node_count());
        f // freed after the clock stops
    });
    println!(
        "validate only (in memory):   {:>9.4} ms  ({} nodes, {:.1} ns a node)",
        parse.as_secs_f64() * 1e3,
        f0.node_count(),
        parse.as_secs_f64() * 1e9 / f0.node_count() as f64
    );
    let fm = SplatFile::parse(mem.bytes()).unwrap();
    let verm = timed(1, || {
        fm.verify().unwrap();
    });
    let verm_gbs = gb / verm.as_secs_f64();
    println!(
        "verify (in-memory buffer):   {:>9.3} ms  {verm_gbs:6.2} GB/s ({:.2}x raw read bandwidth)",
        verm.as_secs_f64() * 1e3,
        verm_gbs / raw_gbs
    );
}
