//! Shared helpers of the text parsers (ASCII PLY, XYZ/PTS/TXT, ASCII PCD):
//! reading a file in newline-aligned blocks for rayon, tokenizing a line
//! without allocating, parsing numbers from bytes, and turning a byte offset
//! into a line number for error messages.

use std::io::Read;
use std::path::Path;

use super::{InputError, io_error, malformed};

/// Target size of one parallel parse block (bytes). Large enough that the
/// per-block overhead (a few small `Vec`s, one rayon task) is negligible,
/// small enough that 2..16 cores get many blocks each for load balancing.
pub(crate) const BLOCK_BYTES: usize = 4 << 20;

/// A line longer than this is an error: a streaming text reader would have to hold it whole.
pub(crate) const MAX_LINE: usize = 64 << 20;

/// Parse a wave of blocks on every core (`parse`: a block's points, or the byte
/// offset in it and what is wrong there), hand each block's points to `take` in file
/// order, then report the progress at the wave's end. A parse error names its line.
pub(crate) fn parse_wave(
    path: &Path,
    wave: &[TextBlock],
    parse: impl Fn(&TextBlock) -> Result<super::Points, (usize, String)> + Sync,
    mut take: impl FnMut(super::Points) -> Result<(), InputError>,
    progress: super::ReadProgress<'_>,
    file_len: u64,
) -> Result<(), InputError> {
    use rayon::prelude::*;
    let parsed: Vec<Result<super::Points, (usize, String)>> = wave.par_iter().map(&parse).collect();
    for (b, r) in wave.iter().zip(parsed) {
        match r {
            Ok(p) => take(p)?,
            Err((at, what)) => {
                return Err(malformed(path, format!("line {}: {what}", b.line_at(at))));
            }
        }
    }
    if let Some(b) = wave.last() {
        progress(b.offset + b.data.len() as u64, file_len);
    }
    Ok(())
}

/// A block of whole lines of a text file.
pub(crate) struct TextBlock {
    /// The bytes: whole lines (the last one may lack its line end at the end of the file).
    pub data: Vec<u8>,
    /// File offset of `data[0]`.
    pub offset: u64,
    /// 1-based line number of `data[0]`.
    pub line: u64,
}

impl TextBlock {
    /// 1-based file line number of byte `off` of the block.
    pub(crate) fn line_at(&self, off: usize) -> u64 {
        self.line + line_number(&self.data, off) as u64 - 1
    }
}

/// Reads a text file from an offset in newline-aligned blocks of about
/// `target` bytes (a line longer than [`MAX_LINE`] is an error), keeping only
/// the block being made and the tail of the last read.
pub(crate) struct TextBlocks {
    file: std::io::BufReader<std::fs::File>,
    /// Bytes read but not yet handed out (the start of the next block).
    carry: Vec<u8>,
    /// File offset and line number of `carry[0]`.
    offset: u64,
    line: u64,
    eof: bool,
    target: usize,
}

impl TextBlocks {
    /// Start at file offset `offset`, which is line `line` (1-based).
    pub(crate) fn open(
        path: &Path,
        offset: u64,
        line: u64,
        target: usize,
    ) -> Result<Self, InputError> {
        use std::io::{Seek, SeekFrom};
        let mut f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
        f.seek(SeekFrom::Start(offset))
            .map_err(|e| io_error(path, e))?;
        Ok(TextBlocks {
            file: std::io::BufReader::with_capacity(1 << 16, f),
            carry: Vec::new(),
            offset,
            line,
            eof: false,
            target: target.max(1),
        })
    }

    /// The next block of whole lines, `None` at the end of the file.
    pub(crate) fn next(&mut self, path: &Path) -> Result<Option<TextBlock>, InputError> {
        let mut buf = std::mem::take(&mut self.carry);
        let mut want = self.target;
        let cut = loop {
            if !self.eof && buf.len() < want {
                let missing = (want - buf.len()) as u64;
                let got = (&mut self.file)
                    .take(missing)
                    .read_to_end(&mut buf)
                    .map_err(|e| io_error(path, e))?;
                if (got as u64) < missing {
                    self.eof = true;
                }
            }
            if self.eof {
                break buf.len();
            }
            if let Some(p) = memchr::memrchr(b'\n', &buf) {
                break p + 1;
            }
            if buf.len() > MAX_LINE {
                return Err(malformed(
                    path,
                    format!(
                        "line {}: longer than {} MiB (not a text point list?)",
                        self.line,
                        MAX_LINE >> 20
                    ),
                ));
            }
            want = buf.len() + self.target.max(1 << 20);
        };
        if cut == 0 {
            return Ok(None);
        }
        self.carry = buf[cut..].to_vec();
        buf.truncate(cut);
        let block = TextBlock {
            offset: self.offset,
            line: self.line,
            data: buf,
        };
        self.offset += cut as u64;
        self.line += memchr::memchr_iter(b'\n', &block.data).count() as u64;
        Ok(Some(block))
    }

