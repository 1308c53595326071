//! Issue 25: what the bake reads back from its work directory and its inputs is not
//! trusted. Each test names the class of the issue it covers; each failed on the code
//! before it (the merge overwrote the input, two plans shared one directory, links were
//! followed, damaged files panicked or baked a different file).

use octasplat_bake::tiled::WorkDir;
use octasplat_testkit::synth::{Sampling, Surface, sample};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn octabake() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_octabake"))
}

/// A noisy torus of `n` points as XYZ text.
fn torus_xyz(path: &Path, n: usize, seed: u64) {
    let cloud = sample(
        Surface::Torus {
            major: 1.0,
            minor: 0.35,
        },
        Sampling {
            n,
            density_ratio: 4.0,
            noise: 0.05,
            seed,
        },
    )
    .cloud;
    octasplat_testkit::write_xyz(path, &cloud.positions);
}

fn octabake_in(dir: &Path, args: &[&str]) -> Output {
    octasplat_testkit::run_in(octabake(), dir, args)
}

fn ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Class 1: `merge -o` reached the input through another spelling of its path (the
/// plan recorded it as typed, relative to the plan's folder).
#[test]
fn merge_never_writes_over_an_input_named_from_another_folder() {
    let (dir, data) = octasplat_testkit::temp_path("data");
    let other = dir.path().join("other");
    std::fs::create_dir_all(&data).unwrap();
    std::fs::create_dir_all(&other).unwrap();
    torus_xyz(&data.join("scan.xyz"), 6_000, 1);
    let before = std::fs::read(data.join("scan.xyz")).unwrap();
    ok(
        &octabake_in(&data, &["plan", "scan.xyz", "--work", "../w", "-q"]),
        "plan",
    );
    ok(
        &octabake_in(&other, &["tile", "--work", "../w", "--index", "0", "-q"]),
        "tile",
    );
    for target in ["../data/scan.xyz", "../data/./scan.xyz"] {
        let out = octabake_in(&other, &["merge", "--work", "../w", "-o", target, "-q"]);
        let err = octasplat_testkit::assert_error_exit(&out, target);
        assert!(err.contains("is the input"), "{err}");
    }
    // A hard link to the input: the same file under another name.
    std::fs::hard_link(data.join("scan.xyz"), other.join("link.xyz")).unwrap();
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(&other, &["merge", "--work", "../w", "-o", "link.xyz", "-q"]),
        "hard link",
    );
    assert!(err.contains("same file"), "{err}");
    assert_eq!(std::fs::read(data.join("scan.xyz")).unwrap(), before);
    // The output is fine elsewhere.
    ok(
        &octabake_in(
            &other,
            &["merge", "--work", "../w", "-o", "out.osplat", "-q"],
        ),
        "merge",
    );
}

/// Class 6: an output inside the work directory would destroy the plan it reads.
#[test]
fn merge_and_bake_refuse_outputs_inside_the_work_directory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 6_000, 2);
    ok(
        &octabake_in(d, &["plan", "scan.xyz", "--work", "w", "-q"]),
        "plan",
    );
    ok(
        &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
        "tile",
    );
    let manifest = std::fs::read(d.join("w/manifest.json")).unwrap();
    let result = std::fs::read(d.join("w/tiles/000000.tile")).unwrap();
    for target in ["w/manifest.json", "w/tiles/000000.tile", "./w/new.osplat"] {
        let err = octasplat_testkit::assert_error_exit(
            &octabake_in(d, &["merge", "--work", "w", "-o", target, "-q"]),
            target,
        );
        assert!(err.contains("inside the work directory"), "{err}");
    }
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(
            d,
            &["bake", "scan.xyz", "--work", "w", "-o", "w/x.osplat", "-q"],
        ),
        "bake",
    );
    assert!(err.contains("inside the work directory"), "{err}");
    assert_eq!(std::fs::read(d.join("w/manifest.json")).unwrap(), manifest);
    assert_eq!(
        std::fs::read(d.join("w/tiles/000000.tile")).unwrap(),
        result
    );
}

