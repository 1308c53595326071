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

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::text_util::{self, BLOCK_BYTES};
use super::{InputError, PointCloud, Points, ReadProgress, malformed};

struct Block {
    points: Points,
    /// Every line had valid 0..255 integers in the colour columns.
    color_ok: bool,
}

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

pub(crate) fn read(path: &Path, progress: ReadProgress<'_>) -> Result<PointCloud, InputError> {
    let mut data = super::read_bytes(path)?;
    // A UTF-8 byte-order mark (spreadsheet exports) would hide the first number.
    if data.starts_with(b"\xEF\xBB\xBF") {
        data.drain(..3);
    }
    if let Some(p) = data[..data.len().min(1 << 16)].iter().position(|&b| b == 0) {
        return Err(malformed(
            path,
            format!("not a text point list: binary data (a NUL byte at offset {p})"),
        ));
    }
    // Find the first data line: decides the header skip and the colour columns.
    let mut body_start = 0;
    let mut ncols = 0;
    let mut header_skipped = false;
    for (off, raw) in text_util::lines(&data) {
        let line = strip_comment(raw);
        if text_util::is_blank(line) || is_count_line(line) {
            continue;
        }
        let first = text_util::sep_tokens(line).next().unwrap_or_default();
        if text_util::parse_f64(first).is_none() {
            if !header_skipped {
                // A column-name header (`x,y,z,r,g,b`): skip it.
                header_skipped = true;
                body_start = data[off..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(data.len(), |p| off + p + 1);
                continue;
            }
            break; // reported as an error by the parser below
        }
        ncols = text_util::sep_tokens(line).count();
        break;
    }
    let body_start = body_start.min(data.len());
    let color_cols: Option<[usize; 3]> = match ncols {
        7 => Some([4, 5, 6]),
        n if n >= 6 => Some([3, 4, 5]),
        _ => None,
    };
    let body = &data[body_start..];
    let total = data.len() as u64;
    let done = AtomicU64::new(body_start as u64);
    let blocks: Vec<Result<Block, (usize, String)>> = text_util::newline_blocks(body, BLOCK_BYTES)
        .into_par_iter()
        .map(|range| {
            let block = &body[range.clone()];
            let mut points = Points::with_capacity(block.len() / 24, color_cols.is_some());
            let mut color_ok = color_cols.is_some();
            let mut toks: [&[u8]; 7] = [&[]; 7];
            for (off, raw) in text_util::lines(block) {
                let line = strip_comment(raw);
                let mut n = 0;
                for t in text_util::sep_tokens(line).take(7) {
                    toks[n] = t;
                    n += 1;
                }
                // Blank, comment-only or a PTS count line.
                if n == 0 || (n == 1 && text_util::parse_uint(toks[0]).is_some()) {
                    continue;
                }
                let at = body_start + range.start + off;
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
                let mut color = None;
                if color_ok && let Some(cols) = color_cols {
                    let ch = |i: usize| {
                        if i < n {
                            text_util::parse_u8_channel(toks[i])
                        } else {
                            None
                        }
                    };
                    match (ch(cols[0]), ch(cols[1]), ch(cols[2])) {
                        (Some(r), Some(g), Some(b)) => color = Some([r, g, b, 255]),
                        _ => color_ok = false,
                    }
                }
                // Keep the colour vector aligned even if colour turns out invalid;
                // it is dropped as a whole below.
                points.push(p, color.or(color_cols.map(|_| [0, 0, 0, 255])));
            }
            let d = done.fetch_add(block.len() as u64, Ordering::Relaxed);
            progress(d + block.len() as u64, total);
            Ok(Block { points, color_ok })
        })
        .collect();
    let mut ok = Vec::with_capacity(blocks.len());
    let mut color_ok = color_cols.is_some();
    for b in blocks {
        match b {
            Ok(b) => {
                color_ok &= b.color_ok;
                ok.push(b.points);
            }
            Err((at, what)) => {
                return Err(malformed(
                    path,
                    format!("line {}: {what}", text_util::line_number(&data, at)),
                ));
            }
        }
    }
    let mut points = Points::concat(ok);
    if !color_ok {
        points.colors = Vec::new();
    }
    progress(total, total);
    Ok(points.into_cloud(color_ok))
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
