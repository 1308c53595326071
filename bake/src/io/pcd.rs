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
//! - `VIEWPOINT` is recorded as the cloud's scanner position for orientation
//!   only when it is not the default `0 0 0 1 0 0 0` (PCL writes that default
//!   for every cloud, registered or not, so it carries no information there);
//!   any `VIEWPOINT` line is recorded as the file's scanner pose (the summary's
//!   `scanners`, the baked file's metadata), in the points' own frame, its
//!   quaternion normalized.
//!
//! Streaming: `ascii` is parsed in 4 MiB newline-aligned blocks, a few at a time
//! in parallel; `binary` in blocks of at most a quarter [`BATCH_POINTS`] records (16 MiB).
//! **`binary_compressed` is the exception**: its data section is one LZF block
//! (field-major), which must be decompressed whole, so this variant needs memory
//! for its compressed and its decompressed data block (the points are then
//! handed on in batches). The other variants need a few batches, whatever the
//! file size.

use std::path::Path;

use rayon::prelude::*;

use super::text_util::{self, BLOCK_BYTES, TextBlocks};
use super::{
    BATCH_POINTS, Emitter, FileSummary, InputError, Points, ReadProgress, Sink, io_error, malformed,
};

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
    /// The scanner position for orientation: `VIEWPOINT`'s translation, unless
    /// the line is PCL's default.
    viewpoint: Option<[f64; 3]>,
    /// `VIEWPOINT` as a pose (translation, unit quaternion `[w, x, y, z]`),
    /// whenever the header has the line, default or not.
    pose: Option<([f64; 3], [f64; 4])>,
    xyz: [usize; 3],
    color: Option<(usize, bool)>,
}

/// What the header's keyword lines said, before the `DATA` line checks it whole.
#[derive(Default)]
struct Keywords {
    names: Vec<String>,
    sizes: Vec<usize>,
    types: Vec<Ty>,
    counts: Option<Vec<usize>>,
    width: Option<usize>,
    height: Option<usize>,
    npoints: Option<usize>,
    pose: Option<([f64; 3], [f64; 4])>,
}

/// The header, line by line ([`Keywords::line`]) up to `DATA`, then checked
/// whole ([`fields_of`], [`Header`]).
fn parse_header(path: &Path, data: &[u8], file_len: u64) -> Result<Header, InputError> {
    let mut kw = Keywords::default();
    for (lineno, (start, line)) in text_util::lines(data).enumerate() {
        let text = String::from_utf8_lossy(line);
        let t = text.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let bad = |what: &str| {
            malformed(
                path,
                format!("PCD header line {}: {what}: {t:?}", lineno + 1),
            )
        };
        if let Some(kind) = kw.line(t, &bad)? {
            let mut data_start = start + line.len();
            if data.get(data_start) == Some(&b'\r') {
                data_start += 1;
            }
            if data.get(data_start) == Some(&b'\n') {
                data_start += 1;
            }
            return kw.finish(path, file_len, kind, data_start);
        }
    }
    Err(malformed(
        path,
        "PCD header has no DATA line (file truncated or not PCD)",
    ))
}

impl Keywords {
    /// Take one keyword line (`t`, trimmed, not a comment); `Some` at `DATA`.
    /// `bad` makes the error naming the file and the line.
    fn line(
        &mut self,
        t: &str,
        bad: &dyn Fn(&str) -> InputError,
    ) -> Result<Option<Data>, InputError> {
        let mut words = t.split_ascii_whitespace();
        let key = words.next().unwrap_or_default();
        let rest: Vec<&str> = words.collect();
        let nums = || -> Result<Vec<usize>, InputError> {
            rest.iter()
                .map(|w| w.parse().map_err(|_| bad("expected integers")))
                .collect()
        };
        let first = || -> Result<usize, InputError> {
            nums()?.first().copied().ok_or_else(|| bad("missing value"))
        };
        match key {
            "VERSION" => {}
            "FIELDS" | "COLUMNS" => self.names = rest.iter().map(|s| s.to_string()).collect(),
            "SIZE" => self.sizes = nums()?,
            "TYPE" => {
                self.types = rest
                    .iter()
                    .map(|w| match *w {
                        "I" => Ok(Ty::I),
                        "U" => Ok(Ty::U),
                        "F" => Ok(Ty::F),
                        _ => Err(bad("TYPE must be I, U or F")),
                    })
                    .collect::<Result<_, _>>()?
            }
            "COUNT" => self.counts = Some(nums()?),
            "WIDTH" => self.width = Some(first()?),
            "HEIGHT" => self.height = Some(first()?),
            "POINTS" => self.npoints = Some(first()?),
            "VIEWPOINT" => self.pose = Some(viewpoint(&rest, bad)?),
            "DATA" => {
                return match rest.first().copied() {
                    Some("ascii") => Ok(Some(Data::Ascii)),
                    Some("binary") => Ok(Some(Data::Binary)),
                    Some("binary_compressed") => Ok(Some(Data::Compressed)),
                    _ => Err(bad("DATA must be ascii, binary or binary_compressed")),
                };
            }
            _ => return Err(bad("unknown PCD header keyword (not a PCD file?)")),
        }
        Ok(None)
    }

