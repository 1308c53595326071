//! XYZ / PTS / TXT / CSV point lists: one point per line.
//!
//! Rules (documented for users in the CLI help by the bake side):
//! - Separators: any run of whitespace, commas or semicolons.
//! - `#` starts a comment to the end of the line; blank lines are skipped.
//! - A line holding exactly one unsigned integer is a PTS point-count line and
//!   is skipped (anywhere, so multi-scan PTS files with one count per scan work).
//! - The first data line may be a column-name header (`x,y,z,r,g,b`): it is
//!   skipped when its first token is not a number.
//! - Columns 1-3 are x y z (any float syntax, including `nan`/`inf`, which make
//!   the point invalid: skipped and counted). Extra columns are ignored.
//! - Colour: the number of columns `n` of the first data line picks where
//!   colour would be: `n == 7` is PTS `x y z intensity r g b` (columns 5-7);
//!   any other `n >= 6` is `x y z r g b ...` (columns 4-6; e.g. CloudCompare's
//!   `x y z r g b nx ny nz`). Those columns are colour only if on **every**
//!   line they are written as integers 0..=255; otherwise (normals, floats,
//!   intensities, missing columns) the file has no colour and the columns are
//!   ignored. `n < 6` never has colour.
//!
//! Streaming: that colour rule needs every line, so a file whose first data line
//! has colour columns is read twice: a first pass checks the colour columns (and
//! stops at the first line without valid colour), the second parses. Both read
//! the file in 4 MiB newline-aligned blocks, a few at a time, parsed in parallel.

use std::path::Path;

use rayon::prelude::*;

use super::text_util::{self, BLOCK_BYTES, TextBlocks};
use super::{Emitter, FileSummary, InputError, Points, ReadProgress, Sink, malformed};

/// Strip a `#` comment.
#[inline]
fn strip_comment(line: &[u8]) -> &[u8] {
    match memchr::memchr(b'#', line) {
        Some(p) => &line[..p],
        None => line,
    }
}

/// A PTS count line: exactly one token, an unsigned integer.
#[inline]
fn is_count_line(line: &[u8]) -> bool {
    let mut t = text_util::sep_tokens(line);
    matches!((t.next(), t.next()), (Some(tok), None) if text_util::parse_uint(tok).is_some())
}

/// Up to 7 tokens of a data line; `None` for a blank, comment-only or PTS count line.
#[inline]
fn tokens<'a>(raw: &'a [u8], toks: &mut [&'a [u8]; 7]) -> Option<usize> {
    let line = strip_comment(raw);
    let mut n = 0;
    for t in text_util::sep_tokens(line).take(7) {
        toks[n] = t;
        n += 1;
    }
    if n == 0 || (n == 1 && text_util::parse_uint(toks[0]).is_some()) {
        None
    } else {
        Some(n)
    }
}

/// The colour of a line with `n` tokens, if its colour columns are integers 0..=255.
#[inline]
fn color_of(toks: &[&[u8]; 7], n: usize, cols: [usize; 3]) -> Option<[u8; 4]> {
    let ch = |i: usize| {
        if i < n {
            text_util::parse_u8_channel(toks[i])
        } else {
            None
        }
    };
    Some([ch(cols[0])?, ch(cols[1])?, ch(cols[2])?, 255])
}

/// The first pass's verdict on one block.
enum ColorCheck {
    /// Every line has colour.
    Ok,
    /// A line has none: the file has no colour.
    No,
    /// A line the parser will reject: the colour does not matter.
    Stop,
}

fn check_colors(block: &[u8], cols: [usize; 3]) -> ColorCheck {
    let mut toks: [&[u8]; 7] = [&[]; 7];
    for (_, raw) in text_util::lines(block) {
        let Some(n) = tokens(raw, &mut toks) else {
            continue;
        };
        if n < 3 {
            return ColorCheck::Stop;
        }
        if color_of(&toks, n, cols).is_none() {
            return ColorCheck::No;
        }
    }
    ColorCheck::Ok
}

