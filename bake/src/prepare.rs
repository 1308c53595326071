//! Stage 1: from the reader's f64 world points to a clean, Morton-ordered f32 local cloud.

use crate::io::PointCloud;
use rayon::prelude::*;

/// The cleaned cloud in the local frame.
#[derive(Clone, Debug, Default)]
pub struct Prepared {
    /// Local positions (`world − origin`), Morton-sorted, without duplicates.
    pub positions: Vec<[f32; 3]>,
    /// Per-point colour, same order.
    pub colors: Option<Vec<[u8; 4]>>,
    /// Per-point lidar attributes, same order.
    pub lidar: Option<crate::io::LidarAttributes>,
    /// Per-point viewpoint in the local frame (f64: a scanner may stand far away), when known.
    /// `None` entries are points whose file gave no scanner position.
    pub viewpoints: Option<Vec<Option<[f64; 3]>>>,
    /// The f64 origin of the local frame.
    pub origin: [f64; 3],
    /// Points skipped here because a coordinate was NaN/Inf (the readers skip their own).
    pub skipped_nonfinite: u64,
    /// Exact duplicates merged (same f32 local position; the first in Morton order is kept).
    pub duplicates_merged: u64,
    /// Far outliers removed before choosing the local frame (see [`far_outlier_limit`]).
    pub far_outliers: u64,
}

/// How far from the median, in multiples of the cloud's largest interquartile range,
/// a point may lie before [`prepare`] removes it as a far outlier. A point much further
/// would stretch the bounding box, put the local origin (its centre) far from the
/// cloud and so collapse the real points onto a coarse f32 grid (one point at 1e30
/// among 1 000 made them all duplicates). 1e5 IQRs keeps every point of any real scan
/// (the far points of a terrestrial scan lie within a few hundred IQRs) while the
/// f32 grid around such an origin stays finer than 1e-2 IQR.
pub const FAR_OUTLIER_IQRS: f64 = 1e5;

