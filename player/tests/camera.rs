//! Camera maths (no GPU).

use glam::{Vec3, Vec4Swizzles};
use octasplat_player::Camera;

#[test]
fn fitted_camera_sees_the_whole_box_inside_the_clip_volume() {
    let lo = Vec3::new(-3.0, 1.0, 10.0);
    let hi = Vec3::new(5.0, 2.0, 12.5);
    for aspect in [0.5, 1.0, 16.0 / 9.0] {
        for (dir, up) in [(Vec3::Z, Vec3::Y), (Vec3::new(1.0, -2.0, 0.3), Vec3::Z)] {
            let c = Camera::fit_from(lo, hi, aspect, dir, up);
            let vp = c.view_proj(aspect, lo, hi);
            for p in corners(lo, hi) {
                let q = vp * p.extend(1.0);
                let n = q.xyz() / q.w;
                assert!(q.w > 0.0, "corner behind the eye");
                assert!(n.x.abs() <= 1.0 && n.y.abs() <= 1.0, "{aspect} {dir}: {n}");
                assert!(n.z > 0.0 && n.z < 1.0, "depth {}", n.z);
            }
        }
    }
}

#[test]
fn pixel_rays_project_back_to_their_pixel_centres() {
    let c = Camera {
        eye: Vec3::new(1.0, 2.0, 3.0),
        target: Vec3::new(-1.0, 0.5, -2.0),
        up: Vec3::Y,
        fov_y_deg: 55.0,
    };
    let (w, h) = (200u32, 120u32);
    let vp = c.view_proj(w as f32 / h as f32, Vec3::splat(-5.0), Vec3::splat(5.0));
    for (px, py) in [(0.0, 0.0), (199.0, 0.0), (57.0, 93.0), (100.0, 60.0)] {
        let (o, d) = c.pixel_ray(px, py, w, h);
        let q = vp * (o + d * 4.0).extend(1.0);
        let n = q.xyz() / q.w;
        // NDC y is up, pixel rows go down; pixel centres at +0.5.
        let sx = (n.x + 1.0) * 0.5 * w as f32 - 0.5;
        let sy = (1.0 - n.y) * 0.5 * h as f32 - 0.5;
        assert!(
            (sx - px).abs() < 1e-3 && (sy - py).abs() < 1e-3,
            "({px},{py}) -> ({sx},{sy})"
        );
    }
}

#[test]
fn orbit_zoom_pan_keep_their_invariants() {
    let mut c = Camera::fit(Vec3::splat(-1.0), Vec3::splat(1.0), 1.0);
    let d0 = (c.eye - c.target).length();
    c.orbit(0.7, 0.3);
    assert!(((c.eye - c.target).length() - d0).abs() < 1e-4 * d0);
    // Pitch clamps short of the pole instead of flipping over it.
    c.orbit(0.0, 10.0);
    let dir = (c.eye - c.target).normalize();
    assert!(dir.dot(Vec3::Y) < 1.0 && dir.dot(Vec3::Y) > 0.99);
    c.zoom(0.5);
    assert!(((c.eye - c.target).length() - 0.5 * d0).abs() < 1e-4 * d0);
    let before = c.eye - c.target;
    c.pan(0.1, -0.2);
    assert!((c.eye - c.target - before).length() < 1e-4);
}

#[test]
fn fit_up_puts_the_files_up_axis_up_on_screen() {
    use octasplat_format::UpAxis;
    let (lo, hi) = (Vec3::new(-1.0, -2.0, 0.0), Vec3::new(3.0, 1.0, 5.0));
    // Unknown and +Y are the plain fit.
    assert_eq!(
        Camera::fit_up(lo, hi, 1.5, UpAxis::Unknown),
        Camera::fit(lo, hi, 1.5)
    );
    assert_eq!(
        Camera::fit_up(lo, hi, 1.5, UpAxis::PosY),
        Camera::fit(lo, hi, 1.5)
    );
    for axis in [
        UpAxis::PosX,
        UpAxis::PosZ,
        UpAxis::NegX,
        UpAxis::NegY,
        UpAxis::NegZ,
    ] {
        let c = Camera::fit_up(lo, hi, 1.5, axis);
        let up = Vec3::from(axis.vector().unwrap());
        assert_eq!(c.up, up, "{axis:?}");
        // A side view: the view direction is perpendicular to up, and the
        // box centre is looked at.
        let f = (c.target - c.eye).normalize();
        assert!(f.dot(up).abs() < 1e-6, "{axis:?}");
        assert!((c.target - (lo + hi) * 0.5).length() < 1e-6);
        // Up on screen: the view matrix maps up to +y.
        let v = c.view().transform_vector3(up);
        assert!((v - Vec3::Y).length() < 1e-5, "{axis:?}: {v}");
    }
}

