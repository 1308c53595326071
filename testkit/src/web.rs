//! Running the web player's TypeScript under node, so a Rust test can compare a
//! web function with its native twin (one implementation checked against the
//! other): the script is bundled with the web's own esbuild
//! (`web/node_modules`, `npm ci --prefix web`) and run by `node` (20 or later).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// `web/src`, absolute: scripts import from it (`{src}` in [`run_ts`]).
pub fn web_src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../web/src")
        .canonicalize()
        .expect("web/src beside the test kit")
}

/// Bundle the TypeScript `script` (every `{src}` in it replaced by [`web_src`])
/// for node, run it with `stdin` as its standard input and return its standard
/// output. Panics, naming what is missing, without node or `web/node_modules`.
pub fn run_ts(script: &str, stdin: &[u8]) -> Vec<u8> {
    let esbuild = Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/node_modules/.bin/esbuild");
    assert!(
        esbuild.exists(),
        "this test runs web/src under node: it needs Node.js and web/node_modules \
         (`npm ci --prefix web`)"
    );
    let dir = tempfile::tempdir().expect("a temporary directory");
    let entry = dir.path().join("entry.ts");
    let src = web_src();
    std::fs::write(
        &entry,
        script.replace("{src}", src.to_str().expect("a UTF-8 path")),
    )
    .expect("write the entry script");
    let bundle = dir.path().join("entry.mjs");
    let built = Command::new(&esbuild)
        .arg(&entry)
        .args([
            "--bundle",
            "--platform=node",
            "--format=esm",
            "--log-level=warning",
        ])
        .arg(format!("--outfile={}", bundle.display()))
        .status()
        .expect("run esbuild");
    assert!(built.success(), "esbuild failed: {built}");
    let mut node = Command::new("node")
        .arg(&bundle)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("run node (Node.js 20 or later: apt-get install -y nodejs)");
    node.stdin
        .take()
        .expect("node's stdin")
        .write_all(stdin)
        .expect("write node's input");
    let out = node.wait_with_output().expect("wait for node");
    assert!(out.status.success(), "node failed: {}", out.status);
    out.stdout
}
