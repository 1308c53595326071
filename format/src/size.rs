//! The one grammar for byte sizes that users type (`octabake --memory`, `octaplay
//! --vram`): a number, possibly with a fraction, and an optional unit `B`, `K`, `M`,
//! `G` or `T` (also spelt `KB`/`KiB` and so on, any case), each a power of 1024.

/// Parse a byte size: `512M`, `8G`, `1.5GiB`, `2000000000`, `64 kb`. Errors say what
/// was expected.
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let v: f64 = num
        .parse()
        .map_err(|_| format!("{s:?}: not a size (try 512M, 8G)"))?;
    let mul = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kb" | "kib" => 1024.0,
        "m" | "mb" | "mib" => 1024.0 * 1024.0,
        "g" | "gb" | "gib" => 1024.0 * 1024.0 * 1024.0,
        "t" | "tb" | "tib" => 1024.0 * 1024.0 * 1024.0 * 1024.0,
        u => return Err(format!("{s:?}: unknown unit {u:?} (use K, M, G or T)")),
    };
    let b = v * mul;
    if !(b.is_finite() && b >= 1.0 && b < u64::MAX as f64) {
        return Err(format!("{s:?}: not a size in bytes (try 512M, 8G)"));
    }
    Ok(b as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_in_every_spelling() {
        for (s, want) in [
            ("512M", 512 << 20),
            ("8G", 8 << 30),
            ("1.5GiB", 3 << 29),
            ("2000000000", 2_000_000_000),
            ("64 kb", 64 << 10),
            ("1t", 1 << 40),
            ("7B", 7),
        ] {
            assert_eq!(parse_bytes(s), Ok(want), "{s}");
        }
        for bad in ["", "M", "-1G", "1X", "0", "0.1", "1e400", "nanG"] {
            assert!(parse_bytes(bad).is_err(), "{bad}");
        }
    }
}
