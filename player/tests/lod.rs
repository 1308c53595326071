//! Level of detail within budgets, on the CPU adapter: holes at every budget,
//! never holes while streaming, frustum culling, splat and memory budgets.

use octasplat_testkit as common;

use common::*;
use glam::Vec3;
use octasplat_player::{Camera, Image, LodOptions, Style};
use octasplat_testkit::{Mask, assert_budget_kept, write_sphere_hierarchy};
use std::path::{Path, PathBuf};
use std::time::Duration;

const MAGENTA: [u8; 3] = [255, 0, 255];
/// Holes allowed, as a fraction of the (eroded) silhouette.
const MAX_HOLES: f64 = 0.0005;
const W: u32 = 192;
const H: u32 = 144;

fn style() -> Style {
    Style {
        background: MAGENTA,
        ..Style::default()
    }
}

/// A 4-level sphere hierarchy (65 536 splats at level 0, leaves of 1024).
fn hierarchy(dir: &Path) -> (PathBuf, u64, Vec<u64>) {
    let path = dir.join("hier.osplat");
    let (sum, levels) = write_sphere_hierarchy(
        &path,
        65_536,
        SPHERE_CENTRE,
        SPHERE_RADIUS,
        1024,
        Default::default(),
        |_, _| {},
    )
    .unwrap();
    assert!(sum.level_count >= 4, "{sum:?}");
    (path, sum.splat_count, levels)
}

fn views() -> Vec<Camera> {
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    [
        (Vec3::Z, Vec3::Y, 0.7),
        (Vec3::new(-1.0, 2.0, 0.5), Vec3::Z, 0.8),
        (Vec3::new(0.3, -1.0, -0.7), Vec3::X, 0.6),
        (Vec3::X, Vec3::Y, 1.0),
    ]
    .into_iter()
    .map(|(d, up, zoom)| {
        let mut c = Camera::fit_from(lo, hi, W as f32 / H as f32, d, up);
        c.zoom(zoom);
        c
    })
    .collect()
}

/// Background pixels inside the silhouette eroded by 2 px, as a fraction of it.
fn holes(img: &Image, cam: &Camera) -> (f64, usize) {
    let inner = Mask::sphere(cam, img.width, img.height, SPHERE_CENTRE, SPHERE_RADIUS).eroded(2);
    let drawn = Mask::not_background(img, MAGENTA);
    (hole_fraction(&drawn, &inner), inner.count())
}

fn save(img: &Image, name: &str) -> PathBuf {
    octasplat_testkit::save_temp_png(img, name)
}

#[test]
fn budgets_from_1_to_100_percent_leave_no_holes_and_are_respected() {
    let test = "budgets_from_1_to_100_percent_leave_no_holes_and_are_respected";
    let Some(mut h) = headless(test, W, H) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (path, _total, levels) = hierarchy(dir.path());
    let fine = levels[0];
    let root_splats = *levels.last().unwrap();
    for (v, cam) in views().iter().enumerate() {
        let mut drawn_by_budget = Vec::new();
        for pct in [1u64, 5, 20, 50, 100] {
            let budget = fine * pct / 100;
            h.load(
                &path,
                LodOptions {
                    budget: Some(budget),
                    sse_px: 0.5,
                    ..Default::default()
                },
            )
            .unwrap();
            let img = h.render(cam, &style()).unwrap();
            let lod = h.viewer().unwrap();
            let s = lod.stats();
            assert!(lod.converged());
            // The budget holds, unless the root alone exceeds it (then the root alone is drawn).
            assert_budget_kept(lod, budget, root_splats, &format!("view {v}, {pct}%"));
            let (frac, sil) = holes(&img, cam);
            assert!(sil > 3000, "silhouette of {sil} px");
            if frac > MAX_HOLES {
                let p = save(&img, &format!("octasplat-lod-v{v}-{pct}.png"));
                panic!(
                    "view {v}, budget {pct}%: holes {:.3}% of the silhouette; image {}",
                    frac * 100.0,
                    p.display()
                );
            }
            if v == 1 {
                save(&img, &format!("octasplat-lod-budget-{pct}.png"));
            }
            drawn_by_budget.push(s.drawn_splats);
        }
        // More budget, more detail.
        assert!(
            drawn_by_budget.windows(2).all(|w| w[0] <= w[1]),
            "view {v}: {drawn_by_budget:?}"
        );
        assert!(
            drawn_by_budget[4] > 4 * drawn_by_budget[0],
            "view {v}: {drawn_by_budget:?}"
        );
    }
}

