//! Loading: buffer segmentation, partial fit, drawing while loading, meshes.

use octasplat_testkit as common;

use common::*;
use glam::Vec3;
use octasplat_format::{SplatFile, mmap::MappedFile};
use octasplat_player::scene::LoadLimits;
use octasplat_player::{Camera, Shading, Style};
use octasplat_testkit::Mask;

fn sphere_camera(aspect: f32) -> Camera {
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    Camera::fit_from(lo, hi, aspect, Vec3::new(0.2, 0.5, 1.0), Vec3::Y)
}

#[test]
fn many_small_buffers_draw_the_same_image_as_one() {
    let Some(mut h) = headless("many_small_buffers_draw_the_same_image_as_one", 96, 96) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for mode in [Colour::None, Colour::Rgba8, Colour::Unaligned] {
        let path = write_sphere(dir.path(), "s.osplat", 5000, mode, 700);
        let m = MappedFile::open(&path).unwrap();
        let f = SplatFile::parse(m.bytes()).unwrap();
        let cam = sphere_camera(1.0);
        let style = Style::default();
        h.load(&f).unwrap();
        let one = h.render(&cam, &style).unwrap();
        // Room for two leaves (of at most 700 splats) per buffer.
        let limits = LoadLimits {
            max_buffer_bytes: 2 * 700 * 56 + 100,
            memory_cap: None,
        };
        let r = h.load_with(&f, "s.osplat", limits).unwrap();
        assert_eq!(r.loaded_splats, 5000);
        assert!(r.warning.is_none());
        assert!(h.scene().unwrap().draw_list().len() >= 8);
        let many = h.render(&cam, &style).unwrap();
        assert!(Mask::not_background(&one, [255; 3]).count() > 2000);
        assert_eq!(one, many, "{mode:?}: segmented upload changed the image");
    }
}

