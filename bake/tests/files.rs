//! Bakes from files: determinism of the written bytes, bad input, the CLI, the shared scans.

use octasplat_bake::{BakeOptions, bake_files};
use octasplat_format::{AlignedBytes, SplatFile};
use octasplat_testkit::bake_args;
use octasplat_testkit::synth::{Sampling, Surface, sample};
use std::io::Write;
use std::path::{Path, PathBuf};

fn quiet() -> BakeOptions {
    BakeOptions::quiet()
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
                run: octasplat_bake::RunOptions {
                    threads: Some(t),
                    ..quiet().run
                },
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
    // 20 000 points over leaves of at most 16 384: at least two leaves under a root.
    assert_eq!(f.levels()[0].splats, 20_000);
    assert!(f.level_count() >= 2, "{} levels", f.level_count());
    assert_eq!(f.nodes()[0].level as u32 + 1, f.level_count());
    let o = f.origin();
    assert!(
        (o[0] - 500_000.0).abs() < 2.0 && (o[1] - 4_000_000.0).abs() < 2.0,
        "origin {o:?}"
    );
    let meta: serde_json::Value = serde_json::from_str(f.metadata()).unwrap();
    assert_eq!(meta["tool"], "octabake");
    assert_eq!(meta["sources"][0], "torus.xyz");
    assert_eq!(meta["params"]["k"], octasplat_bake::Recipe::default().k);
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
    let r = octasplat_testkit::run(exe, &bake_args(&input, &out, &["--json", "--k", "12"]));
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
    let r = octasplat_testkit::run(exe, &bake_args(&bad, &out2, &["-q"]));
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("bad.ply"),
        "stderr does not name the file: {err}"
    );
    assert!(!out2.exists());
}

fn octabake(args: &[&str]) -> std::process::Output {
    octasplat_testkit::run(env!("CARGO_BIN_EXE_octabake"), args)
}

#[test]
fn cli_info_verify_and_export_levels_of_a_hierarchy() {
    let dir = tempfile::tempdir().unwrap();
    let input = write_xyz(dir.path(), "h.xyz", 6000);
    let out = dir.path().join("h.osplat");
    let (i, o) = (input.to_str().unwrap(), out.to_str().unwrap());
    // --node-splats is validated.
    let r = octabake(&["bake", i, "-o", o, "-q", "--node-splats", "100"]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("--node-splats 100"), "{err}");
    assert!(!out.exists());
    let r = octabake(&["bake", i, "-o", o, "-q", "--node-splats", "256"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));

    let r = octabake(&["info", o, "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["version"], "2.0");
    assert_eq!(v["levels"][0]["splats"], 6000);
    assert_eq!(v["up_axis"], "unknown");
    assert_eq!(v["metadata"]["up_axis"], "unknown");
    assert_eq!(v["metadata"]["params"]["node_splats"], 256);
    let levels = v["levels"].as_array().unwrap();
    // 6000 points, at most 256 per node, a quarter kept per level: 4 levels or more.
    assert!(levels.len() >= 4, "{levels:?}");
    let mut prev_err = 0.0;
    for (l, lv) in levels.iter().enumerate() {
        let splats = lv["splats"].as_u64().unwrap();
        assert!(lv["nodes"].as_u64().unwrap() * 256 >= splats, "level {l}");
        if l > 0 {
            let below = levels[l - 1]["splats"].as_u64().unwrap();
            assert!(
                splats * 3 <= below && splats * 5 >= below,
                "level {l}: {splats} of {below}"
            );
        }
        // Each level about twice the spacing of the one below.
        let e = lv["geometric_error_min"].as_f64().unwrap();
        assert!(e > prev_err, "level {l}: error {e} after {prev_err}");
        prev_err = lv["geometric_error_max"].as_f64().unwrap();
    }
    assert_eq!(levels.last().unwrap()["nodes"], 1);
    let text = octabake(&["info", o]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("node table:"));

    let r = octabake(&["verify", o]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stdout).contains("OK"));

    for (level, want) in [("0", 6000), ("1", levels[1]["splats"].as_u64().unwrap())] {
        let ply = dir.path().join(format!("l{level}.ply"));
        let r = octabake(&[
            "export",
            o,
            "--ply",
            ply.to_str().unwrap(),
            "--level",
            level,
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let cloud = octasplat_bake::io::read(&ply, None, &|_, _| {}).unwrap();
        assert_eq!(cloud.positions.len() as u64, want, "level {level}");
        // World coordinates: the georeferenced offset is back.
        assert!(
            cloud
                .positions
                .iter()
                .all(|p| (p[0] - 500_000.0).abs() < 2.0)
        );
    }

    // A flipped byte in a node's data: verify exits non-zero naming the node.
    let mut b = std::fs::read(&out).unwrap();
    let node = {
        let bytes = AlignedBytes::read(&out).unwrap();
        let f = SplatFile::parse(bytes.bytes()).unwrap();
        let k = f.node_count() - 1;
        (k, f.nodes()[k].data_offset as usize, f.nodes()[k].level)
    };
    b[node.1 + 20] ^= 1;
    std::fs::write(&out, &b).unwrap();
    let r = octabake(&["verify", o]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains(&format!("node {} (level {}", node.0, node.2)) && err.contains("h.osplat"),
        "{err}"
    );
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
        assert_eq!(f.levels()[0].splats, s.points.used);
        assert!(
            s.points.used as f64 > 0.95 * s.points.read as f64,
            "{}: too many points dropped",
            p.display()
        );
        for sp in (0..f.node_count())
            .flat_map(|i| f.node_splats(i))
            .step_by(97)
        {
            assert!(
                sp.vertices()
                    .iter()
                    .chain(&sp.normals)
                    .flatten()
                    .all(|c| c.is_finite())
            );
        }
    }
}

#[test]
fn up_axis_is_z_for_lidar_and_e57_only() {
    use octasplat_bake::io::InputFormat;
    use octasplat_bake::up_axis_of;
    use octasplat_format::UpAxis;
    let p = |s: &str| PathBuf::from(s);
    assert_eq!(up_axis_of(&[p("a.las"), p("b.LAZ")], None), UpAxis::PosZ);
    assert_eq!(up_axis_of(&[p("scan.e57")], None), UpAxis::PosZ);
    assert_eq!(up_axis_of(&[p("a.las"), p("b.ply")], None), UpAxis::Unknown);
    for f in ["a.ply", "a.xyz", "a.pcd"] {
        assert_eq!(up_axis_of(&[p(f)], None), UpAxis::Unknown, "{f}");
    }
    assert_eq!(
        up_axis_of(&[p("a.bin")], Some(InputFormat::Las)),
        UpAxis::PosZ
    );
    assert_eq!(up_axis_of(&[], None), UpAxis::Unknown);
}
