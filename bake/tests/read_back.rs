//! `octabake info | verify | export` trust nothing they read back (issue 25): a damaged
//! node (checksum, NaN) is an error naming the file, the node and its level, before
//! anything is written; a file truncated while it is read is an error naming it,
//! never SIGBUS, and `export` leaves no temporary behind.

use octasplat_format::mmap::MappedFile;
use octasplat_format::{RECORD_BYTES, Splat, SplatFile, SplatWriter, UpAxis, WriterOptions};
use octasplat_testkit::flat_splat as splat;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

fn octabake(args: &[&std::ffi::OsStr]) -> Output {
    octasplat_testkit::run(env!("CARGO_BIN_EXE_octabake"), args)
}

/// `leaves` leaves of `per_leaf` splats on a grid (level 0), under parents of 8
/// leaves (level 1) under one root (level 2).
fn write(path: &Path, leaves: usize, per_leaf: usize) {
    let options = WriterOptions {
        origin: [0.0; 3],
        up_axis: UpAxis::PosZ,
        attributes: Vec::new(),
        metadata: "{}".into(),
    };
    let mut w = SplatWriter::create(path, options).unwrap();
    let side = (per_leaf as f32).sqrt().ceil() as usize;
    let mut parents = Vec::new();
    for group in 0..leaves.div_ceil(8) {
        let mut kids = Vec::new();
        let mut coarse = Vec::new();
        for leaf in group * 8..((group + 1) * 8).min(leaves) {
            let s: Vec<Splat> = (0..per_leaf)
                .map(|k| {
                    let (x, y) = ((k % side) as f32, (k / side) as f32);
                    splat([x * 0.1 + leaf as f32 * 10.0, y * 0.1, 0.0], 0.06)
                })
                .collect();
            coarse.push(splat([leaf as f32 * 10.0 + 1.0, 1.0, 0.0], 1.5));
            kids.push(w.add_node(0, 0.1, &s, &[], &[]).unwrap());
        }
        parents.push(w.add_node(1, 1.0, &coarse, &[], &kids).unwrap());
    }
    w.add_node(2, 10.0, &[splat([1.0, 1.0, 0.0], 5.0)], &[], &parents)
        .unwrap();
    w.finish().unwrap();
}