    /// Give back the bytes of `block` from `from` on: the next block starts with them.
    pub(crate) fn unread(&mut self, block: TextBlock, from: usize) {
        if from >= block.data.len() {
            return;
        }
        let line = block.line_at(from);
        let mut rest = block.data;
        rest.drain(..from);
        rest.extend_from_slice(&self.carry);
        self.carry = rest;
        self.offset = block.offset + from as u64;
        self.line = line;
    }

    /// Up to `n` blocks.
    pub(crate) fn wave(&mut self, path: &Path, n: usize) -> Result<Vec<TextBlock>, InputError> {
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            match self.next(path)? {
                Some(b) => out.push(b),
                None => break,
            }
        }
        Ok(out)
    }

    /// Pass over `count` non-blank lines (blank lines after the last one stay
    /// unread); `Ok(Err(found))` when the file has fewer.
    pub(crate) fn skip_nonblank(
        &mut self,
        path: &Path,
        count: u64,
    ) -> Result<Result<(), u64>, InputError> {
        let mut seen = 0u64;
        if count == 0 {
            return Ok(Ok(()));
        }
        while let Some(b) = self.next(path)? {
            let c = count_nonblank(&b.data);
            if seen + c >= count {
                let end = nth_nonblank_end(&b.data, count - seen).unwrap_or(b.data.len());
                self.unread(b, end);
                return Ok(Ok(()));
            }
            seen += c;
        }
        Ok(Err(seen))
    }
}

/// How many parse blocks are in flight at once.
pub(crate) fn wave_len() -> usize {
    rayon::current_num_threads().clamp(2, 8)
}

/// 1-based line number of byte `offset` in `data`.
pub(crate) fn line_number(data: &[u8], offset: usize) -> usize {
    let offset = offset.min(data.len());
    memchr::memchr_iter(b'\n', &data[..offset]).count() + 1
}

/// Iterate over the lines of `data` as `(start offset, line without the line end)`.
pub(crate) fn lines(data: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let mut pos = 0;
    std::iter::from_fn(move || {
        if pos >= data.len() {
            return None;
        }
        let start = pos;
        let end = memchr::memchr(b'\n', &data[pos..]).map_or(data.len(), |p| pos + p);
        pos = end + 1;
        let mut line = &data[start..end];
        if let Some(stripped) = line.strip_suffix(b"\r") {
            line = stripped;
        }
        Some((start, line))
    })
}

/// Number of non-blank lines in `data`.
pub(crate) fn count_nonblank(data: &[u8]) -> u64 {
    let mut n = 0;
    let mut start = 0;
    for nl in memchr::memchr_iter(b'\n', data) {
        n += u64::from(!is_blank(&data[start..nl]));
        start = nl + 1;
    }
    n + u64::from(start < data.len() && !is_blank(&data[start..]))
}

