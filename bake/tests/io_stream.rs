//! Streaming readers (`io::stream`): for every format, a file of a few million
//! points generated here is streamed and
//! - its batches concatenate to exactly what `io::read` returns (positions,
//!   colours, lidar attributes, viewpoints, counts), none empty and none over
//!   `BATCH_POINTS`;
//! - the reader's memory is bounded: the stream runs in a child process (this
//!   test binary re-executed with `OSPLAT_STREAM_CHILD=<file>`, its sink
//!   dropping each batch) that reports its peak RSS growth (`VmHWM` at the end
//!   minus `VmRSS` at the start). For a file of 3.6 M points the growth must be
//!   below what the positions alone would take if held whole, and must not grow
//!   with the file: at most a quarter of the whole-read difference between a
//!   1.2 M-point and a 3.6 M-point file (streaming: ~0).

use std::io::Write;
use std::path::{Path, PathBuf};

use octasplat_bake::io::{self, BATCH_POINTS, Batch, FileSummary};

const N_SMALL: usize = 1_200_000;
const N_BIG: usize = 3_600_000;

fn quiet(_: u64, _: u64) {}

/// A deterministic f32-representable point and colour.
fn point(i: usize) -> [f32; 3] {
    [
        (i % 1000) as f32 * 0.25,
        ((i / 1000) % 1000) as f32 * 0.5 - 100.0,
        (i / 1_000_000) as f32 + 0.125,
    ]
}

fn color(i: usize) -> [u8; 3] {
    [(i % 256) as u8, (i * 7 % 256) as u8, (i * 13 % 256) as u8]
}

fn stream_all(path: &Path) -> (Vec<Batch>, FileSummary) {
    let mut batches = Vec::new();
    let summary = io::stream(path, None, &quiet, &mut |b| {
        batches.push(b);
        Ok(())
    })
    .unwrap_or_else(|e| panic!("stream {}: {e}", path.display()));
    (batches, summary)
}

/// The batches concatenate to exactly `read`'s cloud; returns the point count.
fn assert_stream_matches_read(path: &Path) -> usize {
    let cloud = io::read(path, None, &quiet).unwrap();
    let (batches, summary) = stream_all(path);
    let n = cloud.positions.len();
    assert!(
        n > BATCH_POINTS,
        "{}: the test file must span batches",
        path.display()
    );
    assert!(batches.len() >= 2);
    let mut pos = Vec::with_capacity(n);
    let mut col = Vec::new();
    let mut lidar = io::LidarAttributes::default();
    let mut vps: Vec<Option<[f64; 3]>> = Vec::with_capacity(n);
    for b in &batches {
        assert!(!b.positions.is_empty() && b.positions.len() <= BATCH_POINTS);
        assert_eq!(b.colors.is_some(), summary.has_color);
        assert_eq!(b.lidar.is_some(), summary.has_lidar);
        if let Some(c) = &b.colors {
            assert_eq!(c.len(), b.positions.len());
            col.extend_from_slice(c);
        }
        if let Some(l) = &b.lidar {
            assert_eq!(l.intensity.len(), b.positions.len());
            lidar.extend(l);
        }
        pos.extend_from_slice(&b.positions);
        vps.extend(std::iter::repeat_n(b.viewpoint, b.positions.len()));
    }
    assert!(pos == cloud.positions, "positions differ");
    assert_eq!(summary.points, n as u64);
    assert_eq!(summary.skipped_invalid, cloud.skipped_invalid);
    assert_eq!(summary.has_color, cloud.colors.is_some());
    if let Some(c) = &cloud.colors {
        assert!(&col == c, "colours differ");
    }
    assert_eq!(summary.has_lidar, cloud.lidar.is_some());
    if let Some(l) = &cloud.lidar {
        assert!(&lidar == l, "lidar attributes differ");
    }
    let want_vp: Vec<Option<[f64; 3]>> = match &cloud.viewpoint_index {
        Some(idx) => idx
            .iter()
            .map(|&i| (i != u32::MAX).then(|| cloud.viewpoints[i as usize]))
            .collect(),
        None => vec![None; n],
    };
    assert!(vps == want_vp, "viewpoints differ");
    assert_eq!(summary.crs, cloud.crs);
    n
}

