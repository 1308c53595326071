//! Rendering tests on the CPU adapter: silhouettes, backgrounds, references.

mod common;

use common::*;
use glam::Vec3;
use octasplat_format::{ColorMode, SplatFile, mmap::MappedFile};
use octasplat_player::check::{Mask, compare_to_reference};
use octasplat_player::{Camera, Shading, Style};

fn load(h: &mut octasplat_player::Headless, path: &std::path::Path) -> MappedFile {
    let m = MappedFile::open(path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let r = h.load(&f).unwrap();
    assert_eq!(r.loaded_splats, r.total_splats);
    assert!(r.warning.is_none());
    m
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
    let dir = tempfile::tempdir().unwrap();
    let path = write_sphere(dir.path(), "sphere.osplat", 20_000, ColorMode::None, 4096);
    let _m = load(&mut h, &path);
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
    let dir = tempfile::tempdir().unwrap();
    let path = write_sphere(dir.path(), "s.osplat", 2000, ColorMode::PerSplat, 512);
    let _m = load(&mut h, &path);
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

fn reference(name: &str, mode: ColorMode, style: Style, dir_v: Vec3) {
    let Some(mut h) = headless(name, 128, 128) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = write_sphere(dir.path(), "s.osplat", 3000, mode, 1024);
    let _m = load(&mut h, &path);
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    let cam = Camera::fit_from(lo, hi, 1.0, dir_v, Vec3::Y);
    let img = h.render(&cam, &style).unwrap();
    if let Err(e) = compare_to_reference(&img, &data(&format!("{name}.png"))) {
        panic!("{e}");
    }
}

#[test]
fn reference_sphere_neutral() {
    reference(
        "sphere_neutral",
        ColorMode::None,
        Style::default(),
        Vec3::new(0.3, 0.4, 1.0),
    );
}

#[test]
fn reference_sphere_per_splat_colour() {
    reference(
        "sphere_per_splat",
        ColorMode::PerSplat,
        Style::default(),
        Vec3::new(-0.5, 0.2, 1.0),
    );
}

#[test]
fn reference_sphere_per_vertex_colour_half_splats() {
    reference(
        "sphere_per_vertex_half",
        ColorMode::PerVertex,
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
        ColorMode::None,
        Style {
            shading: Shading::ViewNormals,
            msaa: false,
            background: [0, 0, 0],
            ..Style::default()
        },
        Vec3::new(1.0, 1.0, 1.0),
    );
}
