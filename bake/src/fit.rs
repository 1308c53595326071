//! Stage 5: cubic MLS lift, octagon extents ω1…ω4, the curved vertices and normals
//! (paper eqs. 2–5).

use crate::knn::Neighbours;
use crate::normals::{Frame, Kind, theta};
use octasplat_format::{Splat, ring};

/// Default neighbour count (see `bake/README.md`, "Measured choices", and
/// QUALITY.md): 24, not 16. At k 16 about a sixth of the bunny's points can only
/// support a linear fit under AICc, and those splats show as dark specks among
/// their curved neighbours; k 24 removes the specks and scores better against the
/// mesh on every scan measured (bunny +0.7 dB, Igea +1.1 dB) for ~1.5x bake time.
pub const DEFAULT_K: usize = 24;
/// Default: the point itself enters the fit with weight 1 at height 0.
pub const DEFAULT_FIT_INCLUDES_CENTER: bool = true;
/// Default: the splat is moved onto the MLS surface (centre `r + p(x0)·n`, ring
/// `r + x + p(x)·n`) instead of passing through `r`. Measured on a noisy sphere
/// (`measure_center_projection`): mean distance to the true surface drops from 0.079 to
/// 0.031 spacings (centre) and 0.083 to 0.036 (ring) at noise 0.1, 0.25 → 0.11 at 0.3;
/// identical on clean data.
pub const DEFAULT_PROJECT_CENTER: bool = true;
/// Default: the degree is chosen by AICc (see `bake/README.md`, "Measured choices").
pub const DEFAULT_SELECT_DEGREE: bool = true;
/// Default lower bound of ω, in units of `h`.
pub const DEFAULT_OMEGA_MIN: f32 = 0.25;
/// Default upper bound of ω, in units of `h`.
pub const DEFAULT_OMEGA_MAX: f32 = 3.0;
/// Reciprocal condition estimate (of the equilibrated normal equations) below which a
/// degree is rejected and the next lower one tried.
pub const RCOND_MIN: f64 = 1e-8;
/// A fit whose lift at an octagon vertex exceeds this multiple of the largest ω is
/// rejected (a surface steeper than 60° against its own tangent plane is a bad fit).
pub const MAX_LIFT_RATIO: f64 = 1.7;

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
    /// Choose the degree (cubic, quadratic, linear) by AICc instead of always the highest
    /// that is well conditioned.
    pub select_degree: bool,
    /// Splat axes from the principal directions of a quadratic fitted in the covariance
    /// frame (the surface's own curvature directions) instead of the covariance's
    /// eigenvectors (the paper, which calls them approximately the curvature directions).
    pub curvature_axes: bool,
    /// Width of the fit's Gaussian weight as a multiple of `h` (1: the paper's).
    pub weight_width: f32,
}