    /// The header, at its `DATA` line: fields, xyz and colour, point count.
    fn finish(
        self,
        path: &Path,
        file_len: u64,
        data: Data,
        data_start: usize,
    ) -> Result<Header, InputError> {
        let (fields, point_size) = fields_of(path, &self, file_len)?;
        let find = |name: &str| fields.iter().position(|f| f.name == name);
        let mut xyz = [0; 3];
        for (k, name) in ["x", "y", "z"].iter().enumerate() {
            xyz[k] = find(name)
                .ok_or_else(|| malformed(path, format!("PCD header: FIELDS has no {name:?}")))?;
        }
        let color = match (find("rgb"), find("rgba")) {
            (Some(i), _) => Some((i, false)),
            (None, Some(i)) => Some((i, true)),
            _ => None,
        }
        .filter(|&(i, _)| fields[i].size == 4);
        let w = self
            .width
            .ok_or_else(|| malformed(path, "PCD header has no WIDTH"))?;
        let height = self.height.unwrap_or(1);
        let wh = w
            .checked_mul(height)
            .ok_or_else(|| malformed(path, "PCD header: WIDTH*HEIGHT overflows"))?;
        let points = self.npoints.unwrap_or(wh);
        if points != wh {
            return Err(malformed(
                path,
                format!("PCD header: POINTS {points} != WIDTH*HEIGHT {w}*{height}"),
            ));
        }
        // PCL writes the default for every cloud, registered or not: as a
        // viewpoint for orientation it carries no information.
        let viewpoint = self
            .pose
            .filter(|&(t, q)| t != [0.0; 3] || q != [1.0, 0.0, 0.0, 0.0])
            .map(|(t, _)| t);
        Ok(Header {
            fields,
            points,
            point_size,
            data,
            data_start,
            viewpoint,
            pose: self.pose,
            xyz,
            color,
        })
    }
}

/// `VIEWPOINT tx ty tz qw qx qy qz`: the translation and the quaternion,
/// normalized (a quaternion of length 0, or too small or large to normalize,
/// is an error).
fn viewpoint(
    rest: &[&str],
    bad: &dyn Fn(&str) -> InputError,
) -> Result<([f64; 3], [f64; 4]), InputError> {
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
    let q = [v[3], v[4], v[5], v[6]];
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !(norm.is_finite() && norm > 1e-12) {
        return Err(bad(&format!(
            "VIEWPOINT quaternion (qw qx qy qz) has length {norm}, which cannot be \
             normalized to a rotation"
        )));
    }
    Ok(([v[0], v[1], v[2]], q.map(|c| c / norm)))
}

/// The fields' layout in a row-major point record, and the record's size,
/// every size capped by what the file could hold.
fn fields_of(path: &Path, kw: &Keywords, file_len: u64) -> Result<(Vec<Field>, usize), InputError> {
    let (names, sizes, types) = (&kw.names, &kw.sizes, &kw.types);
    let n = names.len();
    if n == 0 {
        return Err(malformed(path, "PCD header has no FIELDS line"));
    }
    let counts = kw.counts.clone().unwrap_or_else(|| vec![1; n]);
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
    let limit = (file_len as usize).saturating_add(1 << 20);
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
                    names[i], counts[i], file_len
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
                        names[i], file_len
                    ),
                )
            })?;
    }
    Ok((fields, offset))
}

#[inline]
fn unpack(word: u32, rgba: bool) -> [u8; 4] {
    let [b, g, r, a] = word.to_le_bytes();
    [r, g, b, if rgba { a } else { 255 }]
}

