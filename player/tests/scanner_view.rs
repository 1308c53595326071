//! The scanner view (issue 20: `--view scanner`, the web's `view=scanner`):
//! `Camera::scanner`'s rule, its resolution from a baked file's metadata, the
//! error on a file without a scanner, and the web player's `scannerView` /
//! `scannerCamera` (web/src/camera.ts under node) equal to the native camera,
//! on files baked from a PCD with a VIEWPOINT and an E57 with two poses.

use glam::Vec3;
use octasplat_format::UpAxis;
use octasplat_player::Camera;
use octasplat_player::camera::CameraSpec;
use octasplat_player::lod::FileIndex;
use octasplat_testkit::{E57Scan, point_sphere, write_e57, write_pcd};
use std::path::{Path, PathBuf};

fn bake(inputs: &[PathBuf], out: &Path) {
    let opts = octasplat_bake::BakeOptions {
        recipe: octasplat_bake::Recipe {
            node_splats: 512,
            ..Default::default()
        },
        run: octasplat_bake::RunOptions {
            quiet: true,
            ..Default::default()
        },
    };
    octasplat_bake::bake_files(inputs, out, &opts).unwrap();
}

/// A PCD (a point sphere about (1, -2, 3)) with this VIEWPOINT, baked.
fn pcd_file(dir: &Path, viewpoint: &str) -> PathBuf {
    let (pts, _) = point_sphere(3000, 11);
    let pcd = dir.join("depth.pcd");
    write_pcd(&pcd, &pts, None, true);
    let bytes = std::fs::read(&pcd).unwrap();
    let text = b"VIEWPOINT 0 0 0 1 0 0 0";
    let at = bytes.windows(text.len()).position(|w| w == text).unwrap();
    let mut out = bytes[..at].to_vec();
    out.extend_from_slice(format!("VIEWPOINT {viewpoint}").as_bytes());
    out.extend_from_slice(&bytes[at + text.len()..]);
    std::fs::write(&pcd, out).unwrap();
    let file = dir.join("depth.osplat");
    bake(&[pcd], &file);
    file
}

/// An E57 with two posed scans (z-up), baked.
fn e57_file(dir: &Path) -> PathBuf {
    let (a, _) = point_sphere(2500, 5);
    let b: Vec<[f64; 3]> = a.iter().map(|p| [p[0] + 2.5, p[1] + 0.5, p[2]]).collect();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let scans = vec![
        E57Scan {
            world: a,
            rotation: [s, 0.0, 0.0, s],
            scanner: [-3.0, -6.0, 4.0],
            rgb: None,
        },
        E57Scan {
            world: b,
            rotation: [1.0, 0.0, 0.0, 0.0],
            scanner: [6.0, 1.0, 3.5],
            rgb: None,
        },
    ];
    let e57 = dir.join("stations.e57");
    write_e57(&e57, &scans);
    let file = dir.join("stations.osplat");
    bake(&[e57], &file);
    file
}

