//! `octaplay` trusts nothing it reads back (issue 25): a damaged node is skipped
//! with one warning and its parent drawn instead (both the `--level` cut and the
//! streaming level of detail), a file truncated while it is read is an error naming
//! it (never SIGBUS), an attribute stride beyond what a vertex buffer binds is refused
//! at open, a headless render probes no display, and a closed stdout ends quietly.

use common::Colour;
use octasplat_format::mmap::MappedFile;
use octasplat_format::{RECORD_BYTES, SplatFile};
use octasplat_testkit as common;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn octaplay(file: &Path, png: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_octaplay"));
    c.arg(file)
        .arg("--png")
        .arg(png)
        .args(["--size", "160x120"])
        .args(extra)
        .env("OCTASPLAT_ADAPTER", "cpu");
    c
}

fn run(mut c: Command) -> Output {
    c.output().expect("run octaplay")
}

fn ok(out: &Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "octaplay failed: {err}");
    err
}

/// Flip a bit in node `i`'s records; returns its level.
fn damage(path: &Path, i: usize) -> u8 {
    let (at, level) = {
        let m = MappedFile::open(path).unwrap();
        let f = SplatFile::parse(m.bytes()).unwrap();
        let n = f.nodes()[i];
        (n.data_offset as usize, n.level)
    };
    let mut b = std::fs::read(path).unwrap();
    b[at + 2 * RECORD_BYTES + 20] ^= 0x08;
    std::fs::write(path, &b).unwrap();
    level
}

#[test]
fn a_damaged_node_is_skipped_once_with_a_warning_and_its_parent_drawn() {
    // Root (node 0, level 1) over leaves 1..=8 (level 0).
    let (dir, intact) = octasplat_testkit::temp_sphere("intact.osplat", 4000, Colour::Rgba8, 500);
    let bad = dir.path().join("damaged.osplat");
    std::fs::copy(&intact, &bad).unwrap();
    assert_eq!(damage(&bad, 3), 0);
    let png = |n: &str| dir.path().join(n);
    // Level of detail: the intact file refines to the leaves; the damaged one keeps
    // the root, exactly as a render that never refines.
    let err = ok(&run(octaplay(&bad, &png("lod_bad.png"), &[])));
    assert_eq!(
        err.matches("node 3 (level 0) is damaged").count(),
        1,
        "one warning for node 3: {err}"
    );
    assert!(err.contains("damaged.osplat"), "{err}");
    ok(&run(octaplay(
        &intact,
        &png("lod_root.png"),
        &["--sse", "1e9"],
    )));
    ok(&run(octaplay(&intact, &png("lod_full.png"), &[])));
    let read = |n: &str| std::fs::read(png(n)).unwrap();
    assert_eq!(
        read("lod_bad.png"),
        read("lod_root.png"),
        "the parent is drawn"
    );
    assert_ne!(
        read("lod_full.png"),
        read("lod_root.png"),
        "the test must refine"
    );
    // A whole level's cut: the damaged leaf's parent stands in for the level.
    let err = ok(&run(octaplay(&bad, &png("cut_bad.png"), &["--level", "0"])));
    assert_eq!(
        err.matches("node 3 (level 0) is damaged").count(),
        1,
        "one warning for node 3: {err}"
    );
    ok(&run(octaplay(
        &intact,
        &png("cut_root.png"),
        &["--level", "1"],
    )));
    assert_eq!(
        read("cut_bad.png"),
        read("cut_root.png"),
        "the parent is drawn"
    );
    // A damaged root leaves nothing to draw: an error naming the file and the node.
    let root = dir.path().join("root.osplat");
    std::fs::copy(&intact, &root).unwrap();
    damage(&root, 0);
    let out = run(octaplay(&root, &png("root.png"), &[]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("root.osplat") && err.contains("node 0"),
        "{err}"
    );
    assert!(!png("root.png").exists());
}

#[test]
fn an_attribute_stride_over_the_limit_is_refused_at_open_naming_file_stride_and_limit() {
    let (dir, f) = octasplat_testkit::temp_sphere("wide.osplat", 500, Colour::Rgba8, 500);
    let mut b = std::fs::read(&f).unwrap();
    // 2308 bytes per splat: over the SPEC's 252 and wgpu's 2048-byte vertex stride.
    b[98..100].copy_from_slice(&2308u16.to_le_bytes());
    let count = u32::from_le_bytes(b[20..24].try_into().unwrap()) as usize;
    let sum = octasplat_format::spec::header_checksum(&b, 128 + 32 * count);
    b[120..128].copy_from_slice(&sum.to_le_bytes());
    std::fs::write(&f, &b).unwrap();
    let png = dir.path().join("wide.png");
    for extra in [&[][..], &["--level", "0"][..]] {
        let out = run(octaplay(&f, &png, extra));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(
            err.contains("wide.osplat")
                && err.contains("attribute_stride")
                && err.contains("2308 bytes, at most 252"),
            "{err}"
        );
        assert!(!err.contains("Validation"), "{err}");
        assert!(!png.exists());
    }
}

#[test]
fn a_headless_render_probes_no_display() {
    let (dir, f) = octasplat_testkit::temp_sphere("s.osplat", 500, Colour::None, 500);
    let png = dir.path().join("s.png");
    let mut c = octaplay(&f, &png, &[]);
    c.env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("DISPLAY");
    let err = ok(&run(c));
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    assert!(png.exists());
}

#[test]
fn a_closed_stdout_ends_quietly_without_a_panic() {
    let (dir, f) = octasplat_testkit::temp_sphere("s.osplat", 500, Colour::None, 500);
    let png = dir.path().join("s.png");
    let runs: Vec<Command> = vec![
        octaplay(&f, &png, &[]),
        {
            let mut c = Command::new(env!("CARGO_BIN_EXE_octaplay"));
            c.arg("--version");
            c
        },
        {
            let mut c = Command::new(env!("CARGO_BIN_EXE_octaplay"));
            c.arg("--help");
            c
        },
    ];
    for mut c in runs {
        let mut child = c
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the read end before the child writes.
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            matches!(out.status.code(), Some(0 | 141)) || out.status.signal() == Some(13),
            "{c:?}: {:?}: {err}",
            out.status
        );
        assert!(!err.contains("panicked"), "{c:?}: {err}");
    }
    assert!(png.exists());
}

