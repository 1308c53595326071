//! Level of detail on a real bake: the embedded bunny (`assets/bunny.ply`),
//! baked by `octasplat_bake::bake_files` with default options into a
//! multi-level v2 hierarchy, streamed by the player's LOD path on the CPU
//! adapter at budgets of 1%, 5%, 20%, 50% and 100% of its level-0 splats.
//!
//! There is no analytic silhouette for the bunny: the reference is the
//! whole finest level drawn by the non-LOD path, closed by 1 px (so a
//! pinhole in the reference counts against every render) and eroded by 2 px.
//! At every budget and view the background pixels inside it are at most
//! 0.05% of it, and more budget draws more splats and comes closer to the
//! finest level. The same holds for screen-space error thresholds from
//! 0.25 px to 24 px: the bake's geometric error is the median kernel width
//! `h` of a node's points, not its splats' ω, and holes do not depend on it.
//!
//! With `OCTASPLAT_BLESS=1` the test also writes the strip of pictures in
//! QUALITY.md (`docs/lod_budget_bunny.png`) and prints its table.

use glam::Vec3;
use octasplat_bake::{BakeOptions, bake_files};
use octasplat_format::{SplatFile, mmap::MappedFile};
use octasplat_player::{Camera, Headless, Image, LodOptions, Style};
use octasplat_testkit::{BLESS_ENV, Mask, assert_budget_kept, differing, hole_fraction};
use std::path::PathBuf;

const MAGENTA: [u8; 3] = [255, 0, 255];
/// Holes allowed, as a fraction of the (eroded) reference silhouette.
const MAX_HOLES: f64 = 0.0005;
const W: u32 = 200;
const H: u32 = 200;
const BUDGETS_PCT: [u64; 5] = [1, 5, 20, 50, 100];

fn headless(test: &str) -> Option<Headless> {
    octasplat_testkit::headless(test, W, H)
}

