//! The maths of the pipeline on analytic surfaces, through `bake_cloud` (no readers needed).

use octasplat_bake::{BakeOptions, Orient, bake_cloud};
use octasplat_testkit::synth::{Sampling, Surface, sample};

fn opts() -> BakeOptions {
    BakeOptions::quiet()
}

fn world(origin: [f64; 3], p: [f32; 3]) -> [f64; 3] {
    [
        origin[0] + p[0] as f64,
        origin[1] + p[1] as f64,
        origin[2] + p[2] as f64,
    ]
}

fn dot(a: [f64; 3], b: [f32; 3]) -> f64 {
    a[0] * b[0] as f64 + a[1] * b[1] as f64 + a[2] * b[2] as f64
}

struct NormalStats {
    mean_deg: f64,
    inward: usize,
    count: usize,
}

fn normal_stats(surface: Surface, s: Sampling, o: &BakeOptions) -> NormalStats {
    let syn = sample(surface, s);
    let baked = bake_cloud(&syn.cloud, o).expect("bake");
    let mut sum = 0.0;
    let mut inward = 0;
    for sp in &baked.splats {
        let c = world(baked.origin, sp.vertices()[0]);
        let t = syn.surface.normal(c);
        let d = dot(t, sp.normals[0]);
        if d <= 0.0 {
            inward += 1;
        }
        sum += d.abs().min(1.0).acos().to_degrees();
    }
    NormalStats {
        mean_deg: sum / baked.splats.len() as f64,
        inward,
        count: baked.splats.len(),
    }
}

const SPHERE: Surface = Surface::Sphere { radius: 1.0 };
const TORUS: Surface = Surface::Torus {
    major: 1.0,
    minor: 0.35,
};

#[test]
fn normals_accurate_and_outward_on_sphere_and_torus() {
    let mut report = String::new();
    for surface in [SPHERE, TORUS] {
        for density_ratio in [1.0, 10.0] {
            for noise in [0.0, 0.1] {
                let s = Sampling {
                    n: 30_000,
                    density_ratio,
                    noise,
                    seed: 7,
                };
                let st = normal_stats(surface, s, &opts());
                report += &format!(
                    "{surface:?} density×{density_ratio} noise {noise}: mean error {:.3}°, inward {}/{}\n",
                    st.mean_deg, st.inward, st.count
                );
                let limit = if noise > 0.0 { 3.0 } else { 1.0 };
                assert!(
                    st.mean_deg < limit,
                    "mean normal error {:.3}° ≥ {limit}° for {surface:?} density×{density_ratio} noise {noise}",
                    st.mean_deg
                );
                assert_eq!(
                    st.inward, 0,
                    "{} of {} normals point inward for {surface:?} density×{density_ratio} noise {noise}",
                    st.inward, st.count
                );
                assert!(st.count > 29_000, "points lost: {}", st.count);
            }
        }
    }
    println!("{report}");
}

