//! Issue 20 on the real scans: milk.pcd (`VIEWPOINT 0 0 0 1 0 0 0`, a depth
//! camera at the origin) bakes with its scanner in the metadata, and the view
//! from it (`octaplay --view scanner --png`, here through the same library
//! call) shows the scan and differs from the default view. The PNGs are left
//! in the temporary directory (`scanner_view_milk_{default,scanner}.png`).
//! Behind the `shared-data` feature; fails loudly when the data is missing.

#![cfg(feature = "shared-data")]

use octasplat_player::camera::CameraSpec;
use octasplat_player::{Image, RenderOptions, render_file_to_png};
use octasplat_testkit::{SKIP_ENV, shared_data_dir};

/// Fraction of pixels that are not the (white) background.
fn coverage(img: &Image) -> f64 {
    let n = img
        .pixels()
        .filter(|(_, _, p)| p[..3] != [255, 255, 255])
        .count();
    n as f64 / (f64::from(img.width) * f64::from(img.height))
}

#[test]
fn milk_pcd_bakes_its_viewpoint_and_the_scanner_view_shows_the_scan() {
    if std::env::var(SKIP_ENV).is_ok_and(|v| v == "1") {
        println!("SKIPPED GPU test milk scanner view: {SKIP_ENV}=1");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let input = shared_data_dir().join("pcd/milk.pcd");
    let file = dir.path().join("milk.osplat");
    let opts = octasplat_bake::BakeOptions {
        run: octasplat_bake::RunOptions {
            quiet: true,
            ..Default::default()
        },
        ..Default::default()
    };
    octasplat_bake::bake_files(std::slice::from_ref(&input), &file, &opts).unwrap();
    let index = octasplat_player::lod::FileIndex::open(&file).unwrap();
    let scanners = index.scanners.clone().unwrap();
    assert_eq!(scanners.len(), 1, "milk.pcd has one VIEWPOINT");
    assert_eq!(scanners[0].source, "milk.pcd");
    assert_eq!(scanners[0].position, [0.0; 3]);
    assert_eq!(scanners[0].rotation, [1.0, 0.0, 0.0, 0.0]);

    let render = |name: &str, world_camera: CameraSpec| {
        let png = std::env::temp_dir().join(format!("scanner_view_milk_{name}.png"));
        let _ = std::fs::remove_file(&png);
        let o = RenderOptions {
            width: 400,
            height: 300,
            world_camera,
            ..Default::default()
        };
        render_file_to_png(&file, &png, &o).unwrap();
        println!("{}", png.display());
        Image::load_png(&png).unwrap()
    };
    let default = render("default", CameraSpec::default());
    let scanner = render(
        "scanner",
        CameraSpec {
            scanner: Some(0),
            ..Default::default()
        },
    );
    let (cd, cs) = (coverage(&default), coverage(&scanner));
    println!("coverage: default {cd:.3}, scanner {cs:.3}");
    // The scan (a milk carton 0.8 m from the sensor) is drawn in both: 0.105
    // and 0.069 of the frame when this was written.
    assert!(cd > 0.05, "default view covers {cd}");
    assert!(cs > 0.04, "scanner view covers {cs}");
    // From the sensor the carton stands upright (its y axis down the screen):
    // its drawn extent is taller than wide (1.6 when this was written); the
    // oblique default view sees it diagonally.
    let extent = |img: &Image| {
        let (mut x0, mut x1, mut y0, mut y1) = (u32::MAX, 0, u32::MAX, 0);
        for (x, y, p) in img.pixels() {
            if p[..3] != [255, 255, 255] {
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
        }
        f64::from(y1 - y0 + 1) / f64::from(x1 - x0 + 1)
    };
    let tall = extent(&scanner);
    println!("scanner view: drawn height / width {tall:.2}");
    assert!(tall > 1.3, "scanner view: height / width {tall}");
    let differ = default
        .pixels()
        .zip(scanner.pixels())
        .filter(|((_, _, a), (_, _, b))| a != b)
        .count() as f64
        / (400.0 * 300.0);
    assert!(
        differ > 0.05,
        "the scanner view differs from the default in {differ} of the pixels"
    );
}