pub(crate) fn stream(
    path: &Path,
    progress: ReadProgress<'_>,
    sink: Sink<'_>,
) -> Result<FileSummary, InputError> {
    let file_len = super::file_len(path)?;
    let head = super::stream::read_header(path, file_len, b"DATA")?;
    let h = parse_header(path, &head, file_len)?;
    let first_line = memchr::memchr_iter(b'\n', &head[..h.data_start]).count() as u64 + 1;
    drop(head);
    let body_len = file_len - h.data_start as u64;
    let mut sink = sink;
    let mut out = Emitter::new(&mut sink, h.color.is_some(), false);
    out.begin_segment(0, h.viewpoint)?;
    match h.data {
        Data::Ascii => {
            out.reserve((h.points as u64).min(body_len / 6 + 1))?;
            stream_ascii(path, &h, first_line, file_len, progress, &mut out)?
        }
        Data::Binary => {
            let need = h.points as u128 * h.point_size as u128;
            if u128::from(body_len) < need {
                return Err(malformed(
                    path,
                    format!(
                        "truncated: DATA binary declares {} points of {} bytes but the data ends in point {}",
                        h.points,
                        h.point_size,
                        body_len / h.point_size.max(1) as u64
                    ),
                ));
            }
            out.reserve(h.points as u64)?;
            stream_binary(path, &h, file_len, progress, &mut out)?
        }
        Data::Compressed => stream_compressed(path, &h, body_len, &mut out)?,
    }
    progress(file_len, file_len);
    let mut summary = out.finish()?;
    // The reader applies no transform to the points: VIEWPOINT is already in
    // their frame (as PCL's normal estimation takes it).
    summary.scanners = h
        .pose
        .map(|(position, rotation)| super::ScannerPose {
            source: path.to_path_buf(),
            position,
            rotation,
        })
        .into_iter()
        .collect();
    Ok(summary)
}

/// Rows of binary data decoded per block, at most this many bytes (and at most
/// a quarter batch of rows: the decoded block is copied into the batch).
const BLOCK_ROW_BYTES: usize = 16 << 20;

/// A point record larger than this is read field by field (only x, y, z and
/// colour), not whole.
const WIDE_ROW: usize = 1 << 20;

fn stream_binary(
    path: &Path,
    h: &Header,
    file_len: u64,
    progress: ReadProgress<'_>,
    out: &mut Emitter<'_, '_>,
) -> Result<(), InputError> {
    use std::io::{Read, Seek, SeekFrom};
    let io = |e| io_error(path, e);
    let mut f = std::fs::File::open(path).map_err(io)?;
    let ps = h.point_size;
    let start = h.data_start as u64;
    if ps > WIDE_ROW {
        // Few points, each huge (a field with a large COUNT): read the fields needed.
        let mut need: Vec<usize> = h.xyz.to_vec();
        if let Some((ci, _)) = h.color {
            need.push(ci);
        }
        for i in 0..h.points as u64 {
            let row = start + i * ps as u64;
            let mut vals = [0u8; 32];
            for (k, &fi) in need.iter().enumerate() {
                let fl = &h.fields[fi];
                f.seek(SeekFrom::Start(row + fl.offset as u64))
                    .map_err(io)?;
                f.read_exact(&mut vals[k * 8..k * 8 + fl.size])
                    .map_err(io)?;
            }
            let p = [0, 1, 2].map(|k| h.fields[h.xyz[k]].read(&vals[k * 8..]));
            let c = h
                .color
                .map(|(ci, rgba)| unpack(h.fields[ci].read_packed(&vals[24..]), rgba));
            out.push(p, c)?;
        }
        return Ok(());
    }
    f.seek(SeekFrom::Start(start)).map_err(io)?;
    let mut r = std::io::BufReader::with_capacity(1 << 20, f);
    let per_block = (BLOCK_ROW_BYTES / ps.max(1)).clamp(1, BATCH_POINTS / 4);
    let mut buf = Vec::new();
    let mut left = h.points;
    while left > 0 {
        let n = per_block.min(left);
        left -= n;
        buf.resize(n * ps, 0);
        r.read_exact(&mut buf).map_err(io)?;
        let positions: Vec<[f64; 3]> = buf
            .par_chunks_exact(ps)
            .with_min_len(4096)
            .map(|rec| h.xyz.map(|i| h.fields[i].read(&rec[h.fields[i].offset..])))
            .collect();
        let colors: Vec<[u8; 4]> = match h.color {
            Some((i, rgba)) => buf
                .par_chunks_exact(ps)
                .with_min_len(4096)
                .map(|rec| unpack(h.fields[i].read_packed(&rec[h.fields[i].offset..]), rgba))
                .collect(),
            None => Vec::new(),
        };
        out.extend(Points::from_unfiltered(positions, colors))?;
        progress(start + ((h.points - left) * ps) as u64, file_len);
    }
    Ok(())
}

