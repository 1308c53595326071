//! PCL PCD 0.7 (and 0.6 headers): `DATA ascii`, `binary` and `binary_compressed`.
//!
//! - Fields `x y z` (any `TYPE`/`SIZE`, COUNT 1) are required; other fields,
//!   including multi-count ones (histograms) and `_` padding, are skipped.
//! - Colour from a field `rgb` or `rgba` (SIZE 4): a packed float (`TYPE F`,
//!   its bits reinterpreted, as PCL does) or an unsigned/signed int, laid out
//!   `0xAARRGGBB`; `rgb` has alpha 255, `rgba` keeps its alpha byte. In ASCII,
//!   PCL writes a packed `rgb` float as its integer bit pattern; a token that
//!   is an integer is taken as that pattern, anything else is parsed as a float
//!   and its bits used.
//! - `binary` is row-major (point after point); `binary_compressed` is one LZF
//!   block (`u32` compressed size, `u32` uncompressed size, data) holding the
//!   field-major layout PCL writes: all points' first field, then all points'
//!   second field, and so on.
//! - Organized clouds (`HEIGHT > 1`) hold NaN points for pixels without a
//!   return; like every NaN/Inf point those are skipped and counted.
//! - `VIEWPOINT` is recorded as the cloud's scanner position only when it is
//!   not the default `0 0 0 1 0 0 0` (PCL writes that default for every
//!   cloud, registered or not, so it carries no information).

use std::path::Path;

use rayon::prelude::*;

use super::text_util::{self, BLOCK_BYTES};
use super::{InputError, PointCloud, Points, ReadProgress, malformed};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ty {
    I,
    U,
    F,
}

#[derive(Clone, Debug)]
struct Field {
    name: String,
    size: usize,
    ty: Ty,
    count: usize,
    /// Byte offset within a row-major point record.
    offset: usize,
}

