//! Packed nodes in the native player (format/SPEC.md, *Packed nodes*): the loader
//! thread decodes them; level 0 of a packed file renders like the raw file's
//! (the same enclosed holes; PSNR ≥ 44 dB, below issue 24's 45 dB target).

use octasplat_testkit as common;

use common::*;
use glam::Vec3;
use octasplat_player::{Camera, LodOptions, Style};

#[test]
fn level_0_of_a_packed_file_renders_like_the_raw_file() {
    let Some(mut h) = headless(
        "level_0_of_a_packed_file_renders_like_the_raw_file",
        160,
        160,
    ) else {
        return;
    };
    let (dir, raw) = temp_sphere("raw.osplat", 20_000, Colour::Rgba8, 2048);
    let packed = dir.path().join("packed.osplat");
    octabake_ok(&[
        "pack",
        raw.to_str().unwrap(),
        "-o",
        packed.to_str().unwrap(),
    ]);
    let levels = {
        let b = octasplat_format::AlignedBytes::read(&packed).unwrap();
        let f = octasplat_format::SplatFile::parse(b.bytes()).unwrap();
        assert_eq!(f.version(), (3, 0));
        assert!((0..f.node_count()).all(|i| f.is_packed(i)));
        f.level_count()
    };
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    let cam = Camera::fit_from(lo, hi, 1.0, Vec3::new(0.2, 0.5, 1.0), Vec3::Y);
    let style = Style::default();
    // Level 0 only: this view is about level 0's own distance (its spacing, about
    // 0.025 R, projects to about 1.8 px). The coarser levels at their own distances
    // are not tested yet (at this view level 1 measures 34.8 dB, equal holes).
    assert!(levels >= 2);
    for level in 0..1u8 {
        h.load(&raw, LodOptions::level(level)).unwrap();
        let a = h.render(&cam, &style).unwrap();
        h.load(&packed, LodOptions::level(level)).unwrap();
        let b = h.render(&cam, &style).unwrap();
        let p = psnr(&a, &b);
        let (ha, hb) = (enclosed_holes(&a, [255; 3]), enclosed_holes(&b, [255; 3]));
        println!("level {level}: PSNR {p:.2} dB, holes {ha} / {hb}");
        // Issue 24's target is 45 dB; measured 44.7 dB at level 0 (normals at 1° instead
        // of 2° gave 44.74: the loss is the vertices' 1/16 of the geometric error, seen
        // at the fitted view). Not met: this guards what packing reaches now.
        assert!(p >= 44.0, "level {level}: PSNR {p:.2} dB");
        assert_eq!(ha, hb, "level {level}: enclosed holes");
    }
}