#[test]
fn home_is_oblique_from_above_and_top_looks_down_the_up_axis() {
    use octasplat_format::UpAxis;
    use octasplat_player::camera::{HOME_ELEVATION_DEG, fit_check};
    let (lo, hi) = (Vec3::new(-1.0, -2.0, 0.0), Vec3::new(3.0, 1.0, 5.0));
    let centre = (lo + hi) * 0.5;
    for axis in [UpAxis::PosZ, UpAxis::PosY, UpAxis::NegX, UpAxis::Unknown] {
        let up = axis.vector().map_or(Vec3::Y, Vec3::from);
        for aspect in [0.75, 16.0 / 9.0] {
            let h = Camera::home(lo, hi, aspect, axis);
            assert!((h.target - centre).length() < 1e-5);
            // The eye is HOME_ELEVATION_DEG above the horizon, up is up on screen.
            let d = (h.eye - h.target).normalize();
            let elevation = d.dot(up).asin().to_degrees();
            assert!(
                (elevation - HOME_ELEVATION_DEG).abs() < 1e-3,
                "{axis:?}: {elevation}"
            );
            let v = h.view().transform_vector3(up);
            assert!(v.y > 0.8 && v.x.abs() < 1e-4, "{axis:?}: {v}");
            // Not a side view along an axis: oblique in azimuth too.
            let side = Camera::fit_up(lo, hi, aspect, axis);
            let s = (side.eye - side.target).normalize();
            let flat = (d - up * d.dot(up)).normalize();
            assert!(flat.dot(s) < 0.9, "{axis:?}: azimuth equals the side view");
            assert!(
                fit_check(&h, lo, hi, aspect),
                "{axis:?}: sphere not in view"
            );
            let t = Camera::top(lo, hi, aspect, axis);
            let down = (t.target - t.eye).normalize();
            assert!(
                (down + up).length() < 1e-5,
                "{axis:?}: top looks along {down}"
            );
            // The projected box fills the frame along its tighter axis, centred.
            let (w, h, cx, cy) = projected_span(&t, lo, hi, aspect);
            assert!(
                w.max(h) >= 0.97 && w <= 1.0 && h <= 1.0,
                "{axis:?}: top fills {w} x {h}"
            );
            assert!(cx.abs() < 0.02 && cy.abs() < 0.02, "{axis:?}: top centred");
        }
    }
}

/// Boxes for the default view: a flat lidar-like tile, a tall tower, a
/// near-cube, off-origin and thin ones, with several aspects and up axes.
fn fit_box_cases() -> Vec<(Vec3, Vec3, f32, octasplat_format::UpAxis, f32)> {
    use octasplat_format::UpAxis as U;
    let boxes = [
        (Vec3::ZERO, Vec3::new(500.0, 500.0, 30.0)),
        (Vec3::new(-5.0, 0.0, -5.0), Vec3::new(5.0, 80.0, 5.0)),
        (Vec3::splat(-1.0), Vec3::new(1.0, 1.2, 0.9)),
        (Vec3::new(-120.0, 40.0, 3.0), Vec3::new(260.0, 90.0, 41.0)),
        (Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.2, 3.0, 0.05)),
    ];
    let mut out = Vec::new();
    for (i, (lo, hi)) in boxes.into_iter().enumerate() {
        for (j, up) in [
            U::PosZ,
            U::PosY,
            U::Unknown,
            U::NegX,
            U::NegZ,
            U::PosX,
            U::NegY,
        ]
        .into_iter()
        .enumerate()
        {
            let aspect = [4.0 / 3.0, 16.0 / 9.0, 1.0, 0.6][(i + j) % 4];
            let fov = if (i + j) % 3 == 0 { 55.0 } else { 40.0 };
            out.push((lo, hi, aspect, up, fov));
        }
    }
    out
}

/// The 8 corners of the box `lo..hi`.
fn corners(lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    std::array::from_fn(|i| {
        Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    })
}

