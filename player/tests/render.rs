//! Rendering tests on the CPU adapter: silhouettes, backgrounds, references.

use octasplat_testkit as common;

use common::*;
use glam::Vec3;
use octasplat_player::{Camera, LodOptions, Shading, Style};
use octasplat_testkit::{Mask, compare_to_reference};

/// Load `path` drawing level 0's cut whole (every fine splat), through the viewer.
fn load(h: &mut octasplat_player::Headless, path: &std::path::Path) {
    h.load(path, LodOptions::level(0)).unwrap();
}

const MAGENTA: [u8; 3] = [255, 0, 255];

#[test]
fn dense_sphere_fills_its_silhouette_from_every_side() {
    let Some(mut h) = headless(
        "dense_sphere_fills_its_silhouette_from_every_side",
        160,
        120,
    ) else {
        return;
    };
    let (_dir, path) = octasplat_testkit::temp_sphere("sphere.osplat", 20_000, Colour::None, 4096);
    load(&mut h, &path);
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    let dirs = [
        (Vec3::Z, Vec3::Y),
        (-Vec3::Z, Vec3::Y),
        (Vec3::X, Vec3::Y),
        (Vec3::new(-1.0, 2.0, 0.5), Vec3::Z),
        (Vec3::new(0.3, -1.0, -0.7), Vec3::X),
        (Vec3::Y, Vec3::Z),
    ];
    for (i, (d, up)) in dirs.into_iter().enumerate() {
        // Alternate MSAA so single-sample coverage is checked too.
        let style = Style {
            background: MAGENTA,
            msaa: i % 2 == 0,
            ..Style::default()
        };
        let mut cam = Camera::fit_from(lo, hi, 160.0 / 120.0, d, up);
        // Closer than the fit, so the sphere is large in the image.
        cam.zoom(0.7);
        let img = h.render(&cam, &style).unwrap();
        let sil = Mask::sphere(&cam, 160, 120, SPHERE_CENTRE, SPHERE_RADIUS);
        let inner = sil.eroded(2);
        let outer = sil.dilated(3);
        assert!(
            inner.count() > 4000,
            "view {i}: silhouette too small ({})",
            inner.count()
        );
        let drawn = Mask::not_background(&img, MAGENTA);
        let holes: Vec<_> = (0..120)
            .flat_map(|y| (0..160).map(move |x| (x, y)))
            .filter(|&(x, y)| inner.get(x, y) && !drawn.get(x, y))
            .collect();
        let spill: Vec<_> = (0..120)
            .flat_map(|y| (0..160).map(move |x| (x, y)))
            .filter(|&(x, y)| !outer.get(x, y) && drawn.get(x, y))
            .collect();
        if !holes.is_empty() || !spill.is_empty() {
            let p = std::env::temp_dir().join(format!("octasplat-silhouette-{i}.png"));
            img.save_png(&p).unwrap();
            panic!(
                "view {i}: {} background pixels inside the eroded silhouette (first {:?}), \
                 {} drawn pixels outside the dilated one (first {:?}); image: {}",
                holes.len(),
                holes.first(),
                spill.len(),
                spill.first(),
                p.display()
            );
        }
    }
}

#[test]
fn camera_off_model_gives_pure_background() {
    let Some(mut h) = headless("camera_off_model_gives_pure_background", 64, 48) else {
        return;
    };
    let (_dir, path) = octasplat_testkit::temp_sphere("s.osplat", 2000, Colour::Rgba8, 512);
    load(&mut h, &path);
    let bg = [12, 200, 77];
    let style = Style {
        background: bg,
        ..Style::default()
    };
    // Looking away from the sphere.
    let away = Camera {
        eye: SPHERE_CENTRE + Vec3::new(0.0, 0.0, 5.0),
        target: SPHERE_CENTRE + Vec3::new(0.0, 0.0, 10.0),
        up: Vec3::Y,
        fov_y_deg: 40.0,
    };
    let img = h.render(&away, &style).unwrap();
    assert!(
        img.pixels()
            .all(|(_, _, p)| p == [bg[0], bg[1], bg[2], 255])
    );
    // Control: facing it, the same camera position sees the sphere.
    let towards = Camera {
        target: SPHERE_CENTRE,
        ..away
    };
    let img = h.render(&towards, &style).unwrap();
    let drawn = Mask::not_background(&img, bg).count();
    assert!(drawn > 100, "{drawn}");
    // The background is written exactly where nothing is drawn.
    assert_eq!(img.pixel(0, 0), [bg[0], bg[1], bg[2], 255]);
}

fn reference(name: &str, mode: Colour, style: Style, dir_v: Vec3) {
    let Some(mut h) = headless(name, 128, 128) else {
        return;
    };
    let (_dir, path) = octasplat_testkit::temp_sphere("s.osplat", 3000, mode, 1024);
    load(&mut h, &path);
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    let cam = Camera::fit_from(lo, hi, 1.0, dir_v, Vec3::Y);
    let img = h.render(&cam, &style).unwrap();
    if let Err(e) = compare_to_reference(&img, &player_data(&format!("{name}.png"))) {
        panic!("{e}");
    }
}