fn parse_block(block: &[u8], color: Option<[usize; 3]>) -> Result<Points, (usize, String)> {
    let mut points = Points::with_capacity(block.len() / 24, color.is_some());
    let mut toks: [&[u8]; 7] = [&[]; 7];
    for (at, raw) in text_util::lines(block) {
        let Some(n) = tokens(raw, &mut toks) else {
            continue;
        };
        if n < 3 {
            return Err((
                at,
                format!("expected at least 3 columns (x y z), found {n}"),
            ));
        }
        let mut p = [0.0; 3];
        for (k, c) in p.iter_mut().enumerate() {
            *c = text_util::parse_f64(toks[k]).ok_or_else(|| {
                (
                    at,
                    format!(
                        "column {}: not a number: {:?}",
                        k + 1,
                        text_util::show(toks[k])
                    ),
                )
            })?;
        }
        // The first pass checked every line's colour columns.
        let c = color.map(|cols| color_of(&toks, n, cols).unwrap_or([0, 0, 0, 255]));
        points.push(p, c);
    }
    Ok(points)
}

pub(crate) fn stream(
    path: &Path,
    progress: ReadProgress<'_>,
    sink: Sink<'_>,
) -> Result<FileSummary, InputError> {
    let file_len = super::file_len(path)?;
    let head = super::read_head(path, 3 + (1 << 16))?;
    // A UTF-8 byte-order mark (spreadsheet exports) would hide the first number.
    let start = if head.starts_with(b"\xEF\xBB\xBF") {
        3
    } else {
        0
    };
    let probe = &head[start..head.len().min(start + (1 << 16))];
    if let Some(p) = probe.iter().position(|&b| b == 0) {
        return Err(malformed(
            path,
            format!("not a text point list: binary data (a NUL byte at offset {p})"),
        ));
    }
    drop(head);
    // Find the first data line: decides the header skip and the colour columns.
    let mut body_start = (start as u64, 1u64);
    let mut ncols = 0;
    let mut header_skipped = false;
    let mut blocks = TextBlocks::open(path, start as u64, 1, 1 << 16)?;
    'find: while let Some(b) = blocks.next(path)? {
        for (off, raw) in text_util::lines(&b.data) {
            let line = strip_comment(raw);
            if text_util::is_blank(line) || is_count_line(line) {
                continue;
            }
            let first = text_util::sep_tokens(line).next().unwrap_or_default();
            if text_util::parse_f64(first).is_none() {
                if !header_skipped {
                    // A column-name header (`x,y,z,r,g,b`): skip it.
                    header_skipped = true;
                    let end = off + raw.len();
                    let next =
                        memchr::memchr(b'\n', &b.data[end..]).map_or(b.data.len(), |p| end + p + 1);
                    body_start = (b.offset + next as u64, b.line_at(off) + 1);
                    continue;
                }
                break 'find; // reported as an error by the parser below
            }
            ncols = text_util::sep_tokens(line).count();
            break 'find;
        }
    }
    drop(blocks);
    let color_cols: Option<[usize; 3]> = match ncols {
        7 => Some([4, 5, 6]),
        n if n >= 6 => Some([3, 4, 5]),
        _ => None,
    };
    // First pass: colour only if the colour columns are integers 0..=255 on every line.
    let mut color = color_cols;
    if let Some(cols) = color_cols {
        let mut blocks = TextBlocks::open(path, body_start.0, body_start.1, BLOCK_BYTES)?;
        'check: loop {
            let wave = blocks.wave(path, text_util::wave_len())?;
            if wave.is_empty() {
                break;
            }
            let verdicts: Vec<ColorCheck> = wave
                .par_iter()
                .map(|b| check_colors(&b.data, cols))
                .collect();
            for v in verdicts {
                match v {
                    ColorCheck::Ok => {}
                    ColorCheck::No => {
                        color = None;
                        break 'check;
                    }
                    ColorCheck::Stop => break 'check,
                }
            }
        }
    }
    let mut sink = sink;
    let mut out = Emitter::new(&mut sink, color.is_some(), false);
    let mut blocks = TextBlocks::open(path, body_start.0, body_start.1, BLOCK_BYTES)?;
    loop {
        let wave = blocks.wave(path, text_util::wave_len())?;
        if wave.is_empty() {
            break;
        }
        text_util::parse_wave(
            path,
            &wave,
            |b| parse_block(&b.data, color),
            |p| out.extend(p),
            progress,
            file_len,
        )?;
    }
    progress(file_len, file_len);
    out.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn count_lines_and_comments() {
        assert!(is_count_line(b"  12345 "));
        assert!(!is_count_line(b"1 2 3"));
        assert!(!is_count_line(b"1.5"));
        assert_eq!(strip_comment(b"1 2 3 # c"), b"1 2 3 ");
    }
}
