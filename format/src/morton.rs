//! Morton (Z-order) keys that give the spatially coherent node order.

/// Spread the low 21 bits of `v` so that bit `i` lands on bit `3i`.
fn spread3(v: u64) -> u64 {
    let mut x = v & 0x1F_FFFF;
    x = (x | (x << 32)) & 0x001F_0000_0000_FFFF;
    x = (x | (x << 16)) & 0x001F_0000_FF00_00FF;
    x = (x | (x << 8)) & 0x100F_00F0_0F00_F00F;
    x = (x | (x << 4)) & 0x10C3_0C30_C30C_30C3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// 63-bit Morton key of `p` inside the box `[min, max]` (21 bits per axis).
///
/// Each axis is mapped to `floor((p - min) / (max - min) × 2^21)`, clamped to
/// `[0, 2^21 - 1]` (a degenerate axis, or a NaN, gives 0); bit `i` of x, y, z
/// goes to key bit `3i`, `3i + 1`, `3i + 2`. Sorting by the key gives the
/// Z-order curve, so consecutive points are spatially close.
pub fn key(p: [f32; 3], min: [f32; 3], max: [f32; 3]) -> u64 {
    let mut k = 0;
    for a in 0..3 {
        let ext = f64::from(max[a]) - f64::from(min[a]);
        let q = if ext > 0.0 {
            let t = (f64::from(p[a]) - f64::from(min[a])) / ext * f64::from(1u32 << 21);
            // `as` saturates (NaN -> 0); the clamp keeps `p == max` in range.
            (t as u64).min((1 << 21) - 1)
        } else {
            0
        };
        k |= spread3(q) << a;
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interleaves_bits() {
        let (lo, hi) = ([0.0; 3], [1.0; 3]);
        assert_eq!(key([0.0; 3], lo, hi), 0);
        // Top of the range on all axes: all 63 bits set.
        assert_eq!(key([1.0; 3], lo, hi), (1 << 63) - 1);
        // Just past the first cell on x only -> bit 0; on y -> bit 1; on z -> bit 2.
        let cell = 1.5 / f32::powi(2.0, 21);
        assert_eq!(key([cell, 0.0, 0.0], lo, hi), 1);
        assert_eq!(key([0.0, cell, 0.0], lo, hi), 2);
        assert_eq!(key([0.0, 0.0, cell], lo, hi), 4);
        // Highest x bit alone.
        assert_eq!(key([0.5, 0.0, 0.0], lo, hi), 1 << 60);
    }

    #[test]
    fn out_of_box_and_degenerate_clamp() {
        let (lo, hi) = ([0.0; 3], [1.0; 3]);
        assert_eq!(
            key([-5.0, f32::NAN, 9.0], lo, hi),
            key([0.0, 0.0, 1.0], lo, hi)
        );
        assert_eq!(key([3.0, 3.0, 3.0], [3.0; 3], [3.0; 3]), 0);
    }

    #[test]
    fn octants_are_contiguous() {
        // z carries the most significant bit: every point of the lower z half
        // sorts before every point of the upper half, then y, then x.
        let (lo, hi) = ([0.0; 3], [1.0; 3]);
        assert!(key([0.99, 0.99, 0.49], lo, hi) < key([0.0, 0.0, 0.51], lo, hi));
        assert!(key([0.99, 0.49, 0.2], lo, hi) < key([0.0, 0.51, 0.2], lo, hi));
        assert!(key([0.49, 0.2, 0.2], lo, hi) < key([0.51, 0.2, 0.2], lo, hi));
    }
}
