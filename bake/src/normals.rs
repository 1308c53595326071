//! Stage 3: Gaussian-weighted covariance, normal and principal axes (paper eq. 1).

use crate::knn::Neighbours;
use nalgebra::{Matrix3, SymmetricEigen};
use rayon::prelude::*;

/// Default covariance centre. `false`: at the point itself, as the paper writes.
/// See `bake/README.md` ("Measured choices") for the measurement behind it.
pub const DEFAULT_CENTROID: bool = true;

/// `λ_mid / λ_max` below this: the neighbourhood is (nearly) collinear, its normal
/// is not determined by the data.
pub const COLLINEAR_RATIO: f64 = 1e-4;

/// What the covariance said about a neighbourhood.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Kind {
    /// A surface patch: the normal is reliable.
    #[default]
    Surface = 0,
    /// Neighbours on a line: the normal is an arbitrary perpendicular of the line.
    Collinear = 1,
    /// All weight at the point (neighbours coincident or all at zero weight).
    Coincident = 2,
}

/// A point's local frame before orientation (`κ2 = n × κ1` is derived when needed).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Frame {
    /// Unit normal (eigenvector of the smallest eigenvalue).
    pub n: [f32; 3],
    /// Unit first axis (eigenvector of the largest eigenvalue).
    pub k1: [f32; 3],
    /// Degenerate or not.
    pub kind: Kind,
}

/// Gaussian weight `θ(d) = exp(−d²/h²)`.
#[inline]
pub fn theta(d: f64, h: f64) -> f64 {
    (-(d * d) / (h * h)).exp()
}

/// The frame of point `i`. `centroid`: centre the covariance at the weighted
/// centroid (including `r` with weight 1) rather than at `r`.
pub fn frame_of(pos: &[[f32; 3]], nb: &Neighbours, i: usize, centroid: bool) -> Frame {
    let r = pos[i];
    let h = nb.h[i] as f64;
    let fallback = Frame {
        n: [0.0, 0.0, 1.0],
        k1: [1.0, 0.0, 0.0],
        kind: Kind::Coincident,
    };
    if h <= 0.0 || !h.is_finite() {
        return fallback;
    }
    let mut ds: [[f64; 3]; 64] = [[0.0; 3]; 64];
    let mut ws = [0f64; 64];
    let mut m = 0;
    for (j, d) in nb.of(i).take(64) {
        let p = pos[j];
        ds[m] = [
            (p[0] - r[0]) as f64,
            (p[1] - r[1]) as f64,
            (p[2] - r[2]) as f64,
        ];
        ws[m] = theta(d as f64, h);
        m += 1;
    }
    let mut c = [0f64; 3];
    if centroid {
        // r itself is part of the neighbourhood with weight θ(0) = 1 at offset 0.
        let mut wsum = 1.0;
        for t in 0..m {
            for a in 0..3 {
                c[a] += ws[t] * ds[t][a];
            }
            wsum += ws[t];
        }
        for v in &mut c {
            *v /= wsum;
        }
    }
    let mut cov = Matrix3::<f64>::zeros();
    let mut wtot = 0.0;
    for t in 0..m {
        let d = [ds[t][0] - c[0], ds[t][1] - c[1], ds[t][2] - c[2]];
        for a in 0..3 {
            for b in a..3 {
                cov[(a, b)] += ws[t] * d[a] * d[b];
            }
        }
        wtot += ws[t];
    }
    if centroid {
        for a in 0..3 {
            for b in a..3 {
                cov[(a, b)] += c[a] * c[b];
            }
        }
    }
    for a in 0..3 {
        for b in 0..a {
            cov[(a, b)] = cov[(b, a)];
        }
    }
    let scale = h * h * wtot;
    if !(scale > 0.0) || m < 2 {
        return fallback;
    }
    let eig = SymmetricEigen::new(cov / scale);
    let mut ord = [0usize, 1, 2];
    ord.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (l0, l1, l2) = (
        eig.eigenvalues[ord[0]],
        eig.eigenvalues[ord[1]],
        eig.eigenvalues[ord[2]],
    );
    let _ = l0;
    let col = |c: usize| {
        let v = eig.eigenvectors.column(c);
        let len = v.norm();
        [
            (v[0] / len) as f32,
            (v[1] / len) as f32,
            (v[2] / len) as f32,
        ]
    };
    if !(l2 > 1e-12) || !l2.is_finite() {
        return fallback;
    }
    let n = col(ord[0]);
    let k1 = col(ord[2]);
    if n.iter().chain(&k1).any(|v| !v.is_finite()) {
        return fallback;
    }
    let kind = if l1 < COLLINEAR_RATIO * l2 {
        Kind::Collinear
    } else {
        Kind::Surface
    };
    Frame { n, k1, kind }
}

/// The frames of every point (outliers get a default frame and are never used).
pub fn frames(
    pos: &[[f32; 3]],
    nb: &Neighbours,
    centroid: bool,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<Frame> {
    let mut out = vec![Frame::default(); pos.len()];
    const BLOCK: usize = 4096;
    out.par_chunks_mut(BLOCK)
        .enumerate()
        .for_each(|(b, chunk)| {
            for (t, f) in chunk.iter_mut().enumerate() {
                let i = b * BLOCK + t;
                if !nb.outlier[i] {
                    *f = frame_of(pos, nb, i, centroid);
                }
            }
            progress(chunk.len() as u64);
        });
    out
}
