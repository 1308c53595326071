//! Issue 25's fuzz of the work directory: a planned and baked work directory is
//! damaged one way at a time (a flipped bit, a truncation, NaN and huge numbers
//! written over a field, appended bytes, two files swapped, a file replaced by a link
//! to `/dev/zero` or by a FIFO) and every tile and the merge run on it, each under a
//! 2 GiB address-space cap and a time limit. No run may panic, abort, hang or exceed
//! the cap, and a merge that exits 0 must write the clean bake's very bytes.
//!
//! `OCTASPLAT_WORKDIR_FUZZ=N` sets the number of cases (default 160).

use octasplat_testkit::Rng;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn octabake() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_octabake"))
}

/// `octabake ARGS` in `dir` under the caps; its exit code (signals as 128 + n).
fn capped(dir: &Path, args: &[&str]) -> (i32, String) {
    use std::os::unix::process::ExitStatusExt;
    let out = Command::new("timeout")
        .args(["-s", "KILL", "60", "prlimit", "--as=2147483648", "--"])
        .arg(octabake())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("timeout and prlimit (coreutils, util-linux)");
    let code = out
        .status
        .code()
        .unwrap_or_else(|| 128 + out.status.signal().unwrap_or(0));
    (code, String::from_utf8_lossy(&out.stderr).into_owned())
}

fn copy_dir(from: &Path, to: &Path) {
    assert!(
        Command::new("cp")
            .arg("-a")
            .arg(from)
            .arg(to)
            .status()
            .unwrap()
            .success()
    );
}