#[test]
fn scanner_rule_eye_at_the_scanner_looking_at_the_centre_up_axis_up() {
    let (lo, hi) = (Vec3::new(-1.0, -2.0, 0.0), Vec3::new(3.0, 1.0, 5.0));
    let centre = (lo + hi) * 0.5;
    let q = [1.0, 0.0, 0.0, 0.0];
    // Known up axis: it is up; the eye looks at the centre.
    let c = Camera::scanner(lo, hi, UpAxis::PosZ, Vec3::new(8.0, 0.0, 1.0), q, 40.0);
    assert_eq!(c.eye, Vec3::new(8.0, 0.0, 1.0));
    assert_eq!(c.target, centre);
    assert_eq!(c.up, Vec3::Z);
    // Unknown up axis: the sensor's -y (PCL: y down), turned by its rotation
    // (a quarter turn about z takes -y to +x).
    let c = Camera::scanner(lo, hi, UpAxis::Unknown, Vec3::new(1.0, -0.5, -9.0), q, 30.0);
    assert!((c.up - Vec3::NEG_Y).length() < 1e-7, "{}", c.up);
    assert_eq!(c.fov_y_deg, 30.0);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let c = Camera::scanner(
        lo,
        hi,
        UpAxis::Unknown,
        Vec3::new(1.0, -0.5, -9.0),
        [s, 0.0, 0.0, s],
        30.0,
    );
    assert!((c.up - Vec3::X).length() < 1e-6, "{}", c.up);
    // The eye at the centre, or right above it: along the home direction.
    for eye in [centre, centre + Vec3::Z * 7.0] {
        let c = Camera::scanner(lo, hi, UpAxis::PosZ, eye, q, 40.0);
        let home = Camera::home(lo, hi, 1.0, UpAxis::PosZ);
        let want = (home.target - home.eye).normalize();
        let got = (c.target - c.eye).normalize();
        assert!((want - got).length() < 1e-5, "{eye}: {got} vs {want}");
        assert!((c.target - c.eye).length() > 1.0);
    }
}

#[test]
fn view_scanner_resolves_from_the_metadata_in_world_coordinates() {
    let dir = tempfile::tempdir().unwrap();
    let file = e57_file(dir.path());
    let index = FileIndex::open(&file).unwrap();
    let scanners = index.scanners.clone().unwrap();
    assert_eq!(scanners.len(), 2);
    assert_eq!(scanners[1].position, [6.0, 1.0, 3.5]);
    assert_eq!(index.up_axis, UpAxis::PosZ);
    let (lo, hi) = index.bounds;
    for (i, s) in scanners.iter().enumerate() {
        let spec = CameraSpec {
            scanner: Some(i),
            ..Default::default()
        };
        let c = spec.resolve(&index, 1.5).unwrap();
        let world = c.eye.as_dvec3() + glam::DVec3::from_array(index.origin);
        let want = glam::DVec3::from_array(s.position);
        assert!(
            (world - want).length() < 1e-5,
            "scanner {i}: {world} vs {want}"
        );
        assert_eq!(c.target, (lo + hi) * 0.5, "scanner {i}");
        assert_eq!(c.up, Vec3::Z);
    }
    // Out of range, and a file without scanners: errors naming the file.
    let spec = CameraSpec {
        scanner: Some(2),
        ..Default::default()
    };
    let e = spec.resolve(&index, 1.5).unwrap_err().to_string();
    assert!(
        e.contains("stations.osplat") && e.contains("scanner:0 .. scanner:1"),
        "{e}"
    );
    let bare = dir.path().join("bare.osplat");
    octasplat_testkit::write_lod_sphere(dir.path(), "bare.osplat", 2000);
    let index = FileIndex::open(&bare).unwrap();
    assert_eq!(index.scanners, Ok(Vec::new()));
    let spec = CameraSpec {
        scanner: Some(0),
        ..Default::default()
    };
    let e = spec.resolve(&index, 1.5).unwrap_err().to_string();
    assert!(
        e.contains("bare.osplat") && e.contains("records no scanner"),
        "{e}"
    );
}

/// Bundle `script` (importing web/src/*.ts by absolute path; `{src}` is
/// replaced by web/src) with esbuild and run it under node with `input` on stdin.
fn run_web(script: &str, input: &serde_json::Value) -> serde_json::Value {
    let web = Path::new(env!("CARGO_MANIFEST_DIR")).join("../web");
    let esbuild = web.join("node_modules/.bin/esbuild");
    assert!(
        esbuild.exists(),
        "this test runs web/src/camera.ts under node: it needs Node.js and web/node_modules \
         (`npm ci --prefix web`)"
    );
    let dir = tempfile::tempdir().unwrap();
    let entry = dir.path().join("scanner.ts");
    let src = web.join("src").canonicalize().unwrap();
    std::fs::write(&entry, script.replace("{src}", src.to_str().unwrap())).unwrap();
    let bundle = dir.path().join("scanner.mjs");
    let built = std::process::Command::new(&esbuild)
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
    let mut node = std::process::Command::new("node")
        .arg(&bundle)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("run node (Node.js 20 or later: apt-get install -y nodejs)");
    use std::io::Write;
    node.stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let out = node.wait_with_output().unwrap();
    assert!(out.status.success(), "node failed: {}", out.status);
    serde_json::from_slice(&out.stdout).unwrap()
}

