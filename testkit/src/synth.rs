//! Synthetic analytic surfaces (sphere, torus, plane) for the tests and the benches:
//! deterministic samples with known normals and distance functions.

pub use crate::rng::Rng;
use octasplat_bake::io::PointCloud;

/// An analytic surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    /// Sphere of `radius` at the origin.
    Sphere {
        /// Radius.
        radius: f64,
    },
    /// Torus around the z axis: `major` radius of the tube's centre circle, `minor` tube radius.
    Torus {
        /// Distance from the centre to the tube's centre.
        major: f64,
        /// Tube radius.
        minor: f64,
    },
    /// The plane z = 0, square `[-half, half]²`.
    Plane {
        /// Half side.
        half: f64,
    },
}

impl Surface {
    /// Signed distance (positive outside / above).
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        match *self {
            Surface::Sphere { radius } => norm(p) - radius,
            Surface::Torus { major, minor } => {
                let q = (p[0] * p[0] + p[1] * p[1]).sqrt() - major;
                (q * q + p[2] * p[2]).sqrt() - minor
            }
            Surface::Plane { .. } => p[2],
        }
    }
    /// Outward unit normal at (or near) `p`.
    pub fn normal(&self, p: [f64; 3]) -> [f64; 3] {
        match *self {
            Surface::Sphere { .. } => unit(p),
            Surface::Torus { major, .. } => {
                let rho = (p[0] * p[0] + p[1] * p[1]).sqrt().max(1e-300);
                let c = [p[0] / rho * major, p[1] / rho * major, 0.0];
                unit([p[0] - c[0], p[1] - c[1], p[2] - c[2]])
            }
            Surface::Plane { .. } => [0.0, 0.0, 1.0],
        }
    }
    /// Surface area.
    pub fn area(&self) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Surface::Sphere { radius } => 4.0 * PI * radius * radius,
            Surface::Torus { major, minor } => 4.0 * PI * PI * major * minor,
            Surface::Plane { half } => 4.0 * half * half,
        }
    }
    /// One uniformly distributed surface point.
    fn sample(&self, rng: &mut Rng) -> [f64; 3] {
        match *self {
            Surface::Sphere { radius } => {
                let v = unit([rng.normal(), rng.normal(), rng.normal()]);
                [v[0] * radius, v[1] * radius, v[2] * radius]
            }
            Surface::Torus { major, minor } => loop {
                // Area element ∝ (major + minor cos φ): rejection sampling.
                let th = rng.uniform() * std::f64::consts::TAU;
                let ph = rng.uniform() * std::f64::consts::TAU;
                if rng.uniform() * (major + minor) <= major + minor * ph.cos() {
                    let rr = major + minor * ph.cos();
                    break [rr * th.cos(), rr * th.sin(), minor * ph.sin()];
                }
            },
            Surface::Plane { half } => [
                (rng.uniform() * 2.0 - 1.0) * half,
                (rng.uniform() * 2.0 - 1.0) * half,
                0.0,
            ],
        }
    }
}

/// A synthetic cloud with its ground truth.
#[derive(Clone, Debug)]
pub struct Synthetic {
    /// The points.
    pub cloud: PointCloud,
    /// The surface they were sampled from.
    pub surface: Surface,
    /// Mean spacing `sqrt(area / n)` at the mean density.
    pub spacing: f64,
}

/// Sampling options.
#[derive(Clone, Copy, Debug)]
pub struct Sampling {
    /// Number of points.
    pub n: usize,
    /// Density ratio between the densest and sparsest part (1 = uniform), varying linearly
    /// along x across the surface's extent.
    pub density_ratio: f64,
    /// Normal noise standard deviation as a fraction of the mean spacing.
    pub noise: f64,
    /// Seed.
    pub seed: u64,
}

impl Default for Sampling {
    fn default() -> Self {
        Self {
            n: 20_000,
            density_ratio: 1.0,
            noise: 0.0,
            seed: 1,
        }
    }
}

/// Sample `surface`.
pub fn sample(surface: Surface, s: Sampling) -> Synthetic {
    let mut rng = Rng::new(s.seed);
    let extent = match surface {
        Surface::Sphere { radius } => radius,
        Surface::Torus { major, minor } => major + minor,
        Surface::Plane { half } => half,
    };
    let spacing = (surface.area() / s.n as f64).sqrt();
    let mut positions = Vec::with_capacity(s.n);
    while positions.len() < s.n {
        let p = surface.sample(&mut rng);
        if s.density_ratio > 1.0 {
            // Acceptance ∝ density, linear in x from 1 to density_ratio.
            let t = (p[0] / extent * 0.5 + 0.5).clamp(0.0, 1.0);
            let d = 1.0 + (s.density_ratio - 1.0) * t;
            if rng.uniform() * s.density_ratio > d {
                continue;
            }
        }
        let p = if s.noise > 0.0 {
            let nrm = surface.normal(p);
            let e = rng.normal() * s.noise * spacing;
            [p[0] + e * nrm[0], p[1] + e * nrm[1], p[2] + e * nrm[2]]
        } else {
            p
        };
        positions.push(p);
    }
    Synthetic {
        cloud: PointCloud {
            positions,
            ..Default::default()
        },
        surface,
        spacing,
    }
}

fn norm(p: [f64; 3]) -> f64 {
    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
}

fn unit(p: [f64; 3]) -> [f64; 3] {
    let l = norm(p);
    [p[0] / l, p[1] / l, p[2] / l]
}