#[test]
fn a_file_larger_than_the_memory_draws_what_fits_with_a_message() {
    let Some(mut h) = headless(
        "a_file_larger_than_the_memory_draws_what_fits_with_a_message",
        96,
        96,
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = write_sphere(dir.path(), "big.osplat", 8000, Colour::None, 1000);
    let m = MappedFile::open(&path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let limits = LoadLimits {
        max_buffer_bytes: 3000 * 56,
        // Room for 6 of the 8 leaves of 1000 splats: 6000 of 8000 splats.
        memory_cap: Some(6000 * 56 + 10),
    };
    let r = h.load_with(&f, "big.osplat", limits).unwrap();
    assert_eq!(r.total_splats, 8000);
    assert_eq!(r.loaded_splats, 6000);
    let w = r.warning.expect("a warning");
    assert!(
        w.contains("big.osplat") && w.contains("6000 of 8000") && w.contains("6 of 8 nodes"),
        "{w}"
    );
    assert_eq!(h.scene().unwrap().draw_list().len(), 6);
    // The missing splats are the last two leaves of the Morton order: the
    // part of the sphere with the largest z (the key's top bit), then y.
    // The sphere is hollow and drawn two-sided: seen from +X that quarter is
    // missing front and back, a quarter of the disk.
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    let cam = Camera::fit_from(lo, hi, 1.0, Vec3::X, Vec3::Y);
    let part = h.render(&cam, &Style::default()).unwrap();
    h.load(&f).unwrap();
    let full = h.render(&cam, &Style::default()).unwrap();
    let (p, q) = (
        Mask::not_background(&part, [255; 3]).count(),
        Mask::not_background(&full, [255; 3]).count(),
    );
    assert!(
        p > 1000 && (p as f64) < 0.9 * q as f64,
        "partial {p} full {q}"
    );
}

#[test]
fn frames_drawn_while_loading_show_the_loaded_prefix() {
    let Some(mut h) = headless("frames_drawn_while_loading_show_the_loaded_prefix", 96, 96) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = write_sphere(dir.path(), "s.osplat", 6000, Colour::Rgba8, 500);
    let m = MappedFile::open(&path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let cam = sphere_camera(1.0);
    let style = Style::default();
    h.begin_load(&f, "s.osplat").unwrap();
    let empty = h.render(&cam, &style).unwrap();
    assert_eq!(Mask::not_background(&empty, [255; 3]).count(), 0);
    let mut counts = Vec::new();
    // One leaf (500 splats * 56 bytes) per step; 12 leaves.
    while !h.upload_step(&f, 1).unwrap() {
        let img = h.render(&cam, &style).unwrap();
        counts.push(Mask::not_background(&img, [255; 3]).count());
    }
    let last = h.render(&cam, &style).unwrap();
    counts.push(Mask::not_background(&last, [255; 3]).count());
    assert_eq!(counts.len(), 12, "{counts:?}");
    assert!(counts[0] > 0, "{counts:?}");
    assert!(counts.windows(2).all(|w| w[0] <= w[1]), "{counts:?}");
    assert!(counts[0] < *counts.last().unwrap(), "{counts:?}");
    h.load(&f).unwrap();
    assert_eq!(h.render(&cam, &style).unwrap(), last);
}

/// A UV sphere mesh with exact radial normals.
fn uv_sphere(
    centre: Vec3,
    r: f32,
    rings: u32,
    segs: u32,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>, Vec<u32>) {
    let (mut p, mut n, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..=rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..=segs {
            let ph = std::f32::consts::TAU * j as f32 / segs as f32;
            let d = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
            p.push((centre + d * r).to_array());
            n.push(d.to_array());
        }
    }
    for i in 0..rings {
        for j in 0..segs {
            let a = i * (segs + 1) + j;
            let b = a + segs + 1;
            idx.extend([a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    (p, n, idx)
}

fn decode(p: [u8; 4]) -> Vec3 {
    (Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0 * 2.0 - 1.0).normalize()
}

#[test]
fn splats_and_a_mesh_of_the_same_sphere_give_the_same_normals_and_shading() {
    let Some(mut h) = headless("splats_and_a_mesh_of_the_same_sphere", 128, 128) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = write_sphere(dir.path(), "s.osplat", 20_000, Colour::None, 4096);
    let m = MappedFile::open(&path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    h.load(&f).unwrap();
    let (p, n, idx) = uv_sphere(SPHERE_CENTRE, SPHERE_RADIUS, 96, 192);
    let cam = sphere_camera(1.0);
    let bg = [0, 0, 0];
    for shading in [Shading::WorldNormals, Shading::ViewNormals] {
        let style = Style {
            shading,
            background: bg,
            msaa: false,
            ..Style::default()
        };
        let a = h.render(&cam, &style).unwrap();
        let b = h.render_mesh(&p, &n, &idx, &cam, &style).unwrap();
        let inner = Mask::sphere(&cam, 128, 128, SPHERE_CENTRE, SPHERE_RADIUS).eroded(2);
        let mut angles = Vec::new();
        for (x, y, pa) in a.pixels() {
            if inner.get(x, y) {
                let na = decode(pa);
                let nb = decode(b.pixel(x, y));
                angles.push(na.dot(nb).clamp(-1.0, 1.0).acos().to_degrees());
            }
        }
        angles.sort_by(f32::total_cmp);
        let mean = angles.iter().sum::<f32>() / angles.len() as f32;
        let p99 = angles[angles.len() * 99 / 100];
        assert!(angles.len() > 3000);
        // 8-bit encoding alone accounts for about 0.5 degrees.
        assert!(
            mean < 1.5 && p99 < 4.0,
            "{shading:?}: mean {mean} p99 {p99}"
        );
        // And the expected normal: world normal == direction from the centre.
        if shading == Shading::WorldNormals {
            let (x, y) = (64, 64);
            let (o, d) = cam.pixel_ray(x as f32, y as f32, 128, 128);
            let oc = o - SPHERE_CENTRE;
            let bq = oc.dot(d);
            let t = -bq - (bq * bq - oc.length_squared() + 1.0).sqrt();
            let expect = (o + d * t - SPHERE_CENTRE).normalize();
            let got = decode(a.pixel(x, y));
            assert!(got.dot(expect) > 0.999, "{got} vs {expect}");
        }
    }
    // Lit: same fragment shader, so the same shading.
    let style = Style::default();
    let a = h.render(&cam, &style).unwrap();
    let b = h.render_mesh(&p, &n, &idx, &cam, &style).unwrap();
    let inner = Mask::sphere(&cam, 128, 128, SPHERE_CENTRE, SPHERE_RADIUS).eroded(2);
    let diffs: Vec<u8> = a
        .pixels()
        .filter(|&(x, y, _)| inner.get(x, y))
        .map(|(x, y, pa)| {
            (0..3)
                .map(|k| pa[k].abs_diff(b.pixel(x, y)[k]))
                .max()
                .unwrap()
        })
        .collect();
    let big = diffs.iter().filter(|&&d| d > 6).count();
    assert!(
        big * 100 < diffs.len(),
        "{big} of {} lit pixels differ by > 6",
        diffs.len()
    );
}

#[test]
fn bad_meshes_are_errors() {
    let Some(mut h) = headless("bad_meshes_are_errors", 16, 16) else {
        return;
    };
    let cam = sphere_camera(1.0);
    let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let n = [[0.0, 0.0, 1.0]; 3];
    let s = Style::default();
    assert!(h.render_mesh(&p, &n[..2], &[0, 1, 2], &cam, &s).is_err());
    assert!(h.render_mesh(&p, &n, &[0, 1, 3], &cam, &s).is_err());
    assert!(h.render_mesh(&p, &n, &[0, 1], &cam, &s).is_err());
    assert!(h.render_mesh(&p, &n, &[0, 1, 2], &cam, &s).is_ok());
    // Rendering before loading a file is an error, not a panic.
    assert!(matches!(
        h.render(&cam, &s),
        Err(octasplat_player::PlayerError::NothingLoaded)
    ));
}

#[test]
fn level_one_draws_the_coarse_root_without_holes() {
    let Some(mut h) = headless("level_one_draws_the_coarse_root_without_holes", 128, 128) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = write_sphere(dir.path(), "s.osplat", 8000, Colour::None, 1000);
    let m = MappedFile::open(&path).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let cam = sphere_camera(1.0);
    let bg = [255, 0, 255];
    let style = Style {
        background: bg,
        ..Style::default()
    };
    let r = h.load(&f).unwrap();
    assert_eq!((r.total_splats, h.scene().unwrap().cut_nodes), (8000, 8));
    let fine = h.render(&cam, &style).unwrap();
    h.set_level(1);
    let r = h.load(&f).unwrap();
    assert_eq!((r.total_splats, r.loaded_splats), (2000, 2000));
    assert_eq!(h.scene().unwrap().draw_list()[0].node, 0, "the root");
    let coarse = h.render(&cam, &style).unwrap();
    assert_ne!(fine, coarse);
    let inner = Mask::sphere(&cam, 128, 128, SPHERE_CENTRE, SPHERE_RADIUS).eroded(2);
    for (name, img) in [("fine", &fine), ("coarse", &coarse)] {
        let drawn = Mask::not_background(img, bg);
        let holes = (0..128u32)
            .flat_map(|y| (0..128u32).map(move |x| (x, y)))
            .filter(|&(x, y)| inner.get(x, y) && !drawn.get(x, y))
            .count();
        assert_eq!(holes, 0, "{name}: holes in the silhouette");
    }
    // A level above the root's is still the root.
    h.set_level(9);
    assert_eq!(h.load(&f).unwrap().total_splats, 2000);
}
