//! Stage 1, the part shared by every tile: which points are far outliers. (The rest of
//! the preparation, the local f32 frame, the Morton order and the merged duplicates,
//! is the plan's and the tile's: `tiled::plan`, `tiled::tile`.)

/// How far from the median, in multiples of the cloud's largest interquartile range,
/// a point may lie before the plan removes it as a far outlier. A point much further
/// would stretch the bounding box, put the local origin (its centre) far from the
/// cloud and so collapse the real points onto a coarse f32 grid (one point at 1e30
/// among 1 000 made them all duplicates). 1e5 IQRs keeps every point of any real scan
/// (the far points of a terrestrial scan lie within a few hundred IQRs) while the
/// f32 grid around such an origin stays finer than 1e-2 IQR.
pub const FAR_OUTLIER_IQRS: f64 = 1e5;

/// Per axis, the median of `sample` (an evenly strided sample of the finite
/// points), and the distance from it beyond which a point is a far outlier
/// ([`FAR_OUTLIER_IQRS`] times the largest interquartile range); `None` when the
/// sample has no spread to measure by (then nothing is removed).
pub fn far_outlier_limit(sample: &[[f64; 3]]) -> Option<([f64; 3], f64)> {
    if sample.is_empty() {
        return None;
    }
    let mut median = [0.0; 3];
    let mut iqr = 0.0f64;
    let mut v: Vec<f64> = Vec::with_capacity(sample.len());
    for (a, m) in median.iter_mut().enumerate() {
        v.clear();
        v.extend(sample.iter().map(|p| p[a]));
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
