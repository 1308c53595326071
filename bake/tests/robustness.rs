//! The CLI's promises against data loss and misleading runs (issue 13): no output over
//! an input through any spelling, no output over a non-regular file, no hidden
//! temporary file after SIGINT/SIGTERM/SIGHUP, piped input refused instead of read
//! short, an absurd `--threads` refused at once.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn octabake() -> Command {
    Command::new(env!("CARGO_BIN_EXE_octabake"))
}

/// An XYZ file of `n` points on a sphere.
fn xyz(dir: &Path, name: &str, n: usize) -> PathBuf {
    let mut s = String::with_capacity(n * 40);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let a = golden * i as f64;
        s += &format!("{:.6} {:.6} {:.6}\n", r * a.cos(), r * a.sin(), z);
    }
    let p = dir.join(name);
    std::fs::write(&p, s).unwrap();
    p
}

fn run_err(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(!out.status.success(), "expected a failure: {cmd:?}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bake_refuses_to_overwrite_an_input_through_any_spelling() {
    let dir = tempfile::tempdir().unwrap();
    let input = xyz(dir.path(), "in.xyz", 500);
    let before = std::fs::read(&input).unwrap();
    std::os::unix::fs::symlink(&input, dir.path().join("link.xyz")).unwrap();
    std::fs::hard_link(&input, dir.path().join("hard.xyz")).unwrap();
    for out in ["in.xyz", "./in.xyz", "link.xyz", "hard.xyz"] {
        let err = run_err(
            octabake()
                .current_dir(dir.path())
                .args(["bake", "in.xyz", "-q", "-o", out]),
        );
        assert!(err.contains("is the input"), "{out}: {err}");
        assert_eq!(
            std::fs::read(&input).unwrap(),
            before,
            "{out}: input changed"
        );
    }
    assert!(dir.path().join("link.xyz").is_symlink(), "symlink replaced");
}

#[test]
fn export_refuses_to_overwrite_its_input_and_outputs_refuse_non_regular_files() {
    let dir = tempfile::tempdir().unwrap();
    let input = xyz(dir.path(), "in.xyz", 500);
    let splat = dir.path().join("s.osplat");
    let st = octabake()
        .args(["bake", "-q", "-o"])
        .arg(&splat)
        .arg(&input)
        .status()
        .unwrap();
    assert!(st.success());
    let before = std::fs::read(&splat).unwrap();
    std::fs::hard_link(&splat, dir.path().join("h.ply")).unwrap();
    let err = run_err(
        octabake()
            .arg("export")
            .arg(&splat)
            .arg("--ply")
            .arg(dir.path().join("h.ply")),
    );
    assert!(err.contains("is the input"), "{err}");
    assert_eq!(std::fs::read(&splat).unwrap(), before);
    // A FIFO stands for any device node (as root, `-o /dev/null` would be replaced).
    let fifo = dir.path().join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let err = run_err(octabake().args(["bake", "-q", "-o"]).arg(&fifo).arg(&input));
    assert!(err.contains("not a regular file"), "{err}");
    let err = run_err(octabake().arg("export").arg(&splat).arg("--ply").arg(&fifo));
    assert!(err.contains("not a regular file"), "{err}");
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
}

#[test]
fn piped_input_is_refused_not_read_short() {
    let dir = tempfile::tempdir().unwrap();
    let input = xyz(dir.path(), "in.xyz", 4000);
    let out = dir.path().join("o.osplat");
    let mut child = octabake()
        .args(["bake", "/dev/stdin", "--format", "xyz", "-q", "-o"])
        .arg(&out)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let data = std::fs::read(&input).unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        use std::io::Write;
        let _ = stdin.write_all(&data);
    });
    let res = child.wait_with_output().unwrap();
    writer.join().unwrap();
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(!res.status.success(), "a pipe was baked");
    assert!(
        err.contains("/dev/stdin") && err.contains("regular"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn absurd_thread_counts_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let input = xyz(dir.path(), "in.xyz", 500);
    for t in ["0", "100000"] {
        let t0 = Instant::now();
        let err = run_err(
            octabake()
                .args(["bake", "-q", "--threads", t, "-o"])
                .arg(dir.path().join("o.osplat"))
                .arg(&input),
        );
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "--threads {t} took {:?}",
            t0.elapsed()
        );
        assert!(err.contains("--threads"), "{err}");
    }
}