#[test]
fn streaming_never_opens_holes() {
    let Some(mut h) = headless("streaming_never_opens_holes", W, H) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (path, _, _) = hierarchy(dir.path());
    let cams = views();
    // A slow disk (2 ms per node, two reads at a time) and one node uploaded per frame.
    h.load(
        &path,
        LodOptions {
            sse_px: 0.5,
            loader_delay: Duration::from_millis(2),
            max_in_flight: 2,
            ..Default::default()
        },
    )
    .unwrap();
    let mut mid_stream = 0;
    let mut max_nodes = 0;
    // Stream one view, then move the camera and stream again.
    for (v, cam) in [&cams[0], &cams[1]].into_iter().enumerate() {
        let mut frames = 0;
        loop {
            let img = h.render_frame(cam, &style(), 1).unwrap();
            let lod = h.viewer().unwrap();
            let s = lod.stats();
            if lod.converged() {
                break;
            }
            frames += 1;
            assert!(frames < 2000, "no convergence");
            if s.drawn_nodes == 0 {
                assert_eq!(v, 0, "only before the root arrives");
                continue;
            }
            mid_stream += 1;
            max_nodes = max_nodes.max(s.drawn_nodes);
            let (frac, _) = holes(&img, cam);
            if frac > MAX_HOLES {
                let p = save(&img, "octasplat-streaming-hole.png");
                panic!(
                    "view {v}, frame {frames} ({} nodes drawn, {} wanted missing): holes {:.3}%; {}",
                    s.drawn_nodes,
                    s.wanted_missing,
                    frac * 100.0,
                    p.display()
                );
            }
        }
    }
    assert!(mid_stream >= 10, "only {mid_stream} frames mid-stream");
    assert!(max_nodes > 10, "{max_nodes}");
}

