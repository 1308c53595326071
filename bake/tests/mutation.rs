//! Mutation tests per input format: for PLY (ascii and binary), XYZ, LAS, LAZ, E57 and
//! PCD ascii / binary / binary_compressed, a small valid seed file is generated and
//! [`CASES`] seeded mutants of it are read: truncations, bit flips, and header lies
//! (numbers in the header replaced by huge, zero or negative values; for binary
//! headers, fields overwritten with such values). Every mutant must read as a cloud
//! or an error naming the file: no panic, no abort, no out-of-memory.
//!
//! Each format runs in a child process (this binary re-executed with
//! `OSPLAT_MUTATION_WORKER=<format>`) under `prlimit --as` ([`MEMORY_CAP`] of address
//! space), so a huge allocation fails there (an abort) instead of swapping the
//! machine, and the parent reports which mutant did it. The LAS/LAZ reader contains
//! a panic of the `las`/`laz` crates as an error (a safety net for what its checks do
//! not foresee), so a contained panic does not crash the worker; it still fails the
//! test, since the checks before the crates should have refused every mutant here.
//!
//! `harness = false`: `main` is the parent, or a worker when the variable is set.

use octasplat_testkit::Rng;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Mutants per format.
const CASES: usize = 10_000;
/// Address-space cap of each worker: far above what reading a few-kB file needs
/// (threads and allocator arenas included), far below a corrupt-header allocation.
const MEMORY_CAP: u64 = 2 << 30;

const FORMATS: [&str; 9] = [
    "ply_ascii",
    "ply_binary",
    "xyz",
    "las",
    "laz",
    "e57",
    "pcd_ascii",
    "pcd_binary",
    "pcd_compressed",
];

fn main() {
    if let Ok(format) = std::env::var("OSPLAT_MUTATION_WORKER") {
        let dir = PathBuf::from(std::env::var("OSPLAT_MUTATION_DIR").expect("worker dir"));
        worker(&format, &dir);
        return;
    }
    // `cargo test -- FILTER`: run only the formats whose name contains a free argument.
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let exe = std::env::current_exe().expect("own path");
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut children = Vec::new();
    for format in FORMATS {
        if !filters.is_empty() && !filters.iter().any(|f| format.contains(f.as_str())) {
            continue;
        }
        let dir = tmp.path().join(format);
        std::fs::create_dir(&dir).unwrap();
        let child = Command::new("prlimit")
            .arg(format!("--as={MEMORY_CAP}"))
            .arg("--")
            .arg(&exe)
            .env("OSPLAT_MUTATION_WORKER", format)
            .env("OSPLAT_MUTATION_DIR", &dir)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("prlimit (util-linux) is needed to cap the workers' memory");
        children.push((format, dir, child));
    }
    assert!(!children.is_empty(), "no format matches {filters:?}");
    let mut failed = Vec::new();
    for (format, dir, child) in children {
        let out = child.wait_with_output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        print!("{stdout}");
        if !out.status.success() {
            let last = std::fs::read_to_string(dir.join("current")).unwrap_or_default();
            let stderr = String::from_utf8_lossy(&out.stderr);
            let tail: String = stderr
                .chars()
                .rev()
                .take(3000)
                .collect::<Vec<_>>()
                .into_iter()
                .rev()
                .collect();
            eprintln!(
                "mutation worker {format} failed ({}); last case: {last}\n{tail}",
                out.status
            );
            failed.push(format);
        }
    }
    assert!(failed.is_empty(), "mutation workers failed: {failed:?}");
    println!("mutation tests: ok");
}

