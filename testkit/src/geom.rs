//! Small vector maths and nearest-point queries for test sizes (brute force or a
//! bucket grid), rotations, and deterministic point lattices.

/// Cross product.
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// `a / |a|`.
pub fn normalize(a: [f64; 3]) -> [f64; 3] {
    let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    a.map(|c| c / l)
}

/// Squared distance.
pub fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

/// `n · (v − p)`.
pub fn facing(n: [f32; 3], p: [f64; 3], v: [f64; 3]) -> f64 {
    (0..3).map(|k| f64::from(n[k]) * (v[k] - p[k])).sum()
}

/// Index of and distance to the nearest of `pts` to `q` (brute force: test sizes only).
pub fn nearest(pts: &[[f64; 3]], q: [f64; 3]) -> (usize, f64) {
    let (i, d2) = pts
        .iter()
        .enumerate()
        .map(|(i, p)| (i, dist2(*p, q)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("non-empty");
    (i, d2.sqrt())
}

/// A uniform bucket grid over `pts` for nearest-point queries on larger clouds.
pub struct Grid<'a> {
    pts: &'a [[f64; 3]],
    lo: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl<'a> Grid<'a> {
    /// Buckets of edge `cell`.
    pub fn new(pts: &'a [[f64; 3]], cell: f64) -> Self {
        let (lo, hi) = bbox(pts);
        let dims = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / cell) as usize + 1);
        let cells = dims[0] * dims[1] * dims[2];
        assert!(cells < 1 << 26, "grid too fine: {dims:?}");
        let mut g = Grid {
            pts,
            lo,
            cell,
            dims,
            start: vec![0; cells + 1],
            items: vec![0; pts.len()],
        };
        let ids: Vec<usize> = pts.iter().map(|p| g.cell_of(*p)).collect();
        for &c in &ids {
            g.start[c + 1] += 1;
        }
        for c in 0..cells {
            g.start[c + 1] += g.start[c];
        }
        let mut fill = g.start.clone();
        for (i, &c) in ids.iter().enumerate() {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        g
    }

    fn coords(&self, p: [f64; 3]) -> [i64; 3] {
        [0, 1, 2].map(|a| ((p[a] - self.lo[a]) / self.cell).floor() as i64)
    }

    fn cell_of(&self, p: [f64; 3]) -> usize {
        let c = self.coords(p);
        let c = [0, 1, 2].map(|a| c[a].clamp(0, self.dims[a] as i64 - 1) as usize);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Indices of every point within `r` of `q` (`r` at most one cell).
    pub fn within(&self, q: [f64; 3], r: f64) -> Vec<usize> {
        assert!(r <= self.cell);
        let c = self.coords(q);
        let mut out = Vec::new();
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let cc = [c[0] + dx, c[1] + dy, c[2] + dz];
                    if (0..3).any(|a| cc[a] < 0 || cc[a] >= self.dims[a] as i64) {
                        continue;
                    }
                    let id = ((cc[2] as usize * self.dims[1]) + cc[1] as usize) * self.dims[0]
                        + cc[0] as usize;
                    for &i in &self.items[self.start[id] as usize..self.start[id + 1] as usize] {
                        if dist2(self.pts[i as usize], q) <= r * r {
                            out.push(i as usize);
                        }
                    }
                }
            }
        }
        out
    }
}

/// `n` points of a Fibonacci lattice on the sphere `centre`, `radius` (quasi-uniform,
/// deterministic), with their outward unit normals.
pub fn fibonacci_sphere(n: usize, centre: [f64; 3], radius: f64) -> Vec<([f64; 3], [f64; 3])> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            let d = [r * a.cos(), r * a.sin(), z];
            ([0, 1, 2].map(|k| centre[k] + radius * d[k]), d)
        })
        .collect()
}

/// Rotate `p` by the unit quaternion `(w, x, y, z)`.
pub fn rotate(q: [f64; 4], p: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
}

/// A unit quaternion `(w, x, y, z)` for `angle` radians about `axis`.
pub fn quat(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let l = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let s = (0.5 * angle).sin() / l;
    [(0.5 * angle).cos(), axis[0] * s, axis[1] * s, axis[2] * s]
}

/// The axis-aligned bounds `(lo, hi)` of `pts` (infinite and empty for no points).
pub fn bbox(pts: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in pts {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}