#[test]
fn frustum_culling_drops_nodes_outside_the_view() {
    let Some(mut h) = headless("frustum_culling_drops_nodes_outside_the_view", W, H) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (path, _, _) = hierarchy(dir.path());
    h.load(
        &path,
        LodOptions {
            sse_px: 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    // Looking away from the sphere: everything is behind the camera.
    let away = Camera {
        eye: SPHERE_CENTRE + Vec3::new(0.0, 0.0, 3.0),
        target: SPHERE_CENTRE + Vec3::new(0.0, 0.0, 10.0),
        up: Vec3::Y,
        fov_y_deg: 40.0,
    };
    let img = h.render(&away, &style()).unwrap();
    let s = h.viewer().unwrap().stats();
    assert_eq!((s.drawn_nodes, s.culled_nodes), (0, 1), "{s:?}");
    assert!(img.rgba.chunks_exact(4).all(|p| p[..3] == MAGENTA));
    // Close to the +Z side, looking at it: the far side and the edges are culled.
    let close = Camera {
        eye: SPHERE_CENTRE + Vec3::new(0.0, 0.0, 1.6),
        target: SPHERE_CENTRE + Vec3::new(0.0, 0.0, 1.0),
        up: Vec3::Y,
        fov_y_deg: 10.0,
    };
    h.render(&close, &style()).unwrap();
    let lod = h.viewer().unwrap();
    let s = lod.stats();
    assert!(s.culled_nodes > 0 && s.drawn_nodes > 0, "{s:?}");
    let forward = (close.target - close.eye).normalize();
    for &i in lod.draw_list() {
        let n = &lod.nodes()[i as usize];
        let nearest_ahead = [n.bounds_min, n.bounds_max]
            .iter()
            .map(|c| (Vec3::from(*c) - close.eye).dot(forward))
            .fold(f32::MIN, f32::max);
        assert!(nearest_ahead > 0.0, "node {i} lies behind the camera");
    }
    // The view (10° high, 13.3° wide) is at most 2.6 × tan 6.7° = 0.31 from
    // the axis through the sphere: nodes entirely further out in x or y are
    // not drawn.
    let outside = |n: &octasplat_format::NodeRecord| {
        (0..2).any(|a| {
            n.bounds_min[a] > SPHERE_CENTRE[a] + 0.35 || n.bounds_max[a] < SPHERE_CENTRE[a] - 0.35
        })
    };
    assert!(lod.nodes().iter().filter(|n| outside(n)).count() > 10);
    for &i in lod.draw_list() {
        assert!(
            !outside(&lod.nodes()[i as usize]),
            "node {i} is outside the view"
        );
    }
}

#[test]
fn gpu_memory_budget_evicts_least_recently_used_nodes() {
    let Some(mut h) = headless("gpu_memory_budget_evicts_least_recently_used_nodes", W, H) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (path, total, _) = hierarchy(dir.path());
    // 45 % of the file's bytes, with each node's overhead (320 KiB a node on the
    // CPU adapter, which charges the driver's per-draw memory).
    let nodes = {
        let m = octasplat_format::mmap::MappedFile::open(&path).unwrap();
        octasplat_format::SplatFile::parse(m.bytes())
            .unwrap()
            .node_count() as u64
    };
    let class = octasplat_player::AdapterClass::of(&h.gpu().adapter.get_info());
    let per_node = octasplat_player::lod::node_overhead_bytes(class);
    let vram = (total * 56 + nodes * per_node) * 45 / 100;
    h.load(
        &path,
        LodOptions {
            sse_px: 0.5,
            vram: Some(vram),
            ..Default::default()
        },
    )
    .unwrap();
    for round in 0..2 {
        for (v, cam) in views().iter().enumerate() {
            let img = h.render(cam, &style()).unwrap();
            let s = h.viewer().unwrap().stats();
            assert!(
                s.resident_bytes <= vram,
                "round {round} view {v}: {} resident > {vram}",
                s.resident_bytes
            );
            let (frac, _) = holes(&img, cam);
            assert!(frac <= MAX_HOLES, "round {round} view {v}: holes {frac}");
        }
    }
    let s = h.viewer().unwrap().stats();
    assert!(s.evicted_nodes > 0, "{s:?}");
}

#[test]
fn a_file_of_tens_of_thousands_of_one_splat_nodes_stays_within_the_budgets() {
    let test = "a_file_of_tens_of_thousands_of_one_splat_nodes_stays_within_the_budgets";
    let Some(mut h) = headless(test, 96, 96) else {
        return;
    };
    // A root of 2000 splats over 60 000 one-splat leaves: the per-node cost
    // (buffers, bind groups) is charged to the GPU memory budget, so the
    // player does not create tens of thousands of buffers.
    let (_dir, path) = octasplat_testkit::temp_path("tiny.osplat");
    let fine = octasplat_testkit::sphere_splats(60_000, SPHERE_CENTRE, SPHERE_RADIUS, 0.012);
    let coarse = octasplat_testkit::sphere_splats(2000, SPHERE_CENTRE, SPHERE_RADIUS, 0.07);
    octasplat_testkit::write_splat_file(&path, &fine, &coarse, 1, Default::default(), |_| [0; 4])
        .unwrap();
    let vram = 32u64 << 20;
    h.load(
        &path,
        LodOptions {
            vram: Some(vram),
            sse_px: 0.1,
            ..Default::default()
        },
    )
    .unwrap();
    let cam = views()[0];
    let img = h.render(&cam, &style()).unwrap();
    let s = h.viewer().unwrap().stats();
    assert!(s.resident_bytes <= vram, "{s:?}");
    assert!(
        (s.resident_nodes as u64) <= vram / octasplat_player::lod::NODE_OVERHEAD_BYTES,
        "{s:?}"
    );
    // 60 000 leaves do not fit: the root is drawn, whole.
    assert_eq!(h.viewer().unwrap().draw_list(), &[0]);
    let (frac, _) = holes(&img, &cam);
    assert!(frac <= MAX_HOLES, "holes {frac}");
}

/// The streaming player's selection is the pure function's: each frame's
/// [`octasplat_player::Lod::selection`] is `select` over the resident nodes, and
/// converged streaming draws what `select_converged` (the `--dump-selection`
/// fixed point) draws.
#[test]
fn streaming_selects_what_the_pure_selection_selects() {
    use octasplat_player::select::{SelectCamera, select, select_converged};
    let test = "streaming_selects_what_the_pure_selection_selects";
    let Some(mut h) = headless(test, W, H) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (path, _, _) = hierarchy(dir.path());
    for (budget, sse_px) in [(None, 1.5), (Some(20_000), 0.5), (None, 4.0)] {
        h.load(
            &path,
            LodOptions {
                budget,
                sse_px,
                ..Default::default()
            },
        )
        .unwrap();
        for (v, cam) in views().iter().enumerate() {
            let what = format!("budget {budget:?}, sse {sse_px}, view {v}");
            h.converge(cam).unwrap();
            let lod = h.viewer().unwrap();
            let view = SelectCamera::new(cam, W as f32 / H as f32, H, lod.bounds);
            let resident: Vec<bool> = (0..lod.nodes().len()).map(|i| lod.is_resident(i)).collect();
            let direct = select(lod.select_nodes(), &view, &lod.budgets(), &resident, &[]);
            assert_eq!(&direct, lod.selection(), "{what}");
            let (_, fixed, _) = select_converged(lod.select_nodes(), &view, &lod.budgets());
            assert_eq!(fixed.draw, lod.draw_list(), "{what}");
            assert!(!fixed.draw.is_empty(), "{what}");
        }
    }
}