/// Per axis, the median of the finite points, and the distance from it beyond which a
/// point is a far outlier; `None` when the cloud has no spread to measure by (then
/// nothing is removed). Quantiles come from an evenly strided sample of at most
/// 2^20 points, so memory stays small for any cloud.
fn far_outlier_limit(cloud: &PointCloud, finite: &[u32]) -> Option<([f64; 3], f64)> {
    let step = finite.len().div_ceil(1 << 20).max(1);
    let mut median = [0.0; 3];
    let mut iqr = 0.0f64;
    let mut v: Vec<f64> = Vec::with_capacity(finite.len() / step + 1);
    for (a, m) in median.iter_mut().enumerate() {
        v.clear();
        v.extend(
            finite
                .iter()
                .step_by(step)
                .map(|&i| cloud.positions[i as usize][a]),
        );
        let q = |v: &mut Vec<f64>, f: f64| {
            let k = ((v.len() - 1) as f64 * f).round() as usize;
            *v.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let (q1, q2, q3) = (q(&mut v, 0.25), q(&mut v, 0.5), q(&mut v, 0.75));
        *m = q2;
        iqr = iqr.max(q3 - q1);
    }
    (iqr > 0.0 && iqr.is_finite()).then_some((median, iqr * FAR_OUTLIER_IQRS))
}

/// Prepare `cloud`: skip non-finite points, remove far outliers (more than
/// [`FAR_OUTLIER_IQRS`] interquartile ranges from the median), choose the origin (bounding-box centre, f64),
/// convert to f32 local coordinates, sort by Morton key and merge exact duplicates.
/// `viewpoint` (world) is the scanner position of every point whose file gives none;
/// points with a known scanner position keep it.
pub fn prepare(cloud: &PointCloud, viewpoint: Option<[f64; 3]>) -> Prepared {
    let n = cloud.positions.len();
    let finite: Vec<u32> = (0..n as u32)
        .filter(|&i| cloud.positions[i as usize].iter().all(|c| c.is_finite()))
        .collect();
    let skipped_nonfinite = (n - finite.len()) as u64;
    let mut far_outliers = 0;
    let finite = match (!finite.is_empty())
        .then(|| far_outlier_limit(cloud, &finite))
        .flatten()
    {
        Some((median, limit)) => {
            let near: Vec<u32> = finite
                .iter()
                .copied()
                .filter(|&i| {
                    let p = cloud.positions[i as usize];
                    (0..3).all(|a| (p[a] - median[a]).abs() <= limit)
                })
                .collect();
            far_outliers = (finite.len() - near.len()) as u64;
            near
        }
        None => finite,
    };
    if finite.is_empty() {
        return Prepared {
            skipped_nonfinite,
            ..Default::default()
        };
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in &finite {
        let p = cloud.positions[i as usize];
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    // Origin: the bounding-box centre, so a georeferenced scan (coordinates ~1e6 m)
    // keeps full f32 precision relative to its own extent.
    let origin = [
        0.5 * (lo[0] + hi[0]),
        0.5 * (lo[1] + hi[1]),
        0.5 * (lo[2] + hi[2]),
    ];
    let local: Vec<[f32; 3]> = finite
        .par_iter()
        .map(|&i| {
            let p = cloud.positions[i as usize];
            [
                (p[0] - origin[0]) as f32,
                (p[1] - origin[1]) as f32,
                (p[2] - origin[2]) as f32,
            ]
        })
        .collect();
    let mut lmin = [f32::INFINITY; 3];
    let mut lmax = [f32::NEG_INFINITY; 3];
    for p in &local {
        for a in 0..3 {
            lmin[a] = lmin[a].min(p[a]);
            lmax[a] = lmax[a].max(p[a]);
        }
    }
    // (key, index) pairs sorted by the total order (key, then exact coordinates, then
    // input index): deterministic, and exact duplicates end up adjacent. The key sits next
    // to the index, so the comparator rarely touches the coordinates (equal keys are rare).
    let mut keyed: Vec<(u64, u32)> = local
        .par_iter()
        .enumerate()
        .map(|(i, &p)| (octasplat_format::morton::key(p, lmin, lmax), i as u32))
        .collect();
    keyed.par_sort_unstable_by(|&(ka, a), &(kb, b)| {
        ka.cmp(&kb).then_with(|| {
            let (pa, pb) = (local[a as usize], local[b as usize]);
            pa[0]
                .total_cmp(&pb[0])
                .then_with(|| pa[1].total_cmp(&pb[1]))
                .then_with(|| pa[2].total_cmp(&pb[2]))
                .then_with(|| a.cmp(&b))
        })
    });
    let order: Vec<u32> = keyed.into_iter().map(|(_, i)| i).collect();
    let mut kept: Vec<u32> = Vec::with_capacity(order.len());
    for &o in &order {
        if let Some(&last) = kept.last()
            && local[last as usize] == local[o as usize]
        {
            continue;
        }
        kept.push(o);
    }
    let duplicates_merged = (order.len() - kept.len()) as u64;
    let positions: Vec<[f32; 3]> = kept.par_iter().map(|&o| local[o as usize]).collect();
    let colors = cloud.colors.as_ref().and_then(|c| {
        (c.len() == n).then(|| {
            kept.par_iter()
                .map(|&o| c[finite[o as usize] as usize])
                .collect()
        })
    });
    let lidar = cloud.lidar.as_ref().and_then(|l| {
        (l.intensity.len() == n && l.classification.len() == n && l.return_number.len() == n).then(
            || {
                let src = |o: &u32| finite[*o as usize] as usize;
                crate::io::LidarAttributes {
                    intensity: kept.iter().map(|o| l.intensity[src(o)]).collect(),
                    classification: kept.iter().map(|o| l.classification[src(o)]).collect(),
                    return_number: kept.iter().map(|o| l.return_number[src(o)]).collect(),
                }
            },
        )
    });
    let to_local = |v: [f64; 3]| [v[0] - origin[0], v[1] - origin[1], v[2] - origin[2]];
    // Each point keeps its own scanner position; `viewpoint` fills in the points whose
    // file has none (so `a.e57 b.ply --viewpoint V` orients the E57 scans towards their
    // own stations and the PLY towards V).
    let user = viewpoint.map(to_local);
    let viewpoints = match cloud.viewpoint_index.as_ref().filter(|i| i.len() == n) {
        Some(idx) => {
            let vps: Vec<[f64; 3]> = cloud.viewpoints.iter().map(|&v| to_local(v)).collect();
            Some(
                kept.iter()
                    .map(|&o| {
                        vps.get(idx[finite[o as usize] as usize] as usize)
                            .copied()
                            .or(user)
                    })
                    .collect(),
            )
        }
        None => user.map(|v| vec![Some(v); kept.len()]),
    };
    Prepared {
        positions,
        colors,
        lidar,
        viewpoints,
        origin,
        skipped_nonfinite,
        duplicates_merged,
        far_outliers,
    }
}
