//! The `Range` request header (RFC 9110 §14.1-14.2), as a pure function of the
//! header's value and the representation's length.
//!
//! - `bytes=a-b`, `bytes=a-` and `bytes=-n` (a suffix) resolve against the length;
//!   a `last-pos` past the end is clamped, a suffix longer than the file is the
//!   whole file.
//! - A range whose `first-pos` is at or past the end, and a zero-length suffix, are
//!   unsatisfiable; when every range is, the answer is `416` with
//!   `Content-Range: bytes */LEN` ([`RangeRequest::Unsatisfiable`]). An empty file has
//!   no satisfiable range.
//! - A header that is not valid `bytes` syntax (another unit, `a-b` with `b < a`,
//!   garbage, no range at all) is ignored, as RFC 9110 allows: a `200` with the whole
//!   representation ([`RangeRequest::Full`]). So is one with more than
//!   [`MAX_RANGES`] ranges (RFC 9110 §14.2 lets a server ignore "many small ranges",
//!   a sign of a broken client or an attack).
//! - Overlapping and adjacent ranges are coalesced (RFC 9110 §14.6 allows it), in the
//!   order of their first appearance: `bytes=0-9,5-19` is one range `0-19`, and
//!   `bytes=0-,0-,0-` sends the file once, not three times.
//! - Several ranges left after coalescing are answered with one
//!   `206 multipart/byteranges` (see `http.rs`), not with the whole file: a client
//!   that asks for two nodes of a 10 GB file gets those nodes.

/// Most range specs in one header; more, and the header is ignored (a `200`).
pub const MAX_RANGES: usize = 32;

/// An inclusive byte range `start..=end` of a representation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ByteRange {
    /// First byte.
    pub start: u64,
    /// Last byte (inclusive).
    pub end: u64,
}

impl ByteRange {
    /// Its length in bytes (at least 1).
    pub fn len(&self) -> u64 {
        self.end - self.start + 1
    }

    /// Always false: a resolved range holds at least one byte.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The `Content-Range` value for this range of a representation of `total` bytes.
    pub fn content_range(&self, total: u64) -> String {
        format!("bytes {}-{}/{}", self.start, self.end, total)
    }

    fn touches(&self, o: &ByteRange) -> bool {
        // Overlapping or adjacent (no gap between them).
        self.start <= o.end.saturating_add(1) && o.start <= self.end.saturating_add(1)
    }
}

/// What a `Range` header asks of a representation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RangeRequest {
    /// Serve the whole representation with `200` (no header, or one to ignore).
    Full,
    /// `416 Range Not Satisfiable` with `Content-Range: bytes */LEN`.
    Unsatisfiable,
    /// `206 Partial Content`: these ranges, coalesced, in request order (one or more).
    Partial(Vec<ByteRange>),
}

enum Spec {
    /// `a-b` (`b` = `None` for `a-`).
    From(u64, Option<u64>),
    /// `-n`.
    Suffix(u64),
}

/// Digits only (at least one); a value past `u64::MAX` saturates (it is clamped to
/// the length anyway, or past the end).
fn digits(s: &str) -> Option<u64> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    Some(s.bytes().fold(0u64, |acc, b| {
        acc.saturating_mul(10).saturating_add(u64::from(b - b'0'))
    }))
}

fn parse_spec(s: &str) -> Option<Spec> {
    let (a, b) = s.split_once('-')?;
    if a.is_empty() {
        return digits(b).map(Spec::Suffix);
    }
    let first = digits(a)?;
    if b.is_empty() {
        return Some(Spec::From(first, None));
    }
    let last = digits(b)?;
    (last >= first).then_some(Spec::From(first, Some(last)))
}

/// Resolve a `Range` header value against a representation of `len` bytes.
pub fn parse_range(header: &str, len: u64) -> RangeRequest {
    let h = header.trim_matches([' ', '\t']);
    let Some((unit, set)) = h.split_once('=') else {
        return RangeRequest::Full;
    };
    if !unit.eq_ignore_ascii_case("bytes") {
        return RangeRequest::Full;
    }
    let mut specs = Vec::new();
    // Empty list elements (`0-1,,2-3`) are allowed and skipped (RFC 9110 §5.6.1).
    for part in set.split(',').map(|p| p.trim_matches([' ', '\t'])) {
        if part.is_empty() {
            continue;
        }
        if specs.len() == MAX_RANGES {
            return RangeRequest::Full;
        }
        match parse_spec(part) {
            Some(s) => specs.push(s),
            None => return RangeRequest::Full,
        }
    }
    if specs.is_empty() {
        return RangeRequest::Full;
    }
    let mut out: Vec<ByteRange> = Vec::new();
    for s in specs {
        let r = match s {
            Spec::From(first, _) if first >= len => continue,
            Spec::From(first, last) => ByteRange {
                start: first,
                end: last.map_or(len - 1, |l| l.min(len - 1)),
            },
            Spec::Suffix(0) => continue,
            Spec::Suffix(_) if len == 0 => continue,
            Spec::Suffix(n) => ByteRange {
                start: len.saturating_sub(n),
                end: len - 1,
            },
        };
        out.push(r);
    }
    if out.is_empty() {
        return RangeRequest::Unsatisfiable;
    }
    RangeRequest::Partial(coalesce(out))
}

