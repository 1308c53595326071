//! The `octaplay` binary: headless PNG output and bad input.

use octasplat_testkit as common;

use common::*;

use octasplat_player::Image;
use std::path::Path;
use std::process::Output;

fn octaplay(args: &[&str]) -> Output {
    run_cpu(env!("CARGO_BIN_EXE_octaplay"), args)
}

fn assert_clean_failure(out: &Output, png: &Path, expect: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "exit status {:?}, stderr {err}",
        out.status
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    for e in expect {
        assert!(err.contains(e), "stderr lacks `{e}`: {err}");
    }
    assert!(!png.exists(), "an output was written despite the error");
}

#[test]
fn missing_truncated_and_corrupt_files_fail_cleanly() {
    let (dir, png) = octasplat_testkit::temp_path("out.png");
    let png_s = png.to_str().unwrap();
    let missing = dir.path().join("nope.osplat");
    let out = octaplay(&[missing.to_str().unwrap(), "--png", png_s]);
    assert_clean_failure(&out, &png, &["nope.osplat", "No such file"]);

    // A valid file, then damaged copies of it.
    let good = write_sphere(dir.path(), "good.osplat", 600, Colour::Rgba8, 128);
    let bytes = std::fs::read(&good).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.osplat", vec![], "empty"),
        (
            "half.osplat",
            bytes[..bytes.len() / 2].to_vec(),
            "truncated",
        ),
        ("header.osplat", bytes[..40].to_vec(), "truncated"),
        (
            "magic.osplat",
            {
                let mut b = bytes.clone();
                b[0] ^= 0xFF;
                b
            },
            "magic",
        ),
        (
            "text.osplat",
            b"ply\nformat ascii 1.0\nend_header\n".to_vec(),
            "not an .osplat file",
        ),
    ];
    for (name, content, expect) in cases {
        let p = dir.path().join(name);
        std::fs::write(&p, content).unwrap();
        let out = octaplay(&[p.to_str().unwrap(), "--png", png_s]);
        assert_clean_failure(&out, &png, &[name, expect]);
        // Window mode validates the file before it opens a window.
        let out = octaplay(&[p.to_str().unwrap()]);
        assert_clean_failure(&out, &png, &[name]);
    }
    // A flipped byte inside the header is caught too (any message, no panic).
    let mut b = bytes.clone();
    b[20] ^= 0x55;
    let p = dir.path().join("flip.osplat");
    std::fs::write(&p, b).unwrap();
    let out = octaplay(&[p.to_str().unwrap(), "--png", png_s]);
    assert_clean_failure(&out, &png, &["flip.osplat"]);
}

#[test]
fn bad_option_values_fail_cleanly() {
    let (dir, good) = octasplat_testkit::temp_sphere("good.osplat", 300, Colour::None, 128);
    let png = dir.path().join("out.png");
    let (g, o) = (good.to_str().unwrap(), png.to_str().unwrap());
    for (args, expect) in [
        (vec!["--size", "0x10"], "--size"),
        (vec!["--size", "big"], "--size"),
        (vec!["--background", "300,0,0"], "--background"),
        (vec!["--background", "1,2"], "--background"),
        (vec!["--fov", "0"], "--fov"),
        (vec!["--eye", "1,2"], "--eye"),
        (vec!["--eye", "0,0,0", "--target", "0,0,0"], "eye"),
        (vec!["--normals", "sideways"], "--normals"),
        (vec!["--budget", "0"], "--budget"),
        (vec!["--budget", "lots"], "--budget"),
        (vec!["--vram", "12Q"], "--vram"),
        (vec!["--sse", "-1"], "--sse"),
        (vec!["--color", "purple"], "--color"),
    ] {
        let mut a = vec![g, "--png", o];
        a.extend(args);
        let out = octaplay(&a);
        assert_clean_failure(&out, &png, &[expect]);
    }
}