/// Class 2: a work directory in use by another octabake is refused at once, with a
/// message naming it: two plans of different inputs no longer both "succeed".
#[test]
fn a_work_directory_in_use_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("a.xyz"), 6_000, 3);
    torus_xyz(&d.join("b.xyz"), 6_000, 4);
    ok(
        &octabake_in(d, &["plan", "a.xyz", "--work", "w", "-q"]),
        "plan",
    );
    let lock = std::fs::File::open(d.join("w/lock")).unwrap();
    // As a running plan holds it (another process, here another open file).
    lock.try_lock().unwrap();
    for args in [
        &["plan", "b.xyz", "--work", "w", "-q"][..],
        &["tile", "--work", "w", "--index", "0", "-q"],
        &["merge", "--work", "w", "-o", "o.osplat", "-q"],
        &["bake", "b.xyz", "--work", "w", "-o", "o.osplat", "-q"],
    ] {
        let err = octasplat_testkit::assert_error_exit(&octabake_in(d, args), &args.join(" "));
        assert!(err.contains("in use"), "{args:?}: {err}");
        assert!(err.contains('w'), "names the directory: {err}");
    }
    lock.unlock().unwrap();
    // As a running tile holds it: other tiles run beside it, no plan does.
    lock.try_lock_shared().unwrap();
    ok(
        &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
        "tile beside a tile",
    );
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["plan", "b.xyz", "--work", "w", "-q"]),
        "plan beside a tile",
    );
    assert!(err.contains("in use"), "{err}");
    lock.unlock().unwrap();
    ok(
        &octabake_in(d, &["merge", "--work", "w", "-o", "o.osplat", "-q"]),
        "merge",
    );
    assert!(!d.join("w/lock").exists() || d.join("w/manifest.json").exists());
}

/// Class 3: an input that changed after the plan is named, and nothing is baked from
/// the stale tiles; a resumed bake of a changed input plans again.
#[test]
fn an_input_changed_since_the_plan_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 6_000, 5);
    ok(
        &octabake_in(d, &["plan", "scan.xyz", "--work", "w", "-q"]),
        "plan",
    );
    // Truncated to half, as in the case.
    let text = std::fs::read_to_string(d.join("scan.xyz")).unwrap();
    let half: String = text.lines().take(3_000).map(|l| format!("{l}\n")).collect();
    std::fs::write(d.join("scan.xyz"), &half).unwrap();
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
        "tile",
    );
    assert!(err.contains("scan.xyz") && err.contains("changed"), "{err}");
    // The same bake with its own work directory: planned again from the new bytes.
    let w = d.join(".out.osplat.work");
    ok(
        &octabake_in(d, &["plan", "scan.xyz", "--work", s(&w), "-q"]),
        "plan",
    );
    std::fs::write(d.join("scan.xyz"), &text).unwrap();
    let out = octabake_in(d, &["bake", "scan.xyz", "-o", "out.osplat", "--json", "-q"]);
    ok(&out, "bake");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["points"]["read"], 6_000, "{summary}");
}