fn assert_same(native: &Camera, web: &serde_json::Value, scale: f32, what: &str) {
    let v3 =
        |v: &serde_json::Value| Vec3::from_array([0, 1, 2].map(|i| v[i].as_f64().unwrap() as f32));
    for (name, n, w) in [
        ("eye", native.eye, v3(&web["eye"])),
        ("target", native.target, v3(&web["target"])),
        ("up", native.up, v3(&web["up"])),
    ] {
        assert!(
            (n - w).length() <= 1e-6 * scale.max(1.0),
            "{what}: {name} {n} (native) vs {w} (web)"
        );
    }
    assert_eq!(
        web["fovYDeg"].as_f64().unwrap() as f32,
        native.fov_y_deg,
        "{what}"
    );
}

#[test]
fn the_web_players_scanner_camera_equals_the_native_one() {
    let dir = tempfile::tempdir().unwrap();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    // A depth camera 4 m in front of the sphere, turned a quarter about z.
    let pcd = pcd_file(dir.path(), &format!("1.25 -2.5 -1 {s} 0 0 {s}"));
    let e57 = e57_file(dir.path());
    // Files: every scanner of each, through the web's own reader (parsePrefix).
    let mut files = Vec::new();
    let mut natives = Vec::new();
    for (file, fov) in [(&pcd, 40.0f32), (&e57, 55.0)] {
        let index = FileIndex::open(file).unwrap();
        let n = index.scanners.as_ref().unwrap().len();
        assert!(n >= 1, "{}: no scanner", file.display());
        for i in 0..n {
            let spec = CameraSpec {
                scanner: Some(i),
                fov_y_deg: Some(fov),
                ..Default::default()
            };
            let c = spec.resolve(&index, 1.0).unwrap();
            natives.push((
                c,
                (index.bounds.1 - index.bounds.0).length(),
                format!("{} {i}", file.display()),
            ));
            files.push(serde_json::json!([file.to_str().unwrap(), i, fov]));
        }
    }
    // Direct cases, the degenerate ones included.
    let (lo, hi) = (Vec3::new(-1.0, -2.0, 0.0), Vec3::new(3.0, 1.0, 5.0));
    let centre = (lo + hi) * 0.5;
    let mut cases = Vec::new();
    for up in [UpAxis::Unknown, UpAxis::PosY, UpAxis::PosZ, UpAxis::NegX] {
        for eye in [Vec3::new(7.5, -3.25, 0.5), centre, centre + Vec3::Z * 4.0] {
            for q in [[1.0, 0.0, 0.0, 0.0], [0.5, 0.5, 0.5, 0.5], [s, s, 0.0, 0.0]] {
                let c = Camera::scanner(lo, hi, up, eye, q, 35.0);
                natives.push((c, (hi - lo).length(), format!("{up:?} {eye} {q:?}")));
                cases.push(serde_json::json!([
                    lo.to_array(),
                    hi.to_array(),
                    up.code(),
                    eye.to_array(),
                    q,
                    35.0
                ]));
            }
        }
    }
    let script = r#"
import { scannerCamera, scannerView } from "{src}/camera.ts";
import { parsePrefix } from "{src}/format.ts";
import { readFileSync } from "node:fs";
const { files, cases } = JSON.parse(readFileSync(0, "utf8"));
const out = [];
for (const [path, i, fov] of files) {
  const h = parsePrefix(new Uint8Array(readFileSync(path)));
  out.push(scannerCamera(h, i, path, fov));
}
for (const [lo, hi, up, eye, q, fov] of cases) out.push(scannerView(lo, hi, up, eye, q, fov));
process.stdout.write(JSON.stringify(out));
"#;
    let web = run_web(
        script,
        &serde_json::json!({ "files": files, "cases": cases }),
    );
    let web = web.as_array().unwrap();
    assert_eq!(web.len(), natives.len());
    for ((c, scale, what), w) in natives.iter().zip(web) {
        assert_same(c, w, *scale, what);
    }
}

