//! The tiled bake renders like the in-core one: the same cloud baked in one tile
//! and in dozens (`--memory 1M`), drawn by the player, whole at level 0 from six
//! views and with level of detail from afar: PSNR ≥ 40 dB against the in-core
//! bake's image, and no more holes (a seam between tiles would show as either).

use glam::Vec3;
use octasplat_bake::io::PointCloud;
use octasplat_bake::{BakeOptions, bake_cloud_to_file};
use octasplat_format::{SplatFile, mmap::MappedFile};
use octasplat_player::{Camera, Image, LodOptions, Style};
use octasplat_testkit::synth::{Sampling, Surface, sample};
use octasplat_testkit::{enclosed_holes, psnr};
use std::path::Path;

const MAGENTA: [u8; 3] = [255, 0, 255];

/// Background pixels enclosed by drawn ones (not reachable from the border).
fn holes(img: &Image) -> usize {
    enclosed_holes(img, MAGENTA)
}

fn torus() -> PointCloud {
    sample(
        Surface::Torus {
            major: 1.0,
            minor: 0.35,
        },
        Sampling {
            n: 60_000,
            density_ratio: 4.0,
            noise: 0.0,
            seed: 5,
        },
    )
    .cloud
}

fn bunny() -> PointCloud {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bunny.ply");
    octasplat_bake::io::read(&p, None, &|_, _| {}).unwrap()
}

fn style() -> Style {
    Style {
        background: MAGENTA,
        msaa: false,
        ..Style::default()
    }
}

#[test]
fn tiled_bakes_render_like_in_core_bakes() {
    let test = "tiled_bakes_render_like_in_core_bakes";
    let Some(mut h) = octasplat_testkit::headless(test, 256, 256) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut worst = f64::INFINITY;
    for (name, cloud) in [("torus", torus()), ("bunny", bunny())] {
        let paths: Vec<_> = [(8u64 << 30, "in-core"), (1 << 20, "tiled")]
            .iter()
            .map(|&(memory, kind)| {
                let p = dir.path().join(format!("{name}-{kind}.osplat"));
                let s = bake_cloud_to_file(
                    &cloud,
                    &p,
                    &BakeOptions {
                        run: octasplat_bake::RunOptions {
                            quiet: true,
                            memory: octasplat_bake::MemoryBudget::new(memory).unwrap(),
                            ..Default::default()
                        },
                        ..Default::default()
                    },
                )
                .unwrap();
                println!("{name} {kind}: {} tiles", s.tiles.unwrap_or(0));
                p
            })
            .collect();
        let maps: Vec<MappedFile> = paths.iter().map(|p| MappedFile::open(p).unwrap()).collect();
        let files: Vec<SplatFile> = maps
            .iter()
            .map(|m| SplatFile::parse(m.bytes()).unwrap())
            .collect();
        let (lo, hi) = files[0].bounds();
        let (lo, hi) = (Vec3::from(lo), Vec3::from(hi));
        let views = [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            -Vec3::X,
            Vec3::new(0.5, 1.0, 0.3),
            Vec3::new(-0.4, -0.3, 1.0),
        ];
        let mut check = |what: String, a: &Image, b: &Image| {
            let db = psnr(a, b);
            let (ha, hb) = (holes(a), holes(b));
            worst = worst.min(db);
            println!("{name} {what}: PSNR {db:.2} dB, holes in-core {ha} tiled {hb}");
            if db < 40.0 || hb > ha + ha / 10 + 2 {
                let pa = octasplat_testkit::save_temp_png(
                    a,
                    &format!("octasplat-tiled-{name}-incore.png"),
                );
                let pb = octasplat_testkit::save_temp_png(
                    b,
                    &format!("octasplat-tiled-{name}-tiled.png"),
                );
                panic!(
                    "{name} {what}: PSNR {db:.2} dB (need 40), holes {ha} vs {hb}; images {} and {}",
                    pa.display(),
                    pb.display()
                );
            }
        };
        // Level 0, whole, six views.
        for (i, d) in views.iter().enumerate() {
            let up = if d.y.abs() > 0.9 { Vec3::Z } else { Vec3::Y };
            let cam = Camera::fit_from(lo, hi, 1.0, *d, up);
            let imgs: Vec<Image> = paths
                .iter()
                .map(|p| {
                    h.load(p, LodOptions::level(0)).unwrap();
                    h.render(&cam, &style()).unwrap()
                })
                .collect();
            check(format!("level 0, view {i}"), &imgs[0], &imgs[1]);
        }
        // Level of detail from afar within a budget of a fifth of the splats: the coarse
        // levels (built per tile, with their own halos) are what is drawn.
        let d = Vec3::new(0.3, 0.5, 1.0);
        let near = Camera::fit_from(lo, hi, 1.0, d, Vec3::Y);
        let far = Camera {
            eye: near.target + (near.eye - near.target) * 2.0,
            ..near
        };
        let imgs: Vec<Image> = paths
            .iter()
            .map(|p| {
                let budget = Some(cloud.positions.len() as u64 / 5);
                h.load(
                    p,
                    LodOptions {
                        budget,
                        ..LodOptions::default()
                    },
                )
                .unwrap();
                h.render(&far, &style()).unwrap()
            })
            .collect();
        check(
            "level of detail, 2x the framing distance, budget 1/5".into(),
            &imgs[0],
            &imgs[1],
        );
    }
    println!("worst PSNR {worst:.2} dB");
}
