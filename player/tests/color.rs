//! Colour modes on the CPU adapter: classification (ASPRS colours),
//! intensity and elevation through the viridis ramp, defaults per file,
//! attributes uploaded directly or repacked.

use octasplat_testkit as common;

use common::*;
use glam::Vec3;
use octasplat_format::{AttrType, UpAxis, WriterOptions, attr};
use octasplat_player::{Camera, ColorMode, Image, LodOptions, Style};
use octasplat_testkit::{attr_desc as desc, write_sphere_hierarchy};
use std::path::{Path, PathBuf};

const W: u32 = 96;
const H: u32 = 96;

/// Classification 6 (building) above the centre, 2 (ground) below; intensity
/// rising with x from 0 to 65535. `aligned`: class at 0, intensity at 2
/// (stride 4, uploaded as is); else class at 0, an `rgba8` at 1 (which wgpu
/// cannot read in place) and intensity at 6: repacked.
fn write(dir: &Path, name: &str, aligned: bool, options: WriterOptions) -> PathBuf {
    let path = dir.join(name);
    let mut options = options;
    options.attributes = if aligned {
        vec![
            desc(attr::CLASSIFICATION, AttrType::U8, 1),
            desc("pad", AttrType::U8, 1),
            desc(attr::INTENSITY, AttrType::U16, 1),
        ]
    } else {
        vec![
            desc(attr::CLASSIFICATION, AttrType::U8, 1),
            desc(attr::RGBA8, AttrType::U8, 4),
            desc(attr::INTENSITY, AttrType::U16, 1),
        ]
    };
    let i_at = if aligned { 2 } else { 6 };
    write_sphere_hierarchy(
        &path,
        8192,
        SPHERE_CENTRE,
        SPHERE_RADIUS,
        512,
        options,
        |s, rec| {
            let p = Vec3::from(s.centre) - SPHERE_CENTRE;
            rec[0] = if p.y > 0.0 { 6 } else { 2 };
            let t = ((p.x / SPHERE_RADIUS) * 0.5 + 0.5).clamp(0.0, 1.0);
            rec[i_at..i_at + 2].copy_from_slice(&((t * 65535.0) as u16).to_le_bytes());
            if !aligned {
                rec[1..5].copy_from_slice(&[0, 0, 255, 255]);
            }
        },
    )
    .unwrap();
    path
}

fn camera() -> Camera {
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    Camera::fit_from(lo, hi, 1.0, Vec3::Z, Vec3::Y)
}

fn render(h: &mut octasplat_player::Headless, path: &Path, mode: Option<ColorMode>) -> Image {
    h.load(path, LodOptions::default()).unwrap();
    if let Some(m) = mode {
        h.viewer_mut().unwrap().color_mode = m;
    }
    let img = h.render(&camera(), &Style::default()).unwrap();
    img.save_png(&std::env::temp_dir().join(format!(
        "octasplat-color-{}-{}.png",
        path.file_stem().unwrap().to_string_lossy(),
        mode.map_or("default", ColorMode::name)
    )))
    .unwrap();
    img
}

fn px(img: &Image, x: u32, y: u32) -> [i32; 3] {
    let p = img.pixel(x, y);
    [p[0] as i32, p[1] as i32, p[2] as i32]
}

#[test]
fn classification_and_intensity_colour_the_sphere() {
    let Some(mut h) = headless("classification_and_intensity_colour_the_sphere", W, H) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let aligned = write(dir.path(), "aligned.osplat", true, Default::default());
    let packed = write(dir.path(), "packed.osplat", false, Default::default());
    for path in [&aligned, &packed] {
        let img = render(&mut h, path, Some(ColorMode::Classification));
        // Top (building): red; bottom (ground): brown, r > g > b.
        let top = px(&img, W / 2, H / 2 - 16);
        let bottom = px(&img, W / 2, H / 2 + 16);
        assert!(
            top[0] > 2 * top[1] && top[0] > 2 * top[2],
            "building {top:?}"
        );
        assert!(
            bottom[0] > bottom[1] && bottom[1] > bottom[2] + 10,
            "ground {bottom:?}"
        );
        let img = render(&mut h, path, Some(ColorMode::Intensity));
        // Left (x = -0.64 R): viridis 0.18, purple-blue, b > g; right: viridis
        // 0.82, yellow-green, g > b and redder than the left.
        let left = px(&img, W / 2 - 18, H / 2);
        let right = px(&img, W / 2 + 18, H / 2);
        assert!(left[2] > left[1] + 20, "low intensity {left:?}");
        assert!(
            right[1] > right[2] + 60 && right[0] > left[0] + 30,
            "high intensity {right:?}"
        );
    }
    // The file's records uploaded as is and repacked give the same image.
    for m in [ColorMode::Classification, ColorMode::Intensity] {
        let a = render(&mut h, &aligned, Some(m));
        let b = render(&mut h, &packed, Some(m));
        assert!(a.rgba == b.rgba, "{m:?}: direct and repacked differ");
    }
    // The packed file's rgba8 (blue) in rgb mode, its default.
    let img = render(&mut h, &packed, None);
    assert_eq!(h.viewer().unwrap().color_mode, ColorMode::Rgb);
    let c = px(&img, W / 2, H / 2);
    assert!(c[2] > c[0] + 80 && c[2] > c[1] + 80, "blue {c:?}");
    // A file without colour in rgb mode is the neutral material, like none.
    let a = render(&mut h, &aligned, Some(ColorMode::Rgb));
    let b = render(&mut h, &aligned, Some(ColorMode::None));
    assert!(a.rgba == b.rgba);
    let centre = px(&b, W / 2, H / 2);
    assert!((centre[0] - centre[2]).abs() < 30, "grey {centre:?}");
}

#[test]
fn elevation_is_the_default_for_georeferenced_lidar() {
    let Some(mut h) = headless("elevation_is_the_default_for_georeferenced_lidar", W, H) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let geo = write(
        dir.path(),
        "geo.osplat",
        true,
        WriterOptions {
            origin: [515_000.0, 4_200_000.0, 100.0],
            up_axis: UpAxis::PosZ,
            ..Default::default()
        },
    );
    let plain = write(dir.path(), "plain.osplat", true, Default::default());
    h.load(&geo, LodOptions::default()).unwrap();
    assert_eq!(h.viewer().unwrap().color_mode, ColorMode::Elevation);
    h.load(&plain, LodOptions::default()).unwrap();
    assert_eq!(h.viewer().unwrap().color_mode, ColorMode::None);
    // Elevation along +z, seen from the side with z up on screen.
    h.load(&geo, LodOptions::default()).unwrap();
    let lo = SPHERE_CENTRE - Vec3::splat(SPHERE_RADIUS);
    let hi = SPHERE_CENTRE + Vec3::splat(SPHERE_RADIUS);
    let side = Camera::fit_from(lo, hi, 1.0, -Vec3::Y, Vec3::Z);
    let img = h.render(&side, &Style::default()).unwrap();
    img.save_png(&std::env::temp_dir().join("octasplat-color-elevation.png"))
        .unwrap();
    let top = px(&img, W / 2, H / 2 - 18);
    let bottom = px(&img, W / 2, H / 2 + 18);
    assert!(top[1] > top[2] + 40, "high: yellow-green {top:?}");
    assert!(bottom[2] > bottom[1], "low: purple-blue {bottom:?}");
}
