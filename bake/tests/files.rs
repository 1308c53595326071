//! Bakes from files: determinism of the written bytes, bad input, the CLI, the shared scans.

use octasplat_bake::synth::{Sampling, Surface, sample};
use octasplat_bake::{BakeOptions, bake_files};
use octasplat_format::{AlignedBytes, SplatFile};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

fn quiet() -> BakeOptions {
    BakeOptions {
        quiet: true,
        ..BakeOptions::default()
    }
}

fn write_xyz(dir: &Path, name: &str, n: usize) -> PathBuf {
    let syn = sample(
        Surface::Torus {
            major: 1.0,
            minor: 0.4,
        },
        Sampling {
            n,
            noise: 0.05,
            ..Default::default()
        },
    );
    let path = dir.join(name);
    let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    for p in &syn.cloud.positions {
        // A georeferenced offset: the baker must subtract an f64 origin first.
        writeln!(
            f,
            "{:.9} {:.9} {:.9}",
            p[0] + 500_000.0,
            p[1] + 4_000_000.0,
            p[2] + 100.0
        )
        .unwrap();
    }
    path
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn output_is_byte_identical_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_xyz(dir.path(), "torus.xyz", 20_000);
    let mut outs = Vec::new();
    for t in [1, 2] {
        let out = dir.path().join(format!("t{t}.osplat"));
        let s = bake_files(
            std::slice::from_ref(&input),
            &out,
            &BakeOptions {
                threads: Some(t),
                ..quiet()
            },
        )
        .unwrap();
        assert_eq!(s.points.used, 20_000);
        assert_eq!(s.output_bytes, Some(std::fs::metadata(&out).unwrap().len()));
        outs.push(AlignedBytes::read(&out).unwrap());
    }
    assert!(
        outs[0].bytes() == outs[1].bytes(),
        "files differ between --threads 1 and --threads 2"
    );
    let f = SplatFile::parse(outs[0].bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.splat_count(), 20_000);
    let o = f.origin();
    assert!(
        (o[0] - 500_000.0).abs() < 2.0 && (o[1] - 4_000_000.0).abs() < 2.0,
        "origin {o:?}"
    );
    let meta: serde_json::Value = serde_json::from_str(f.metadata()).unwrap();
    assert_eq!(meta["tool"], "octabake");
    assert_eq!(meta["sources"][0], "torus.xyz");
    assert_eq!(meta["params"]["k"], BakeOptions::default().k);
    assert_eq!(meta["points"]["used"], 20_000);
}

fn expect_failure(dir: &Path, input: &Path, needle: &str) {
    let out = dir.join("out.osplat");
    let before = files_in(dir);
    let e = bake_files(&[input.to_path_buf()], &out, &quiet()).unwrap_err();
    let msg = e.to_string();
    let name = input.file_name().unwrap().to_string_lossy();
    assert!(msg.contains(&*name), "error does not name the file: {msg}");
    assert!(
        msg.to_lowercase().contains(needle),
        "error {msg:?} does not say {needle:?}"
    );
    assert_eq!(files_in(dir), before, "bake left files behind");
}

#[test]
fn bad_inputs_fail_clearly_and_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let empty = d.join("empty.ply");
    std::fs::write(&empty, b"").unwrap();
    expect_failure(d, &empty, "");
    let unknown = d.join("scan.foo");
    std::fs::write(&unknown, b"1 2 3\n").unwrap();
    expect_failure(d, &unknown, "unknown input format");
    let few = d.join("few.xyz");
    std::fs::write(&few, b"0 0 0\n1 0 0\n0 1 0\n").unwrap();
    expect_failure(d, &few, "too few usable points");
    let truncated = d.join("trunc.ply");
    std::fs::write(
        &truncated,
        b"ply\nformat binary_little_endian 1.0\nelement vertex 100\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0\0\0",
    )
    .unwrap();
    expect_failure(d, &truncated, "");
    let garbage = d.join("garbage.xyz");
    std::fs::write(&garbage, b"1 2 3\nfoo bar baz\n").unwrap();
    expect_failure(d, &garbage, "");
    let missing = d.join("missing.ply");
    expect_failure(d, &missing, "");
}

#[test]
fn cli_bakes_prints_json_and_fails_with_nonzero_exit() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_xyz(dir.path(), "t.xyz", 3000);
    let out = dir.path().join("t.osplat");
    let exe = env!("CARGO_BIN_EXE_octabake");
    let r = Command::new(exe)
        .args([
            "bake",
            input.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--json",
            "--k",
            "12",
        ])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&r.stdout).expect("stdout is the JSON summary");
    assert_eq!(v["points"]["used"], 3000);
    assert_eq!(v["params"]["k"], 12);
    assert!(v["stages"].as_array().unwrap().len() >= 6);
    assert!(out.exists());

    let bad = dir.path().join("bad.ply");
    std::fs::write(
        &bad,
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n",
    )
    .unwrap();
    let out2 = dir.path().join("bad.osplat");
    let r = Command::new(exe)
        .args([
            "bake",
            bad.to_str().unwrap(),
            "-o",
            out2.to_str().unwrap(),
            "-q",
        ])
        .output()
        .unwrap();
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("bad.ply"),
        "stderr does not name the file: {err}"
    );
    assert!(!out2.exists());
}

#[cfg(feature = "shared-data")]
#[test]
fn every_ply_in_the_shared_data_bakes() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    assert!(data.is_dir(), "{} is missing", data.display());
    let mut plys = Vec::new();
    let mut stack = vec![data];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("ply")) {
                plys.push(p);
            }
        }
    }
    plys.sort();
    assert!(
        plys.len() >= 6,
        "expected the bunny, raw scans and Igea: {plys:?}"
    );
    let dir = tempfile::tempdir().unwrap();
    for p in &plys {
        let out = dir.path().join("o.osplat");
        let s = bake_files(std::slice::from_ref(p), &out, &quiet())
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        let bytes = AlignedBytes::read(&out).unwrap();
        let f = SplatFile::parse(bytes.bytes()).unwrap();
        f.verify().unwrap();
        println!(
            "{}: {} read, {} used, {} outliers, {} dup, {} components, fit {:?}",
            p.display(),
            s.points.read,
            s.points.used,
            s.points.outliers_removed,
            s.points.duplicates_merged,
            s.components,
            s.fit
        );
        assert_eq!(f.splat_count(), s.points.used);
        assert!(
            s.points.used as f64 > 0.95 * s.points.read as f64,
            "{}: too many points dropped",
            p.display()
        );
        for i in (0..f.splat_count()).step_by(97) {
            let sp = f.splat(i);
            assert!(
                sp.positions
                    .iter()
                    .chain(&sp.normals)
                    .flatten()
                    .all(|c| c.is_finite())
            );
        }
    }
}
