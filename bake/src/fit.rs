//! Stage 5: cubic MLS lift, octagon extents ω1…ω4, the curved vertices and normals
//! (paper eqs. 2–5).

use crate::knn::Neighbours;
use crate::normals::{Frame, Kind, theta};
use octasplat_format::Splat;

/// Default neighbour count (see `bake/README.md`, "Measured choices").
pub const DEFAULT_K: usize = 16;
/// Default: the point itself enters the fit with weight 1 at height 0.
pub const DEFAULT_FIT_INCLUDES_CENTER: bool = true;
/// Default: the centre vertex stays at `r` (the paper's choice).
pub const DEFAULT_PROJECT_CENTER: bool = false;
/// Default lower bound of ω, in units of `h`.
pub const DEFAULT_OMEGA_MIN: f32 = 0.25;
/// Default upper bound of ω, in units of `h`.
pub const DEFAULT_OMEGA_MAX: f32 = 1.5;
/// Reciprocal condition estimate (of the equilibrated normal equations) below which a
/// degree is rejected and the next lower one tried.
pub const RCOND_MIN: f64 = 1e-8;
/// A fit whose lift at an octagon vertex exceeds this multiple of the largest ω is
/// rejected (a surface steeper than 60° against its own tangent plane is a bad fit).
pub const MAX_LIFT_RATIO: f64 = 1.7;

/// `tan 22.5° = √2 − 1`.
pub const S: f32 = std::f32::consts::SQRT_2 - 1.0;

/// Parameters of the fit stage.
#[derive(Clone, Copy, Debug)]
pub struct FitParams {
    /// Flat splats: no lift, the normal on all 9 vertices.
    pub flat: bool,
    /// `r` enters the fit.
    pub include_center: bool,
    /// Centre vertex projected onto the MLS surface.
    pub project_center: bool,
    /// ω bounds in units of h.
    pub omega_min: f32,
    /// ω upper bound in units of h.
    pub omega_max: f32,
}

/// What happened while fitting one splat.
#[derive(Clone, Copy, Debug, Default)]
pub struct FitInfo {
    /// Polynomial degree used (3, 2, 1, or 0 = flat).
    pub degree: u8,
    /// Degrees rejected for conditioning.
    pub ill_conditioned: u8,
    /// Degrees rejected for an excessive lift.
    pub lift_rejected: u8,
    /// Sectors with no neighbour.
    pub empty_sectors: u8,
    /// ω values raised to the lower bound.
    pub clamped_min: u8,
    /// ω values lowered to the upper bound.
    pub clamped_max: u8,
    /// The result had a non-finite value and was replaced by a flat splat.
    pub repaired: bool,
}

/// A bivariate polynomial of degree ≤ 3 in h-scaled coordinates; coefficient order
/// `1, u, v, u², uv, v², u³, u²v, uv², v³`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Poly(pub [f64; 10]);

impl Poly {
    fn basis(u: f64, v: f64) -> [f64; 10] {
        [
            1.0,
            u,
            v,
            u * u,
            u * v,
            v * v,
            u * u * u,
            u * u * v,
            u * v * v,
            v * v * v,
        ]
    }
    /// Value at `(u, v)`.
    pub fn eval(&self, u: f64, v: f64) -> f64 {
        Self::basis(u, v)
            .iter()
            .zip(&self.0)
            .map(|(a, b)| a * b)
            .sum()
    }
    /// Gradient `(∂p/∂u, ∂p/∂v)` at `(u, v)`.
    pub fn grad(&self, u: f64, v: f64) -> (f64, f64) {
        let c = &self.0;
        let pu = c[1]
            + 2.0 * c[3] * u
            + c[4] * v
            + 3.0 * c[6] * u * u
            + 2.0 * c[7] * u * v
            + c[8] * v * v;
        let pv = c[2]
            + c[4] * u
            + 2.0 * c[5] * v
            + c[7] * u * u
            + 2.0 * c[8] * u * v
            + 3.0 * c[9] * v * v;
        (pu, pv)
    }
}

/// Coefficients per degree.
const NCOEF: [usize; 4] = [1, 3, 6, 10];