fn status_kib(key: &str) -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = s.lines().find(|l| l.starts_with(key)).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

/// The child: stream the file, dropping batches, and print the peak RSS growth.
#[test]
fn memory_child() {
    let Ok(path) = std::env::var("OSPLAT_STREAM_CHILD") else {
        return;
    };
    let rss0 = status_kib("VmRSS:");
    let mut points = 0u64;
    let summary = io::stream(Path::new(&path), None, &quiet, &mut |b| {
        points += b.positions.len() as u64;
        Ok(())
    })
    .unwrap();
    assert_eq!(points, summary.points);
    let growth = status_kib("VmHWM:").saturating_sub(rss0) * 1024;
    println!("STREAM_GROWTH {growth} POINTS {points}");
}

/// Peak RSS growth (bytes) of streaming `path` in a child process.
fn child_growth(path: &Path) -> (u64, u64) {
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["memory_child", "--exact", "--nocapture", "--test-threads=1"])
        .env("OSPLAT_STREAM_CHILD", path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "child failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let at = stdout
        .find("STREAM_GROWTH")
        .unwrap_or_else(|| panic!("no report: {stdout}"));
    let w: Vec<&str> = stdout[at..].split_whitespace().collect();
    (w[1].parse().unwrap(), w[3].parse().unwrap())
}

/// Streaming memory does not grow with the file, and stays below what the
/// positions alone of the big file would take.
fn assert_bounded(small: &Path, big: &Path) {
    let (gs, ns) = child_growth(small);
    let (gb, nb) = child_growth(big);
    let whole_big = nb * 24;
    let whole_diff = (nb - ns) * 24;
    eprintln!(
        "{}: {ns} points +{} MB, {nb} points +{} MB (positions alone {} MB)",
        big.display(),
        gs >> 20,
        gb >> 20,
        whole_big >> 20
    );
    assert!(
        gb < whole_big,
        "streaming {nb} points grew the RSS by {gb} bytes, more than the {whole_big} bytes of its positions"
    );
    assert!(
        gb < gs + whole_diff / 4,
        "streaming memory grows with the file: {gs} bytes for {ns} points, {gb} for {nb}"
    );
}

fn bufw(path: &Path) -> std::io::BufWriter<std::fs::File> {
    std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path).unwrap())
}

fn write_ply_binary(path: &Path, n: usize) {
    let mut w = bufw(path);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment streamed\nelement vertex {n}\n\
         property float x\nproperty float y\nproperty float z\nproperty uchar red\n\
         property uchar green\nproperty uchar blue\nelement face 2\n\
         property list uchar int vertex_indices\nend_header\n"
    )
    .unwrap();
    for i in 0..n {
        let mut p = point(i);
        if i % 1000 == 999 {
            p[1] = f32::NAN;
        }
        for v in p {
            w.write_all(&v.to_le_bytes()).unwrap();
        }
        w.write_all(&color(i)).unwrap();
    }
    for _ in 0..2 {
        w.write_all(&[3]).unwrap();
        for v in [0i32, 1, 2] {
            w.write_all(&v.to_le_bytes()).unwrap();
        }
    }
}

fn write_ply_ascii(path: &Path, n: usize) {
    let mut w = bufw(path);
    write!(
        w,
        "ply\nformat ascii 1.0\nelement edge 2\nproperty int a\nproperty int b\n\
         element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 1\n\n1 2\n"
    )
    .unwrap();
    for i in 0..n {
        let p = point(i);
        let c = color(i);
        writeln!(w, "{} {} {} {} {} {}", p[0], p[1], p[2], c[0], c[1], c[2]).unwrap();
    }
    writeln!(w, "3 0 1 2").unwrap();
}

/// `x y z r g b`; with `bad_last`, the last line's colour is not an integer,
/// so the whole file has no colour (only a first pass can know that).
fn write_xyz(path: &Path, n: usize, bad_last: bool) {
    let mut w = bufw(path);
    writeln!(w, "# streamed\n{n}\nx,y,z,r,g,b").unwrap();
    for i in 0..n {
        let p = point(i);
        let c = color(i);
        if i % 100_000 == 5 {
            writeln!(w, "nan {} {} {} {} {}", p[1], p[2], c[0], c[1], c[2]).unwrap();
        } else if bad_last && i == n - 1 {
            writeln!(w, "{} {} {} 0.5 0.5 0.5", p[0], p[1], p[2]).unwrap();
        } else {
            writeln!(w, "{} {} {} {} {} {}", p[0], p[1], p[2], c[0], c[1], c[2]).unwrap();
        }
    }
}