#[test]
fn curved_octagons_follow_a_sphere_far_closer_than_flat_ones() {
    // 1500 points on the unit sphere: spacing ≈ 0.09, so a splat spans ≈ 10° of arc.
    let syn = sample(
        SPHERE,
        Sampling {
            n: 1500,
            ..Default::default()
        },
    );
    let curved = bake_cloud(&syn.cloud, &opts()).unwrap();
    let flat = bake_cloud(
        &syn.cloud,
        &BakeOptions {
            recipe: octasplat_bake::Recipe {
                flat: true,
                ..opts().recipe
            },
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(curved.splats.len(), flat.splats.len());
    let err = |b: &octasplat_bake::Baked| {
        let mut s = 0.0;
        let mut m = 0usize;
        for sp in &b.splats {
            for v in &sp.vertices()[1..] {
                s += syn.surface.distance(world(b.origin, *v)).abs();
                m += 1;
            }
        }
        s / m as f64
    };
    let (ec, ef) = (err(&curved), err(&flat));
    println!(
        "mean vertex distance to the sphere: curved {ec:.3e}, flat {ef:.3e}, ratio {:.1}",
        ef / ec
    );
    assert!(
        ef > 1e-3,
        "the flat octagons should visibly leave the sphere: {ef}"
    );
    assert!(
        ef >= 4.0 * ec,
        "curved {ec:.3e} is not 4× closer than flat {ef:.3e}"
    );
    // Flat mode: one normal on all 9 vertices.
    for sp in &flat.splats {
        for nrm in &sp.normals[1..] {
            assert_eq!(nrm, &sp.normals[0]);
        }
    }
}

#[test]
fn a_plane_gives_flat_octagons_with_the_plane_normal() {
    let syn = sample(
        Surface::Plane { half: 1.0 },
        Sampling {
            n: 5000,
            noise: 0.0,
            ..Default::default()
        },
    );
    let b = bake_cloud(&syn.cloud, &opts()).unwrap();
    assert_eq!(b.splats.len(), 5000);
    let mut max_dev = 0f64;
    let mut max_z = 0f64;
    for sp in &b.splats {
        for (p, nrm) in sp.vertices().iter().zip(&sp.normals) {
            // The seed orients +z, the tree keeps every normal on that side.
            max_dev = max_dev.max(1.0 - nrm[2] as f64);
            max_z = max_z.max(world(b.origin, *p)[2].abs());
        }
    }
    println!("plane: max 1 - n_z {max_dev:.2e}, max |z| {max_z:.2e}");
    assert!(
        max_dev < 1e-6,
        "vertex normals deviate from the plane normal: 1 - n_z = {max_dev}"
    );
    assert!(max_z < 1e-6, "octagon vertices leave the plane: {max_z}");
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f64; 3] {
    [
        (a[0] - b[0]) as f64,
        (a[1] - b[1]) as f64,
        (a[2] - b[2]) as f64,
    ]
}
fn d3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = d3(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Independent check of ω: brute-force k-NN over the splat centres, the splat's own
/// frame recovered from its vertices, and in each 90° sector with a neighbour the
/// octagon must extend at least as far as that nearest neighbour.
fn check_reach(surface: Surface, density_ratio: f64) {
    // Flat: a planar ring's extents can be read back exactly.
    let o = BakeOptions {
        recipe: octasplat_bake::Recipe {
            flat: true,
            ..opts().recipe
        },
        ..opts()
    };
    let syn = sample(
        surface,
        Sampling {
            n: 3000,
            density_ratio,
            seed: 3,
            ..Default::default()
        },
    );
    let b = bake_cloud(&syn.cloud, &o).unwrap();
    println!("{:?}", b.summary.fit);
    let centres: Vec<[f32; 3]> = b.splats.iter().map(|s| s.vertices()[0]).collect();
    let mut checked = 0;
    for (i, sp) in b.splats.iter().enumerate() {
        let c = sp.vertices()[0];
        let mut nn: Vec<(f64, usize)> = centres
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(j, q)| (d3(sub(*q, c), sub(*q, c)), j))
            .collect();
        nn.sort_by(|a, b| a.0.total_cmp(&b.0));
        nn.truncate(o.recipe.k);
        let n = unit([
            sp.normals[0][0] as f64,
            sp.normals[0][1] as f64,
            sp.normals[0][2] as f64,
        ]);
        let k2 = unit(sub(sp.vertices()[2], sp.vertices()[1]));
        let k1 = cross(k2, n);
        let omega = [
            d3(sub(sp.vertices()[1], c), k1),
            d3(sub(sp.vertices()[3], c), k2),
            -d3(sub(sp.vertices()[5], c), k1),
            -d3(sub(sp.vertices()[7], c), k2),
        ];
        let mut seen = [false; 4];
        for &(_, j) in &nn {
            let dv = sub(centres[j], c);
            let (x, y) = (d3(dv, k1), d3(dv, k2));
            let (s, ext) = if x.abs() >= y.abs() {
                (if x > 0.0 { 0 } else { 2 }, x.abs())
            } else {
                (if y > 0.0 { 1 } else { 3 }, y.abs())
            };
            if seen[s] {
                continue;
            }
            seen[s] = true;
            checked += 1;
            assert!(
                omega[s] >= ext * (1.0 - 1e-4),
                "splat {i}: sector {s} reaches {:.4e} but its nearest neighbour lies at {ext:.4e}",
                omega[s]
            );
        }
    }
    assert!(
        checked > 3 * b.splats.len(),
        "too few sectors checked: {checked}"
    );
}

#[test]
fn every_octagon_reaches_its_nearest_neighbour_in_each_sector() {
    check_reach(SPHERE, 1.0);
    check_reach(TORUS, 10.0);
}

#[test]
fn thread_count_does_not_change_the_result() {
    let syn = sample(
        TORUS,
        Sampling {
            n: 20_000,
            noise: 0.1,
            density_ratio: 3.0,
            seed: 11,
        },
    );
    let one = bake_cloud(
        &syn.cloud,
        &BakeOptions {
            run: octasplat_bake::RunOptions {
                threads: Some(1),
                ..opts().run
            },
            ..opts()
        },
    )
    .unwrap();
    let two = bake_cloud(
        &syn.cloud,
        &BakeOptions {
            run: octasplat_bake::RunOptions {
                threads: Some(2),
                ..opts().run
            },
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(one.splats.len(), two.splats.len());
    let bits = |b: &octasplat_bake::Baked| {
        b.splats
            .iter()
            .chain(&b.coarse)
            .flat_map(|s| {
                s.vertices()
                    .into_iter()
                    .chain(s.normals)
                    .flatten()
                    .map(|v| v.to_bits())
            })
            .collect::<Vec<u32>>()
    };
    assert!(
        bits(&one) == bits(&two),
        "splats differ between 1 and 2 threads"
    );
}

#[test]
fn degenerate_neighbourhoods_are_counted_and_never_nan() {
    let mut syn = sample(
        Surface::Plane { half: 1.0 },
        Sampling {
            n: 2000,
            ..Default::default()
        },
    );
    let pts = &mut syn.cloud.positions;
    // A straight line of 60 points far from the plane: collinear neighbourhoods.
    for t in 0..60 {
        pts.push([5.0 + t as f64 * 0.01, 5.0, 5.0]);
    }
    // Exact duplicates of plane points and NaN/Inf points.
    for t in 0..25 {
        let p = pts[t * 3];
        pts.push(p);
    }
    pts.push([f64::NAN, 0.0, 0.0]);
    pts.push([0.0, f64::INFINITY, 0.0]);
    pts.push([0.0, 0.0, f64::NEG_INFINITY]);
    // Nearly coincident cluster (distinct f32 values, spread 1e-6): a blob, not a surface.
    for t in 0..12 {
        pts.push([
            -5.0 + (t % 3) as f64 * 1e-6,
            -5.0 + (t / 3) as f64 * 1e-6,
            -5.0,
        ]);
    }
    let b = bake_cloud(&syn.cloud, &opts()).unwrap();
    let p = &b.summary.points;
    println!("{:?}", p);
    assert_eq!(p.skipped_invalid, 3);
    assert_eq!(p.duplicates_merged, 25);
    assert!(
        p.degenerate_collinear >= 50,
        "collinear not detected: {}",
        p.degenerate_collinear
    );
    for sp in &b.splats {
        for v in sp.vertices().iter().chain(&sp.normals) {
            assert!(
                v.iter().all(|c| c.is_finite()),
                "non-finite value in {sp:?}"
            );
        }
        for nrm in &sp.normals {
            let l = (nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]).sqrt();
            assert!((l - 1.0).abs() < 1e-4, "normal not unit: {nrm:?}");
        }
    }
    assert_eq!(
        p.used + p.outliers_removed,
        2000 + 60 + 12,
        "every point is either baked or counted as an outlier"
    );
}

#[test]
fn isolated_outliers_make_no_giant_splats() {
    let mut syn = sample(
        SPHERE,
        Sampling {
            n: 10_000,
            ..Default::default()
        },
    );
    let far = [
        [3.0, 0.0, 0.0],
        [0.0, -2.5, 0.4],
        [0.3, 0.2, 1.8],
        [-1.6, 0.0, 0.0],
    ];
    for f in far {
        syn.cloud.positions.push(f);
    }
    let b = bake_cloud(&syn.cloud, &opts()).unwrap();
    assert!(
        b.summary.points.outliers_removed >= 4,
        "{:?}",
        b.summary.points
    );
    let mut max_r = 0f64;
    for sp in &b.splats {
        for v in &sp.vertices()[1..] {
            let d = sub(*v, sp.vertices()[0]);
            max_r = max_r.max(d3(d, d).sqrt());
        }
        let c = world(b.origin, sp.vertices()[0]);
        assert!(
            syn.surface.distance(c).abs() < 1e-5,
            "an outlier was baked at {c:?}"
        );
    }
    assert!(
        max_r < 4.0 * syn.spacing,
        "a splat reaches {max_r}, spacing {}",
        syn.spacing
    );
}

#[test]
fn too_few_points_is_a_clear_error() {
    let syn = sample(
        SPHERE,
        Sampling {
            n: 5,
            ..Default::default()
        },
    );
    let e = bake_cloud(&syn.cloud, &opts()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("too few usable points: 5"), "{msg}");
}

#[test]
fn viewpoint_orientation_faces_the_viewpoint() {
    let syn = sample(
        Surface::Plane { half: 1.0 },
        Sampling {
            n: 3000,
            ..Default::default()
        },
    );
    let b = bake_cloud(
        &syn.cloud,
        &BakeOptions {
            recipe: octasplat_bake::Recipe {
                viewpoint: Some([0.2, 0.1, -4.0]),
                ..opts().recipe
            },
            ..opts()
        },
    )
    .unwrap();
    assert_eq!(b.summary.params.orient_used, "viewpoint");
    assert!(b.splats.iter().all(|s| s.normals[0][2] < -0.999));
    let e = bake_cloud(
        &syn.cloud,
        &BakeOptions {
            recipe: octasplat_bake::Recipe {
                orient: Orient::Viewpoint,
                ..opts().recipe
            },
            ..opts()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("no known scanner position"), "{e}");
}

/// The measurements behind the defaults (`cargo test --release -p octasplat-bake --test maths
/// measure_choices -- --ignored --nocapture`); figures recorded in `bake/README.md`.
#[test]
#[ignore]
fn measure_choices() {
    let configs: Vec<(String, BakeOptions)> = {
        let mut v = Vec::new();
        for k in [12usize, 16, 20, 24] {
            for centroid in [false, true] {
                for select_degree in [false, true] {
                    v.push((
                        format!("k={k:2} centroid={centroid:5} aicc={select_degree:5}"),
                        BakeOptions {
                            recipe: octasplat_bake::Recipe {
                                k,
                                centroid,
                                select_degree,
                                ..opts().recipe
                            },
                            ..opts()
                        },
                    ));
                }
            }
        }
        for inc in [false, true] {
            v.push((
                format!("default but fit_includes_r={inc}"),
                BakeOptions {
                    recipe: octasplat_bake::Recipe {
                        fit_includes_center: inc,
                        ..opts().recipe
                    },
                    ..opts()
                },
            ));
        }
        v
    };
    for (surface, noise, density) in [(SPHERE, 0.1, 1.0), (TORUS, 0.1, 10.0), (TORUS, 0.0, 10.0)] {
        println!("{surface:?} noise {noise} density×{density}");
        let s = Sampling {
            n: 30_000,
            density_ratio: density,
            noise,
            seed: 7,
        };
        for (name, o) in &configs {
            let t = std::time::Instant::now();
            let mls = normal_stats(surface, s, o);
            let pca = normal_stats(
                surface,
                s,
                &BakeOptions {
                    recipe: octasplat_bake::Recipe {
                        flat: true,
                        ..o.recipe.clone()
                    },
                    ..o.clone()
                },
            );
            println!(
                "  {name}: MLS normal {:.3}°, PCA normal {:.3}°, inward {}/{}  ({:.2} s)",
                mls.mean_deg,
                pca.mean_deg,
                mls.inward,
                pca.inward,
                t.elapsed().as_secs_f64()
            );
        }
    }
}

/// Whether projecting the centre onto the MLS surface removes noise: mean distance of
/// the centre vertices to the true surface (`--ignored`, figures in `bake/README.md`).
#[test]
#[ignore]
fn measure_center_projection() {
    for noise in [0.0, 0.1, 0.3] {
        let syn = sample(
            SPHERE,
            Sampling {
                n: 30_000,
                noise,
                seed: 5,
                ..Default::default()
            },
        );
        let mut line = format!("sphere noise {noise}:");
        for project_center in [false, true] {
            let b = bake_cloud(
                &syn.cloud,
                &BakeOptions {
                    recipe: octasplat_bake::Recipe {
                        project_center,
                        ..opts().recipe
                    },
                    ..opts()
                },
            )
            .unwrap();
            let (mut dc, mut dv) = (0.0, 0.0);
            for sp in &b.splats {
                dc += syn
                    .surface
                    .distance(world(b.origin, sp.vertices()[0]))
                    .abs();
                for v in &sp.vertices()[1..] {
                    dv += syn.surface.distance(world(b.origin, *v)).abs() / 8.0;
                }
            }
            let m = b.splats.len() as f64 * syn.spacing;
            line += &format!(
                "  project={project_center}: centre {:.4} spacing, ring {:.4} spacing;",
                dc / m,
                dv / m
            );
        }
        println!("{line}");
    }
}
