//! Player memory per node is bounded and counted in `--vram` (issue 25): on the CPU
//! adapter every draw costs the driver about 300 KiB, so a file of tens of thousands
//! of one-splat nodes used to grow without bound (`--level 0` aborted in LLVM, the
//! level of detail drew thousands of nodes). Now the level of detail charges that
//! overhead per node and plays within the budgets, and a `--level` cut that cannot
//! fit is refused at once.

use octasplat_testkit::write_flat_tree;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// `n` one-splat leaves on a grid under parents of 16 children, level by level,
/// up to one root (a valid file: about 170 bytes a node).
fn write_tiny(path: &Path, n: usize) {
    let side = (n as f32).sqrt().ceil() as usize;
    let centres: Vec<[f32; 3]> = (0..n)
        .map(|k| [(k % side) as f32, (k / side) as f32, 0.0])
        .collect();
    write_flat_tree(path, &centres, 16, 4.0);
}

/// Run octaplay on the CPU adapter under a 6 GiB address-space cap (lavapipe
/// reserves about 1 GiB of address space; before the fix a level-0 cut of this
/// file took more than 8 GiB); returns (status code, stderr, seconds).
fn octaplay(file: &Path, png: &Path, extra: &[&str]) -> (Option<i32>, String, f64) {
    let t = Instant::now();
    let out = Command::new("prlimit")
        .arg("--as=6442450944")
        .arg(env!("CARGO_BIN_EXE_octaplay"))
        .arg(file)
        .arg("--png")
        .arg(png)
        .args(["--size", "128x96"])
        .args(extra)
        .env("OCTASPLAT_ADAPTER", "cpu")
        .output()
        .expect("run prlimit (util-linux) and octaplay");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t.elapsed().as_secs_f64(),
    )
}

#[test]
fn a_file_of_65536_one_splat_nodes_plays_within_the_budgets_or_is_refused_at_once() {
    let (dir, f) = octasplat_testkit::temp_path("tiny.osplat");
    write_tiny(&f, 65_536);
    let png = dir.path().join("tiny.png");
    // The default view streams within --vram: the per-node overhead bounds the nodes.
    let (code, err, secs) = octaplay(&f, &png, &[]);
    assert_eq!(code, Some(0), "{err}");
    assert!(png.exists());
    assert!(secs < 60.0, "took {secs:.1} s");
    // A tighter budget still renders (the root at least), quickly.
    std::fs::remove_file(&png).unwrap();
    let (code, err, _) = octaplay(&f, &png, &["--vram", "8M"]);
    assert_eq!(code, Some(0), "{err}");
    // The whole finest level is 65 536 draws: refused at once, with the reason.
    std::fs::remove_file(&png).unwrap();
    let (code, err, secs) = octaplay(&f, &png, &["--level", "0"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("tiny.osplat")
            && err.contains("level 0 is 65536 nodes")
            && err.contains("--vram"),
        "{err}"
    );
    assert!(
        secs < Duration::from_secs(30).as_secs_f64(),
        "took {secs:.1} s"
    );
    assert!(!png.exists());
    // A coarser level fits and renders.
    let (code, err, _) = octaplay(&f, &png, &["--level", "2"]);
    assert_eq!(code, Some(0), "{err}");
}