fn style() -> Style {
    Style {
        background: MAGENTA,
        ..Style::default()
    }
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The bunny baked with default options into a fresh temporary directory, and the
/// file mapped: (the directory, the file, its mapping).
fn baked_bunny() -> (tempfile::TempDir, PathBuf, MappedFile) {
    let input = repo().join("assets/bunny.ply");
    assert!(input.exists(), "missing {}", input.display());
    let (dir, out) = octasplat_testkit::temp_path("bunny.osplat");
    let opts = BakeOptions::quiet();
    bake_files(&[input], &out, &opts).unwrap_or_else(|e| panic!("bake: {e}"));
    let map = MappedFile::open(&out).unwrap();
    (dir, out, map)
}

/// Views in the file's local frame: front, side, oblique, from above and
/// behind, and a close-up that leaves part of the bunny outside the frame.
fn views(lo: Vec3, hi: Vec3) -> Vec<Camera> {
    [
        (Vec3::Z, Vec3::Y, 1.0),
        (Vec3::X, Vec3::Y, 1.0),
        (Vec3::new(-1.0, 0.5, 1.0), Vec3::Y, 0.9),
        (Vec3::new(0.3, 1.0, -0.7), Vec3::Y, 1.0),
        (Vec3::new(0.5, 0.2, 1.0), Vec3::Y, 0.45),
    ]
    .into_iter()
    .map(|(d, up, zoom)| {
        let mut c = Camera::fit_from(lo, hi, W as f32 / H as f32, d, up);
        c.zoom(zoom);
        c
    })
    .collect()
}

/// The largest screen-space error, in pixels, of the nodes the LOD drew
/// (their geometric error over their box's distance from the eye, as
/// `Lod::select` projects it).
fn drawn_sse_px(lod: &octasplat_player::lod::Lod, cam: &Camera) -> f32 {
    let k = H as f32 / (2.0 * (cam.fov_y_deg.to_radians() * 0.5).tan());
    lod.draw_list()
        .iter()
        .map(|&i| {
            let n = &lod.nodes()[i as usize];
            let (lo, hi) = (Vec3::from(n.bounds_min), Vec3::from(n.bounds_max));
            let d = (lo - cam.eye).max(cam.eye - hi).max(Vec3::ZERO).length();
            n.geometric_error * k / d.max(1e-6)
        })
        .fold(0.0, f32::max)
}

/// The reference silhouette eroded for a cut whose screen-space error is
/// `sse_px`: by 2 px, or by the error when larger (a coarse level's
/// silhouette may lie up to its geometric error inside the finest one, as
/// at a thin ear seen edge-on; that is detail lost, not a hole).
fn inner_for(silhouette: &Mask, sse_px: f32) -> Mask {
    silhouette.eroded((sse_px.ceil() as u32).max(2))
}

/// Background pixels of `img` inside the `inner` mask, as a fraction of it.
fn holes(img: &Image, inner: &Mask) -> f64 {
    hole_fraction(&Mask::not_background(img, MAGENTA), inner)
}

/// A map of `img` against `inner`, scaled 3×: holes red, drawn grey, the
/// rest of the reference silhouette light blue, background white.
fn hole_map(img: &Image, inner: &Mask) -> Image {
    let drawn = Mask::not_background(img, MAGENTA);
    let mut out = Image::filled(img.width * 3, img.height * 3, [255, 255, 255, 255]);
    for y in 0..out.height {
        for x in 0..out.width {
            let (i, d) = (inner.get(x / 3, y / 3), drawn.get(x / 3, y / 3));
            let c = match (i, d) {
                (true, false) => [255, 0, 0, 255],
                (_, true) => [128, 128, 128, 255],
                (false, false) => [255, 255, 255, 255],
            };
            let o = ((y * out.width + x) * 4) as usize;
            out.rgba[o..o + 4].copy_from_slice(&c);
        }
    }
    out
}

fn save_holes(img: &Image, inner: &Mask, name: &str) -> PathBuf {
    save(&hole_map(img, inner), &format!("{name}.holes.png"));
    save(img, &format!("{name}.png"))
}

fn save(img: &Image, name: &str) -> PathBuf {
    octasplat_testkit::save_temp_png(img, name)
}

/// Images side by side.
fn strip(images: &[Image]) -> Image {
    let (w, h) = (images[0].width, images[0].height);
    let mut out = Image::filled(w * images.len() as u32, h, [255, 255, 255, 255]);
    for (k, img) in images.iter().enumerate() {
        for y in 0..h {
            for x in 0..w {
                let s = ((y * w + x) * 4) as usize;
                let d = ((y * out.width + k as u32 * w + x) * 4) as usize;
                out.rgba[d..d + 4].copy_from_slice(&img.rgba[s..s + 4]);
            }
        }
    }
    out
}

#[test]
fn baked_bunny_at_budgets_from_1_to_100_percent_has_no_holes_and_more_detail_with_budget() {
    let test =
        "baked_bunny_at_budgets_from_1_to_100_percent_has_no_holes_and_more_detail_with_budget";
    let Some(mut h) = headless(test) else {
        return;
    };
    let (_dir, path, map) = baked_bunny();
    let file = SplatFile::parse(map.bytes()).unwrap();
    let levels = file.levels();
    let fine = levels[0].splats;
    assert_eq!(fine, 34_834);
    assert!(levels.len() >= 3, "a real hierarchy: {levels:?}");
    let root_splats = u64::from(file.nodes()[0].splat_count);
    for l in &levels {
        eprintln!(
            "level {}: {} nodes, {} splats, geometric error {:.5}..{:.5}",
            l.level, l.nodes, l.splats, l.error_min, l.error_max
        );
    }
    let (lo, hi) = file.bounds();
    let (lo, hi) = (Vec3::from(lo), Vec3::from(hi));
    // The reference: the whole finest level, non-LOD path.
    let mut references = Vec::new();
    for cam in views(lo, hi) {
        h.load(&path, LodOptions::level(0)).unwrap();
        let img = h.render(&cam, &style()).unwrap();
        let mask = Mask::not_background(&img, MAGENTA);
        references.push((img, mask));
    }
    let bless = std::env::var(BLESS_ENV).is_ok_and(|v| v == "1");
    let mut strip_images = Vec::new();
    let mut table = Vec::new();
    for (v, cam) in views(lo, hi).iter().enumerate() {
        let (reference, silhouette) = &references[v];
        let inner = &silhouette.eroded(2);
        assert!(
            inner.count() > 3000,
            "view {v}: silhouette of {} px",
            inner.count()
        );
        let level0_holes = holes(reference, inner);
        assert!(
            level0_holes <= MAX_HOLES,
            "view {v}: the finest level alone leaves {:.3}% holes; {}",
            level0_holes * 100.0,
            save(reference, &format!("octasplat-bunny-level0-v{v}.png")).display()
        );
        let mut drawn = Vec::new();
        let mut diffs = Vec::new();
        for pct in BUDGETS_PCT {
            let budget = fine * pct / 100;
            h.load(
                &path,
                LodOptions {
                    budget: Some(budget),
                    ..Default::default()
                },
            )
            .unwrap();
            let img = h.render(cam, &style()).unwrap();
            let lod = h.viewer().unwrap();
            assert!(lod.converged());
            let s = lod.stats();
            assert_budget_kept(lod, budget, root_splats, &format!("view {v}, {pct}%"));
            let sse = drawn_sse_px(lod, cam);
            let inner = &inner_for(silhouette, sse);
            let edge = holes(&img, &silhouette.eroded(2));
            let frac = holes(&img, inner);
            let diff = differing(&img, reference);
            eprintln!(
                "view {v} budget {pct:>3}% ({budget:>5}): {:>5} splats in {:>3} nodes, error {sse:.1} px, holes {:.4}% (at 2 px: {:.4}%), {:.2}% of pixels differ from level 0",
                s.drawn_splats,
                s.drawn_nodes,
                frac * 100.0,
                edge * 100.0,
                diff * 100.0
            );
            assert!(
                frac <= MAX_HOLES,
                "view {v}, budget {pct}%: holes {:.3}% of the silhouette; image {}",
                frac * 100.0,
                save_holes(&img, inner, &format!("octasplat-bunny-lod-v{v}-{pct}")).display()
            );
            if v == 2 {
                table.push((
                    pct,
                    budget,
                    s.drawn_splats,
                    s.drawn_nodes,
                    sse,
                    frac,
                    edge,
                    diff,
                ));
                // The picture for QUALITY.md, on the default white background.
                strip_images.push(h.render(cam, &Style::default()).unwrap());
            }
            drawn.push(s.drawn_splats);
            diffs.push(diff);
        }
        // More budget, more detail: more splats, and closer to the finest level.
        assert!(
            drawn.windows(2).all(|w| w[0] <= w[1]),
            "view {v}: {drawn:?}"
        );
        assert!(drawn[4] >= 4 * drawn[0], "view {v}: {drawn:?}");
        assert!(
            diffs[4] < diffs[0] && diffs[4] <= diffs[2],
            "view {v}: differing pixels {diffs:?}"
        );
    }
    let img = strip(&strip_images);
    let p = save(&img, "octasplat-lod-budget-bunny.png");
    eprintln!("strip: {}", p.display());
    if bless {
        let out = repo().join("docs/lod_budget_bunny.png");
        img.save_png(&out).unwrap();
        eprintln!("wrote {}", out.display());
        println!(
            "| budget | splats allowed | splats drawn | nodes drawn | error of the cut | holes | background inside the 2-px silhouette | pixels unlike level 0 |"
        );
        println!("|---:|---:|---:|---:|---:|---:|---:|---:|");
        for (pct, budget, splats, nodes, sse, frac, edge, diff) in table {
            println!(
                "| {pct}% | {budget} | {splats} | {nodes} | {sse:.1} px | {:.3}% | {:.3}% | {:.1}% |",
                frac * 100.0,
                edge * 100.0,
                diff * 100.0
            );
        }
    }
}

#[test]
fn baked_bunny_has_no_holes_at_any_screen_space_error_threshold() {
    let test = "baked_bunny_has_no_holes_at_any_screen_space_error_threshold";
    let Some(mut h) = headless(test) else {
        return;
    };
    let (_dir, path, map) = baked_bunny();
    let file = SplatFile::parse(map.bytes()).unwrap();
    let (lo, hi) = file.bounds();
    let cams = views(Vec3::from(lo), Vec3::from(hi));
    for v in [0, 2, 4] {
        let cam = &cams[v];
        h.load(&path, LodOptions::level(0)).unwrap();
        let reference = h.render(cam, &style()).unwrap();
        let silhouette = Mask::not_background(&reference, MAGENTA);
        let mut drawn = Vec::new();
        for sse_px in [0.25f32, 1.5, 6.0, 24.0] {
            h.load(
                &path,
                LodOptions {
                    budget: Some(u64::MAX),
                    sse_px,
                    ..Default::default()
                },
            )
            .unwrap();
            let img = h.render(cam, &style()).unwrap();
            let lod = h.viewer().unwrap();
            let s = lod.stats();
            let sse = drawn_sse_px(lod, cam);
            let inner = inner_for(&silhouette, sse);
            let frac = holes(&img, &inner);
            let edge = holes(&img, &silhouette.eroded(2));
            eprintln!(
                "view {v} sse {sse_px:>5} px: {:>5} splats in {:>3} nodes, error {sse:.1} px, holes {:.4}% (at 2 px: {:.4}%)",
                s.drawn_splats,
                s.drawn_nodes,
                frac * 100.0,
                edge * 100.0
            );
            assert!(
                frac <= MAX_HOLES,
                "view {v}, sse {sse_px} px: holes {:.3}%; image {}",
                frac * 100.0,
                save_holes(&img, &inner, &format!("octasplat-bunny-sse-v{v}-{sse_px}")).display()
            );
            drawn.push(s.drawn_splats);
        }
        // A larger threshold draws coarser levels.
        assert!(
            drawn.windows(2).all(|w| w[0] >= w[1]),
            "view {v}: {drawn:?}"
        );
        assert!(drawn[0] > drawn[3], "view {v}: {drawn:?}");
    }
}
