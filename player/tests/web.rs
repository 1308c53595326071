//! The web player's suite (`web/`), in the project's one test command: its
//! type check and format check (`npm run check`), its node and browser tests
//! (`npm test`: the reader and xxh3 against the format's test vector, the
//! selection against `octaplay --dump-selection` at 24 cameras, the page in
//! headless Chromium with WebGPU and WebGL2 against `octaplay --png`,
//! streaming, hostile files, all served by this build's `octaplay serve`
//! (`OSPLAT_OCTAPLAY`); its printed URL opened as it is; `export-web` on a
//! static host), and that the committed build `web/dist` (which
//! `octaplay serve` embeds) is a fresh build of `web/src`.
//!
//! Needs `npm ci --prefix web` and Debian's `chromium` (`apt-get install -y
//! chromium`); without them these tests FAIL with the commands to run. They
//! never skip.

use octasplat_bake::{BakeOptions, bake_files};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn web() -> PathBuf {
    repo().join("web")
}

/// Fail loudly when node, the npm packages or Chromium are missing.
fn require_tools() {
    let node = Command::new("node").arg("--version").output();
    assert!(
        node.is_ok_and(|o| o.status.success()),
        "the web tests need Node.js (20 or later) and npm: apt-get install -y nodejs npm"
    );
    assert!(
        web().join("node_modules/.bin/esbuild").exists()
            && web().join("node_modules/playwright-core").exists(),
        "the web tests need web/node_modules: run `npm ci --prefix web`"
    );
    let chromium = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .into_iter()
        .chain([
            PathBuf::from("/usr/lib/chromium/chromium"),
            PathBuf::from("/usr/bin/chromium"),
        ])
        .any(|p| p.exists());
    assert!(
        chromium,
        "the web browser tests need Chromium: apt-get install -y chromium (or set CHROMIUM)"
    );
}

/// Run `npm ARGS` in web/ with `envs`; panic with its output on failure.
fn npm(args: &[&str], envs: &[(&str, &Path)]) {
    let mut cmd = Command::new("npm");
    cmd.args(args).current_dir(web());
    for (k, v) in envs {
        cmd.env(k, v);
    }
    let status = cmd
        .status()
        .unwrap_or_else(|e| panic!("cannot run npm {args:?}: {e}"));
    assert!(status.success(), "npm {args:?} in web/ failed: {status}");
}

/// The bunny baked with 2048-splat nodes (a tree deep enough to stream at a 10 k budget).
fn bake_bunny(dir: &Path) -> PathBuf {
    let out = dir.join("bunny.osplat");
    let mut opts = BakeOptions::quiet();
    opts.recipe.node_splats = 2048;
    bake_files(&[repo().join("assets/bunny.ply")], &out, &opts)
        .unwrap_or_else(|e| panic!("bake assets/bunny.ply: {e}"));
    out
}

#[test]
fn web_check_and_test_suite_pass() {
    require_tools();
    npm(&["run", "check"], &[]);
    let dir = tempfile::tempdir().expect("temp dir");
    let bunny = bake_bunny(dir.path());
    let output = repo().join("target/web-test");
    std::fs::create_dir_all(&output).expect("target/web-test");
    npm(
        &["test"],
        &[
            ("OSPLAT_OCTAPLAY", Path::new(env!("CARGO_BIN_EXE_octaplay"))),
            ("OSPLAT_BUNNY", &bunny),
            ("OSPLAT_WEB_OUTPUT", &output),
        ],
    );
    let shot = output.join("browser/web_bunny.png");
    assert!(
        shot.exists(),
        "the browser test left no screenshot at {}",
        shot.display()
    );
}

#[test]
fn web_dist_is_a_fresh_build_of_web_src() {
    require_tools();
    let dir = tempfile::tempdir().expect("temp dir");
    let status = Command::new("node")
        .arg("build.mjs")
        .arg("--out")
        .arg(dir.path())
        .current_dir(web())
        .status()
        .expect("run node build.mjs");
    assert!(status.success(), "node build.mjs failed: {status}");
    let list = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
            .map(|e| {
                e.expect("dir entry")
                    .file_name()
                    .to_string_lossy()
                    .into_owned()
            })
            .collect();
        v.sort();
        v
    };
    let committed = web().join("dist");
    assert_eq!(
        list(&committed),
        list(dir.path()),
        "web/dist holds other files than a fresh build: run `npm run build --prefix web` and commit web/dist"
    );
    for name in list(dir.path()) {
        let fresh = std::fs::read(dir.path().join(&name)).expect("fresh build file");
        let old = std::fs::read(committed.join(&name)).expect("web/dist file");
        assert!(
            fresh == old,
            "web/dist/{name} differs from a fresh build of web/src: run `npm run build --prefix web` and commit web/dist"
        );
    }
}