fn worker(format: &str, dir: &Path) {
    let (name, seed, header_len) = seed_file(format, dir);
    let status = dir.join("current");
    let ext = name.rsplit('.').next().unwrap();
    let path = dir.join(format!("mutant.{ext}"));
    let seed_of = format.bytes().fold(0x9E37_79B9_7F4A_7C15u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01B3)
    });
    let mut rng = Rng(seed_of | 1);
    let (mut ok, mut err, mut contained) = (0usize, 0usize, 0usize);
    // A panic that escapes `read` names its case; the hook runs before unwinding.
    for case in 0..CASES {
        let (bytes, what) = mutate(&seed, header_len, format, &mut rng);
        std::fs::write(&status, format!("case {case}: {what}")).unwrap();
        std::fs::write(&path, &bytes).unwrap();
        match octasplat_bake::io::read(&path, None, &|_, _| {}) {
            Ok(_) => ok += 1,
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains(&path.display().to_string()),
                    "case {case} ({what}): the error does not name the file: {msg}"
                );
                if msg.contains("decoder failed") {
                    contained += 1;
                }
                err += 1;
            }
        }
    }
    assert_eq!(
        contained, 0,
        "{format}: {contained} mutants made a dependency panic (contained, but the checks \
         before the crates should have refused them): see the panic messages above"
    );
    println!(
        "{format}: {CASES} mutants of a {}-byte seed: {ok} read, {err} errors ({contained} of \
         them contained dependency panics)",
        seed.len()
    );
    std::io::stdout().flush().unwrap();
}

const HUGE: [&str; 12] = [
    "0",
    "-1",
    "-2147483648",
    "4294967295",
    "4294967296",
    "1000000000",
    "2305843009213693952",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999999",
    "nan",
    "1e300",
];
const HUGE_BIN: [u64; 10] = [
    0,
    1,
    u64::MAX,
    1 << 63,
    1 << 36,
    1 << 32,
    u32::MAX as u64,
    i32::MAX as u64,
    1 << 16,
    0xFFFF,
];

fn mutate(seed: &[u8], header_len: usize, format: &str, rng: &mut Rng) -> (Vec<u8>, String) {
    let mut b = seed.to_vec();
    let what = match rng.index(3) {
        0 => {
            let cut = rng.index(b.len());
            b.truncate(cut);
            format!("truncated to {cut} bytes")
        }
        1 => {
            let flips = 1 + rng.index(4);
            let mut at = Vec::new();
            for _ in 0..flips {
                // Half the flips in the header, where they matter most.
                let i = if rng.index(2) == 0 {
                    rng.index(header_len)
                } else {
                    rng.index(b.len())
                };
                b[i] ^= 1 << rng.index(8);
                at.push(i);
            }
            format!("bits flipped at {at:?}")
        }
        _ if is_text_header(format) => {
            // Replace one number of the header text.
            let runs = number_runs(&b[..header_len]);
            let (s, e) = runs[rng.index(runs.len())];
            let v = HUGE[rng.index(HUGE.len())];
            let old = String::from_utf8_lossy(&b[s..e]).into_owned();
            b.splice(s..e, v.bytes());
            format!("header number {old:?} at {s} replaced by {v}")
        }
        _ => {
            // A binary field: header region or the file's tail (LAZ chunk table, E57 XML).
            let width = [2usize, 4, 8][rng.index(3)];
            let v = HUGE_BIN[rng.index(HUGE_BIN.len())];
            let region = if rng.index(3) == 0 {
                b.len().saturating_sub(256)..b.len()
            } else {
                0..header_len
            };
            let i = region.start + rng.index(region.len());
            let i = i.min(b.len().saturating_sub(width));
            b[i..i + width].copy_from_slice(&v.to_le_bytes()[..width]);
            format!("{width}-byte field at {i} set to {v:#x}")
        }
    };
    if format == "e57" && rng.index(4) != 0 {
        // The E57 pages carry CRCs: mostly fix them, so the lies reach the parser.
        fix_e57_crcs(&mut b);
    }
    (b, what)
}

fn is_text_header(format: &str) -> bool {
    format.starts_with("ply") || format.starts_with("pcd") || format == "xyz"
}

/// Byte ranges of the runs of ASCII digits in `b`.
fn number_runs(b: &[u8]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() {
            let s = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            runs.push((s, i));
        } else {
            i += 1;
        }
    }
    assert!(!runs.is_empty(), "the seed header has no numbers");
    runs
}

