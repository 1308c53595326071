//! Loading a level's cut whole through the streaming viewer: a cut that does
//! not fit in `--vram` is refused with its figures, drawing while loading,
//! meshes against splats, coarse levels.

use octasplat_testkit as common;

use common::*;
use glam::Vec3;
use octasplat_player::{Camera, LodOptions, PlayerError, Shading, Style};
use octasplat_testkit::Mask;

fn sphere_camera(aspect: f32) -> Camera {
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    Camera::fit_from(lo, hi, aspect, Vec3::new(0.2, 0.5, 1.0), Vec3::Y)
}

#[test]
fn a_level_that_does_not_fit_in_vram_is_refused_with_the_figures() {
    let Some(mut h) = headless(
        "a_level_that_does_not_fit_in_vram_is_refused_with_the_figures",
        96,
        96,
    ) else {
        return;
    };
    let (_dir, path) = octasplat_testkit::temp_sphere("big.osplat", 8000, Colour::None, 1000);
    let overhead = octasplat_player::lod::node_overhead_bytes(octasplat_player::AdapterClass::of(
        &h.gpu().adapter.get_info(),
    ));
    // Level 0 is 8 leaves of 1000 splats: 8000 records and 8 nodes' overhead.
    let need = 8000 * 56 + 8 * overhead;
    let small = LodOptions {
        vram: Some(need - 1),
        ..LodOptions::level(0)
    };
    let e = match h.load(&path, small) {
        Err(PlayerError::CutTooLarge(e)) => e,
        Err(e) => panic!("another error: {e}"),
        Ok(()) => panic!("a cut larger than --vram was accepted"),
    };
    assert_eq!(
        (
            e.level,
            e.nodes,
            e.splats,
            e.data_bytes,
            e.vram,
            e.default_vram
        ),
        (0, 8, 8000, 8000 * 56, need - 1, false)
    );
    assert_eq!(e.needed_bytes(), need);
    let msg = e.to_string();
    assert!(
        msg.contains("big.osplat")
            && msg.contains("level 0 is 8 nodes of 8000 splats")
            && msg.contains("--vram"),
        "{msg}"
    );
    // Nothing is loaded by a refused cut: rendering is an error, not a part of it.
    assert!(matches!(
        h.render(&sphere_camera(1.0), &Style::default()),
        Err(PlayerError::NothingLoaded)
    ));
    // Exactly what it needs is enough, and every splat is drawn.
    let exact = LodOptions {
        vram: Some(need),
        ..LodOptions::level(0)
    };
    h.load(&path, exact).unwrap();
    let img = h.render(&sphere_camera(1.0), &Style::default()).unwrap();
    let s = h.viewer().unwrap().stats();
    assert_eq!((s.drawn_nodes, s.drawn_splats), (8, 8000));
    assert_eq!(s.resident_bytes, need);
    assert!(Mask::not_background(&img, [255; 3]).count() > 2000);
    // --budget chooses the per-node level of detail: refused with a level.
    let with_budget = LodOptions {
        budget: Some(1000),
        ..LodOptions::level(0)
    };
    let e = h.load(&path, with_budget).unwrap_err();
    assert!(e.to_string().contains("--budget"), "{e}");
}

#[test]
fn frames_drawn_while_loading_show_the_loaded_nodes() {
    let Some(mut h) = headless("frames_drawn_while_loading_show_the_loaded_nodes", 96, 96) else {
        return;
    };
    let (_dir, path) = octasplat_testkit::temp_sphere("s.osplat", 6000, Colour::Rgba8, 500);
    let cam = sphere_camera(1.0);
    let style = Style::default();
    let slow = LodOptions {
        max_in_flight: 1,
        loader_delay: std::time::Duration::from_millis(5),
        ..LodOptions::level(0)
    };
    h.load(&path, slow).unwrap();
    let mut counts = Vec::new();
    // At most one leaf (500 splats * 56 bytes + colours) uploaded per frame; 12 leaves.
    loop {
        let img = h.render_frame(&cam, &style, 1).unwrap();
        counts.push(Mask::not_background(&img, [255; 3]).count());
        if h.viewer().unwrap().converged() {
            break;
        }
        assert!(counts.len() < 100_000, "never converged: {counts:?}");
    }
    assert_eq!(counts[0], 0, "nothing resident in the first frame");
    assert!(counts.windows(2).all(|w| w[0] <= w[1]), "{counts:?}");
    let distinct = counts.windows(2).filter(|w| w[0] < w[1]).count();
    assert!(distinct >= 6, "the image grows node by node: {counts:?}");
    let last = h.render_frame(&cam, &style, 1).unwrap();
    h.load(&path, LodOptions::level(0)).unwrap();
    assert_eq!(h.render(&cam, &style).unwrap(), last);
}

fn decode(p: [u8; 4]) -> Vec3 {
    (Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0 * 2.0 - 1.0).normalize()
}

#[test]
fn splats_and_a_mesh_of_the_same_sphere_give_the_same_normals_and_shading() {
    let Some(mut h) = headless("splats_and_a_mesh_of_the_same_sphere", 128, 128) else {
        return;
    };
    let (_dir, path) = octasplat_testkit::temp_sphere("s.osplat", 20_000, Colour::None, 4096);
    h.load(&path, LodOptions::level(0)).unwrap();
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
    let (_dir, path) = octasplat_testkit::temp_sphere("s.osplat", 8000, Colour::None, 1000);
    let cam = sphere_camera(1.0);
    let bg = [255, 0, 255];
    let style = Style {
        background: bg,
        ..Style::default()
    };
    h.load(&path, LodOptions::level(0)).unwrap();
    let fine = h.render(&cam, &style).unwrap();
    let s = h.viewer().unwrap().stats();
    assert_eq!((s.drawn_splats, s.drawn_nodes), (8000, 8));
    h.load(&path, LodOptions::level(1)).unwrap();
    let coarse = h.render(&cam, &style).unwrap();
    assert_eq!(h.viewer().unwrap().stats().drawn_splats, 2000);
    assert_eq!(h.viewer().unwrap().draw_list(), [0], "the root");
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
    h.load(&path, LodOptions::level(9)).unwrap();
    h.render(&cam, &style).unwrap();
    assert_eq!(h.viewer().unwrap().draw_list(), [0]);
}