#[test]
fn a_file_truncated_while_octaplay_reads_it_is_an_error_never_sigbus() {
    // About 25 MB in leaves of 4096: long enough to read on the CPU adapter.
    let (dir, pristine) =
        octasplat_testkit::temp_sphere("pristine.osplat", 400_000, Colour::Rgba8, 4096);
    let len = std::fs::metadata(&pristine).unwrap().len();
    let work = dir.path().join("shrinking.osplat");
    let png = dir.path().join("out.png");
    let mut rounds = Vec::new();
    for level in [true, false] {
        let extra: &[&str] = if level { &["--level", "0"] } else { &[] };
        std::fs::copy(&pristine, &work).unwrap();
        let t = Instant::now();
        ok(&run(octaplay(&work, &png, extra)));
        let full = t.elapsed();
        for frac in [0.2, 0.4, 0.6, 0.8] {
            std::fs::copy(&pristine, &work).unwrap();
            let _ = std::fs::remove_file(&png);
            let child = octaplay(&work, &png, extra)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            std::thread::sleep(full.mul_f64(frac).max(Duration::from_millis(5)));
            std::fs::OpenOptions::new()
                .write(true)
                .open(&work)
                .unwrap()
                .set_len(len / 3)
                .unwrap();
            let out = child.wait_with_output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr).into_owned();
            assert_ne!(
                out.status.signal(),
                Some(7),
                "SIGBUS at {frac} ({level}): {err}"
            );
            assert!(!err.contains("panicked"), "{err}");
            if !out.status.success() {
                assert!(err.contains("shrinking.osplat"), "{err}");
                assert!(!png.exists(), "a failed render wrote its PNG");
            }
            rounds.push((level, frac, out.status.code(), err));
        }
    }
    assert!(
        rounds
            .iter()
            .any(|r| r.3.contains("shrank while being read")),
        "no round caught the file shrinking: {rounds:#?}"
    );
}