fn crc32c(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in data {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0x82F6_3B78
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn fix_e57_crcs(b: &mut [u8]) {
    for page in b.chunks_exact_mut(1024) {
        let crc = crc32c(&page[..1020]);
        page[1020..].copy_from_slice(&crc.to_be_bytes());
    }
}

/// A small valid seed file for `format` in `dir`: (file name, bytes, header length).
/// The seed itself must read in full, or the mutants test nothing.
fn seed_file(format: &str, dir: &Path) -> (String, Vec<u8>, usize) {
    let (name, bytes, h) = write_seed(format, dir);
    let cloud = octasplat_bake::io::read(&dir.join(&name), None, &|_, _| {})
        .unwrap_or_else(|e| panic!("seed {format}: {e}"));
    assert_eq!(cloud.positions.len(), 300, "seed {format}");
    (name, bytes, h)
}

fn write_seed(format: &str, dir: &Path) -> (String, Vec<u8>, usize) {
    let n = 300;
    let pts: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let t = i as f64 * 0.37;
            [
                t.cos() * 2.0,
                t.sin() * 2.0,
                (i as f64 * 0.01).round() / 4.0,
            ]
        })
        .collect();
    let rgb = |i: usize| [(i % 256) as u8, (i * 7 % 256) as u8, (i * 13 % 256) as u8];
    let (name, bytes, header_len): (&str, Vec<u8>, usize) = match format {
        "ply_ascii" | "ply_binary" => {
            let binary = format == "ply_binary";
            let mut b = format!(
                "ply\nformat {} 1.0\ncomment seed\nelement vertex {n}\nproperty float x\n\
                 property float y\nproperty double z\nproperty uchar red\nproperty uchar green\n\
                 property uchar blue\nelement face 2\nproperty list uchar int vertex_indices\n\
                 end_header\n",
                if binary {
                    "binary_little_endian"
                } else {
                    "ascii"
                }
            )
            .into_bytes();
            let h = b.len();
            for (i, p) in pts.iter().enumerate() {
                let c = rgb(i);
                if binary {
                    b.extend_from_slice(&(p[0] as f32).to_le_bytes());
                    b.extend_from_slice(&(p[1] as f32).to_le_bytes());
                    b.extend_from_slice(&p[2].to_le_bytes());
                    b.extend_from_slice(&c);
                } else {
                    b.extend_from_slice(
                        format!("{} {} {} {} {} {}\n", p[0], p[1], p[2], c[0], c[1], c[2])
                            .as_bytes(),
                    );
                }
            }
            for f in 0..2i32 {
                if binary {
                    b.push(3);
                    for v in [f, f + 1, f + 2] {
                        b.extend_from_slice(&v.to_le_bytes());
                    }
                } else {
                    b.extend_from_slice(format!("3 {f} {} {}\n", f + 1, f + 2).as_bytes());
                }
            }
            ("seed.ply", b, h)
        }
        "xyz" => {
            let mut b = b"# seed\n".to_vec();
            for (i, p) in pts.iter().enumerate() {
                let c = rgb(i);
                b.extend_from_slice(
                    format!("{} {} {} {} {} {}\n", p[0], p[1], p[2], c[0], c[1], c[2]).as_bytes(),
                );
            }
            let h = b.len().min(512);
            ("seed.xyz", b, h)
        }
        "las" | "laz" => {
            let compressed = format == "laz";
            let mut hb = las::Builder::from((1, 4));
            hb.point_format = las::point::Format::new(3).unwrap();
            hb.point_format.is_compressed = compressed;
            let t = |offset| las::Transform {
                scale: 0.001,
                offset,
            };
            hb.transforms = las::Vector {
                x: t(0.0),
                y: t(0.0),
                z: t(0.0),
            };
            let evlr = las::Vlr {
                user_id: "octasplat".into(),
                record_id: 1,
                description: "seed evlr".into(),
                data: vec![7; 40],
            };
            hb.evlrs.push(evlr);
            let path = dir.join(format!("seed.{format}"));
            let header = hb.into_header().unwrap();
            let mut w = las::Writer::from_path(&path, header).unwrap();
            for (i, p) in pts.iter().enumerate() {
                let c = rgb(i);
                w.write_point(las::Point {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                    gps_time: Some(i as f64),
                    color: Some(las::Color::new(
                        u16::from(c[0]) << 8,
                        u16::from(c[1]) << 8,
                        u16::from(c[2]) << 8,
                    )),
                    ..Default::default()
                })
                .unwrap();
            }
            w.close().unwrap();
            let b = std::fs::read(&path).unwrap();
            let start = u32::from_le_bytes(b[96..100].try_into().unwrap()) as usize;
            // The header, the VLRs and (LAZ) the chunk-table offset after them.
            let h = (start + 8).min(b.len());
            return (format!("seed.{format}"), b, h);
        }
        "e57" => {
            use e57::{E57Writer, Record, RecordValue};
            let path = dir.join("seed.e57");
            let mut w = E57Writer::from_file(&path, "octasplat-mutation").unwrap();
            let proto = vec![
                Record::CARTESIAN_X_F64,
                Record::CARTESIAN_Y_F64,
                Record::CARTESIAN_Z_F64,
                Record::COLOR_RED_U8,
                Record::COLOR_GREEN_U8,
                Record::COLOR_BLUE_U8,
            ];
            let mut pc = w.add_pointcloud("scan", proto).unwrap();
            pc.set_transform(Some(octasplat_testkit::e57_pose(
                [1.0, 0.0, 0.0, 0.0],
                [0.5, 0.0, 0.0],
            )));
            for (i, p) in pts.iter().enumerate() {
                let mut v = vec![
                    RecordValue::Double(p[0]),
                    RecordValue::Double(p[1]),
                    RecordValue::Double(p[2]),
                ];
                v.extend(rgb(i).map(|x| RecordValue::Integer(i64::from(x))));
                pc.add_point(v).unwrap();
            }
            pc.finalize().unwrap();
            w.finalize().unwrap();
            let mut b = std::fs::read(&path).unwrap();
            let before = b.clone();
            fix_e57_crcs(&mut b);
            assert_eq!(
                b, before,
                "the test's E57 CRC fix-up disagrees with the writer"
            );
            let h = 48.min(b.len());
            return ("seed.e57".into(), b, h);
        }
        "pcd_ascii" | "pcd_binary" | "pcd_compressed" => {
            let data = &format[4..];
            let data = if data == "compressed" {
                "binary_compressed"
            } else {
                data
            };
            let mut b = format!(
                "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb hist\nSIZE 4 4 8 4 2\n\
                 TYPE F F F U I\nCOUNT 1 1 1 1 3\nWIDTH {n}\nHEIGHT 1\n\
                 VIEWPOINT 1 2 3 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
            )
            .into_bytes();
            let h = b.len();
            let packed = |i: usize| {
                let c = rgb(i);
                (u32::from(c[0]) << 16) | (u32::from(c[1]) << 8) | u32::from(c[2])
            };
            match data {
                "ascii" => {
                    for (i, p) in pts.iter().enumerate() {
                        b.extend_from_slice(
                            format!("{} {} {} {} 1 -2 3\n", p[0], p[1], p[2], packed(i)).as_bytes(),
                        );
                    }
                }
                "binary" => {
                    for (i, p) in pts.iter().enumerate() {
                        b.extend_from_slice(&(p[0] as f32).to_le_bytes());
                        b.extend_from_slice(&(p[1] as f32).to_le_bytes());
                        b.extend_from_slice(&p[2].to_le_bytes());
                        b.extend_from_slice(&packed(i).to_le_bytes());
                        for v in [1i16, -2, 3] {
                            b.extend_from_slice(&v.to_le_bytes());
                        }
                    }
                }
                _ => {
                    let mut raw = Vec::new();
                    for p in &pts {
                        raw.extend_from_slice(&(p[0] as f32).to_le_bytes());
                    }
                    for p in &pts {
                        raw.extend_from_slice(&(p[1] as f32).to_le_bytes());
                    }
                    for p in &pts {
                        raw.extend_from_slice(&p[2].to_le_bytes());
                    }
                    for i in 0..n {
                        raw.extend_from_slice(&packed(i).to_le_bytes());
                    }
                    for _ in 0..n {
                        for v in [1i16, -2, 3] {
                            raw.extend_from_slice(&v.to_le_bytes());
                        }
                    }
                    let c = lzf::compress(&raw).unwrap();
                    b.extend_from_slice(&(c.len() as u32).to_le_bytes());
                    b.extend_from_slice(&(raw.len() as u32).to_le_bytes());
                    b.extend_from_slice(&c);
                }
            }
            // The size prefix of binary_compressed counts as header.
            ("seed.pcd", b, h + 8)
        }
        _ => panic!("unknown format {format}"),
    };
    std::fs::write(dir.join(name), &bytes).unwrap();
    let h = header_len.min(bytes.len());
    (name.to_string(), bytes, h)
}
