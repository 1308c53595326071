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

/// A file whose node table is longer than the web's 256 kB first request:
/// 12 000 random splats in 4-splat leaves, parents of 4 (4001 nodes, a
/// 384 kB table; `octasplat_testkit::format::tree_bytes`).
fn big_table(dir: &Path) -> PathBuf {
    let out = dir.join("bigtable.osplat");
    std::fs::write(
        &out,
        octasplat_testkit::format::tree_bytes(12_000, 4, false, 20),
    )
    .unwrap_or_else(|e| panic!("write {}: {e}", out.display()));
    out
}

#[test]
fn web_check_and_test_suite_pass() {
    require_tools();
    npm(&["run", "check"], &[]);
    let dir = tempfile::tempdir().expect("temp dir");
    let bunny = bake_bunny(dir.path());
    let big = big_table(dir.path());
    let output = repo().join("target/web-test");
    std::fs::create_dir_all(&output).expect("target/web-test");
    npm(
        &["test"],
        &[
            ("OSPLAT_OCTAPLAY", Path::new(env!("CARGO_BIN_EXE_octaplay"))),
            ("OSPLAT_BUNNY", &bunny),
            ("OSPLAT_BIG_TABLE", &big),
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

/// The scans of ../shared/data the shared-data suite plays (path under it).
#[cfg(feature = "shared-data")]
const SHARED_SCANS: &[&str] = &[
    "bunny/bunny_points_34834.ply",
    "igea/igea.ply",
    "lidar/autzen_trim.laz",
    "e57/bunnyFloat.e57",
    "pcd/milk.pcd",
    "pcd/rs1.pcd",
];

/// Bake `input` into `dir` with 1024-splat nodes (several levels even for the
/// smallest scan) under a 128 MiB memory budget (`octabake --memory 128M
/// --node-splats 1024`: the larger scans bake in several tiles).
#[cfg(feature = "shared-data")]
fn bake_shared(input: &Path, dir: &Path) -> PathBuf {
    let stem = input.file_stem().expect("file name").to_string_lossy();
    let out = dir.join(format!("{stem}.osplat"));
    let mut opts = BakeOptions::quiet();
    opts.recipe.node_splats = 1024;
    opts.run.memory = octasplat_bake::MemoryBudget::parse("128M").expect("128M");
    bake_files(&[input.to_path_buf()], &out, &opts)
        .unwrap_or_else(|e| panic!("bake {}: {e}", input.display()));
    out
}

/// The web suite over ../shared/data (`npm run test:shared`): the web's
/// selection equals `octaplay --dump-selection` on each shared scan at 24
/// world cameras; and the "same picture as native" frames of the bunny
/// (WebGPU, WebGL2 and `octaplay --png` at the browser test's cameras) have
/// hole counts against `bun_zipper.ply` equal within 0.01 % of the silhouette, counted here with the quality
/// harness's rule (background inside the mesh's silhouette eroded by
/// [`RIM_PIXELS`](octasplat::quality::metrics::RIM_PIXELS)), and PSNR >= 35 dB
/// against native.
#[cfg(feature = "shared-data")]
#[test]
fn web_shared_data_suite_passes() {
    use octasplat::quality::Mesh;
    use octasplat::quality::metrics::{RIM_PIXELS, hole_fraction, psnr};
    use octasplat_player::{Headless, Image, Mask, Style, camera::CameraSpec, lod::FileIndex};

    require_tools();
    let data = octasplat_testkit::shared_data_dir();
    let dir = tempfile::tempdir().expect("temp dir");
    let files: Vec<PathBuf> = SHARED_SCANS
        .iter()
        .map(|s| bake_shared(&data.join(s), dir.path()))
        .collect();
    let list = files
        .iter()
        .map(|p| p.to_str().expect("utf-8 temp path"))
        .collect::<Vec<_>>()
        .join("\n");
    let list_file = dir.path().join("shared-files.txt");
    std::fs::write(&list_file, &list).expect("write the list");
    let output = repo().join("target/web-test");
    std::fs::create_dir_all(&output).expect("target/web-test");
    let mut cmd = Command::new("npm");
    cmd.args(["run", "test:shared"])
        .current_dir(web())
        .env("OSPLAT_OCTAPLAY", env!("CARGO_BIN_EXE_octaplay"))
        .env("OSPLAT_SHARED_FILES", &list)
        .env("OSPLAT_SHARED_BUNNY", &files[0])
        .env("OSPLAT_WEB_OUTPUT", &output);
    let status = cmd.status().expect("run npm run test:shared");
    assert!(
        status.success(),
        "npm run test:shared in web/ failed: {status}"
    );

    // Hole counts against the mesh, one rule for all three pictures.
    let out = output.join("shared-picture");
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("manifest.json")).expect("shared-picture/manifest.json"),
    )
    .expect("manifest.json");
    let index = FileIndex::open(&files[0]).expect("index the bunny bake");
    let mesh = Mesh::read_ply(&data.join("bunny/bun_zipper.ply"))
        .expect("read bun_zipper.ply")
        .to_local(index.origin);
    let cams = manifest.as_array().expect("a list of cameras");
    assert_eq!(cams.len(), 2, "{manifest}");
    let v3 = |v: &serde_json::Value| -> [f64; 3] {
        let a = v.as_array().expect("a 3-vector");
        [0, 1, 2].map(|k| a[k].as_f64().expect("a number"))
    };
    for (k, c) in cams.iter().enumerate() {
        let size = c["size"].as_u64().expect("size") as u32;
        let spec = CameraSpec {
            eye: Some(v3(&c["eye"])),
            target: Some(v3(&c["target"])),
            up: Some(v3(&c["up"])),
            fov_y_deg: Some(c["fov"].as_f64().expect("fov") as f32),
            ..Default::default()
        };
        let camera = spec.resolve(&index, 1.0).expect("resolve the camera");
        let mut h = Headless::new(size, size).expect("a headless renderer");
        let style = Style::default();
        let reference = h
            .render_mesh(
                &mesh.positions,
                &mesh.normals,
                &mesh.indices,
                &camera,
                &style,
            )
            .expect("render the mesh");
        let silhouette = Mask::not_background(&reference, style.background);
        let inner = silhouette.eroded(RIM_PIXELS).count();
        assert!(
            inner > (size * size / 20) as usize,
            "camera {k}: the mesh covers {inner} pixels"
        );
        let path = |key: &str| PathBuf::from(c[key].as_str().unwrap_or_else(|| panic!("{key}")));
        let native = Image::load_png(&path("native")).expect("octaplay's PNG");
        let holes = |img: &Image| {
            let f = hole_fraction(&silhouette, &Mask::not_background(img, style.background));
            (f * inner as f64).round() as usize
        };
        let native_holes = holes(&native);
        for kind in ["webgpu", "webgl2"] {
            let rgba = std::fs::read(path(kind)).expect("the web frame");
            assert_eq!(rgba.len(), (size * size * 4) as usize, "{kind} frame size");
            let web = Image {
                width: size,
                height: size,
                rgba,
            };
            let web_holes = holes(&web);
            let everywhere = Mask {
                width: size,
                height: size,
                bits: vec![true; (size * size) as usize],
            };
            let db = psnr(&web, &native, &everywhere);
            eprintln!(
                "camera {k} {kind}: holes against the mesh {web_holes} (native {native_holes}) of {inner} pixels; PSNR {db:.2} dB against octaplay --png"
            );
            assert!(db >= 35.0, "camera {k} {kind}: PSNR {db:.2} dB");
            // Equal up to 0.01 % of the silhouette (4 pixels of 49 429): SwiftShader's
            // GLSL and lavapipe rasterize splat edges differently (PSNR about 43 dB
            // between them): with issue 21's coarse fits the bunny has 10 hole pixels
            // at camera 1 on lavapipe and in WebGPU, 8 in WebGL2 (2026-12-25).
            let slack = inner / 10_000;
            assert!(
                web_holes.abs_diff(native_holes) <= slack,
                "camera {k} {kind}: hole counts against the mesh {web_holes}, native {native_holes} (of {inner} pixels; at most {slack} apart)"
            );
            // The count sees a hole: the web frame with a 16-pixel square of
            // background at the silhouette's centre counts at least 200 more.
            let (mut sx, mut sy, mut n) = (0u64, 0u64, 0u64);
            for (i, _) in silhouette.bits.iter().enumerate().filter(|(_, b)| **b) {
                sx += (i as u64) % u64::from(size);
                sy += (i as u64) / u64::from(size);
                n += 1;
            }
            let (cx, cy) = ((sx / n) as u32, (sy / n) as u32);
            let mut cut = web.clone();
            for y in cy - 8..cy + 8 {
                for x in cx - 8..cx + 8 {
                    let i = 4 * (y * size + x) as usize;
                    cut.rgba[i..i + 3].copy_from_slice(&style.background);
                }
            }
            let cut_holes = holes(&cut);
            assert!(
                cut_holes >= web_holes + 200,
                "camera {k} {kind}: a cleared square counts {cut_holes} holes, the frame {web_holes}"
            );
        }
    }
}
