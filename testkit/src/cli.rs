//! Running the `octabake` and `octaplay` binaries from tests: find (or build) them,
//! run them, and assert a clean failure (a non-zero exit, a message naming the file,
//! no panic, no output left behind).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The `octabake` binary of this build: `$OCTABAKE` if set, else the one beside this
/// test's target directory (`target/PROFILE/octabake`), built with cargo first (once
/// per test process; a no-op when it is up to date, and `cargo test --workspace` has
/// built it already). A root test cannot name it with `CARGO_BIN_EXE_*`: it belongs
/// to another package. Built with `--workspace`, so its dependencies' features are
/// resolved as in `cargo test --workspace` (with `-p` they differ, and cargo would
/// rebuild the dependencies, and then the binary again for the next workspace run).
pub fn octabake() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(p) = std::env::var_os("OCTABAKE") {
            return PathBuf::from(p);
        }
        // target/PROFILE/deps/TEST-HASH
        let exe = std::env::current_exe().unwrap();
        let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
        let target_dir = profile_dir.parent().unwrap();
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
        let mut build = Command::new(cargo);
        build
            .args(["build", "--workspace", "--bin", "octabake"])
            .arg("--target-dir")
            .arg(target_dir)
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
        if release {
            build.arg("--release");
        }
        let status = build.status().expect("run cargo build for octabake");
        assert!(
            status.success(),
            "cargo build --workspace --bin octabake failed"
        );
        let bin = profile_dir.join(format!("octabake{}", std::env::consts::EXE_SUFFIX));
        assert!(bin.is_file(), "no octabake at {}", bin.display());
        bin
    })
}

/// Run `octabake ARGS` to completion (stdout and stderr captured).
pub fn run_octabake<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(octabake())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("run {}: {e}", octabake().display()))
}

/// Run `octabake ARGS`, panic with its stderr unless it exits 0, and return its stdout.
pub fn octabake_ok<S: AsRef<OsStr>>(args: &[S]) -> String {
    let out = run_octabake(args);
    let line: Vec<_> = args.iter().map(|a| a.as_ref().to_string_lossy()).collect();
    assert!(
        out.status.success(),
        "octabake {} failed ({}):\n{}",
        line.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("octabake writes UTF-8")
}

/// The arguments `bake INPUT -o OUTPUT EXTRA...` of `octabake` (both paths UTF-8).
pub fn bake_args<'a>(input: &'a Path, output: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let utf8 = |p: &'a Path| {
        p.to_str()
            .unwrap_or_else(|| panic!("{} is not UTF-8", p.display()))
    };
    let mut args = vec!["bake", utf8(input), "-o", utf8(output)];
    args.extend_from_slice(extra);
    args
}

/// What a failed run printed, for the checks of [`assert_clean_failure`].
pub fn stderr_of(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Assert that `out` is a clean failure: a non-zero exit code (not a signal), no
/// panic (`panicked at` nowhere in stderr), and a message that names `file` (its
/// `display()` form). Returns stderr for further checks.
pub fn assert_clean_failure(out: &Output, file: &Path) -> String {
    let err = stderr_of(out);
    assert!(
        !out.status.success(),
        "expected a failure for {}, got {}; stderr:\n{err}",
        file.display(),
        out.status
    );
    assert!(
        out.status.code().is_some(),
        "killed by a signal ({}) for {}; stderr:\n{err}",
        out.status,
        file.display()
    );
    assert!(!err.contains("panicked at"), "panicked:\n{err}");
    assert!(
        err.contains(&file.display().to_string()),
        "the message does not name {}:\n{err}",
        file.display()
    );
    err
}

/// Assert that `out` is an error exit: code 1 (not a panic, abort or signal) and a
/// stderr that starts with `error: ` and has no panic in it. `what` names the case in
/// the failure. Returns stderr.
pub fn assert_error_exit(out: &Output, what: &str) -> String {
    let err = stderr_of(out);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{what}: expected a clean failure, got {:?} (a panic, abort or signal): {err}",
        out.status
    );
    assert!(err.starts_with("error: "), "{what}: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    err
}

/// Assert that nothing but `keep` is left in `dir` (no output, no temporary file).
pub fn assert_only(dir: &Path, keep: &[&str]) {
    let mut want: Vec<String> = keep.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(dir_names(dir), want, "left behind in {}", dir.display());
}

/// The names in `dir`, sorted.
pub fn dir_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Run `bin ARGS` in `dir` with stdin closed, to completion (stdout and stderr captured).
pub fn run_in(bin: impl AsRef<Path>, dir: &Path, args: &[&str]) -> Output {
    let bin = bin.as_ref();
    Command::new(bin)
        .current_dir(dir)
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("run {}: {e}", bin.display()))
}

/// Run `bin ARGS` to completion (stdout and stderr captured).
pub fn run<S: AsRef<OsStr>>(bin: impl AsRef<Path>, args: &[S]) -> Output {
    output_of(Command::new(bin.as_ref()).args(args))
}

/// Run `bin ARGS` on the CPU adapter (`OCTASPLAT_ADAPTER=cpu`), to completion.
pub fn run_cpu<S: AsRef<OsStr>>(bin: impl AsRef<Path>, args: &[S]) -> Output {
    output_of(
        Command::new(bin.as_ref())
            .args(args)
            .env("OCTASPLAT_ADAPTER", "cpu"),
    )
}

/// `cmd` on the CPU adapter (`OCTASPLAT_ADAPTER=cpu`), with no Wayland display and
/// the X display `display` (`None`: `DISPLAY` removed), as the headless and window
/// tests run the binaries.
pub fn on_cpu_adapter<'a>(cmd: &'a mut Command, display: Option<&str>) -> &'a mut Command {
    match display {
        Some(d) => cmd.env("DISPLAY", d),
        None => cmd.env_remove("DISPLAY"),
    };
    cmd.env_remove("WAYLAND_DISPLAY")
        .env("OCTASPLAT_ADAPTER", "cpu")
}

/// Run `cmd` to completion (stdout and stderr captured); a failure to start it
/// panics naming the program.
pub fn output_of(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("run {}: {e}", Path::new(cmd.get_program()).display()))
}

/// The stderr of `out`, which must be a failure (a non-zero exit).
pub fn failure_stderr(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    stderr_of(out)
}
