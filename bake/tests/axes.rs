//! Splat axes: `--axes curvature` aligns each octagon with the surface's
//! principal curvature directions; the paper's covariance axes do not, on
//! randomly sampled points.

use octasplat_bake::io::PointCloud;
use octasplat_bake::{Axes, BakeOptions, Orient, bake_cloud};
use octasplat_testkit::synth::Rng;

/// Mean angle (degrees, folded into 0..45) between each interior splat's κ1 and the
/// cylinder axis `a`, for a random patch of the unit cylinder around `a`.
fn mean_axis_angle(axes: Axes) -> f64 {
    let a = [30f64.to_radians().cos(), 30f64.to_radians().sin(), 0.0];
    let b = [-a[1], a[0], 0.0]; // a × z: the curved direction at the top
    let mut rng = Rng::new(11);
    let mut positions = Vec::new();
    for _ in 0..8000 {
        let t = rng.uniform() * 2.0 - 1.0;
        let phi = (rng.uniform() * 2.0 - 1.0) * 60f64.to_radians();
        let (s, c) = phi.sin_cos();
        positions.push([
            t * a[0] + s * b[0],
            t * a[1] + s * b[1],
            t * a[2] + s * b[2] + c,
        ]);
    }
    let cloud = PointCloud {
        positions,
        ..Default::default()
    };
    let opts = BakeOptions {
        recipe: octasplat_bake::Recipe {
            axes,
            orient: Orient::Mst,
            ..Default::default()
        },
        run: octasplat_bake::RunOptions {
            quiet: true,
            ..Default::default()
        },
    };
    let baked = bake_cloud(&cloud, &opts).unwrap();
    let (mut sum, mut count) = (0.0, 0);
    for sp in &baked.splats {
        let w = [0, 1, 2].map(|i| baked.origin[i] + sp.vertices()[0][i] as f64);
        let t = w[0] * a[0] + w[1] * a[1];
        let across = w[0] * b[0] + w[1] * b[1];
        // Interior only: away from the patch's borders.
        if t.abs() > 0.7 || across.abs() > 0.7 {
            continue;
        }
        // v1 − v6 = (ω1 + ω3) κ1 + (lift difference) n: project out the centre normal.
        let n = sp.normals[0].map(f64::from);
        let mut d = [0, 1, 2].map(|i| (sp.vertices()[1][i] - sp.vertices()[6][i]) as f64);
        let dn = d[0] * n[0] + d[1] * n[1] + d[2] * n[2];
        d = [0, 1, 2].map(|i| d[i] - dn * n[i]);
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let cos = ((d[0] * a[0] + d[1] * a[1] + d[2] * a[2]) / len)
            .abs()
            .min(1.0);
        let deg = cos.acos().to_degrees();
        sum += deg.min(90.0 - deg);
        count += 1;
    }
    assert!(count > 2000, "too few interior splats: {count}");
    sum / count as f64
}

#[test]
fn curvature_axes_follow_the_principal_directions() {
    let curvature = mean_axis_angle(Axes::Curvature);
    let covariance = mean_axis_angle(Axes::Covariance);
    println!(
        "mean angle to the principal directions: curvature axes {curvature:.2}°, covariance axes {covariance:.2}°"
    );
    assert!(
        curvature < 3.0,
        "curvature axes off by {curvature:.2}° on average"
    );
    // Random samples give covariance axes with no relation to the curvature
    // (uniform would be 22.5°): the option is not a no-op.
    assert!(
        covariance > 4.0 * curvature,
        "covariance {covariance:.2}° vs curvature {curvature:.2}°"
    );
}
