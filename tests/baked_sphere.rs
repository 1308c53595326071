//! Bake + render end to end: a densely baked sphere, rendered from several
//! directions on the CPU adapter, leaves no background pixel inside its
//! analytic silhouette (eroded by 2 px) and none outside it (dilated by 3 px).

use glam::Vec3;
use octasplat_bake::{BakeOptions, bake_cloud_to_file};
use octasplat_format::{SplatFile, mmap::MappedFile};
use octasplat_player::{Camera, LodOptions, Style};
use octasplat_testkit::synth::{Sampling, Surface, sample};
use octasplat_testkit::{Mask, headless};

const MAGENTA: [u8; 3] = [255, 0, 255];

/// `max_hole_fraction`: the share of the eroded silhouette allowed to show background.
fn check_views(test: &str, density_ratio: f64, noise: f64, max_hole_fraction: f64) {
    let (w, h) = (200, 150);
    let Some(mut gpu) = headless(test, w, h) else {
        return;
    };
    let radius = 1.0;
    let synth = sample(
        Surface::Sphere { radius },
        Sampling {
            n: 25_000,
            density_ratio,
            noise,
            seed: 7,
        },
    );
    let (_dir, path) = octasplat_testkit::temp_path("sphere.osplat");
    let opts = BakeOptions::quiet();
    let summary = bake_cloud_to_file(&synth.cloud, &path, &opts).unwrap();
    assert_eq!(summary.points.used, 25_000);
    let map = MappedFile::open(&path).unwrap();
    let file = SplatFile::parse(map.bytes()).unwrap();
    file.verify().unwrap();
    gpu.load(&path, LodOptions::level(0)).unwrap();
    assert_eq!(gpu.viewer().unwrap().cut_splats(), 25_000);
    // The camera works in the file's local frame: world = origin + local.
    let o = file.origin();
    let centre = -Vec3::new(o[0] as f32, o[1] as f32, o[2] as f32);
    let (lo, hi) = (centre - Vec3::splat(1.0), centre + Vec3::splat(1.0));
    let dirs = [
        (Vec3::Z, Vec3::Y),
        (-Vec3::Z, Vec3::Y),
        (Vec3::X, Vec3::Y),
        (-Vec3::X, Vec3::Z),
        (Vec3::new(-1.0, 2.0, 0.5), Vec3::Z),
        (Vec3::new(0.3, -1.0, -0.7), Vec3::X),
    ];
    for (i, (d, up)) in dirs.into_iter().enumerate() {
        let style = Style {
            background: MAGENTA,
            msaa: i % 2 == 0,
            ..Style::default()
        };
        let mut cam = Camera::fit_from(lo, hi, w as f32 / h as f32, d, up);
        cam.zoom(0.7);
        let img = gpu.render(&cam, &style).unwrap();
        let sil = Mask::sphere(&cam, w, h, centre, radius as f32);
        let inner = sil.eroded(2);
        let outer = sil.dilated(3);
        let drawn = Mask::not_background(&img, MAGENTA);
        assert!(inner.count() > 5000, "view {i}: silhouette too small");
        let holes = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| inner.get(x, y) && !drawn.get(x, y))
            .count();
        let blobs = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| !outer.get(x, y) && drawn.get(x, y))
            .count();
        let hole_fraction = holes as f64 / inner.count() as f64;
        if hole_fraction > max_hole_fraction || blobs > 0 {
            let out = std::env::temp_dir().join(format!("octasplat-{test}-view{i}.png"));
            img.save_png(&out).unwrap();
            panic!(
                "{test} view {i}: {holes} holes inside the silhouette, {blobs} blob pixels outside; image {}",
                out.display()
            );
        }
    }
}

#[test]
fn baked_sphere_covers_its_silhouette_from_every_side() {
    check_views("baked_sphere_uniform", 1.0, 0.0, 0.0);
}

#[test]
fn baked_sphere_with_tenfold_density_and_noise_covers_its_silhouette() {
    // Noise of 0.1 x the spacing along the normal can open a pinhole where three
    // displaced splats meet: held to the project's hole budget (issue 5: 0.05%).
    check_views("baked_sphere_varying_noisy", 10.0, 0.1, 0.0005);
}
