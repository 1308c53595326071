//! Issue 25: `octaplay --png` over a damaged file. One byte of a small coloured file
//! is changed at each of a spread of places (header, tables, every node's records and
//! attributes); each render either fails cleanly (exit 1, an `error:` message, no PNG
//! left) or succeeds with the original's very image, or with one warning naming the
//! damaged node whose parent it drew instead. Never a panic, abort or signal.
//!
//! `OCTASPLAT_MUTATED_RENDERS=N` sets the number of mutants (default 80; each is a
//! lavapipe render of about a third of a second).

use common::{Colour, write_sphere};
use octasplat_testkit as common;
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Output, Stdio};

fn render(file: &Path, png: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_octaplay"))
        .arg(file)
        .arg("--png")
        .arg(png)
        .args(["--size", "96x72"])
        .env("OCTASPLAT_ADAPTER", "cpu")
        .stdin(Stdio::null())
        .output()
        .expect("run octaplay")
}

#[test]
fn a_damaged_file_renders_as_the_original_or_its_parents_or_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = write_sphere(d, "o.osplat", 3000, Colour::Rgba8, 400);
    let bytes = std::fs::read(&file).unwrap();
    let original = render(&file, &d.join("o.png"));
    assert!(
        original.status.success(),
        "{}",
        String::from_utf8_lossy(&original.stderr)
    );
    let want = std::fs::read(d.join("o.png")).unwrap();
    let cases: u64 = std::env::var("OCTASPLAT_MUTATED_RENDERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(80);
    let (mut same, mut parents, mut refused) = (0, 0, 0);
    for c in 0..cases {
        // Spread over the file: the first cases in the header and tables, the rest
        // across the node blocks.
        let h = (c + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let at = if c < 8 {
            (h % 512) as usize
        } else {
            (h % bytes.len() as u64) as usize
        };
        let xor = ((h >> 56) as u8).max(1);
        let mut m = bytes.clone();
        m[at] ^= xor;
        let mutant = d.join("m.osplat");
        std::fs::write(&mutant, &m).unwrap();
        let png = d.join("m.png");
        let _ = std::fs::remove_file(&png);
        let out = render(&mutant, &png);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        let what = format!("byte {at} ^ {xor:#04x}");
        assert!(
            !err.contains("panicked") && out.status.signal().is_none(),
            "{what}: {:?}: {err}",
            out.status
        );
        match out.status.code() {
            Some(0) => {
                let got = std::fs::read(&png).unwrap();
                if got == want {
                    same += 1;
                } else {
                    assert!(
                        err.contains("is damaged") && err.contains("m.osplat"),
                        "{what}: a different image without a warning naming the node: {err}"
                    );
                    parents += 1;
                }
            }
            Some(1) => {
                assert!(err.contains("error"), "{what}: {err}");
                assert!(!png.exists(), "{what}: a failed render left its PNG");
                refused += 1;
            }
            other => panic!("{what}: exit {other:?}: {err}"),
        }
    }
    println!(
        "{cases} mutants: {same} the original image, {parents} drawn from their parents, {refused} refused"
    );
    assert!(refused + parents > 0, "no mutant was noticed");
}