#[test]
fn png_mode_writes_the_requested_image() {
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU test png_mode_writes_the_requested_image: {SKIP_ENV}=1");
        return;
    }
    let (dir, file) = octasplat_testkit::temp_sphere("s.osplat", 3000, Colour::None, 512);
    let png = dir.path().join("out.png");
    let (f, o) = (file.to_str().unwrap(), png.to_str().unwrap());
    // `octaplay FILE --png OUT ARGS`, which must succeed: the image and stdout.
    let render = |args: &[&str]| {
        let out = octaplay(&[&[f, "--png", o][..], args].concat());
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        (Image::load_png(&png).unwrap(), stdout)
    };
    let (img, stdout) = render(&["--size", "80x50", "--background", "10,20,30"]);
    assert_eq!(stdout.trim(), o);
    assert_eq!((img.width, img.height), (80, 50));
    // Fitted: background in the corners (exactly), the model in the centre.
    for (x, y) in [(0, 0), (79, 0), (0, 49), (79, 49)] {
        assert_eq!(img.pixel(x, y), [10, 20, 30, 255]);
    }
    assert_ne!(img.pixel(40, 25), [10, 20, 30, 255]);

    // Camera options: 40×40 on a 1,2,3 background from `eye` towards `target`, and `more`.
    let c = SPHERE_CENTRE;
    let eye = format!("{},{},{}", c.x, c.y, c.z + 4.0);
    let from_eye = |target: &str, more: &[&str]| {
        let view: [&str; 8] = [
            "--size",
            "40x40",
            "--background",
            "1,2,3",
            "--eye",
            &eye,
            "--target",
            target,
        ];
        render(&[&view[..], more].concat()).0
    };
    // Pointing away from the model: pure background.
    let away = format!("{},{},{}", c.x, c.y, c.z + 8.0);
    let img = from_eye(&away, &["--up", "0,1,0", "--fov", "60"]);
    assert!(img.pixels().all(|(_, _, p)| p == [1, 2, 3, 255]));
    // The same eye looking at the model sees it (and -values parse).
    let target = format!("{},{},{}", c.x, c.y, c.z);
    let img = from_eye(&target, &["--half", "--normals", "world", "--no-msaa"]);
    let drawn = img
        .pixels()
        .filter(|&(_, _, p)| p != [1, 2, 3, 255])
        .count();
    assert!(drawn > 200, "{drawn}");
}