#[test]
fn octaplay_view_scanner_renders_from_the_scanner_and_refuses_files_without_one() {
    use octasplat_testkit::{SKIP_ENV, run_cpu};
    let octaplay = |args: &[&str]| run_cpu(env!("CARGO_BIN_EXE_octaplay"), args);
    let dir = tempfile::tempdir().unwrap();
    // The sensor 6 m in front of the sphere (about (1, -2, 3)), looking at it.
    let file = pcd_file(dir.path(), "1 -2 -3 1 0 0 0");
    let bare = octasplat_testkit::write_lod_sphere(dir.path(), "bare.osplat", 2000);
    let png = dir.path().join("none.png");
    let (f, b, p) = (
        file.to_str().unwrap(),
        bare.to_str().unwrap(),
        png.to_str().unwrap(),
    );
    for (args, expect) in [
        (vec![b, "--png", p, "--view", "scanner"], "bare.osplat"),
        (
            vec![f, "--png", p, "--view", "scanner:1"],
            "records 1 scanner position (scanner:0)",
        ),
        (vec![f, "--png", p, "--view", "sensor"], "--view"),
        (
            vec![f, "--png", p, "--view", "scanner", "--eye", "0,0,0"],
            "--eye",
        ),
    ] {
        let out = octaplay(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}: succeeded");
        assert!(
            !err.contains("panicked") && err.contains(expect),
            "{args:?}: {err}"
        );
        assert!(!png.exists(), "{args:?}: an image was written");
    }
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU part of octaplay_view_scanner: {SKIP_ENV}=1");
        return;
    }
    let render = |name: &str, extra: &[&str]| {
        let out_png = dir.path().join(name);
        let mut a = vec![f, "--png", out_png.to_str().unwrap(), "--size", "160x120"];
        a.extend(extra);
        let out = octaplay(&a);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        octasplat_player::Image::load_png(&out_png).unwrap()
    };
    let default = render("default.png", &[]);
    let scanner = render("scanner.png", &["--view", "scanner"]);
    assert_eq!(
        render("scanner0.png", &["--view", "scanner:0"]).rgba,
        scanner.rgba
    );
    let drawn = |img: &octasplat_player::Image| {
        img.pixels()
            .filter(|(_, _, p)| p[..3] != [255, 255, 255])
            .count()
    };
    // A unit sphere 6 m away in a 40-degree view: 0.46 of the frame's height
    // across, ~13% of the pixels (2498 when this was written); the fitted
    // default view, its box filling the frame, about twice as many (4797).
    let (nd, ns) = (drawn(&default), drawn(&scanner));
    assert!((1500..3500).contains(&ns), "scanner view draws {ns} pixels");
    assert!(nd * 2 > ns * 3, "default {nd} vs scanner {ns} pixels");
    // Centred: the sphere's centre is on the view axis.
    let (mut sx, mut sy) = (0.0, 0.0);
    for (x, y, p) in scanner.pixels() {
        if p[..3] != [255, 255, 255] {
            sx += f64::from(x);
            sy += f64::from(y);
        }
    }
    let (cx, cy) = (sx / ns as f64, sy / ns as f64);
    assert!(
        (cx - 79.5).abs() < 3.0 && (cy - 59.5).abs() < 3.0,
        "centroid ({cx}, {cy})"
    );
}
