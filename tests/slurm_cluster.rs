//! Issue 12 on a real Slurm: `deploy/slurm/test-local-slurm.sh` starts a private
//! one-node Slurm (munged, slurmctld, slurmd), bakes the embedded bunny with
//! `octabake bake` and with plan + job array + afterok merge (one array task failing
//! on purpose and requeued), and compares the files byte for byte. Behind the
//! `slurm` feature; needs root and the Debian packages `slurm-wlm` and `munge`, and
//! fails loudly without them.

#![cfg(feature = "slurm")]

use octasplat_testkit as common;

use std::path::Path;
use std::process::Command;

#[test]
fn cluster_bake_on_a_one_node_slurm_equals_the_single_process_bake() {
    let bin = common::octabake();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("deploy/slurm/test-local-slurm.sh");
    // The budget is the script's (the cluster and both bakes), not the build's.
    let start = std::time::Instant::now();
    let out = Command::new("bash")
        .arg(&script)
        .arg(bin)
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
