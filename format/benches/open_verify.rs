//! Benchmark: open + validate time and `verify` throughput of a >= 1 GiB
//! `.osplat` file, beside the raw read bandwidth of the same file, all in one run.
//!
//! `cargo bench -p octasplat-format --bench open_verify`
//! Environment: `OSPLAT_BENCH_DIR` (where the temporary file goes, default the
//! system temp dir), `OSPLAT_BENCH_MIB` (file size, default 1100 MiB).
//! The file was just written, so all reads are from the page cache: the raw
//! read figure is the memory-bandwidth ceiling the other two are compared to.

use octasplat_format::mmap::MappedFile;
use octasplat_format::{
    AlignedBytes, ColorMode, SPLAT_BYTES, Splat, SplatFile, SplatWriter, WriterOptions,
};
use std::io::Read;
use std::time::{Duration, Instant};

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let mib: u64 = std::env::var("OSPLAT_BENCH_MIB")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1100);
    let dir = std::env::var_os("OSPLAT_BENCH_DIR").map_or_else(std::env::temp_dir, Into::into);
    let tmp = tempfile::tempdir_in(&dir).expect("temporary directory");
    let path = tmp.path().join("bench.osplat");
    let splats = mib * (1 << 20) / (SPLAT_BYTES as u64 + 4);

    // Write: a grid of flat octagons with per-splat colour.
    let t = Instant::now();
    let options = WriterOptions {
        chunk_size: 4096,
        origin: [1e5, 2e5, 10.0],
        color_mode: ColorMode::PerSplat,
    };
    let mut w = SplatWriter::create(&path, options).expect("create");
    let side = (splats as f64).cbrt().ceil() as u64;
    for i in 0..splats {
        let c = [
            (i % side) as f32,
            ((i / side) % side) as f32,
            (i / side / side) as f32,
        ];
        let mut s = Splat::default();
        s.positions[0] = c;
        s.normals[0] = [0.0, 0.0, 1.0];
        for v in 1..9 {
            let a = (v - 1) as f32 * std::f32::consts::TAU / 8.0;
            s.positions[v] = [c[0] + 0.4 * a.cos(), c[1] + 0.4 * a.sin(), c[2] + 0.05];
            s.normals[v] = [0.1 * a.cos(), 0.1 * a.sin(), 1.0];
        }
        w.push(&s, &[[i as u8, 0, 0, 255]]).expect("push");
    }
    let summary = w.finish(r#"{"tool":"open_verify bench"}"#).expect("finish");
    let write_s = t.elapsed().as_secs_f64();
    let bytes = summary.file_bytes;
    let gb = bytes as f64 / 1e9;
    println!(
        "file: {} splats, {} chunks, {bytes} bytes ({:.3} GiB)",
        summary.splat_count,
        summary.chunk_count,
        bytes as f64 / (1u64 << 30) as f64
    );
    println!(
        "write (generate + quantize + hash + fsync): {write_s:.2} s, {:.2} GB/s",
        gb / write_s
    );

    // Raw read bandwidth: the whole file into a buffer, 3 runs.
    let mut buf = vec![0u8; bytes as usize];
    let raw = median(
        (0..3)
            .map(|_| {
                let t = Instant::now();
                std::fs::File::open(&path)
                    .unwrap()
                    .read_exact(&mut buf)
                    .unwrap();
                t.elapsed()
            })
            .collect(),
    );
    drop(buf);
    let raw_gbs = gb / raw.as_secs_f64();
    println!(
        "raw read into a buffer:      {:>9.3} ms  {raw_gbs:6.2} GB/s",
        raw.as_secs_f64() * 1e3
    );

    // Open (map) + parse/validate, 11 runs.
    let open = median(
        (0..11)
            .map(|_| {
                let t = Instant::now();
                let map = MappedFile::open(&path).unwrap();
                let f = SplatFile::parse(map.bytes()).unwrap();
                std::hint::black_box(f.chunk_count());
                t.elapsed()
            })
            .collect(),
    );
    println!(
        "open + validate (mmap):      {:>9.3} ms  ({:.5} of the raw read time)",
        open.as_secs_f64() * 1e3,
        open.as_secs_f64() / raw.as_secs_f64()
    );

    // verify over the mapped file, 3 runs.
    let map = MappedFile::open(&path).unwrap();
    let f = SplatFile::parse(map.bytes()).unwrap();
    let ver = median(
        (0..3)
            .map(|_| {
                let t = Instant::now();
                f.verify().unwrap();
                t.elapsed()
            })
            .collect(),
    );
    let ver_gbs = gb / ver.as_secs_f64();
    println!(
        "verify (mmap):               {:>9.3} ms  {ver_gbs:6.2} GB/s ({:.2}x raw read bandwidth)",
        ver.as_secs_f64() * 1e3,
        ver_gbs / raw_gbs
    );

    // verify over an in-memory copy: hashing speed without page-fault cost.
    let mem = AlignedBytes::read(&path).unwrap();
    let fm = SplatFile::parse(mem.bytes()).unwrap();
    let verm = median(
        (0..3)
            .map(|_| {
                let t = Instant::now();
                fm.verify().unwrap();
                t.elapsed()
            })
            .collect(),
    );
    let verm_gbs = gb / verm.as_secs_f64();
    println!(
        "verify (in-memory buffer):   {:>9.3} ms  {verm_gbs:6.2} GB/s ({:.2}x raw read bandwidth)",
        verm.as_secs_f64() * 1e3,
        verm_gbs / raw_gbs
    );
    // `tmp` is removed here.
}