#[test]
fn reference_sphere_neutral() {
    reference(
        "sphere_neutral",
        Colour::None,
        Style::default(),
        Vec3::new(0.3, 0.4, 1.0),
    );
}

#[test]
fn reference_sphere_rgba8_colour() {
    reference(
        "sphere_rgba8",
        Colour::Rgba8,
        Style::default(),
        Vec3::new(-0.5, 0.2, 1.0),
    );
}

#[test]
fn reference_sphere_unaligned_rgba8_half_splats() {
    reference(
        "sphere_unaligned_rgba8_half",
        Colour::Unaligned,
        Style {
            half_splats: true,
            background: [30, 30, 40],
            ..Style::default()
        },
        Vec3::new(0.0, 0.0, 1.0),
    );
}

#[test]
fn reference_sphere_view_normals() {
    reference(
        "sphere_view_normals",
        Colour::None,
        Style {
            shading: Shading::ViewNormals,
            msaa: false,
            background: [0, 0, 0],
            ..Style::default()
        },
        Vec3::new(1.0, 1.0, 1.0),
    );
}

/// PSNR (dB) over the RGB channels of two images of one size.
fn psnr(a: &octasplat_player::Image, b: &octasplat_player::Image) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height));
    let (mut sum, mut n) = (0f64, 0usize);
    for (pa, pb) in a.rgba.chunks_exact(4).zip(b.rgba.chunks_exact(4)) {
        for k in 0..3 {
            let d = f64::from(pa[k]) - f64::from(pb[k]);
            sum += d * d;
            n += 1;
        }
    }
    let mse = sum / n as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0 * 255.0 / mse).log10()
    }
}

#[test]
fn a_v2_file_renders_like_its_unquantized_octagons_drawn_as_a_mesh() {
    let (w, hgt) = (192, 144);
    let Some(mut h) = headless("a_v2_file_renders_like_its_unquantized_octagons", w, hgt) else {
        return;
    };
    let n = 6000;
    let (_dir, path) = octasplat_testkit::temp_sphere("s.osplat", n, Colour::None, 1024);
    load(&mut h, &path);
    // The same fine splats, unquantized, as a plain triangle mesh.
    let fine =
        octasplat_testkit::sphere_splats(n, SPHERE_CENTRE, SPHERE_RADIUS, 3.0 / (n as f32).sqrt());
    let (mut p, mut nrm, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for (s, splat) in fine.iter().enumerate() {
        p.extend(splat.vertices());
        nrm.extend(splat.normals);
        idx.extend(
            octasplat_format::SPLAT_INDICES
                .iter()
                .map(|&i| u32::from(i) + 9 * s as u32),
        );
    }
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    let views = [
        (Vec3::new(0.3, 0.4, 1.0), Vec3::Y, Shading::Lit, true),
        (Vec3::new(-1.0, 0.2, -0.3), Vec3::Y, Shading::Lit, false),
        (
            Vec3::new(0.2, -1.0, 0.1),
            Vec3::Z,
            Shading::WorldNormals,
            false,
        ),
        (
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::Y,
            Shading::ViewNormals,
            true,
        ),
    ];
    for (i, (d, up, shading, msaa)) in views.into_iter().enumerate() {
        let style = Style {
            background: MAGENTA,
            shading,
            msaa,
            ..Style::default()
        };
        let mut cam = Camera::fit_from(lo, hi, w as f32 / hgt as f32, d, up);
        cam.zoom(0.8);
        let a = h.render(&cam, &style).unwrap();
        let b = h.render_mesh(&p, &nrm, &idx, &cam, &style).unwrap();
        let inner = Mask::sphere(&cam, w, hgt, SPHERE_CENTRE, SPHERE_RADIUS).eroded(1);
        assert!(inner.count() > 5000, "view {i}: {}", inner.count());
        let holes = |img: &octasplat_player::Image| {
            let drawn = Mask::not_background(img, MAGENTA);
            img.pixels()
                .filter(|&(x, y, _)| inner.get(x, y) && !drawn.get(x, y))
                .count()
        };
        let (ha, hb) = (holes(&a), holes(&b));
        let db = psnr(&a, &b);
        println!("view {i} ({shading:?}, msaa {msaa}): PSNR {db:.2} dB, holes file {ha} mesh {hb}");
        if db < 45.0 || ha != hb {
            let pa = octasplat_testkit::save_temp_png(&a, &format!("octasplat-v2-file-{i}.png"));
            let pb = octasplat_testkit::save_temp_png(&b, &format!("octasplat-v2-mesh-{i}.png"));
            panic!(
                "view {i}: PSNR {db:.2} dB (need 45), holes {ha} vs {hb}; images {} and {}",
                pa.display(),
                pb.display()
            );
        }
    }
}