fn files_of(work: &Path) -> Vec<PathBuf> {
    let mut v = vec![work.join("manifest.json")];
    let mut tiles: Vec<PathBuf> = std::fs::read_dir(work.join("tiles"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    tiles.sort();
    v.extend(tiles);
    v
}

/// Damage `work` one way; a description.
fn damage(work: &Path, rng: &mut Rng) -> String {
    let files = files_of(work);
    let f = &files[rng.below(files.len() as u64) as usize];
    let name = f.strip_prefix(work).unwrap().display().to_string();
    let mut bytes = std::fs::read(f).unwrap();
    let len = bytes.len() as u64;
    match rng.below(8) {
        0 | 1 => {
            let at = rng.below(len) as usize;
            let bit = rng.below(8);
            bytes[at] ^= 1 << bit;
            std::fs::write(f, &bytes).unwrap();
            format!("{name}: bit {bit} of byte {at} flipped")
        }
        2 => {
            let to = rng.below(len) as usize;
            bytes.truncate(to);
            std::fs::write(f, &bytes).unwrap();
            format!("{name}: truncated to {to} bytes")
        }
        3 => {
            let values: [[u8; 8]; 4] = [
                f64::NAN.to_le_bytes(),
                1e300f64.to_le_bytes(),
                [0xFF; 8],
                (f32::NAN.to_bits() as u64 | (f32::INFINITY.to_bits() as u64) << 32).to_le_bytes(),
            ];
            let v = values[rng.below(4) as usize];
            let at = (rng.below(len.saturating_sub(8).max(1)) as usize) & !3;
            let end = (at + 8).min(bytes.len());
            bytes[at..end].copy_from_slice(&v[..end - at]);
            std::fs::write(f, &bytes).unwrap();
            format!("{name}: 8 bytes at {at} overwritten with {v:02x?}")
        }
        4 => {
            let n = 1 + rng.below(300) as usize;
            bytes.extend((0..n).map(|i| i as u8));
            std::fs::write(f, &bytes).unwrap();
            format!("{name}: {n} bytes appended")
        }
        5 => {
            let ext = f.extension().map(|e| e.to_owned());
            let same: Vec<&PathBuf> = files
                .iter()
                .filter(|g| *g != f && g.extension().map(|e| e.to_owned()) == ext)
                .collect();
            let Some(g) = same.get(rng.below(same.len() as u64) as usize) else {
                return format!("{name}: left alone (nothing to swap with)");
            };
            let tmp = work.join("swap");
            std::fs::rename(f, &tmp).unwrap();
            std::fs::rename(g, f).unwrap();
            std::fs::rename(&tmp, g).unwrap();
            format!(
                "{name} and {} swapped",
                g.strip_prefix(work).unwrap().display()
            )
        }
        6 => {
            std::fs::remove_file(f).unwrap();
            std::os::unix::fs::symlink("/dev/zero", f).unwrap();
            format!("{name}: a link to /dev/zero")
        }
        _ => {
            std::fs::remove_file(f).unwrap();
            assert!(Command::new("mkfifo").arg(f).status().unwrap().success());
            format!("{name}: a FIFO")
        }
    }
}

#[test]
fn a_damaged_work_directory_never_panics_hangs_or_bakes_another_file() {
    let root = tempfile::tempdir().unwrap();
    let d = root.path();
    // A torus cut into several tiles, baked once cleanly.
    let mut rng = Rng(25);
    let mut angle = || rng.below(1 << 20) as f64 / (1u64 << 20) as f64 * std::f64::consts::TAU;
    let s = octasplat_testkit::torus_xyz_text((0..16_000).map(|_| (angle(), angle())));
    std::fs::write(d.join("scan.xyz"), s).unwrap();
    let clean = d.join("clean");
    let (code, err) = capped(
        d,
        &[
            "plan", "scan.xyz", "--work", "clean", "--memory", "1M", "-q",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let tiles = std::fs::read_dir(clean.join("tiles"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "pts"))
        .count();
    assert!(tiles >= 3, "{tiles} tiles");
    for i in 0..tiles {
        let (code, err) = capped(
            d,
            &["tile", "--work", "clean", "--index", &i.to_string(), "-q"],
        );
        assert_eq!(code, 0, "{err}");
    }
    let (code, err) = capped(d, &["merge", "--work", "clean", "-o", "clean.osplat", "-q"]);
    assert_eq!(code, 0, "{err}");
    let want = std::fs::read(d.join("clean.osplat")).unwrap();

    let cases: u64 = std::env::var("OCTASPLAT_WORKDIR_FUZZ")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(160);
    let (mut same, mut refused) = (0, 0);
    for case in 0..cases {
        let work = d.join(format!("w{case}"));
        copy_dir(&clean, &work);
        let what = damage(&work, &mut rng);
        let w = work.file_name().unwrap().to_str().unwrap().to_string();
        let mut codes = Vec::new();
        let mut failed = None;
        for i in 0..tiles {
            let (code, err) = capped(d, &["tile", "--work", &w, "--index", &i.to_string(), "-q"]);
            codes.push(code);
            if code != 0 {
                failed = Some(err);
            }
        }
        let out = d.join(format!("o{case}.osplat"));
        let (code, err) = capped(
            d,
            &["merge", "--work", &w, "-o", out.to_str().unwrap(), "-q"],
        );
        codes.push(code);
        for (c, e) in codes.iter().zip(std::iter::repeat(&err)) {
            assert!(
                *c == 0 || *c == 1,
                "case {case} ({what}): exit {c} (a panic, abort, kill or timeout): {e}"
            );
        }
        if code == 0 {
            let got = std::fs::read(&out).unwrap();
            assert!(
                got == want,
                "case {case} ({what}): exit 0 with a different file"
            );
            same += 1;
        } else {
            assert!(
                err.starts_with("error: ") && !err.contains("panicked"),
                "case {case} ({what}): {err}"
            );
            assert!(
                !out.exists(),
                "case {case} ({what}): a failed merge left its output"
            );
            refused += 1;
            let _ = failed;
        }
        let _ = std::fs::remove_dir_all(&work);
        let _ = std::fs::remove_file(&out);
    }
    println!("{cases} damaged work directories: {same} baked the clean bytes, {refused} refused");
    assert_eq!(same + refused, cases);
}