#[test]
fn a_v1_file_is_refused_once_with_the_rebake_hint() {
    let (dir, png) = octasplat_testkit::temp_path("out.png");
    // A v1 header: the magic, then version 1.0, then the old header's bytes.
    let mut v1 = b"\x89OSPLAT\n".to_vec();
    v1.extend_from_slice(&1u16.to_le_bytes());
    v1.extend_from_slice(&0u16.to_le_bytes());
    v1.resize(256, 0);
    let p = dir.path().join("old.osplat");
    std::fs::write(&p, v1).unwrap();
    for args in [
        vec![p.to_str().unwrap(), "--png", png.to_str().unwrap()],
        vec![p.to_str().unwrap()],
    ] {
        let out = octaplay(&args);
        assert_clean_failure(&out, &png, &["old.osplat", "v1.0", "octabake bake"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            err.matches("octabake bake").count(),
            1,
            "hint repeated: {err}"
        );
        assert_eq!(err.matches("v1.0").count(), 1, "message repeated: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
    }
}

#[test]
fn eye_and_target_are_world_coordinates_and_level_selects_the_cut() {
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU test eye_and_target_are_world_coordinates: {SKIP_ENV}=1");
        return;
    }
    // A sphere file whose local frame sits at a large world origin.
    let dir = tempfile::tempdir().unwrap();
    let origin = [500_000.25f64, 4_200_000.5, 120.0];
    let (fine, coarse) =
        octasplat_testkit::sphere_levels(3000, SPHERE_CENTRE, SPHERE_RADIUS, 3.0 / 3000f32.sqrt());
    let file = dir.path().join("geo.osplat");
    octasplat_testkit::write_splat_file(
        &file,
        &fine,
        &coarse,
        512,
        octasplat_format::WriterOptions {
            origin,
            up_axis: octasplat_format::UpAxis::PosZ,
            ..Default::default()
        },
        |_| [0; 4],
    )
    .unwrap();
    let png = dir.path().join("out.png");
    let (f, o) = (file.to_str().unwrap(), png.to_str().unwrap());
    let world = |d: [f64; 3]| {
        let c = SPHERE_CENTRE;
        format!(
            "{},{},{}",
            origin[0] + f64::from(c.x) + d[0],
            origin[1] + f64::from(c.y) + d[1],
            origin[2] + f64::from(c.z) + d[2]
        )
    };
    let drawn = |extra: &[&str]| {
        let mut a = vec![f, "--png", o, "--size", "48x48", "--background", "1,2,3"];
        a.extend(extra);
        let out = octaplay(&a);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = Image::load_png(&png).unwrap();
        img.pixels()
            .filter(|&(_, _, p)| p != [1, 2, 3, 255])
            .count()
    };
    // World eye 4 units above the centre looking at the world centre: the sphere.
    let (eye, target) = (world([0.0, -4.0, 0.0]), world([0.0, 0.0, 0.0]));
    let seen = drawn(&["--eye", &eye, "--target", &target]);
    assert!(seen > 300, "{seen}");
    // The same numbers read as local coordinates would look at empty space.
    let c = SPHERE_CENTRE;
    let local_eye = format!("{},{},{}", c.x, c.y - 4.0, c.z);
    let local_target = format!("{},{},{}", c.x, c.y, c.z);
    assert_eq!(drawn(&["--eye", &local_eye, "--target", &local_target]), 0);
    // The default camera (z-up file) sees it too, at either level.
    assert!(drawn(&[]) > 300);
    assert!(drawn(&["--level", "1"]) > 300);
    assert!(drawn(&["--level", "7"]) > 300);
}

#[test]
fn png_refuses_to_overwrite_its_input() {
    let (dir, f) = octasplat_testkit::temp_sphere("in.osplat", 300, Colour::None, 128);
    let before = std::fs::read(&f).unwrap();
    // The same file, named two ways.
    let other = dir.path().join(".").join("in.osplat");
    for out_path in [&f, &other] {
        let out = octaplay(&[f.to_str().unwrap(), "--png", out_path.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{err}");
        assert!(err.contains("refusing to overwrite"), "{err}");
        assert_eq!(std::fs::read(&f).unwrap(), before, "the input changed");
    }
}

#[test]
fn budgets_and_colour_flags_render() {
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU test budgets_and_colour_flags_render: {SKIP_ENV}=1");
        return;
    }
    let (dir, f) = octasplat_testkit::temp_sphere("s.osplat", 3000, Colour::Rgba8, 512);
    let png = dir.path().join("out.png");
    let (fs, o) = (f.to_str().unwrap(), png.to_str().unwrap());
    let mut counts = Vec::new();
    for extra in [
        vec!["--budget", "1", "--vram", "64M"],
        vec!["--budget", "1M", "--sse", "0.5", "--color", "normal"],
        vec!["--color", "elevation"],
        vec!["--color", "none"],
    ] {
        let mut a = vec![fs, "--png", o, "--size", "48x48", "--background", "1,2,3"];
        a.extend(extra.iter().copied());
        let out = octaplay(&a);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = Image::load_png(&png).unwrap();
        counts.push(
            img.pixels()
                .filter(|&(_, _, p)| p != [1, 2, 3, 255])
                .count(),
        );
    }
    assert!(counts.iter().all(|&c| c > 300), "{counts:?}");
}

#[test]
fn level_honours_color_and_vram_and_refuses_budget_and_sse() {
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU test level_honours_color_and_vram: {SKIP_ENV}=1");
        return;
    }
    // 2000 fine splats coloured by direction, in 4 leaves of 512 under a root.
    let (dir, file) = octasplat_testkit::temp_sphere("coloured.osplat", 2000, Colour::Rgba8, 512);
    let f = file.to_str().unwrap();
    let bg = [1u8, 2, 3];
    let render = |name: &str, extra: &[&str]| -> (Output, std::path::PathBuf) {
        let png = dir.path().join(name);
        let mut a = vec![f, "--png", png.to_str().unwrap(), "--size", "64x64"];
        a.extend(["--background", "1,2,3"]);
        a.extend(extra);
        (octaplay(&a), png)
    };
    let image = |name: &str, extra: &[&str]| -> Image {
        let (out, png) = render(name, extra);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        Image::load_png(&png).unwrap()
    };
    let drawn = |img: &Image| -> Vec<[u8; 4]> {
        img.pixels()
            .map(|(_, _, p)| p)
            .filter(|p| p[..3] != bg)
            .collect()
    };
    // Channel spread of a pixel: 0 for grey.
    let spread = |p: &[u8; 4]| p[..3].iter().max().unwrap() - p[..3].iter().min().unwrap();
    let rgb = image("rgb.png", &["--level", "0", "--color", "rgb"]);
    let none = image("none.png", &["--level", "0", "--color", "none"]);
    let elevation = image("elev.png", &["--level", "0", "--color", "elevation"]);
    let (rgb_px, none_px, elev_px) = (drawn(&rgb), drawn(&none), drawn(&elevation));
    assert!(rgb_px.len() > 1000, "{}", rgb_px.len());
    // The same splats, so the same coverage; only the colour differs.
    assert_eq!(rgb_px.len(), none_px.len());
    assert_eq!(rgb_px.len(), elev_px.len());
    // `none` is the lit grey clay material: nearly equal channels everywhere.
    let grey_spread = none_px.iter().map(spread).max().unwrap();
    assert!(grey_spread <= 20, "none: a channel spread of {grey_spread}");
    // `rgb` shows the file's direction colours: strongly coloured pixels.
    let coloured = rgb_px.iter().filter(|p| spread(p) > 80).count();
    assert!(
        coloured * 4 > rgb_px.len(),
        "rgb: {coloured} of {} coloured",
        rgb_px.len()
    );
    // `elevation` is the viridis ramp over the height: another image again.
    let differ = |a: &Image, b: &Image| {
        a.pixels()
            .zip(b.pixels())
            .filter(|(x, y)| x.2 != y.2)
            .count()
    };
    assert!(differ(&rgb, &elevation) * 2 > rgb_px.len());
    assert!(differ(&none, &elevation) * 2 > rgb_px.len());
    // The default colour of a file with rgba8 is rgb, with --level as without it.
    assert_eq!(image("default.png", &["--level", "0"]), rgb);

    // --vram: the cut's 2000 records and colours plus a per-node overhead for
    // each of its 4 nodes (320 KiB on a CPU adapter) fit in 2M, not in 100K.
    let fits = image(
        "fits.png",
        &["--level", "0", "--color", "rgb", "--vram", "2M"],
    );
    assert_eq!(fits, rgb);
    let (out, png) = render("small.png", &["--level", "0", "--vram", "100K"]);
    assert_eq!(out.status.code(), Some(1));
    assert_clean_failure(
        &out,
        &png,
        &[
            "coloured.osplat",
            "level 0 is 4 nodes of 2000 splats",
            "0.1 MiB allowed (--vram)",
        ],
    );
    // --budget and --sse choose the per-node level of detail: refused with --level.
    for extra in [["--budget", "500"], ["--sse", "4"]] {
        let (out, png) = render("refused.png", &[&["--level", "0"][..], &extra[..]].concat());
        assert_eq!(out.status.code(), Some(2));
        assert_clean_failure(&out, &png, &["--level", extra[0], "cannot be used"]);
    }
}
