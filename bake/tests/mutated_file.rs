//! Issue 25: a damaged `.osplat` through `octabake verify`, `info` and `export`. Every
//! byte of a small file is changed in turn, and a larger baked file at random places;
//! each command either fails cleanly (exit 1, one `error:` message, never a panic,
//! abort or signal) or succeeds with the original's very output (a byte no reader
//! looks at). `verify` must refuse every mutant that any of them would read differently.
//!
//! `OCTASPLAT_MUTATED_FILE_CASES=N` sets the random mutants of the larger file
//! (default 2000; each runs three commands, about 2 ms each).

use std::path::{Path, PathBuf};
use std::process::Output;

fn octabake() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_octabake"))
}

fn run(dir: &Path, args: &[&str]) -> Output {
    octasplat_testkit::run_in(octabake(), dir, args)
}

/// The outputs a mutant is compared by: `verify`'s verdict (its first words, without
/// the timing), `info --json`, and the exported PLY (points and mesh).
#[derive(Debug, PartialEq)]
struct Seen {
    verify: Result<String, String>,
    info: Result<String, String>,
    export: Result<Vec<u8>, String>,
}

fn seen(dir: &Path, file: &str, what: &str) -> Seen {
    let v = run(dir, &["verify", file]);
    let verify = if v.status.success() {
        let s = String::from_utf8_lossy(&v.stdout).into_owned();
        // `FILE: OK: … checksums match (SIZE in TIME)`: the verdict, without the
        // name or the timing.
        let verdict = s.split_once(": ").map_or(s.as_str(), |x| x.1);
        Ok(verdict.split(" (").next().unwrap_or("").to_string())
    } else {
        Err(octasplat_testkit::assert_error_exit(
            &v,
            &format!("{what}: verify"),
        ))
    };
    let i = run(dir, &["info", file, "--json"]);
    let info = if i.status.success() {
        let mut j: serde_json::Value = serde_json::from_slice(&i.stdout).unwrap();
        // The path is the only thing allowed to differ.
        j.as_object_mut().map(|o| o.remove("file"));
        Ok(j.to_string())
    } else {
        Err(octasplat_testkit::assert_error_exit(
            &i,
            &format!("{what}: info"),
        ))
    };
    let _ = std::fs::remove_file(dir.join("out.ply"));
    let e = run(dir, &["export", file, "--ply", "out.ply", "--mesh"]);
    let export = if e.status.success() {
        // The PLY's header names its source: the mutant's name is not a difference.
        let ply = std::fs::read(dir.join("out.ply")).unwrap();
        let end = ply
            .windows(11)
            .position(|w| w == b"end_header\n")
            .expect("a PLY header")
            + 11;
        let header = String::from_utf8(ply[..end].to_vec())
            .unwrap()
            .replace(file, "FILE");
        let mut out = header.into_bytes();
        out.extend_from_slice(&ply[end..]);
        Ok(out)
    } else {
        let err = octasplat_testkit::assert_error_exit(&e, &format!("{what}: export"));
        let left: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains("out.ply"))
            .collect();
        assert!(left.is_empty(), "{what}: export failed and left {left:?}");
        Err(err)
    };
    Seen {
        verify,
        info,
        export,
    }
}

/// Each command either fails cleanly or gives the original's output; and when any
/// command reads the mutant differently, `verify` refuses it.
fn check(dir: &Path, original: &Seen, bytes: &[u8], at: usize, xor: u8) -> bool {
    let mut m = bytes.to_vec();
    m[at] ^= xor;
    std::fs::write(dir.join("m.osplat"), &m).unwrap();
    let what = format!("byte {at} ^ {xor:#04x}");
    let s = seen(dir, "m.osplat", &what);
    if let Ok(v) = &s.verify {
        assert_eq!(Ok(v), original.verify.as_ref(), "{what}");
    }
    if let Ok(i) = &s.info {
        assert_eq!(
            Ok(i),
            original.info.as_ref(),
            "{what}: info read it differently"
        );
    }
    if let Ok(e) = &s.export {
        assert!(
            Ok(e) == original.export.as_ref(),
            "{what}: export wrote a different file"
        );
    }
    s.verify.is_err()
}

fn xor_of(seed: u64) -> u8 {
    let x = (seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as u8;
    if x == 0 { 0x80 } else { x }
}

#[test]
fn every_byte_of_a_small_file_reads_back_or_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../format/tests/data/vector.osplat"
    ))
    .unwrap();
    std::fs::write(d.join("o.osplat"), &bytes).unwrap();
    let original = seen(d, "o.osplat", "original");
    assert!(
        original.verify.is_ok() && original.export.is_ok(),
        "{original:?}"
    );
    let mut refused = 0;
    for at in 0..bytes.len() {
        refused += usize::from(check(d, &original, &bytes, at, xor_of(at as u64)));
    }
    println!(
        "{} mutants, one per byte: {refused} refused by verify",
        bytes.len()
    );
    // Header, tables and node data are all covered by checksums.
    assert!(
        refused * 10 >= bytes.len() * 9,
        "{refused} of {}",
        bytes.len()
    );
}

#[test]
fn random_places_of_a_baked_file_read_back_or_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A baked torus with several nodes and levels.
    let mut x = 7u64;
    let mut angle = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 * std::f64::consts::TAU
    };
    let s = octasplat_testkit::torus_xyz_text((0..6_000).map(|_| (angle(), angle())));
    std::fs::write(d.join("t.xyz"), s).unwrap();
    let b = run(
        d,
        &[
            "bake",
            "t.xyz",
            "-o",
            "o.osplat",
            "--node-splats",
            "256",
            "-q",
        ],
    );
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let bytes = std::fs::read(d.join("o.osplat")).unwrap();
    let original = seen(d, "o.osplat", "original");
    assert!(original.verify.is_ok(), "{original:?}");
    let cases: u64 = std::env::var("OCTASPLAT_MUTATED_FILE_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2000);
    let mut refused = 0;
    for c in 0..cases {
        let h = (c + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let at = (h % bytes.len() as u64) as usize;
        refused += usize::from(check(d, &original, &bytes, at, xor_of(h)));
    }
    println!(
        "{cases} random mutants of a {}-byte file: {refused} refused by verify",
        bytes.len()
    );
}