/// Class 4: links in or at the work directory are never followed.
#[test]
fn links_at_or_in_the_work_directory_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 6_000, 6);
    let victim = d.join("victim");
    std::fs::create_dir(&victim).unwrap();
    // At the default work directory.
    std::os::unix::fs::symlink(&victim, d.join(".out.osplat.work")).unwrap();
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["bake", "scan.xyz", "-o", "out.osplat", "-q"]),
        "default work is a link",
    );
    assert!(err.contains("symbolic link"), "{err}");
    assert_eq!(std::fs::read_dir(&victim).unwrap().count(), 0);
    // At a tile's points, the manifest, the tiles folder.
    ok(
        &octabake_in(d, &["plan", "scan.xyz", "--work", "w", "-q"]),
        "plan",
    );
    let pts = d.join("w/tiles/000000.pts");
    std::fs::rename(&pts, d.join("moved.pts")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &pts).unwrap();
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
        "points are a link",
    );
    assert!(
        err.contains("000000.pts") && err.contains("symbolic link"),
        "{err}"
    );
    std::fs::remove_file(&pts).unwrap();
    let manifest = d.join("w/manifest.json");
    std::fs::rename(&manifest, d.join("moved.json")).unwrap();
    std::os::unix::fs::symlink(d.join("moved.json"), &manifest).unwrap();
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
        "manifest is a link",
    );
    assert!(err.contains("manifest.json"), "{err}");
}

/// Class 12 and the stale sweep (class 5): an interrupted plan leaves no spool in a
/// kept work directory; the temporaries it does leave (SIGKILL) are removed by the
/// next plan only when no writer holds them.
#[test]
fn an_early_signal_leaves_no_spool_in_a_kept_work_directory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 400_000, 7);
    let w = d.join("w");
    let mut child = Command::new(octabake())
        .current_dir(d)
        .args(["plan", "scan.xyz", "--work", "w", "-q"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the spool to appear, then interrupt.
    let t0 = std::time::Instant::now();
    let spooling = || {
        std::fs::read_dir(&w)
            .map(|r| {
                r.flatten()
                    .any(|e| e.file_name().to_string_lossy().contains("spool"))
            })
            .unwrap_or(false)
    };
    while !spooling() && t0.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    assert!(spooling(), "no spool appeared");
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let status = child.wait().unwrap();
    let left: Vec<String> = std::fs::read_dir(&w)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("spool") || n.ends_with(".tmp"))
        .collect();
    if status.success() {
        // It finished before the signal landed: then the spool is gone too.
        assert!(left.is_empty(), "{left:?}");
    } else {
        assert_eq!(status.code(), Some(130), "{status:?}");
        assert!(left.is_empty(), "left in the kept work directory: {left:?}");
    }
}

/// Class 7: a manifest that lies (values out of range, boxes that are not the
/// tiles', counts that do not add up) is refused at once, naming it and how to recover:
/// `k = 100000` no longer hangs, `k = 0` and `node_splats = 0` no longer bake.
#[test]
fn a_manifest_out_of_range_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 20_000, 8);
    ok(
        &octabake_in(
            d,
            &["plan", "scan.xyz", "--work", "w", "--memory", "1M", "-q"],
        ),
        "plan",
    );
    let wd = WorkDir::new(&d.join("w"));
    let good = wd.load().unwrap();
    assert!(good.tiles.len() >= 3, "{} tiles", good.tiles.len());
    type Lie = fn(&mut octasplat_bake::tiled::Manifest);
    let lies: [(&str, Lie); 9] = [
        ("k 100000", |m| m.options.k = 100_000),
        ("k 0", |m| m.options.k = 0),
        ("node_splats 0", |m| m.options.node_splats = 0),
        ("NaN box", |m| m.lmax[1] = f32::NAN),
        ("tile box", |m| m.tiles[1].hi[0] += 0.25),
        ("tile count", |m| m.tiles[0].points += 1),
        ("overlap", |m| m.tiles[1].prefix = m.tiles[0].prefix),
        ("origin", |m| m.origin[2] = f64::INFINITY),
        ("points", |m| m.points_read = 3),
    ];
    for (what, lie) in lies {
        let mut m = good.clone();
        lie(&mut m);
        wd.store(&m).unwrap();
        let t0 = std::time::Instant::now();
        let err = octasplat_testkit::assert_error_exit(
            &octabake_in(d, &["tile", "--work", "w", "--index", "1", "-q"]),
            what,
        );
        assert!(
            t0.elapsed().as_secs() < 20,
            "{what}: took {:?}",
            t0.elapsed()
        );
        assert!(
            err.contains("manifest.json") && err.contains("plan again"),
            "{what}: {err}"
        );
    }
    // One byte changed by hand: the checksum.
    wd.store(&good).unwrap();
    let path = d.join("w/manifest.json");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replacen("\"k\": 24", "\"k\": 25", 1)).unwrap();
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
        "edited",
    );
    assert!(err.contains("checksum"), "{err}");
}