/// Rotate the tangent axes `(k1, k2)` onto the principal curvature directions of a
/// weighted quadratic fitted to the neighbours in that frame. `None` when the
/// quadratic cannot be fitted or is umbilic (no preferred direction).
fn curvature_frame(
    pos: &[[f32; 3]],
    nb: &Neighbours,
    i: usize,
    h: f64,
    n: [f32; 3],
    k1: [f32; 3],
    k2: [f32; 3],
) -> Option<([f32; 3], [f32; 3])> {
    let r = pos[i];
    let mut samples = [[0f64; 4]; 65];
    let mut m = 0;
    for (j, d) in nb.of(i).take(64) {
        let q = pos[j];
        let dv = [0, 1, 2].map(|a| q[a] as f64 - r[a] as f64);
        let dot = |v: [f32; 3]| dv[0] * v[0] as f64 + dv[1] * v[1] as f64 + dv[2] * v[2] as f64;
        samples[m] = [dot(k1) / h, dot(k2) / h, dot(n) / h, theta(d as f64, h)];
        m += 1;
    }
    samples[m] = [0.0, 0.0, 0.0, 1.0];
    m += 1;
    if m < NCOEF[2] + 1 {
        return None;
    }
    let (a, b) = normal_equations(&samples[..m]);
    let c = solve_degree(&a, &b, 2)?.0;
    // Quadratic form c3 u² + c4 uv + c5 v²: its eigenvectors are at φ and φ + 90°.
    let (diff, off) = (c[3] - c[5], c[4]);
    if (diff * diff + off * off).sqrt() <= 1e-3 * (c[3].abs() + c[5].abs()) + 1e-12 {
        return None;
    }
    let phi = 0.5 * off.atan2(diff);
    let (cs, sn) = (phi.cos() as f32, phi.sin() as f32);
    let nk1 = [0, 1, 2].map(|a| cs * k1[a] + sn * k2[a]);
    let nk2 = cross(n, nk1);
    Some((nk1, nk2))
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
    /// Viewpoint orientation: the fitted centre normal faced away from the viewpoint,
    /// so the splat was fitted again in the flipped frame.
    pub viewpoint_flipped: bool,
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

/// Weighted normal equations of the full cubic on h-scaled samples `(u, v, f, w)`
/// (upper triangle filled). The basis is ordered by degree, so the leading
/// `m × m` block is the system of every lower degree.
pub fn normal_equations(samples: &[[f64; 4]]) -> ([[f64; 10]; 10], [f64; 10]) {
    let mut a = [[0f64; 10]; 10];
    let mut b = [0f64; 10];
    for s in samples {
        let phi = Poly::basis(s[0], s[1]);
        for r in 0..10 {
            let wr = s[3] * phi[r];
            b[r] += wr * s[2];
            for c in r..10 {
                a[r][c] += wr * phi[c];
            }
        }
    }
    (a, b)
}

/// Solve the leading block of degree `deg` of the normal equations. Returns `None`
/// when the equilibrated system is not positive definite or its reciprocal
/// condition estimate is below [`RCOND_MIN`].
pub fn solve_degree(a: &[[f64; 10]; 10], b: &[f64; 10], deg: usize) -> Option<Poly> {
    let m = NCOEF[deg];
    let mut a = *a;
    let mut b = *b;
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

/// Weighted least squares of degree `deg` (see [`normal_equations`], [`solve_degree`]).
pub fn solve_ls(samples: &[[f64; 4]], deg: usize) -> Option<Poly> {
    if samples.len() < NCOEF[deg] {
        return None;
    }
    let (a, b) = normal_equations(samples);
    solve_degree(&a, &b, deg)
}

/// Small-sample Akaike criterion of a fit: `n ln(RSS/Σw) + 2p + 2p(p+1)/(n−p−1)`, with
/// `n` the number of samples and the weighted residual floored at f32 resolution
/// (so exact data, e.g. a plane, picks the simplest model). Lower is better.
pub fn aicc(samples: &[[f64; 4]], c: &Poly, deg: usize) -> f64 {
    let p = NCOEF[deg] as f64;
    let n = samples.len() as f64;
    if n - p - 1.0 <= 0.0 {
        return f64::INFINITY;
    }
    let (mut rss, mut ws) = (0f64, 0f64);
    for s in samples {
        let e = c.eval(s[0], s[1]) - s[2];
        rss += s[3] * e * e;
        ws += s[3];
    }
    let mse = (rss / ws).max(1e-14);
    n * mse.ln() + 2.0 * p + 2.0 * p * (p + 1.0) / (n - p - 1.0)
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
    let axes = splat_axes(pos, nb, frame, flip, i, h, p);
    let (samples, m, omega) = local_samples(pos, nb, i, h, axes, p.include_center, p.weight_width);
    let samples = &samples[..m];
    let omega = clamp_extents(omega, h as f32, p, &mut info);
    let ring2 = ring(omega);
    let wmax = omega.iter().fold(0f32, |a, &b| a.max(b)) as f64;
    // The polynomial: highest degree that is well conditioned and has a sane lift.
    info.degree = 0;
    let poly = if !p.flat && frame.kind == Kind::Surface {
        fit_poly(samples, &ring2, h, wmax, p, &mut info)
    } else {
        Poly::default()
    };
    let s = lifted_splat(r, h, axes, omega, &ring2, &poly, p.project_center);
    let s = repaired(s, r, h as f32, axes, &mut info);
    debug_assert!(s.invalid().is_none(), "{:?}: {s:?}", s.invalid());
    (s, info)
}

/// The frame `(n, κ1, κ2)` splat `i` is fitted in and stored with: the oriented
/// normal, κ1 from the frame (or the principal curvature direction with
/// `curvature_axes`), made orthonormal and right-handed to f32 precision (κ1
/// re-projected off n in f64, κ2 = n × κ1).
fn splat_axes(
    pos: &[[f32; 3]],
    nb: &Neighbours,
    frame: &Frame,
    flip: bool,
    i: usize,
    h: f64,
    p: &FitParams,
) -> ([f32; 3], [f32; 3], [f32; 3]) {
    let n = if flip {
        [-frame.n[0], -frame.n[1], -frame.n[2]]
    } else {
        frame.n
    };
    let (k1, k2) = (frame.k1, cross(n, frame.k1));
    let k1 = if p.curvature_axes && !p.flat && frame.kind == Kind::Surface {
        curvature_frame(pos, nb, i, h, n, k1, k2).map_or(k1, |f| f.0)
    } else {
        k1
    };
    orthonormal(n, k1)
}

/// The local samples of point `i` in its frame `(n, κ1, κ2)` — `(x, y)` in the
/// tangent plane, `f` the height (all over `h`), `w` the weight (unscaled); with
/// `include_center` the point itself last — how many there are, and the extent of
/// each 90° sector (centred on +κ1, +κ2, −κ1, −κ2) along its axis: its nearest
/// neighbour's, NaN for an empty sector.
fn local_samples(
    pos: &[[f32; 3]],
    nb: &Neighbours,
    i: usize,
    h: f64,
    (n, k1, k2): ([f32; 3], [f32; 3], [f32; 3]),
    include_center: bool,
    width: f32,
) -> ([[f64; 4]; 65], usize, [f32; 4]) {
    let r = pos[i];
    let r64 = [r[0] as f64, r[1] as f64, r[2] as f64];
    let mut samples = [[0f64; 4]; 65];
    let mut m = 0;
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
        samples[m] = [x / h, y / h, f / h, theta(d as f64, h * f64::from(width))];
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
    if include_center {
        samples[m] = [0.0, 0.0, 0.0, 1.0];
        m += 1;
    }
    (samples, m, omega)
}

/// The sector extents `omega` filled and clamped to `[omega_min, omega_max]·hf`
/// (counted in `info`). An empty sector (scan border, hole) takes the smallest ω of
/// the other sectors, so a border splat reaches about as far outwards as its
/// tightest neighbour spacing.
fn clamp_extents(mut omega: [f32; 4], hf: f32, p: &FitParams, info: &mut FitInfo) -> [f32; 4] {
    let (lo, hi) = (p.omega_min * hf, p.omega_max * hf);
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
    omega
}

/// The height polynomial of a surface splat: of the highest degree (3 down to 1)
/// that is well conditioned and lifts no ring vertex (nor, with `project_center`,
/// the centre) beyond [`MAX_LIFT_RATIO`] of the largest extent `wmax`; with
/// `select_degree` the one of the best [`aicc`] among those. Sets `info.degree`
/// (left as it is when none fits) and counts the rejections.
fn fit_poly(
    samples: &[[f64; 4]],
    ring2: &[[f32; 2]],
    h: f64,
    wmax: f64,
    p: &FitParams,
    info: &mut FitInfo,
) -> Poly {
    let mut poly = Poly::default();
    let (a, b) = normal_equations(samples);
    let mut best = f64::INFINITY;
    for deg in (1..=3usize).rev() {
        if samples.len() < NCOEF[deg] {
            info.ill_conditioned += 1;
            continue;
        }
        match solve_degree(&a, &b, deg) {
            None => info.ill_conditioned += 1,
            Some(c) => {
                let c0 = c.eval(0.0, 0.0);
                // The projected centre must stay within the splat's own extent too.
                let ok = (!p.project_center || (h * c0).abs() <= wmax)
                    && ring2.iter().all(|x| {
                        let lift = h * (c.eval(x[0] as f64 / h, x[1] as f64 / h) - c0);
                        lift.abs() <= MAX_LIFT_RATIO * wmax
                    });
                if !ok {
                    info.lift_rejected += 1;
                    continue;
                }
                if !p.select_degree {
                    poly = c;
                    info.degree = deg as u8;
                    break;
                }
                let score = aicc(samples, &c, deg);
                if score < best {
                    best = score;
                    poly = c;
                    info.degree = deg as u8;
                }
            }
        }
    }
    poly
}

/// The splat of point `r` in its frame with extents `omega` (ring vertices `ring2`)
/// lifted by `poly`, and its normals.
fn lifted_splat(
    r: [f32; 3],
    h: f64,
    (n, k1, k2): ([f32; 3], [f32; 3], [f32; 3]),
    omega: [f32; 4],
    ring2: &[[f32; 2]],
    poly: &Poly,
    project_center: bool,
) -> Splat {
    let c0 = poly.eval(0.0, 0.0);
    let normal_at = |u: f64, v: f64| {
        let (pu, pv) = poly.grad(u, v);
        normalize([
            -pu * k1[0] as f64 - pv * k2[0] as f64 + n[0] as f64,
            -pu * k1[1] as f64 - pv * k2[1] as f64 + n[1] as f64,
            -pu * k1[2] as f64 - pv * k2[2] as f64 + n[2] as f64,
        ])
    };
    // Centre: on the MLS surface (`r + h·p(0)·n`) or through `r` (the paper). The ring
    // vertex at (x, y) is `r + x·κ1 + y·κ2 + h·(p(x/h, y/h) − base)·n` with base 0
    // (projected) or p(0) (through r): either way its lift above the centre is
    // `h·(p(u, v) − p(0))`.
    let centre = if project_center {
        let r64 = [r[0] as f64, r[1] as f64, r[2] as f64];
        let z = h * c0;
        [0, 1, 2].map(|a| (r64[a] + z * n[a] as f64) as f32)
    } else {
        r
    };
    let mut s = Splat {
        centre,
        frame: [k1, k2, n],
        omega,
        ..Splat::default()
    };
    s.normals[0] = normal_at(0.0, 0.0);
    for (t, x) in ring2.iter().enumerate() {
        let (u, v) = (x[0] as f64 / h, x[1] as f64 / h);
        s.lift[t] = (h * (poly.eval(u, v) - c0)) as f32;
        s.normals[t + 1] = normal_at(u, v);
    }
    s
}

/// `s`, or where any of its numbers is not finite (never NaN in the output) a flat
/// octagon of half-`hf` extents at `r` in a valid frame (`axes` if finite), marked
/// repaired in `info`.
fn repaired(
    s: Splat,
    r: [f32; 3],
    hf: f32,
    (n, k1, k2): ([f32; 3], [f32; 3], [f32; 3]),
    info: &mut FitInfo,
) -> Splat {
    let finite = s
        .centre
        .iter()
        .chain(s.frame.iter().flatten())
        .chain(&s.omega)
        .chain(&s.lift)
        .chain(s.normals.iter().flatten())
        .all(|c| c.is_finite());
    if finite {
        return s;
    }
    info.repaired = true;
    info.degree = 0;
    let (n, k1, k2) = if n.iter().chain(&k1).chain(&k2).all(|c| c.is_finite()) {
        (n, k1, k2)
    } else {
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    };
    let w = if hf.is_finite() && hf > 0.0 {
        0.5 * hf
    } else {
        1e-6
    };
    Splat {
        centre: r,
        frame: [k1, k2, n],
        omega: [w; 4],
        lift: [0.0; 8],
        normals: [n; 9],
    }
}

/// `(n, κ1, κ2)`: `n` normalized, `κ1` made perpendicular to it and normalized,
/// `κ2 = n × κ1` (so `κ1 × κ2 = n`), computed in f64. A `κ1` (nearly) parallel to
/// `n` is replaced by any perpendicular axis. Non-finite input stays non-finite.
pub fn orthonormal(n: [f32; 3], k1: [f32; 3]) -> ([f32; 3], [f32; 3], [f32; 3]) {
    let n64 = n.map(f64::from);
    let ln = (n64[0] * n64[0] + n64[1] * n64[1] + n64[2] * n64[2]).sqrt();
    let n64 = n64.map(|c| c / ln);
    let proj = |t: [f64; 3]| {
        let d = t[0] * n64[0] + t[1] * n64[1] + t[2] * n64[2];
        let v = [t[0] - d * n64[0], t[1] - d * n64[1], t[2] - d * n64[2]];
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        (v.map(|c| c / l), l)
    };
    let (mut t, l) = proj(k1.map(f64::from));
    if !(l > 1e-6) && l.is_finite() {
        let alt = if n64[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        t = proj(alt).0;
    }
    let k2 = [
        n64[1] * t[2] - n64[2] * t[1],
        n64[2] * t[0] - n64[0] * t[2],
        n64[0] * t[1] - n64[1] * t[0],
    ];
    (
        n64.map(|c| c as f32),
        t.map(|c| c as f32),
        k2.map(|c| c as f32),
    )
}

/// The same octagon seen from the other side: the frame `[κ1, −κ2, −n]`, so ω2 and ω4
/// swap, ring vertex `j` becomes `(1 − j) mod 8` with its lift negated, and every
/// normal is negated. Exact: [`splat_of`] with the opposite `flip` gives these very
/// bits (every step of the fit is odd or even in `y` and `n`), which the tiled bake
/// relies on to flip whole pieces of surface after the fit.
pub fn flipped(s: &Splat) -> Splat {
    let [k1, k2, n] = s.frame;
    let neg = |v: [f32; 3]| [-v[0], -v[1], -v[2]];
    let sigma = |j: usize| (9 - j) % 8;
    let mut out = Splat {
        centre: s.centre,
        frame: [k1, neg(k2), neg(n)],
        omega: [s.omega[0], s.omega[3], s.omega[2], s.omega[1]],
        ..*s
    };
    out.normals[0] = neg(s.normals[0]);
    for j in 0..8 {
        out.lift[j] = -s.lift[sigma(j)];
        out.normals[j + 1] = neg(s.normals[sigma(j) + 1]);
    }
    out
}
