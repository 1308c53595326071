//! Octahedral normal encoding: error bound over many normals, poles and seams.

mod common;
use common::{Rng, angle_deg};
use octasplat_format::{decode_normal, encode_normal};

/// The bound the format promises (SPEC.md).
const SPEC_MAX_DEG: f64 = 0.5;
/// What 2 × 16-bit precise octahedral encoding actually achieves (≈ 0.003°);
/// a tighter check so that a regression that stays under 0.5° still shows.
const ACHIEVED_MAX_DEG: f64 = 0.01;

fn err_deg(n: [f64; 3]) -> f64 {
    let e = encode_normal(n.map(|c| c as f32));
    angle_deg(decode_normal(e), n)
}

fn special_normals() -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let t = 1.0 / 3f64.sqrt();
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                v.push([sx * t, sy * t, sz * t]); // octahedron face centres
                // Near the poles, tiny components of every sign.
                v.push([sx * 1e-7, sy * 1e-7, sz]);
                v.push([sx * 1e-4, sy * 3e-4, sz]);
            }
            v.push([sx, 0.0, 0.0]);
            v.push([0.0, sy, 0.0]);
            v.push([sx * s, sy * s, 0.0]); // equator = the fold seam
            v.push([sx * s, 0.0, sy * s]);
            v.push([0.0, sx * s, sy * s]);
        }
        v.push([0.0, 0.0, sx]);
        v.push([-0.0, -0.0, sx]);
    }
    // Just above and below the equator, all around it.
    for k in 0..3600 {
        let a = k as f64 * std::f64::consts::TAU / 3600.0;
        for z in [-1e-6, -1e-3, 0.0, 1e-3, 1e-6, -0.999_999, 0.999_999] {
            let r = (1.0f64 - z * z).sqrt();
            v.push([r * a.cos(), r * a.sin(), z]);
        }
    }
    v
}

#[test]
fn special_normals_within_bound() {
    let mut worst = 0.0f64;
    for n in special_normals() {
        let e = err_deg(n);
        assert!(
            e <= SPEC_MAX_DEG,
            "normal {n:?}: error {e}° > {SPEC_MAX_DEG}°"
        );
        worst = worst.max(e);
    }
    assert!(
        worst <= ACHIEVED_MAX_DEG,
        "worst special-case error {worst}°"
    );
    eprintln!("special normals: max error {worst:.5}°");
}

#[test]
fn random_normals_within_bound() {
    let mut rng = Rng(42);
    let mut worst = 0.0f64;
    for _ in 0..1_000_000 {
        let n = rng.unit();
        let e = err_deg(n);
        assert!(
            e <= SPEC_MAX_DEG,
            "normal {n:?}: error {e}° > {SPEC_MAX_DEG}°"
        );
        worst = worst.max(e);
    }
    assert!(worst <= ACHIEVED_MAX_DEG, "worst random error {worst}°");
    eprintln!("1e6 random normals: max error {worst:.5}°");
}

#[test]
fn every_code_decodes_to_a_unit_vector() {
    // Includes -32768 (clamped to -1) and the square's corners and edges.
    let codes = [i16::MIN, -32767, -20000, -1, 0, 1, 12345, 32766, 32767];
    for &a in &codes {
        for &b in &codes {
            let n = decode_normal([a, b]);
            let l = n.iter().map(|c| c * c).sum::<f32>().sqrt();
            assert!((l - 1.0).abs() < 1e-6, "code {a},{b} -> {n:?} (|n| = {l})");
            assert!(n.iter().all(|c| c.is_finite()));
        }
    }
    // Poles and an axis.
    assert_eq!(decode_normal([0, 0]), [0.0, 0.0, 1.0]);
    let down = decode_normal([32767, 32767]);
    assert!((down[2] + 1.0).abs() < 1e-6, "{down:?}");
    let x = decode_normal([32767, 0]);
    assert!((x[0] - 1.0).abs() < 1e-6, "{x:?}");
}

#[test]
fn unnormalized_and_degenerate_inputs() {
    // Length does not matter.
    let n = [3.0f64, -4.0, 12.0];
    let l = 13.0;
    let e1 = encode_normal(n.map(|c| c as f32));
    let e2 = encode_normal(n.map(|c| (c / l) as f32));
    assert_eq!(e1, e2);
    // Zero and NaN encode as +Z (the writer rejects them before this).
    assert_eq!(encode_normal([0.0; 3]), [0, 0]);
    assert_eq!(encode_normal([f32::NAN, 0.0, 1.0]), [0, 0]);
}
