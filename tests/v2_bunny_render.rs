//! A real bake (the embedded bunny), written as a v2 file and drawn by the
//! player, against the same level-0 octagons unquantized (the baker's own
//! splats) drawn as a plain triangle mesh: PSNR ≥ 45 dB and the same number of
//! holes, from six views, lit and with normals shown as colours.

use glam::Vec3;
use octasplat_bake::{BakeOptions, bake_cloud, bake_cloud_to_file};
use octasplat_format::{SPLAT_INDICES, SplatFile, mmap::MappedFile};
use octasplat_player::{Camera, Image, LodOptions, Shading, Style};
use octasplat_testkit::{enclosed_holes, psnr};
use std::path::Path;

const MAGENTA: [u8; 3] = [255, 0, 255];

/// Background pixels enclosed by drawn ones (not reachable from the border).
fn holes(img: &Image) -> usize {
    enclosed_holes(img, MAGENTA)
}

#[test]
fn baked_bunny_file_renders_like_its_unquantized_octagons() {
    let test = "baked_bunny_file_renders_like_its_unquantized_octagons";
    let Some(mut h) = octasplat_testkit::headless(test, 256, 256) else {
        return;
    };
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bunny.ply");
    let cloud = octasplat_bake::io::read(&input, None, &|_, _| {}).unwrap();
    let opts = BakeOptions::quiet();
    let baked = bake_cloud(&cloud, &opts).unwrap();
    let (_dir, path) = octasplat_testkit::temp_path("bunny.osplat");
    bake_cloud_to_file(&cloud, &path, &opts).unwrap();
    let map = MappedFile::open(&path).unwrap();
    let file = SplatFile::parse(map.bytes()).unwrap();
    h.load(&path, LodOptions::level(0)).unwrap();
    assert_eq!(
        h.viewer().unwrap().cut_splats(),
        baked.splats.len() as u64,
        "level 0 drawn"
    );
    // The baker's level-0 splats, unquantized, as a triangle mesh.
    let (mut p, mut nrm, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for (s, splat) in baked.splats.iter().enumerate() {
        p.extend(splat.vertices());
        nrm.extend(splat.normals);
        idx.extend(SPLAT_INDICES.iter().map(|&i| u32::from(i) + 9 * s as u32));
    }
    let (lo, hi) = file.bounds();
    let (lo, hi) = (Vec3::from(lo), Vec3::from(hi));
    let views = [
        (Vec3::Z, Shading::Lit),
        (-Vec3::Z, Shading::Lit),
        (Vec3::X, Shading::WorldNormals),
        (-Vec3::X, Shading::Lit),
        (Vec3::new(0.5, 1.0, 0.3), Shading::ViewNormals),
        (Vec3::new(-0.4, -0.3, 1.0), Shading::Lit),
    ];
    let mut worst = f64::INFINITY;
    for (i, (d, shading)) in views.into_iter().enumerate() {
        let style = Style {
            background: MAGENTA,
            shading,
            msaa: false,
            ..Style::default()
        };
        let up = if d.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
        let cam = Camera::fit_from(lo, hi, 1.0, d, up);
        let a = h.render(&cam, &style).unwrap();
        let b = h.render_mesh(&p, &nrm, &idx, &cam, &style).unwrap();
        let db = psnr(&a, &b);
        let (ha, hb) = (holes(&a), holes(&b));
        worst = worst.min(db);
        println!("view {i} ({shading:?}): PSNR {db:.2} dB, holes file {ha} mesh {hb}");
        if db < 45.0 || ha != hb {
            let pa =
                octasplat_testkit::save_temp_png(&a, &format!("octasplat-bunny-v2-file-{i}.png"));
            let pb =
                octasplat_testkit::save_temp_png(&b, &format!("octasplat-bunny-v2-mesh-{i}.png"));
            panic!(
                "view {i}: PSNR {db:.2} dB (need 45), holes {ha} vs {hb}; images {} and {}",
                pa.display(),
                pb.display()
            );
        }
    }
    println!("worst PSNR {worst:.2} dB");
}