/// Class 7, the tiles' point files: truncated, swapped, emptied or foreign files are
/// named, not baked into a model with a hole.
#[test]
fn damaged_point_files_are_named_not_baked_into_a_hole() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 20_000, 9);
    ok(
        &octabake_in(
            d,
            &["plan", "scan.xyz", "--work", "w", "--memory", "1M", "-q"],
        ),
        "plan",
    );
    let tiles = d.join("w/tiles");
    let a = tiles.join("000000.pts");
    let b = tiles.join("000001.pts");
    let (ka, kb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let cases: [(&str, Vec<u8>, Vec<u8>); 4] = [
        ("truncated", ka[..ka.len() / 2].to_vec(), kb.clone()),
        ("empty", Vec::new(), kb.clone()),
        ("swapped", kb.clone(), ka.clone()),
        ("foreign", vec![7u8; ka.len()], kb.clone()),
    ];
    for (what, ca, cb) in cases {
        std::fs::write(&a, &ca).unwrap();
        std::fs::write(&b, &cb).unwrap();
        let err = octasplat_testkit::assert_error_exit(
            &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
            what,
        );
        assert!(err.contains("pts"), "{what}: {err}");
    }
    // A FIFO where a tile's points were: refused, not waited on.
    std::fs::remove_file(&a).unwrap();
    assert!(Command::new("mkfifo").arg(&a).status().unwrap().success());
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["tile", "--work", "w", "--index", "0", "-q"]),
        "fifo",
    );
    assert!(err.contains("FIFO"), "{err}");
}

/// Class 11: a closed standard output ends the command quietly with 128 + SIGPIPE.
#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 6_000, 10);
    ok(
        &octabake_in(d, &["bake", "scan.xyz", "-o", "out.osplat", "-q"]),
        "bake",
    );
    for args in [
        &["info", "out.osplat"][..],
        &["info", "out.osplat", "--json"],
        &["verify", "out.osplat"],
    ] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(octabake())
            .current_dir(d)
            .args(args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(141),
            "{args:?}: {:?} {err}",
            out.status
        );
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

/// Class 13: a cloud beyond what the bake computes in f32 is named as such, not
/// blamed on the work directory.
#[test]
fn a_cloud_at_a_huge_scale_is_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut s = String::new();
    for i in 0..2_000 {
        let t = i as f64 * 0.01;
        s.push_str(&format!(
            "{:e} {:e} {:e}\n",
            t.cos() * 1e30,
            t.sin() * 1e30,
            (i % 7) as f64 * 1e29
        ));
    }
    std::fs::write(d.join("huge.xyz"), s).unwrap();
    let err = octasplat_testkit::assert_error_exit(
        &octabake_in(d, &["bake", "huge.xyz", "-o", "out.osplat", "-q"]),
        "huge",
    );
    assert!(err.contains("huge.xyz") && err.contains("f32"), "{err}");
    assert!(!err.contains("damaged"), "{err}");
    assert!(!d.join("out.osplat").exists());
}

/// Class 14: a legal output name near the file system's limit bakes (the work
/// directory and temporaries beside it get shortened names).
#[test]
fn a_long_output_name_bakes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    torus_xyz(&d.join("scan.xyz"), 6_000, 11);
    let name = format!("{}.osplat", "n".repeat(240));
    ok(
        &octabake_in(d, &["bake", "scan.xyz", "-o", &name, "-q"]),
        "bake",
    );
    assert!(d.join(&name).is_file());
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}