fn write_las(path: &Path, n: usize, laz: bool) {
    let mut b = las::Builder::from((1, 2));
    b.point_format = las::point::Format::new(3).unwrap();
    b.point_format.is_compressed = laz;
    b.transforms = octasplat_testkit::las_transforms(0.001, [1_000_000.0, 5_000_000.0, 0.0]);
    let mut w = las::Writer::from_path(path, b.into_header().unwrap()).unwrap();
    for i in 0..n {
        let p = point(i);
        let c = color(i).map(|v| u16::from(v) * 257);
        w.write_point(las::Point {
            x: 1_000_000.0 + f64::from(p[0]),
            y: 5_000_000.0 + f64::from(p[1]),
            z: f64::from(p[2]),
            intensity: (i % 65536) as u16,
            return_number: (i % 3 + 1) as u8,
            number_of_returns: 3,
            classification: las::point::Classification::new((i % 10) as u8).unwrap(),
            color: Some(las::Color::new(c[0], c[1], c[2])),
            gps_time: Some(i as f64),
            ..Default::default()
        })
        .unwrap();
    }
    w.close().unwrap();
}

/// Two posed scans (colour, a few invalid points) of `n` points in all.
fn write_e57(path: &Path, n: usize) {
    use e57::{E57Writer, Record, RecordDataType, RecordName, RecordValue};
    let mut w = E57Writer::from_file(path, "stream-guid").unwrap();
    let color = |name| Record {
        name,
        data_type: RecordDataType::U8,
    };
    for (s, t) in [[10.0, -5.0, 2.0], [-3.0, 4.0, 1.5]]
        .into_iter()
        .enumerate()
    {
        let proto = vec![
            Record::CARTESIAN_X_F32,
            Record::CARTESIAN_Y_F32,
            Record::CARTESIAN_Z_F32,
            Record::CARTESIAN_INVALID_STATE,
            color(RecordName::ColorRed),
            color(RecordName::ColorGreen),
            color(RecordName::ColorBlue),
        ];
        let mut pc = w.add_pointcloud(&format!("scan-{s}"), proto).unwrap();
        pc.set_transform(Some(octasplat_testkit::e57_pose([1.0, 0.0, 0.0, 0.0], t)));
        for i in s * n / 2..(s + 1) * n / 2 {
            let p = point(i);
            let c = self::color(i);
            pc.add_point(vec![
                RecordValue::Single(p[0]),
                RecordValue::Single(p[1]),
                RecordValue::Single(p[2]),
                RecordValue::Integer(i64::from(i % 5000 == 7)),
                RecordValue::Integer(i64::from(c[0])),
                RecordValue::Integer(i64::from(c[1])),
                RecordValue::Integer(i64::from(c[2])),
            ])
            .unwrap();
        }
        pc.finalize().unwrap();
    }
    w.finalize().unwrap();
}

fn pack(c: [u8; 3]) -> u32 {
    (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2])
}