/// `binary_compressed`: one LZF block for the whole data section, so the one
/// variant read whole (its compressed and decompressed block); the points are
/// then handed on in batches.
fn stream_compressed(
    path: &Path,
    h: &Header,
    body_len: u64,
    out: &mut Emitter<'_, '_>,
) -> Result<(), InputError> {
    use std::io::{Read, Seek, SeekFrom};
    let io = |e| io_error(path, e);
    if body_len < 8 {
        return Err(malformed(
            path,
            "truncated: DATA binary_compressed needs an 8-byte size prefix",
        ));
    }
    let mut f = std::fs::File::open(path).map_err(io)?;
    f.seek(SeekFrom::Start(h.data_start as u64)).map_err(io)?;
    let mut sizes = [0u8; 8];
    f.read_exact(&mut sizes).map_err(io)?;
    let csize = u32::from_le_bytes([sizes[0], sizes[1], sizes[2], sizes[3]]) as usize;
    let usize_ = u32::from_le_bytes([sizes[4], sizes[5], sizes[6], sizes[7]]) as usize;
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
    if body_len - 8 < csize as u64 {
        return Err(malformed(
            path,
            format!(
                "truncated: DATA binary_compressed declares {csize} compressed bytes, only {} present",
                body_len - 8
            ),
        ));
    }
    if h.points == 0 {
        return Ok(());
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
    let mut compressed = vec![0u8; csize];
    f.read_exact(&mut compressed).map_err(io)?;
    let raw = lzf::decompress(&compressed, usize_).map_err(|e| {
        malformed(
            path,
            format!("DATA binary_compressed: corrupt LZF data: {e}"),
        )
    })?;
    drop(compressed);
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
    let color = h.color.map(|(ci, rgba)| (ci, rgba, col(ci)));
    let mut at = 0;
    while at < n {
        let end = (at + BATCH_POINTS / 4).min(n);
        let positions: Vec<[f64; 3]> = (at..end)
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| {
                [0, 1, 2].map(|k| {
                    let (bytes, stride) = xyz[k];
                    h.fields[h.xyz[k]].read(&bytes[i * stride..])
                })
            })
            .collect();
        let colors: Vec<[u8; 4]> = match color {
            Some((ci, rgba, (bytes, stride))) => (at..end)
                .into_par_iter()
                .with_min_len(4096)
                .map(|i| unpack(h.fields[ci].read_packed(&bytes[i * stride..]), rgba))
                .collect(),
            None => Vec::new(),
        };
        out.extend(Points::from_unfiltered(positions, colors))?;
        at = end;
    }
    Ok(())
}

fn parse_ascii_block(
    h: &Header,
    ntok: usize,
    wanted: &[usize],
    color_tok: Option<(usize, Ty, bool)>,
    block: &[u8],
) -> Result<Points, (usize, String)> {
    let mut out = Points::with_capacity(block.len() / 24, h.color.is_some());
    let mut toks: Vec<&[u8]> = Vec::with_capacity(ntok.min(256));
    for (at, line) in text_util::lines(block) {
        if text_util::is_blank(line) {
            continue;
        }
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
}

fn stream_ascii(
    path: &Path,
    h: &Header,
    first_line: u64,
    file_len: u64,
    progress: ReadProgress<'_>,
    out: &mut Emitter<'_, '_>,
) -> Result<(), InputError> {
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
    let wanted: Vec<usize> = h.xyz.iter().map(|&i| tok_index[i]).collect();
    let color_tok = h
        .color
        .map(|(i, rgba)| (tok_index[i], h.fields[i].ty, rgba));
    let mut blocks = TextBlocks::open(path, h.data_start as u64, first_line, BLOCK_BYTES)?;
    let mut seen = 0u64;
    loop {
        let wave = blocks.wave(path, text_util::wave_len())?;
        if wave.is_empty() {
            break;
        }
        text_util::parse_wave(
            path,
            &wave,
            |b| parse_ascii_block(h, ntok, &wanted, color_tok, &b.data),
            |p| {
                seen += p.positions.len() as u64 + p.skipped;
                out.extend(p)
            },
            progress,
            file_len,
        )?;
    }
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
    Ok(())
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