impl Field {
    /// Decode the first value of this field from `b` (little-endian).
    #[inline]
    fn read(&self, b: &[u8]) -> f64 {
        let mut a = [0u8; 8];
        a[..self.size].copy_from_slice(&b[..self.size]);
        match (self.ty, self.size) {
            (Ty::F, 4) => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            (Ty::F, _) => f64::from_le_bytes(a),
            (Ty::U, 1) => f64::from(a[0]),
            (Ty::U, 2) => f64::from(u16::from_le_bytes([a[0], a[1]])),
            (Ty::U, 4) => f64::from(u32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            (Ty::U, _) => u64::from_le_bytes(a) as f64,
            (Ty::I, 1) => f64::from(a[0] as i8),
            (Ty::I, 2) => f64::from(i16::from_le_bytes([a[0], a[1]])),
            (Ty::I, 4) => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
            (Ty::I, _) => i64::from_le_bytes(a) as f64,
        }
    }

    /// The packed colour word of an `rgb`/`rgba` field (4 bytes, any type: bits as is).
    #[inline]
    fn read_packed(&self, b: &[u8]) -> u32 {
        u32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Data {
    Ascii,
    Binary,
    Compressed,
}

struct Header {
    fields: Vec<Field>,
    points: usize,
    point_size: usize,
    data: Data,
    data_start: usize,
    viewpoint: Option<[f64; 3]>,
    xyz: [usize; 3],
    color: Option<(usize, bool)>,
}

fn parse_header(path: &Path, data: &[u8]) -> Result<Header, InputError> {
    let mut names: Vec<String> = Vec::new();
    let mut sizes: Vec<usize> = Vec::new();
    let mut types: Vec<Ty> = Vec::new();
    let mut counts: Option<Vec<usize>> = None;
    let (mut width, mut height, mut npoints) = (None::<usize>, 1usize, None::<usize>);
    let mut viewpoint = None;
    for (lineno, (start, line)) in text_util::lines(data).enumerate() {
        let lineno = lineno + 1;
        let text = String::from_utf8_lossy(line);
        let t = text.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let bad = |what: &str| malformed(path, format!("PCD header line {lineno}: {what}: {t:?}"));
        let mut words = t.split_ascii_whitespace();
        let key = words.next().unwrap_or_default();
        let rest: Vec<&str> = words.collect();
        let nums = || -> Result<Vec<usize>, InputError> {
            rest.iter()
                .map(|w| w.parse().map_err(|_| bad("expected integers")))
                .collect()
        };
        match key {
            "VERSION" => {}
            "FIELDS" | "COLUMNS" => names = rest.iter().map(|s| s.to_string()).collect(),
            "SIZE" => sizes = nums()?,
            "TYPE" => {
                types = rest
                    .iter()
                    .map(|w| match *w {
                        "I" => Ok(Ty::I),
                        "U" => Ok(Ty::U),
                        "F" => Ok(Ty::F),
                        _ => Err(bad("TYPE must be I, U or F")),
                    })
                    .collect::<Result<_, _>>()?
            }
            "COUNT" => counts = Some(nums()?),
            "WIDTH" => {
                width = Some(
                    nums()?
                        .first()
                        .copied()
                        .ok_or_else(|| bad("missing value"))?,
                )
            }
            "HEIGHT" => {
                height = nums()?
                    .first()
                    .copied()
                    .ok_or_else(|| bad("missing value"))?
            }
            "POINTS" => {
                npoints = Some(
                    nums()?
                        .first()
                        .copied()
                        .ok_or_else(|| bad("missing value"))?,
                )
            }
            "VIEWPOINT" => {
                let v: Vec<f64> = rest
                    .iter()
                    .map(|w| w.parse().map_err(|_| bad("expected 7 numbers")))
                    .collect::<Result<_, _>>()?;
                if v.len() != 7 {
                    return Err(bad("expected 7 numbers (tx ty tz qw qx qy qz)"));
                }
                if let Some(k) = v.iter().position(|c| !c.is_finite()) {
                    let name = ["tx", "ty", "tz", "qw", "qx", "qy", "qz"][k];
                    return Err(bad(&format!(
                        "VIEWPOINT {name} is {}, expected a finite number",
                        v[k]
                    )));
                }
                if v != [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0] {
                    viewpoint = Some([v[0], v[1], v[2]]);
                }
            }
            "DATA" => {
                let kind = match rest.first().copied() {
                    Some("ascii") => Data::Ascii,
                    Some("binary") => Data::Binary,
                    Some("binary_compressed") => Data::Compressed,
                    _ => return Err(bad("DATA must be ascii, binary or binary_compressed")),
                };
                let mut data_start = start + line.len();
                if data.get(data_start) == Some(&b'\r') {
                    data_start += 1;
                }
                if data.get(data_start) == Some(&b'\n') {
                    data_start += 1;
                }
                let n = names.len();
                if n == 0 {
                    return Err(malformed(path, "PCD header has no FIELDS line"));
                }
                let counts = counts.clone().unwrap_or_else(|| vec![1; n]);
                if sizes.len() != n || types.len() != n || counts.len() != n {
                    return Err(malformed(
                        path,
                        format!(
                            "PCD header: FIELDS has {n} entries but SIZE has {}, TYPE {}, COUNT {}",
                            sizes.len(),
                            types.len(),
                            counts.len()
                        ),
                    ));
                }
                // A point record much larger than the whole file cannot be present even
                // once: this caps every size computed from the header by the file length
                // (with slack, so a header-only file with wide fields stays valid).
                let limit = data.len().saturating_add(1 << 20);
                let mut fields = Vec::with_capacity(n);
                let mut offset = 0usize;
                for i in 0..n {
                    let ok = match types[i] {
                        Ty::F => matches!(sizes[i], 4 | 8),
                        _ => matches!(sizes[i], 1 | 2 | 4 | 8),
                    };
                    if counts[i] > limit {
                        return Err(malformed(
                            path,
                            format!(
                                "PCD header: field {:?} has COUNT {}, which exceeds what the \
                                 file's {} bytes could hold",
                                names[i],
                                counts[i],
                                data.len()
                            ),
                        ));
                    }
                    if !ok || counts[i] == 0 {
                        return Err(malformed(
                            path,
                            format!(
                                "PCD header: field {:?} has an unsupported TYPE/SIZE/COUNT {:?}/{}/{}",
                                names[i], types[i], sizes[i], counts[i]
                            ),
                        ));
                    }
                    fields.push(Field {
                        name: names[i].clone(),
                        size: sizes[i],
                        ty: types[i],
                        count: counts[i],
                        offset,
                    });
                    offset = sizes[i]
                        .checked_mul(counts[i])
                        .and_then(|b| offset.checked_add(b))
                        .filter(|&o| o <= limit)
                        .ok_or_else(|| {
                            malformed(
                                path,
                                format!(
                                    "PCD header: SIZE x COUNT of the fields up to {:?} exceeds \
                                     the file's {} bytes (one point cannot be that large)",
                                    names[i],
                                    data.len()
                                ),
                            )
                        })?;
                }
                let find = |name: &str| fields.iter().position(|f| f.name == name);
                let mut xyz = [0; 3];
                for (k, name) in ["x", "y", "z"].iter().enumerate() {
                    xyz[k] = find(name).ok_or_else(|| {
                        malformed(path, format!("PCD header: FIELDS has no {name:?}"))
                    })?;
                }
                let color = match (find("rgb"), find("rgba")) {
                    (Some(i), _) => Some((i, false)),
                    (None, Some(i)) => Some((i, true)),
                    _ => None,
                }
                .filter(|&(i, _)| fields[i].size == 4);
                let w = width.ok_or_else(|| malformed(path, "PCD header has no WIDTH"))?;
                let wh = w
                    .checked_mul(height)
                    .ok_or_else(|| malformed(path, "PCD header: WIDTH*HEIGHT overflows"))?;
                let points = npoints.unwrap_or(wh);
                if points != wh {
                    return Err(malformed(
                        path,
                        format!("PCD header: POINTS {points} != WIDTH*HEIGHT {w}*{height}"),
                    ));
                }
                return Ok(Header {
                    fields,
                    points,
                    point_size: offset,
                    data: kind,
                    data_start,
                    viewpoint,
                    xyz,
                    color,
                });
            }
            _ => return Err(bad("unknown PCD header keyword (not a PCD file?)")),
        }
    }
    Err(malformed(
        path,
        "PCD header has no DATA line (file truncated or not PCD)",
    ))
}

#[inline]
fn unpack(word: u32, rgba: bool) -> [u8; 4] {
    let [b, g, r, a] = word.to_le_bytes();
    [r, g, b, if rgba { a } else { 255 }]
}

pub(crate) fn read(path: &Path, progress: ReadProgress<'_>) -> Result<PointCloud, InputError> {
    let data = super::read_bytes(path)?;
    let h = parse_header(path, &data)?;
    let total = data.len() as u64;
    let body = &data[h.data_start..];
    let has_color = h.color.is_some();
    let points = match h.data {
        Data::Ascii => read_ascii(path, &data, &h)?,
        Data::Binary => {
            let need = h.points as u128 * h.point_size as u128;
            if (body.len() as u128) < need {
                return Err(malformed(
                    path,
                    format!(
                        "truncated: DATA binary declares {} points of {} bytes but the data ends in point {}",
                        h.points,
                        h.point_size,
                        body.len() / h.point_size.max(1)
                    ),
                ));
            }
            let rows = &body[..need as usize];
            let ps = h.point_size;
            let positions: Vec<[f64; 3]> = rows
                .par_chunks_exact(ps)
                .with_min_len(4096)
                .map(|rec| h.xyz.map(|i| h.fields[i].read(&rec[h.fields[i].offset..])))
                .collect();
            let colors: Vec<[u8; 4]> = match h.color {
                Some((i, rgba)) => rows
                    .par_chunks_exact(ps)
                    .with_min_len(4096)
                    .map(|rec| unpack(h.fields[i].read_packed(&rec[h.fields[i].offset..]), rgba))
                    .collect(),
                None => Vec::new(),
            };
            Points::from_unfiltered(positions, colors)
        }
        Data::Compressed => read_compressed(path, body, &h)?,
    };
    progress(total, total);
    let mut cloud = points.into_cloud(has_color);
    if let Some(v) = h.viewpoint {
        cloud.viewpoint_index = Some(vec![0; cloud.positions.len()]);
        cloud.viewpoints = vec![v];
    }
    Ok(cloud)
}

fn read_compressed(path: &Path, body: &[u8], h: &Header) -> Result<Points, InputError> {
    if body.len() < 8 {
        return Err(malformed(
            path,
            "truncated: DATA binary_compressed needs an 8-byte size prefix",
        ));
    }
    let csize = u32::from_le_bytes([body[0], body[1], body[2], body[3]]) as usize;
    let usize_ = u32::from_le_bytes([body[4], body[5], body[6], body[7]]) as usize;
    let expect = h.points as u128 * h.point_size as u128;
    if usize_ as u128 != expect {
        return Err(malformed(
            path,
            format!(
                "DATA binary_compressed: uncompressed size {usize_} != POINTS {} * point size {}",
                h.points, h.point_size
            ),
        ));
    }
    if body.len() - 8 < csize {
        return Err(malformed(
            path,
            format!(
                "truncated: DATA binary_compressed declares {csize} compressed bytes, only {} present",
                body.len() - 8
            ),
        ));
    }
    if h.points == 0 {
        return Ok(Points::default());
    }
    // LZF expands at most 264 bytes from a 3-byte back reference (< 89x): a
    // larger declared size is corrupt, and must not drive a huge allocation.
    if usize_ as u128 > csize as u128 * 89 + 64 {
        return Err(malformed(
            path,
            format!(
                "DATA binary_compressed: {csize} compressed bytes cannot expand to {usize_} \
                 (corrupt sizes)"
            ),
        ));
    }
    let raw = lzf::decompress(&body[8..8 + csize], usize_).map_err(|e| {
        malformed(
            path,
            format!("DATA binary_compressed: corrupt LZF data: {e}"),
        )
    })?;
    if raw.len() != usize_ {
        return Err(malformed(
            path,
            format!(
                "DATA binary_compressed: decompressed to {} bytes, expected {usize_}",
                raw.len()
            ),
        ));
    }
    // Field-major: field f's values start at points * (its row-major offset).
    let n = h.points;
    let col = |fi: usize| {
        let f = &h.fields[fi];
        // n * point_size == raw.len() (checked above), so these cannot overflow.
        let start = n * f.offset;
        (&raw[start..start + n * f.size * f.count], f.size * f.count)
    };
    let xyz = h.xyz.map(col);
    let positions: Vec<[f64; 3]> = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| {
            [0, 1, 2].map(|k| {
                let (bytes, stride) = xyz[k];
                h.fields[h.xyz[k]].read(&bytes[i * stride..])
            })
        })
        .collect();
    let colors: Vec<[u8; 4]> = match h.color {
        Some((ci, rgba)) => {
            let (bytes, stride) = col(ci);
            (0..n)
                .into_par_iter()
                .with_min_len(4096)
                .map(|i| unpack(h.fields[ci].read_packed(&bytes[i * stride..]), rgba))
                .collect()
        }
        None => Vec::new(),
    };
    Ok(Points::from_unfiltered(positions, colors))
}

fn read_ascii(path: &Path, data: &[u8], h: &Header) -> Result<Points, InputError> {
    // Token index of each field's first value.
    let mut tok_index = Vec::with_capacity(h.fields.len());
    // Counts are each <= the file length and their byte sum fits the file (checked by
    // `parse_header`), so this sum cannot overflow.
    let mut t = 0usize;
    for f in &h.fields {
        tok_index.push(t);
        t = t.saturating_add(f.count);
    }
    let ntok = t;
    let body = &data[h.data_start..];
    let has_color = h.color.is_some();
    let wanted: Vec<usize> = h.xyz.iter().map(|&i| tok_index[i]).collect();
    let color_tok = h
        .color
        .map(|(i, rgba)| (tok_index[i], h.fields[i].ty, rgba));
    let blocks: Vec<Result<Points, (usize, String)>> = text_util::newline_blocks(body, BLOCK_BYTES)
        .into_par_iter()
        .map(|range| {
            let block = &body[range.clone()];
            let mut out = Points::with_capacity(block.len() / 24, has_color);
            let mut toks: Vec<&[u8]> = Vec::with_capacity(ntok.min(256));
            for (off, line) in text_util::lines(block) {
                if text_util::is_blank(line) {
                    continue;
                }
                let at = h.data_start + range.start + off;
                toks.clear();
                toks.extend(text_util::ws_tokens(line).take(ntok));
                if toks.len() < ntok {
                    return Err((at, format!("expected {ntok} values, found {}", toks.len())));
                }
                let mut p = [0.0; 3];
                for k in 0..3 {
                    p[k] = text_util::parse_f64(toks[wanted[k]]).ok_or_else(|| {
                        (
                            at,
                            format!(
                                "field {:?}: not a number: {:?}",
                                ["x", "y", "z"][k],
                                text_util::show(toks[wanted[k]])
                            ),
                        )
                    })?;
                }
                let c = match color_tok {
                    None => None,
                    Some((ti, ty, rgba)) => {
                        let tok = toks[ti];
                        let word = match text_util::parse_uint(tok) {
                            Some(v) => u32::try_from(v).ok(),
                            None => text_util::parse_f64(tok).map(|v| match ty {
                                Ty::F => (v as f32).to_bits(),
                                _ => v as i64 as u32,
                            }),
                        };
                        let word = word.ok_or_else(|| {
                            (
                                at,
                                format!("colour field: bad value {:?}", text_util::show(tok)),
                            )
                        })?;
                        Some(unpack(word, rgba))
                    }
                };
                out.push(p, c);
            }
            Ok(out)
        })
        .collect();
    let mut ok = Vec::with_capacity(blocks.len());
    for b in blocks {
        match b {
            Ok(p) => ok.push(p),
            Err((at, what)) => {
                return Err(malformed(
                    path,
                    format!("line {}: {what}", text_util::line_number(data, at)),
                ));
            }
        }
    }
    let points = Points::concat(ok);
    let seen = points.positions.len() as u64 + points.skipped;
    if seen < h.points as u64 {
        return Err(malformed(
            path,
            format!(
                "truncated: DATA ascii declares {} points but has {seen} lines",
                h.points
            ),
        ));
    }
    if seen > h.points as u64 {
        return Err(malformed(
            path,
            format!(
                "DATA ascii declares {} points but has {seen} lines",
                h.points
            ),
        ));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_colour() {
        assert_eq!(unpack(0x80FF_4020, false), [0xFF, 0x40, 0x20, 255]);
        assert_eq!(unpack(0x80FF_4020, true), [0xFF, 0x40, 0x20, 0x80]);
    }
}
