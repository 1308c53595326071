//! Issue 12 on a real Slurm: `deploy/slurm/test-local-slurm.sh` starts a private
//! one-node Slurm (munged, slurmctld, slurmd), bakes the embedded bunny with
//! `octabake bake` and with plan + job array + afterok merge (one array task failing
//! on purpose and requeued), and compares the files byte for byte. Behind the
//! `slurm` feature; needs root and the Debian packages `slurm-wlm` and `munge`, and
//! fails loudly without them.

#![cfg(feature = "slurm")]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `octabake` binary of this build: `$OCTABAKE` if set, else the one beside this
/// test's target directory (`target/PROFILE/octabake`), built with cargo first (a
/// no-op when it is up to date; `cargo test --workspace` has built it already).
fn octabake() -> PathBuf {
    if let Some(p) = std::env::var_os("OCTABAKE") {
        return PathBuf::from(p);
    }
    // target/PROFILE/deps/slurm_cluster-HASH
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
    let target_dir = profile_dir.parent().unwrap();
    let release = profile_dir.file_name().is_some_and(|n| n == "release");
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
    let mut build = Command::new(cargo);
    build
        .args(["build", "-p", "octasplat-bake", "--bin", "octabake"])
        .arg("--target-dir")
        .arg(target_dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    if release {
        build.arg("--release");
    }
    let status = build.status().expect("run cargo build for octabake");
    assert!(
        status.success(),
        "cargo build -p octasplat-bake --bin octabake failed"
    );
    let bin = profile_dir.join(format!("octabake{}", std::env::consts::EXE_SUFFIX));
    assert!(bin.is_file(), "no octabake at {}", bin.display());
    bin
}

#[test]
fn cluster_bake_on_a_one_node_slurm_equals_the_single_process_bake() {
    let bin = octabake();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/slurm/test-local-slurm.sh");
    // The budget is the script's (the cluster and both bakes), not the build's.
    let start = std::time::Instant::now();
    let out = Command::new("bash")
        .arg(&script)
        .arg(&bin)
        .output()
        .expect("run bash deploy/slurm/test-local-slurm.sh");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    eprintln!("{stderr}");
    assert!(
        out.status.success(),
        "deploy/slurm/test-local-slurm.sh failed ({}); is slurm-wlm and munge installed \
         (apt-get install -y slurm-wlm munge) and is this root?\n--- stdout\n{stdout}\n--- stderr\n{stderr}",
        out.status
    );
    assert!(stdout.contains("same bytes as octabake bake"), "{stdout}");
    assert!(
        start.elapsed().as_secs() < 180,
        "the Slurm test took {:?}; the budget is 3 minutes",
        start.elapsed()
    );
}