/// Weighted least squares of degree `deg` on h-scaled samples `(u, v, f, w)`.
/// Returns `None` when the equilibrated normal equations are not positive definite
/// or their reciprocal condition estimate is below [`RCOND_MIN`].
pub fn solve_ls(samples: &[[f64; 4]], deg: usize) -> Option<Poly> {
    let m = NCOEF[deg];
    if samples.len() < m {
        return None;
    }
    let mut a = [[0f64; 10]; 10];
    let mut b = [0f64; 10];
    for s in samples {
        let phi = Poly::basis(s[0], s[1]);
        for r in 0..m {
            let wr = s[3] * phi[r];
            b[r] += wr * s[2];
            for c in r..m {
                a[r][c] += wr * phi[c];
            }
        }
    }
    // Jacobi equilibration: unit diagonal, so the pivots measure conditioning.
    let mut d = [0f64; 10];
    for r in 0..m {
        if !(a[r][r] > 0.0) {
            return None;
        }
        d[r] = 1.0 / a[r][r].sqrt();
    }
    for r in 0..m {
        for c in r..m {
            a[r][c] *= d[r] * d[c];
            a[c][r] = a[r][c];
        }
        b[r] *= d[r];
    }
    // Cholesky, in place (lower triangle).
    let mut lmin = f64::INFINITY;
    let mut lmax = 0f64;
    for j in 0..m {
        let mut s = a[j][j];
        for t in 0..j {
            s -= a[j][t] * a[j][t];
        }
        if !(s > 0.0) {
            return None;
        }
        let l = s.sqrt();
        lmin = lmin.min(l);
        lmax = lmax.max(l);
        a[j][j] = l;
        for i in j + 1..m {
            let mut s = a[i][j];
            for t in 0..j {
                s -= a[i][t] * a[j][t];
            }
            a[i][j] = s / l;
        }
    }
    if (lmin / lmax).powi(2) < RCOND_MIN {
        return None;
    }
    let mut y = [0f64; 10];
    for i in 0..m {
        let mut s = b[i];
        for t in 0..i {
            s -= a[i][t] * y[t];
        }
        y[i] = s / a[i][i];
    }
    let mut x = [0f64; 10];
    for i in (0..m).rev() {
        let mut s = y[i];
        for t in i + 1..m {
            s -= a[t][i] * x[t];
        }
        x[i] = s / a[i][i];
    }
    let mut c = [0f64; 10];
    for i in 0..m {
        c[i] = x[i] * d[i];
    }
    c.iter().all(|v| v.is_finite()).then_some(Poly(c))
}

