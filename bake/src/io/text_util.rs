//! Shared helpers of the text parsers (ASCII PLY, XYZ/PTS/TXT, ASCII PCD):
//! splitting a buffer into newline-aligned blocks for rayon, tokenizing a line
//! without allocating, parsing numbers from bytes, and turning a byte offset
//! into a line number for error messages.

use std::ops::Range;

/// Target size of one parallel parse block (bytes). Large enough that the
/// per-block overhead (a few small `Vec`s, one rayon task) is negligible,
/// small enough that 2..16 cores get many blocks each for load balancing.
pub(crate) const BLOCK_BYTES: usize = 4 << 20;

/// Split `data` into consecutive ranges of about `target` bytes, each ending
/// just after a `\n` (or at the end of `data`).
pub(crate) fn newline_blocks(data: &[u8], target: usize) -> Vec<Range<usize>> {
    let target = target.max(1);
    let mut blocks = Vec::with_capacity(data.len() / target + 1);
    let mut start = 0;
    while start < data.len() {
        let mut end = (start + target).min(data.len());
        if end < data.len() {
            match data[end..].iter().position(|&b| b == b'\n') {
                Some(p) => end += p + 1,
                None => end = data.len(),
            }
        }
        blocks.push(start..end);
        start = end;
    }
    blocks
}

/// 1-based line number of byte `offset` in `data`.
pub(crate) fn line_number(data: &[u8], offset: usize) -> usize {
    let offset = offset.min(data.len());
    data[..offset].iter().filter(|&&b| b == b'\n').count() + 1
}

/// Iterate over the lines of `data` as `(start offset, line without the line end)`.
pub(crate) fn lines(data: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let mut pos = 0;
    std::iter::from_fn(move || {
        if pos >= data.len() {
            return None;
        }
        let start = pos;
        let end = match data[pos..].iter().position(|&b| b == b'\n') {
            Some(p) => pos + p,
            None => data.len(),
        };
        pos = end + 1;
        let mut line = &data[start..end];
        if let Some(stripped) = line.strip_suffix(b"\r") {
            line = stripped;
        }
        Some((start, line))
    })
}

/// True for a line holding only whitespace.
#[inline]
pub(crate) fn is_blank(line: &[u8]) -> bool {
    line.iter().all(|b| b.is_ascii_whitespace())
}

/// Tokens of a line separated by ASCII whitespace (PLY, PCD).
#[inline]
pub(crate) fn ws_tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

/// Tokens of a line separated by ASCII whitespace, commas or semicolons (XYZ/CSV).
#[inline]
pub(crate) fn sep_tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|&b| b.is_ascii_whitespace() || b == b',' || b == b';')
        .filter(|t| !t.is_empty())
}

/// Parse a decimal floating-point token (`1`, `-2.5e3`, `nan`, `inf`).
///
/// `std`'s parser (Eisel-Lemire) is exact and fast enough that tokenizing,
/// not number conversion, dominates; the UTF-8 check of a short token is a
/// handful of instructions.
#[inline]
pub(crate) fn parse_f64(tok: &[u8]) -> Option<f64> {
    let s = std::str::from_utf8(tok).ok()?;
    // `std` rejects a leading '+' only for some forms; accept it uniformly.
    let s = s.strip_prefix('+').unwrap_or(s);
    s.parse::<f64>().ok()
}

/// Parse an unsigned decimal integer token made of digits only (no sign, no
/// point, no exponent); `None` otherwise or on overflow.
#[inline]
pub(crate) fn parse_uint(tok: &[u8]) -> Option<u64> {
    if tok.is_empty() || tok.len() > 19 {
        return None;
    }
    let mut v: u64 = 0;
    for &b in tok {
        if !b.is_ascii_digit() {
            return None;
        }
        v = v * 10 + u64::from(b - b'0');
    }
    Some(v)
}

/// Parse a colour channel written as an integer 0..=255 (digits only).
#[inline]
pub(crate) fn parse_u8_channel(tok: &[u8]) -> Option<u8> {
    parse_uint(tok).and_then(|v| u8::try_from(v).ok())
}

/// Shorten a token for an error message.
pub(crate) fn show(tok: &[u8]) -> String {
    let s = String::from_utf8_lossy(&tok[..tok.len().min(40)]).into_owned();
    if tok.len() > 40 { format!("{s}...") } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_and_end_at_newlines() {
        let data = b"1 2 3\n4 5 6\n7 8 9\n10 11 12";
        for target in 1..30 {
            let blocks = newline_blocks(data, target);
            assert_eq!(blocks.first().unwrap().start, 0);
            assert_eq!(blocks.last().unwrap().end, data.len());
            for w in blocks.windows(2) {
                assert_eq!(w[0].end, w[1].start);
                assert_eq!(data[w[0].end - 1], b'\n');
            }
        }
        assert!(newline_blocks(b"", 4).is_empty());
    }

    #[test]
    fn numbers_and_tokens() {
        assert_eq!(parse_f64(b"-2.5e3"), Some(-2500.0));
        assert_eq!(parse_f64(b"+1"), Some(1.0));
        assert!(parse_f64(b"nan").unwrap().is_nan());
        assert_eq!(parse_f64(b"1.2.3"), None);
        assert_eq!(parse_u8_channel(b"255"), Some(255));
        assert_eq!(parse_u8_channel(b"256"), None);
        assert_eq!(parse_u8_channel(b"2.0"), None);
        let t: Vec<_> = sep_tokens(b" 1,2;\t3  4 ").collect();
        assert_eq!(t, vec![&b"1"[..], b"2", b"3", b"4"]);
        assert_eq!(line_number(b"a\nb\nc", 4), 3);
        let l: Vec<_> = lines(b"a\r\n\nb").map(|(_, l)| l).collect();
        assert_eq!(l, vec![&b"a"[..], b"", b"b"]);
    }
}