fn write_pcd(path: &Path, n: usize, data: &str) {
    let mut w = bufw(path);
    write!(
        w,
        "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n\
         WIDTH {n}\nHEIGHT 1\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    )
    .unwrap();
    let p = |i: usize| {
        let mut p = point(i);
        if i % 777 == 3 {
            p[2] = f32::INFINITY;
        }
        p
    };
    match data {
        "ascii" => {
            for i in 0..n {
                let q = p(i);
                writeln!(w, "{} {} {} {}", q[0], q[1], q[2], pack(color(i))).unwrap();
            }
        }
        "binary" => {
            for i in 0..n {
                for v in p(i) {
                    w.write_all(&v.to_le_bytes()).unwrap();
                }
                w.write_all(&pack(color(i)).to_le_bytes()).unwrap();
            }
        }
        _ => {
            let mut raw = Vec::with_capacity(n * 16);
            for k in 0..3 {
                for i in 0..n {
                    raw.extend_from_slice(&p(i)[k].to_le_bytes());
                }
            }
            for i in 0..n {
                raw.extend_from_slice(&pack(color(i)).to_le_bytes());
            }
            let comp = lzf::compress(&raw).unwrap();
            w.write_all(&(comp.len() as u32).to_le_bytes()).unwrap();
            w.write_all(&(raw.len() as u32).to_le_bytes()).unwrap();
            w.write_all(&comp).unwrap();
        }
    }
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// Writes a small and a big file with `write(path, n)`, checks the big one
/// against `read`, and the memory of streaming both.
fn check_format(name: &str, write: impl Fn(&Path, usize)) -> PathBuf {
    let dir = tmp();
    let small = dir.path().join(format!("small.{name}"));
    let big = dir.path().join(format!("big.{name}"));
    write(&small, N_SMALL);
    write(&big, N_BIG);
    assert_stream_matches_read(&big);
    assert_bounded(&small, &big);
    dir.keep()
}

#[test]
fn ply_binary_streams_in_bounded_memory() {
    let dir = check_format("ply", write_ply_binary);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn ply_ascii_streams_with_elements_before_and_after() {
    let dir = tmp();
    let path = dir.path().join("a.ply");
    write_ply_ascii(&path, 1_300_000);
    let n = assert_stream_matches_read(&path);
    assert_eq!(n, 1_300_000);
}

#[test]
fn xyz_streams_in_bounded_memory() {
    let dir = check_format("xyz", |p, n| write_xyz(p, n, false));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn xyz_colour_is_decided_by_every_line() {
    let dir = tmp();
    let path = dir.path().join("a.xyz");
    write_xyz(&path, 1_200_000, true);
    assert_stream_matches_read(&path);
    let (batches, summary) = stream_all(&path);
    assert!(!summary.has_color && batches.iter().all(|b| b.colors.is_none()));
    assert_eq!(summary.skipped_invalid, 12);
}

#[test]
fn las_streams_in_bounded_memory() {
    let dir = check_format("las", |p, n| write_las(p, n, false));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn laz_streams_like_read() {
    let dir = tmp();
    let path = dir.path().join("a.laz");
    write_las(&path, 1_200_000, true);
    assert_stream_matches_read(&path);
    let (batches, _) = stream_all(&path);
    // 16-bit colour mapped with >> 8 (the first pass found values above 255).
    assert_eq!(
        batches[1].colors.as_ref().unwrap()[5][..3],
        color(BATCH_POINTS + 5)
    );
}

#[test]
fn e57_streams_scan_by_scan_in_bounded_memory() {
    let dir = check_format("e57", write_e57);
    let big = dir.join("big.e57");
    let (batches, _) = stream_all(&big);
    let vps: Vec<_> = batches.iter().map(|b| b.viewpoint.unwrap()).collect();
    assert_eq!(vps.first(), Some(&[10.0, -5.0, 2.0]));
    assert_eq!(vps.last(), Some(&[-3.0, 4.0, 1.5]));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn pcd_binary_streams_in_bounded_memory() {
    let dir = check_format("pcd", |p, n| write_pcd(p, n, "binary"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn pcd_ascii_and_compressed_stream_like_read() {
    let dir = tmp();
    for data in ["ascii", "binary_compressed"] {
        let path = dir.path().join(format!("{data}.pcd"));
        write_pcd(&path, 1_200_000, data);
        assert_stream_matches_read(&path);
        let (batches, _) = stream_all(&path);
        assert!(batches.iter().all(|b| b.viewpoint == Some([1.0, 2.0, 3.0])));
    }
}

#[test]
fn a_sink_error_stops_the_read() {
    let dir = tmp();
    let path = dir.path().join("a.ply");
    write_ply_binary(&path, BATCH_POINTS * 2 + 10);
    let mut calls = 0;
    let err = io::stream(&path, None, &quiet, &mut |_| {
        calls += 1;
        Err(io::InputError::Malformed {
            path: PathBuf::from("sink"),
            what: "stop here".into(),
        })
    })
    .unwrap_err();
    assert_eq!(calls, 1);
    assert!(err.to_string().contains("stop here"), "{err}");
}