/// The extent of the box's 8 projected corners in NDC: (half width, half
/// height, centre x, centre y).
fn projected_span(c: &Camera, lo: Vec3, hi: Vec3, aspect: f32) -> (f32, f32, f32, f32) {
    let vp = c.view_proj(aspect, lo, hi);
    let (mut x0, mut x1, mut y0, mut y1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
    for p in corners(lo, hi) {
        let q = vp * p.extend(1.0);
        assert!(q.w > 0.0, "corner {p} behind the eye");
        let (x, y) = (q.x / q.w, q.y / q.w);
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    (
        (x1 - x0) / 2.0,
        (y1 - y0) / 2.0,
        (x0 + x1) / 2.0,
        (y0 + y1) / 2.0,
    )
}

#[test]
fn default_view_fills_the_frame_with_the_projected_box() {
    for (lo, hi, aspect, up, fov) in fit_box_cases() {
        let c = Camera::fit_box(lo, hi, aspect, up, fov);
        let (w, h, cx, cy) = projected_span(&c, lo, hi, aspect);
        // The tighter axis is filled (98% margin), nothing leaves the frame,
        // and the projected box is centred.
        assert!(
            w.max(h) >= 0.97 && w <= 1.0 && h <= 1.0,
            "{lo} {hi} {up:?} {aspect}: {w} x {h}"
        );
        assert!(
            cx.abs() < 0.02 && cy.abs() < 0.02,
            "{lo} {hi} {up:?}: centre {cx},{cy}"
        );
        assert_eq!(c.fov_y_deg, fov);
        // Seen from the home direction, with the file's up axis up on screen.
        let home = Camera::home(lo, hi, aspect, up);
        let (d, dh) = (
            (c.eye - c.target).normalize(),
            (home.eye - home.target).normalize(),
        );
        assert!((d - dh).length() < 1e-4, "{up:?}: {d} vs {dh}");
        assert_eq!(c.up, home.up);
        // Never smaller than the sphere fit.
        if fov == octasplat_player::camera::DEFAULT_FOV_Y_DEG {
            let (sw, sh, _, _) = projected_span(&home, lo, hi, aspect);
            assert!(w.max(h) >= sw.max(sh) - 1e-5, "{w} {h} vs sphere {sw} {sh}");
        }
    }
    // A flat lidar tile (z up, 4:3): the box fills the frame along its tighter
    // axis, where the sphere fit leaves it about half the frame.
    use octasplat_format::UpAxis;
    let (lo, hi, aspect) = (Vec3::ZERO, Vec3::new(500.0, 500.0, 30.0), 4.0 / 3.0);
    let (w, h, _, _) = projected_span(
        &Camera::fit_box(lo, hi, aspect, UpAxis::PosZ, 40.0),
        lo,
        hi,
        aspect,
    );
    let (sw, sh, _, _) =
        projected_span(&Camera::home(lo, hi, aspect, UpAxis::PosZ), lo, hi, aspect);
    assert!(w.max(h) >= 0.95, "box fit fills {w} x {h}");
    assert!(sw.max(sh) < 0.8, "sphere fit fills {sw} x {sh}");
}

/// `Camera::fit_box` and the web player's `fitBox` (`web/src/camera.ts`, run
/// under node after an esbuild bundle) give the same camera; so do the T
/// key's `Camera::top` and the web's `top`.
#[test]
fn default_view_equals_the_web_players_fit_box() {
    let web = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../web");
    let esbuild = web.join("node_modules/.bin/esbuild");
    assert!(
        esbuild.exists(),
        "this test runs web/src/camera.ts under node: it needs Node.js and web/node_modules \
         (`npm ci --prefix web`)"
    );
    let (dir, entry) = octasplat_testkit::temp_path("fit.ts");
    let camera_ts = web.join("src/camera.ts").canonicalize().unwrap();
    std::fs::write(
        &entry,
        format!(
            "import {{ fitBox, top }} from {:?};\n\
             import {{ readFileSync }} from \"node:fs\";\n\
             const cases = JSON.parse(readFileSync(0, \"utf8\"));\n\
             const out = cases.map(([lo, hi, aspect, up, fov]) => ({{ box: fitBox(lo, hi, Math.fround(aspect), up, fov), top: top(lo, hi, Math.fround(aspect), up) }}));\n\
             process.stdout.write(JSON.stringify(out));\n",
            camera_ts.to_str().unwrap()
        ),
    )
    .unwrap();
    let bundle = dir.path().join("fit.mjs");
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
    let cases = fit_box_cases();
    let input: Vec<serde_json::Value> = cases
        .iter()
        .map(|(lo, hi, aspect, up, fov)| {
            serde_json::json!([lo.to_array(), hi.to_array(), aspect, up.code(), fov])
        })
        .collect();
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
        .write_all(serde_json::to_string(&input).unwrap().as_bytes())
        .unwrap();
    let out = node.wait_with_output().unwrap();
    assert!(out.status.success(), "node failed: {}", out.status);
    let web_cams: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(web_cams.len(), cases.len());
    let v3 =
        |v: &serde_json::Value| Vec3::from_array([0, 1, 2].map(|i| v[i].as_f64().unwrap() as f32));
    for ((lo, hi, aspect, up, fov), w) in cases.iter().zip(&web_cams) {
        let scale = (*hi - *lo).length();
        // The default view (fitBox) and the T key's top view (top).
        for (view, c, w, fov) in [
            (
                "fit_box",
                Camera::fit_box(*lo, *hi, *aspect, *up, *fov),
                &w["box"],
                *fov,
            ),
            (
                "top",
                Camera::top(*lo, *hi, *aspect, *up),
                &w["top"],
                octasplat_player::camera::DEFAULT_FOV_Y_DEG,
            ),
        ] {
            for (name, native, web) in [
                ("eye", c.eye, v3(&w["eye"])),
                ("target", c.target, v3(&w["target"])),
                ("up", c.up, v3(&w["up"])),
            ] {
                assert!(
                    (native - web).length() <= 1e-5 * scale.max(1.0),
                    "{view} {lo} {hi} {up:?} {aspect}: {name} {native} (native) vs {web} (web)"
                );
            }
            assert_eq!(w["fovYDeg"].as_f64().unwrap() as f32, fov);
        }
    }
}