/// Merge overlapping and adjacent ranges until none touch; each merged range takes
/// the place of the first of its members.
fn coalesce(mut v: Vec<ByteRange>) -> Vec<ByteRange> {
    'again: loop {
        for i in 0..v.len() {
            for j in i + 1..v.len() {
                if v[i].touches(&v[j]) {
                    v[i] = ByteRange {
                        start: v[i].start.min(v[j].start),
                        end: v[i].end.max(v[j].end),
                    };
                    v.remove(j);
                    continue 'again;
                }
            }
        }
        return v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(start: u64, end: u64) -> ByteRange {
        ByteRange { start, end }
    }

    fn partial(h: &str, len: u64) -> Vec<ByteRange> {
        match parse_range(h, len) {
            RangeRequest::Partial(v) => v,
            other => panic!("{h}: {other:?}"),
        }
    }

    #[test]
    fn single_ranges() {
        assert_eq!(partial("bytes=0-0", 10), [r(0, 0)]);
        assert_eq!(partial("bytes=2-5", 10), [r(2, 5)]);
        assert_eq!(partial("bytes=2-", 10), [r(2, 9)]);
        assert_eq!(partial("bytes=9-", 10), [r(9, 9)]);
        // last-pos past the end is clamped.
        assert_eq!(partial("bytes=5-100", 10), [r(5, 9)]);
        assert_eq!(partial("bytes=0-99999999999999999999999", 10), [r(0, 9)]);
        // Suffixes.
        assert_eq!(partial("bytes=-3", 10), [r(7, 9)]);
        assert_eq!(partial("bytes=-10", 10), [r(0, 9)]);
        assert_eq!(partial("bytes=-50", 10), [r(0, 9)]);
        // Unit case-insensitive, whitespace around elements.
        assert_eq!(partial(" BYTES=1-2 ", 10), [r(1, 2)]);
        assert_eq!(partial("bytes= 1-2 ,\t", 10), [r(1, 2)]);
        assert_eq!(r(2, 5).content_range(10), "bytes 2-5/10");
        assert_eq!(r(2, 5).len(), 4);
    }

    #[test]
    fn unsatisfiable() {
        for h in [
            "bytes=10-",
            "bytes=10-20",
            "bytes=100-200",
            "bytes=-0",
            "bytes=10-,-0,18446744073709551615-",
        ] {
            assert_eq!(parse_range(h, 10), RangeRequest::Unsatisfiable, "{h}");
        }
        // An empty file has no satisfiable range, a suffix included.
        for h in ["bytes=0-", "bytes=0-0", "bytes=-1"] {
            assert_eq!(parse_range(h, 0), RangeRequest::Unsatisfiable, "{h}");
        }
        // One satisfiable range among unsatisfiable ones is served alone.
        assert_eq!(partial("bytes=50-60,1-2,-0", 10), [r(1, 2)]);
    }

    #[test]
    fn invalid_syntax_is_ignored() {
        for h in [
            "",
            "bytes",
            "bytes=",
            "bytes=,",
            "bytes=abc",
            "bytes=1",
            "bytes=5-3",
            "bytes=-",
            "bytes=--1",
            "bytes=1-2-3",
            "bytes=+1-2",
            "bytes=0x10-",
            "bytes=1 -2",
            "bytes=1-2,x",
            "items=0-5",
            "bytes 0-5",
            "0-5",
        ] {
            assert_eq!(parse_range(h, 10), RangeRequest::Full, "`{h}`");
        }
    }

    #[test]
    fn multiple_ranges_coalesce_in_request_order() {
        assert_eq!(partial("bytes=0-1,5-6", 10), [r(0, 1), r(5, 6)]);
        assert_eq!(partial("bytes=5-6,0-1", 10), [r(5, 6), r(0, 1)]);
        // Overlapping and adjacent ranges merge.
        assert_eq!(partial("bytes=0-4,3-7", 10), [r(0, 7)]);
        assert_eq!(partial("bytes=0-4,5-7", 10), [r(0, 7)]);
        assert_eq!(partial("bytes=0-,0-,0-", 10), [r(0, 9)]);
        assert_eq!(
            partial("bytes=-2,0-1,5-5,2-3", 10),
            [r(8, 9), r(0, 3), r(5, 5)]
        );
        // A merge that makes an earlier range touch a later one merges again.
        assert_eq!(partial("bytes=0-1,6-7,3-4,2-2", 10), [r(0, 4), r(6, 7)]);
        assert_eq!(partial("bytes=0-1,6-7,2-5", 10), [r(0, 7)]);
    }

    #[test]
    fn too_many_ranges_are_ignored() {
        let many = |n: u64| {
            let specs: Vec<String> = (0..n).map(|i| format!("{}-{}", 2 * i, 2 * i)).collect();
            format!("bytes={}", specs.join(","))
        };
        assert_eq!(
            partial(&many(MAX_RANGES as u64), 1000).len(),
            MAX_RANGES,
            "exactly the limit is served"
        );
        assert_eq!(
            parse_range(&many(MAX_RANGES as u64 + 1), 1000),
            RangeRequest::Full
        );
    }
}