#[test]
fn signals_leave_no_temporary_file_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let input = xyz(dir.path(), "big.xyz", 400_000);
    for (sig, num) in [("TERM", 15), ("INT", 2), ("HUP", 1)] {
        let out_dir = dir.path().join(sig);
        std::fs::create_dir(&out_dir).unwrap();
        let out = out_dir.join("o.osplat");
        let mut child = octabake()
            .args(["bake", "-q", "--threads", "1", "-o"])
            .arg(&out)
            .arg(&input)
            .spawn()
            .unwrap();
        // Wait until the output's temporary file exists (the fit is under way).
        let t0 = Instant::now();
        loop {
            let tmp = std::fs::read_dir(&out_dir)
                .unwrap()
                .any(|e| e.unwrap().file_name().to_string_lossy().ends_with(".tmp"));
            if tmp {
                break;
            }
            assert!(
                child.try_wait().unwrap().is_none(),
                "SIG{sig}: the bake ended before its temporary file was seen"
            );
            assert!(t0.elapsed() < Duration::from_secs(120), "no temporary file");
            std::thread::sleep(Duration::from_millis(5));
        }
        let st = Command::new("kill")
            .arg(format!("-{sig}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(st.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(128 + num), "SIG{sig}: {status}");
        let left: Vec<String> = std::fs::read_dir(&out_dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(left.is_empty(), "SIG{sig} left {left:?}");
    }
}

#[test]
fn coordinates_beyond_f32_name_the_input() {
    let dir = tempfile::tempdir().unwrap();
    // Every coordinate × 1e300 (as a LAS scale of 1e300 gives): beyond f32 even
    // relative to the cloud's centre.
    let input = dir.path().join("in.xyz");
    let mut s = String::new();
    for i in 0..500 {
        let t = f64::from(i) * 0.37;
        s += &format!(
            "{:e} {:e} {:e}\n",
            t.cos() * 1e300,
            t.sin() * 1e300,
            t * 1e297
        );
    }
    std::fs::write(&input, s).unwrap();
    let out = dir.path().join("o.osplat");
    let err = run_err(octabake().args(["bake", "-q", "-o"]).arg(&out).arg(&input));
    assert!(
        err.contains(&input.display().to_string()) && err.contains("f32 range"),
        "{err}"
    );
    assert!(!err.contains("cannot write"), "{err}");
    assert!(!out.exists());
}

#[test]
fn a_bake_without_splats_is_an_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = String::new();
    for i in 0..3000 {
        let t = i as f64;
        s += &format!(
            "{:e} {:e} {:e}\n",
            t.cos() * 1e-30,
            t.sin() * 1e-30,
            (t * 0.1).sin() * 1e-30
        );
    }
    let input = dir.path().join("tiny.xyz");
    std::fs::write(&input, s).unwrap();
    let out = dir.path().join("o.osplat");
    let err = run_err(octabake().args(["bake", "-q", "-o"]).arg(&out).arg(&input));
    assert!(
        err.contains("tiny.xyz") && err.contains("no splats"),
        "{err}"
    );
    assert!(!out.exists());
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "a temporary file was left");
}

#[test]
fn pcd_viewpoint_nan_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = String::from(
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 1\n\
         VIEWPOINT nan 0 0 1 0 0 0\nPOINTS 100\nDATA ascii\n",
    );
    for i in 0..100 {
        s += &format!("{} {} 0\n", i % 10, i / 10);
    }
    let input = dir.path().join("v.pcd");
    std::fs::write(&input, s).unwrap();
    let err = octasplat_bake::io::read(&input, None, &|_, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("v.pcd") && err.contains("VIEWPOINT tx"),
        "{err}"
    );
}

#[test]
fn one_far_outlier_does_not_collapse_the_cloud() {
    let dir = tempfile::tempdir().unwrap();
    let input = xyz(dir.path(), "in.xyz", 1000);
    let mut s = std::fs::read_to_string(&input).unwrap();
    s += "1e30 1e30 1e30\n";
    std::fs::write(&input, s).unwrap();
    let out = dir.path().join("o.osplat");
    let res = octabake()
        .args(["bake", "-q", "--json", "-o"])
        .arg(&out)
        .arg(&input)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(res.status.success(), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&res.stdout).unwrap();
    let used = j["points"]["used"].as_u64().unwrap();
    assert!(used >= 990, "only {used} of 1000 points used: {j}");
    assert!(
        j["points"]["outliers_removed"].as_u64().unwrap() >= 1,
        "{j}"
    );
}

#[test]
fn a_refused_memory_map_is_explained_once() {
    let dir = tempfile::tempdir().unwrap();
    // A sparse 4 GiB file: mapping it needs more address space than the 1 GiB cap.
    let big = dir.path().join("big.osplat");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(4 << 30)
        .unwrap();
    let out = Command::new("prlimit")
        .arg(format!("--as={}", 1u64 << 30))
        .arg("--")
        .arg(env!("CARGO_BIN_EXE_octabake"))
        .arg("info")
        .arg(&big)
        .output()
        .expect("prlimit (util-linux)");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("big.osplat") && err.contains("cannot memory-map"),
        "{err}"
    );
    assert_eq!(err.matches("Cannot allocate memory").count(), 1, "{err}");
}