/// Offset just after the line end of the `n`-th (1-based) non-blank line of
/// `data`, if it has that many.
pub(crate) fn nth_nonblank_end(data: &[u8], n: u64) -> Option<usize> {
    let mut seen = 0;
    let mut start = 0;
    while start < data.len() {
        let end = memchr::memchr(b'\n', &data[start..]).map_or(data.len(), |p| start + p + 1);
        if !is_blank(&data[start..end]) {
            seen += 1;
            if seen == n {
                return Some(end);
            }
        }
        start = end;
    }
    None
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

/// Exact powers of ten representable in f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The decimal digits of `t` from `*i` on, appended to the digit value `m`
/// (`sig`: its significant digits so far; `*i` moves past them): how many there
/// were, or `None` past 19 significant digits (`m` could overflow).
#[inline]
fn take_digits(t: &[u8], i: &mut usize, m: &mut u64, sig: &mut u32) -> Option<i32> {
    let mut taken = 0;
    while *i < t.len() && t[*i].is_ascii_digit() {
        if *m != 0 || t[*i] != b'0' {
            *sig += 1;
            if *sig > 19 {
                return None;
            }
        }
        *m = *m * 10 + u64::from(t[*i] - b'0');
        taken += 1;
        *i += 1;
    }
    Some(taken)
}

/// Clinger's fast path for the plain decimal tokens point files are made of
/// (`-12.345`, `1.5e-3`): with at most 2^53 as the digit value and a power of
/// ten up to 10^22, both are exact in f64 and one IEEE multiply or divide is
/// correctly rounded, so the result equals `str::parse`'s. Anything else
/// (more digits, large exponents, `nan`, `inf`, garbage) returns `None` and
/// goes to the standard parser.
#[inline]
fn fast_f64(t: &[u8]) -> Option<f64> {
    let mut i = 0;
    let neg = match *t.first()? {
        b'-' => {
            i = 1;
            true
        }
        b'+' => {
            i = 1;
            false
        }
        _ => false,
    };
    let mut m: u64 = 0;
    let mut sig = 0u32; // significant digits taken into m
    let mut exp: i32 = 0;
    let mut any = take_digits(t, &mut i, &mut m, &mut sig)? > 0;
    if i < t.len() && t[i] == b'.' {
        i += 1;
        let fraction = take_digits(t, &mut i, &mut m, &mut sig)?;
        exp -= fraction;
        any |= fraction > 0;
    }
    if !any {
        return None;
    }
    if i < t.len() && (t[i] == b'e' || t[i] == b'E') {
        i += 1;
        let eneg = match t.get(i) {
            Some(b'-') => {
                i += 1;
                true
            }
            Some(b'+') => {
                i += 1;
                false
            }
            _ => false,
        };
        let start = i;
        let mut e: i32 = 0;
        while i < t.len() && t[i].is_ascii_digit() && i - start < 5 {
            e = e * 10 + i32::from(t[i] - b'0');
            i += 1;
        }
        if i == start {
            return None;
        }
        exp += if eneg { -e } else { e };
    }
    if i != t.len() || m > (1u64 << 53) {
        return None;
    }
    let v = m as f64;
    let v = match exp {
        0 => v,
        1..=22 => v * POW10[exp as usize],
        -22..=-1 => v / POW10[(-exp) as usize],
        _ => return None,
    };
    Some(if neg { -v } else { v })
}

/// Parse a decimal floating-point token (`1`, `-2.5e3`, `nan`, `inf`):
/// [`fast_f64`] for the common case, else `std`'s exact parser.
#[inline]
pub(crate) fn parse_f64(tok: &[u8]) -> Option<f64> {
    if let Some(v) = fast_f64(tok) {
        return Some(v);
    }
    let s = std::str::from_utf8(tok).ok()?;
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
    fn streamed_blocks_end_at_newlines_and_count_lines() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.txt");
        let mut data = Vec::new();
        for i in 0..50_000 {
            data.extend_from_slice(format!("{i} 1 2\n").as_bytes());
            if i % 1000 == 0 {
                data.extend_from_slice(b"\n \n");
            }
        }
        data.extend_from_slice(b"last");
        std::fs::write(&path, &data).unwrap();
        let mut r = TextBlocks::open(&path, 0, 1, 1000).unwrap();
        let mut got = Vec::new();
        let mut line = 1;
        while let Some(b) = r.next(&path).unwrap() {
            assert_eq!(b.offset as usize, got.len());
            assert_eq!(b.line, line);
            line += memchr::memchr_iter(b'\n', &b.data).count() as u64;
            got.extend_from_slice(&b.data);
        }
        assert_eq!(got, data);
        // Skipping non-blank lines, then reading the rest.
        let mut r = TextBlocks::open(&path, 0, 1, 1000).unwrap();
        assert_eq!(r.skip_nonblank(&path, 0).unwrap(), Ok(()));
        assert_eq!(r.skip_nonblank(&path, 2).unwrap(), Ok(()));
        let b = r.next(&path).unwrap().unwrap();
        assert!(b.data.starts_with(b"2 1 2\n"), "{:?}", &b.data[..10]);
        let mut r = TextBlocks::open(&path, 0, 1, 1000).unwrap();
        assert_eq!(r.skip_nonblank(&path, 50_002).unwrap(), Err(50_001));
    }

    #[test]
    fn fast_float_path_matches_std_exactly() {
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut fast_hits = 0;
        for _ in 0..200_000 {
            let r = next();
            let mag = f64::from_bits(r & 0x3FFF_FFFF_FFFF_FFFF) * 1e-300;
            let v = if r & 1 == 0 { mag } else { -mag };
            let digits = (r >> 8) % 18;
            let forms = [
                format!("{v}"),
                format!("{v:.*}", digits as usize),
                format!("{v:e}"),
                format!("{:.*e}", (r >> 16) as usize % 12, v),
                format!("{}", (r >> 20) % 100_000),
                format!("{}.{:0>3}", (r >> 24) % 1000, (r >> 40) % 1000),
            ];
            for s in forms {
                let want: f64 = s.parse().unwrap();
                let got = parse_f64(s.as_bytes()).unwrap();
                assert_eq!(got.to_bits(), want.to_bits(), "{s}");
                fast_hits += usize::from(fast_f64(s.as_bytes()).is_some());
            }
        }
        assert!(fast_hits > 200_000, "fast path used {fast_hits} times");
        for s in [
            "1e", "1e+", ".", "-", "+.e1", "1.2.3", "0x10", "1_0", "--1", "",
        ] {
            assert_eq!(parse_f64(s.as_bytes()), None, "{s}");
        }
        assert_eq!(
            parse_f64(b"-0").map(f64::to_bits),
            Some((-0.0f64).to_bits())
        );
        assert_eq!(parse_f64(b".5"), Some(0.5));
        assert_eq!(parse_f64(b"5."), Some(5.0));
        assert_eq!(parse_f64(b"1E5"), Some(1e5));
        assert_eq!(
            parse_f64(b"123456789012345678901234"),
            Some(1.2345678901234568e23)
        );
        assert!(parse_f64(b"-inf").unwrap().is_infinite());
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