/// Node `i`'s data offset and level.
fn node(path: &Path, i: usize) -> (usize, u8) {
    let m = MappedFile::open(path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let n = f.nodes()[i];
    (n.data_offset as usize, n.level)
}

fn failure(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp") || n.ends_with(".ply"))
        .collect()
}

#[test]
fn export_and_info_refuse_a_damaged_node_naming_file_node_and_level() {
    let (dir, p) = octasplat_testkit::temp_path("damaged.osplat");
    write(&p, 12, 50);
    let ply = dir.path().join("out.ply");
    let ok = octabake(&[
        "export".as_ref(),
        p.as_os_str(),
        "--ply".as_ref(),
        ply.as_os_str(),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    std::fs::remove_file(&ply).unwrap();
    // Node 7 is a leaf: root 0, parents 1..3, leaves 3..15.
    let (at, level) = node(&p, 7);
    assert_eq!(level, 0);
    let mut b = std::fs::read(&p).unwrap();
    b[at + 3 * RECORD_BYTES + 17] ^= 0x10;
    std::fs::write(&p, &b).unwrap();
    for mesh in [false, true] {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "export".as_ref(),
            p.as_os_str(),
            "--ply".as_ref(),
            ply.as_os_str(),
        ];
        if mesh {
            args.push("--mesh".as_ref());
        }
        let err = failure(&octabake(&args));
        assert!(
            err.contains("damaged.osplat") && err.contains("node 7 (level 0"),
            "{err}"
        );
        assert!(
            leftovers(dir.path()).is_empty(),
            "{:?}",
            leftovers(dir.path())
        );
    }
    // The coarse level does not contain node 7: its export is intact.
    let ok = octabake(&[
        "export".as_ref(),
        p.as_os_str(),
        "--ply".as_ref(),
        ply.as_os_str(),
        "--level".as_ref(),
        "1".as_ref(),
    ]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    for json in [false, true] {
        let mut args: Vec<&std::ffi::OsStr> = vec!["info".as_ref(), p.as_os_str()];
        if json {
            args.push("--json".as_ref());
        }
        let out = octabake(&args);
        let err = failure(&out);
        assert!(
            err.contains("damaged.osplat") && err.contains("node 7 (level 0"),
            "{err}"
        );
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn export_refuses_a_nan_scale_instead_of_writing_nan_coordinates() {
    let (dir, p) = octasplat_testkit::temp_path("nan.osplat");
    write(&p, 3, 40);
    // Leaf node 4 (root 0, parent 1, leaves 2..5), splat 20: an interior splat.
    let (at, _) = node(&p, 4);
    let rec = at + 20 * RECORD_BYTES;
    let mut b = std::fs::read(&p).unwrap();
    for bit in 114..126 {
        b[rec + bit / 8] |= 1 << (bit % 8);
    }
    rechecksum(&mut b, 4);
    std::fs::write(&p, &b).unwrap();
    let ply = dir.path().join("nan.ply");
    let err = failure(&octabake(&[
        "export".as_ref(),
        p.as_os_str(),
        "--ply".as_ref(),
        ply.as_os_str(),
    ]));
    assert!(
        err.contains("nan.osplat") && err.contains("node 4 (level 0") && err.contains("NaN"),
        "{err}"
    );
    assert!(
        leftovers(dir.path()).is_empty(),
        "{:?}",
        leftovers(dir.path())
    );
    let err = failure(&octabake(&["verify".as_ref(), p.as_os_str()]));
    assert!(err.contains("node 4 (level 0"), "{err}");
}

/// Give node `i` a checksum matching its (edited) block: its node record's, then
/// the node table's section checksum, then the header's.
fn rechecksum(b: &mut [u8], i: usize) {
    use xxhash_rust::xxh3::xxh3_64;
    let u64_at = |b: &[u8], o: usize| u64::from_le_bytes(b[o..o + 8].try_into().unwrap());
    let count = u32::from_le_bytes(b[20..24].try_into().unwrap()) as usize;
    let entry = (0..count)
        .map(|k| 128 + 32 * k)
        .find(|&e| u32::from_le_bytes(b[e..e + 4].try_into().unwrap()) == 1)
        .unwrap();
    let (table, table_len) = (
        u64_at(b, entry + 8) as usize,
        u64_at(b, entry + 16) as usize,
    );
    let rec = table + i * octasplat_format::spec::NODE_BYTES;
    let m = octasplat_format::AlignedBytes::from_slice(b);
    // The block's extent, from the reader (`parse` checks no checksum of node data).
    let block_sum = xxh3_64(SplatFile::parse(m.bytes()).unwrap().node_block(i));
    b[rec + 80..rec + 88].copy_from_slice(&block_sum.to_le_bytes());
    let sum = xxh3_64(&b[table..table + table_len]);
    b[entry + 24..entry + 32].copy_from_slice(&sum.to_le_bytes());
    let end = 128 + 32 * count;
    let h = octasplat_format::spec::header_checksum(b, end);
    b[120..128].copy_from_slice(&h.to_le_bytes());
}

#[test]
fn a_file_truncated_while_verify_or_export_reads_it_is_an_error_never_sigbus() {
    let (dir, pristine) = octasplat_testkit::temp_path("pristine.osplat");
    // About 60 MB: long enough to read that a truncation lands mid-read.
    write(&pristine, 128, 8192);
    let len = std::fs::metadata(&pristine).unwrap().len();
    let work = dir.path().join("shrinking.osplat");
    let ply = dir.path().join("shrinking.ply");
    let mut shrank = 0;
    for round in 0..16u64 {
        std::fs::copy(&pristine, &work).unwrap();
        let export = round % 2 == 1;
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_octabake"));
        if export {
            cmd.args([
                "export".as_ref(),
                work.as_os_str(),
                "--ply".as_ref(),
                ply.as_os_str(),
            ]);
        } else {
            cmd.args(["verify".as_ref(), work.as_os_str()]);
        }
        let child = cmd
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(10 + 15 * (round / 2)));
        std::fs::OpenOptions::new()
            .write(true)
            .open(&work)
            .unwrap()
            .set_len(len / 2)
            .unwrap();
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_ne!(
            out.status.signal(),
            Some(libc_sigbus()),
            "round {round}: SIGBUS: {err}"
        );
        assert_ne!(out.status.code(), Some(135), "round {round}: {err}");
        if !out.status.success() {
            assert!(err.contains("shrinking.osplat"), "round {round}: {err}");
            assert!(!err.contains("panicked"), "round {round}: {err}");
            if err.contains("shrank while being read") {
                shrank += 1;
            }
            if export {
                assert!(
                    !ply.exists(),
                    "round {round}: a partial export was committed"
                );
            }
        }
        let tmp: Vec<_> = leftovers(dir.path())
            .into_iter()
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(tmp.is_empty(), "round {round}: {tmp:?}");
        let _ = std::fs::remove_file(&ply);
    }
    assert!(
        shrank > 0,
        "no round truncated the file while it was being read"
    );
}

/// SIGBUS on Linux.
fn libc_sigbus() -> i32 {
    7
}