/// The octagon ring in local plane coordinates (paper eq. 4, corrected), CCW seen from +n.
pub fn ring(w: [f32; 4]) -> [[f32; 2]; 8] {
    let [w1, w2, w3, w4] = w;
    [
        [w1, -S * w4],
        [w1, S * w2],
        [S * w1, w2],
        [-S * w3, w2],
        [-w3, S * w2],
        [-w3, -S * w4],
        [-S * w3, -w4],
        [S * w1, -w4],
    ]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(v: [f64; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [(v[0] / l) as f32, (v[1] / l) as f32, (v[2] / l) as f32]
}

/// Bake one splat. `flip`: the oriented normal is `−frame.n` (κ2 flips with it).
pub fn splat_of(
    pos: &[[f32; 3]],
    nb: &Neighbours,
    frame: &Frame,
    flip: bool,
    i: usize,
    p: &FitParams,
) -> (Splat, FitInfo) {
    let mut info = FitInfo::default();
    let r = pos[i];
    let h = nb.h[i] as f64;
    let n = if flip {
        [-frame.n[0], -frame.n[1], -frame.n[2]]
    } else {
        frame.n
    };
    let k1 = frame.k1;
    let k2 = cross(n, k1);
    let r64 = [r[0] as f64, r[1] as f64, r[2] as f64];
    // Local samples: (x, y) in the tangent plane, f the height, w the weight (unscaled).
    let mut samples = [[0f64; 4]; 65];
    let mut m = 0;
    // Sector nearest neighbours: extent along the sector's axis.
    let mut omega = [f32::NAN; 4];
    for (j, d) in nb.of(i).take(64) {
        let q = pos[j];
        let dv = [
            q[0] as f64 - r64[0],
            q[1] as f64 - r64[1],
            q[2] as f64 - r64[2],
        ];
        let x = dv[0] * k1[0] as f64 + dv[1] * k1[1] as f64 + dv[2] * k1[2] as f64;
        let y = dv[0] * k2[0] as f64 + dv[1] * k2[1] as f64 + dv[2] * k2[2] as f64;
        let f = dv[0] * n[0] as f64 + dv[1] * n[1] as f64 + dv[2] * n[2] as f64;
        samples[m] = [x / h, y / h, f / h, theta(d as f64, h)];
        m += 1;
        // Sectors of 90° centred on +κ1, +κ2, −κ1, −κ2; lists are nearest first.
        let (sector, ext) = if x.abs() >= y.abs() {
            (if x > 0.0 { 0 } else { 2 }, x.abs())
        } else {
            (if y > 0.0 { 1 } else { 3 }, y.abs())
        };
        if ext > 0.0 && omega[sector].is_nan() {
            omega[sector] = ext as f32;
        }
    }
    if p.include_center {
        samples[m] = [0.0, 0.0, 0.0, 1.0];
        m += 1;
    }
    let samples = &samples[..m];
    let hf = h as f32;
    let (lo, hi) = (p.omega_min * hf, p.omega_max * hf);
    // Empty sector (scan border, hole): the smallest ω of the other sectors, so a
    // border splat reaches about as far outwards as its tightest neighbour spacing.
    let fill = omega
        .iter()
        .filter(|w| !w.is_nan())
        .fold(f32::INFINITY, |a, &b| a.min(b));
    let fill = if fill.is_finite() { fill } else { 0.5 * hf };
    for w in &mut omega {
        if w.is_nan() {
            info.empty_sectors += 1;
            *w = fill;
        }
        if *w < lo {
            info.clamped_min += 1;
            *w = lo;
        } else if *w > hi {
            info.clamped_max += 1;
            *w = hi;
        }
    }
    let ring2 = ring(omega);
    let wmax = omega.iter().fold(0f32, |a, &b| a.max(b)) as f64;

    // The polynomial: highest degree that is well conditioned and has a sane lift.
    let mut poly = Poly::default();
    info.degree = 0;
    if !p.flat && frame.kind == Kind::Surface {
        for deg in (1..=3usize).rev() {
            match solve_ls(samples, deg) {
                None => info.ill_conditioned += 1,
                Some(c) => {
                    let c0 = c.eval(0.0, 0.0);
                    let ok = ring2.iter().all(|x| {
                        let lift = h * (c.eval(x[0] as f64 / h, x[1] as f64 / h) - c0);
                        lift.abs() <= MAX_LIFT_RATIO * wmax
                    });
                    if ok {
                        poly = c;
                        info.degree = deg as u8;
                        break;
                    }
                    info.lift_rejected += 1;
                }
            }
        }
    }
    let c0 = poly.eval(0.0, 0.0);
    let to_world = |x: f64, y: f64, z: f64| {
        [
            (r64[0] + x * k1[0] as f64 + y * k2[0] as f64 + z * n[0] as f64) as f32,
            (r64[1] + x * k1[1] as f64 + y * k2[1] as f64 + z * n[1] as f64) as f32,
            (r64[2] + x * k1[2] as f64 + y * k2[2] as f64 + z * n[2] as f64) as f32,
        ]
    };
    let normal_at = |u: f64, v: f64| {
        let (pu, pv) = poly.grad(u, v);
        normalize([
            -pu * k1[0] as f64 - pv * k2[0] as f64 + n[0] as f64,
            -pu * k1[1] as f64 - pv * k2[1] as f64 + n[1] as f64,
            -pu * k1[2] as f64 - pv * k2[2] as f64 + n[2] as f64,
        ])
    };
    let mut s = Splat::default();
    s.positions[0] = if p.project_center {
        to_world(0.0, 0.0, h * c0)
    } else {
        r
    };
    s.normals[0] = normal_at(0.0, 0.0);
    for (t, x) in ring2.iter().enumerate() {
        let (u, v) = (x[0] as f64 / h, x[1] as f64 / h);
        let lift = h * (poly.eval(u, v) - c0);
        s.positions[t + 1] = to_world(x[0] as f64, x[1] as f64, lift);
        s.normals[t + 1] = normal_at(u, v);
    }
    let finite = s
        .positions
        .iter()
        .chain(&s.normals)
        .all(|v| v.iter().all(|c| c.is_finite()));
    if !finite {
        // Never NaN in the output: a flat octagon of half-h extents in a valid frame.
        info.repaired = true;
        info.degree = 0;
        let (n, k1, k2) = if n.iter().chain(&k1).all(|c| c.is_finite()) {
            (n, k1, k2)
        } else {
            ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        };
        let w = if hf.is_finite() && hf > 0.0 {
            0.5 * hf
        } else {
            1e-6
        };
        s.positions[0] = r;
        s.normals = [n; 9];
        for (t, x) in ring([w; 4]).iter().enumerate() {
            for a in 0..3 {
                s.positions[t + 1][a] = r[a] + x[0] * k1[a] + x[1] * k2[a];
            }
        }
    }
    (s, info)
}
