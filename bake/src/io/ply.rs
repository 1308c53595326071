//! Stanford PLY reader: ascii, binary_little_endian, binary_big_endian.
//!
//! Hand-written rather than `ply-rs-bw` (4.x): that crate reads a line into a
//! `String` per element and builds a key map (or calls a property-access trait
//! once per property) per element, on one thread, so each vertex costs several
//! allocations and dynamic calls. PLY's grammar is a dozen header keywords, and
//! the hot path here is trivial: the binary vertex element with a fixed stride
//! is decoded straight from the file buffer in parallel blocks (memory-bandwidth
//! bound), and ASCII lines are tokenized in place in parallel newline-aligned
//! blocks with no per-line allocation. Everything the crate would add (a generic
//! element model) is exactly what we skip.
//!
//! Measured (3 M vertices `x y z red green blue`, same 2-core machine under
//! the same load, whole read to `Vec`s): ply-rs-bw 4.0.1 `DefaultElement`
//! 4.8 s binary / 7.4 s ASCII (0.6 / 0.4 Mpts/s); this reader 0.5 s / 1.5 s
//! (6 / 2 Mpts/s; ~60 / ~180 ns of CPU per vertex, so it scales with cores).
//!
//! Supported: any element order; extra properties and elements (faces,
//! `range_grid`, `tristrips`, list properties anywhere, including in the vertex
//! element) are skipped; unknown header lines (`obj_info`, `comment`, other
//! vendor keywords) are ignored; `x y z` of any scalar type; colour from
//! `red green blue [alpha]` (also `r g b a` and `diffuse_*`): integer types are
//! taken as 0..255 (`ushort` as 0..65535, mapped with `>> 8`), float types as
//! 0..1. Every declared element must be fully present in the data: a truncated
//! file is an error naming the element and the instance where the data ends.
//!
//! Streaming: the file is never held whole. Binary: elements before and after
//! the vertex element are skipped by seeking (list lengths read one by one),
//! fixed-stride vertices are read in blocks of at most 16 MiB and decoded in
//! parallel; vertices with list properties are walked one by one through a
//! 1 MiB buffer. ASCII: the lines are read in 4 MiB newline-aligned blocks, a
//! few at a time, the vertex lines of each parsed in parallel; a truncated
//! vertex element is reported before what its partial last line would give.

use std::path::Path;

use rayon::prelude::*;

use super::text_util::{self, BLOCK_BYTES, TextBlock, TextBlocks};
use super::{
    BATCH_POINTS, Emitter, FileSummary, InputError, Points, ReadProgress, Sink, io_error, malformed,
};

/// A PLY scalar property type (also used by the quality harness's mesh reader).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    /// `char` / `int8`.
    I8,
    /// `uchar` / `uint8`.
    U8,
    /// `short` / `int16`.
    I16,
    /// `ushort` / `uint16`.
    U16,
    /// `int` / `int32`.
    I32,
    /// `uint` / `uint32`.
    U32,
    /// `float` / `float32`.
    F32,
    /// `double` / `float64`.
    F64,
}

impl Scalar {
    /// The type named in a `property` header line, or `None` if unknown.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    /// Bytes per value in a binary body.
    pub fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    /// Decode one value (big-endian when `be`); `b` must hold at least `self.size()` bytes.
    #[inline]
    pub fn read(self, b: &[u8], be: bool) -> f64 {
        #[inline]
        fn arr<const N: usize>(b: &[u8], be: bool) -> [u8; N] {
            let mut a = [0u8; N];
            a.copy_from_slice(&b[..N]);
            if be {
                a.reverse();
            }
            a
        }
        match self {
            Self::I8 => f64::from(b[0] as i8),
            Self::U8 => f64::from(b[0]),
            Self::I16 => f64::from(i16::from_le_bytes(arr(b, be))),
            Self::U16 => f64::from(u16::from_le_bytes(arr(b, be))),
            Self::I32 => f64::from(i32::from_le_bytes(arr(b, be))),
            Self::U32 => f64::from(u32::from_le_bytes(arr(b, be))),
            Self::F32 => f64::from(f32::from_le_bytes(arr(b, be))),
            Self::F64 => f64::from_le_bytes(arr(b, be)),
        }
    }

    /// A colour channel of this type as 0..255.
    #[inline]
    fn to_channel(self, v: f64) -> u8 {
        let v = match self {
            Self::F32 | Self::F64 => v * 255.0,
            Self::U16 => (v as u32 >> 8) as f64,
            _ => v,
        };
        if v.is_nan() {
            0
        } else {
            v.round().clamp(0.0, 255.0) as u8
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
}

impl Element {
    /// Bytes per instance when all properties are scalars.
    fn fixed_stride(&self) -> Option<usize> {
        self.props
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(s) => Some(s.size()),
                Kind::List { .. } => None,
            })
            .sum()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    /// Byte offset of the first data byte (just after `end_header\n`).
    data_start: usize,
}

fn parse_header(path: &Path, data: &[u8]) -> Result<Header, InputError> {
    if !(data.starts_with(b"ply\n") || data.starts_with(b"ply\r\n")) {
        return Err(malformed(
            path,
            format!(
                "not a PLY file: it must start with the line \"ply\" (starts with {:?})",
                String::from_utf8_lossy(&data[..data.len().min(16)])
            ),
        ));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (lineno, (start, line)) in text_util::lines(data).enumerate().skip(1) {
        let lineno = lineno + 1;
        let text = String::from_utf8_lossy(line);
        let mut words = text.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let bad = |what: &str| malformed(path, format!("header line {lineno}: {what}: {text:?}"));
        match keyword {
            "format" => {
                encoding = Some(match words.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::BinaryLe,
                    Some("binary_big_endian") => Encoding::BinaryBe,
                    _ => return Err(bad("unknown format")),
                });
            }
            "element" => {
                let (Some(name), Some(count)) = (words.next(), words.next()) else {
                    return Err(bad("expected `element NAME COUNT`"));
                };
                let count: u64 = count.parse().map_err(|_| bad("bad element count"))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            "property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(bad("property before any element"));
                };
                let ty = words
                    .next()
                    .ok_or_else(|| bad("expected a property type"))?;
                let kind = if ty == "list" {
                    let count = words.next().and_then(Scalar::parse);
                    let item = words.next().and_then(Scalar::parse);
                    match (count, item) {
                        (Some(count), Some(item))
                            if !matches!(count, Scalar::F32 | Scalar::F64) =>
                        {
                            Kind::List { count, item }
                        }
                        _ => return Err(bad("bad list property types")),
                    }
                } else {
                    Kind::Scalar(Scalar::parse(ty).ok_or_else(|| bad("unknown property type"))?)
                };
                let name = words.next().ok_or_else(|| bad("property without a name"))?;
                el.props.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            "end_header" => {
                let mut data_start = start + line.len();
                // Skip the line end exactly ("\n" or "\r\n"); binary data follows.
                if data.get(data_start) == Some(&b'\r') {
                    data_start += 1;
                }
                if data.get(data_start) == Some(&b'\n') {
                    data_start += 1;
                }
                let encoding =
                    encoding.ok_or_else(|| malformed(path, "PLY header has no `format` line"))?;
                return Ok(Header {
                    encoding,
                    elements,
                    data_start,
                });
            }
            // comment, obj_info and vendor extensions carry nothing we need.
            _ => {}
        }
    }
    Err(malformed(
        path,
        "PLY header has no `end_header` line (file truncated or not PLY)",
    ))
}

/// Slots of the wanted vertex properties.
const X: usize = 0;
const R: usize = 3;
const A: usize = 6;

struct VertexLayout {
    /// For each vertex property, the slot (x y z r g b a) it fills.
    slot: Vec<Option<usize>>,
    /// Type of each slot's property.
    ty: [Scalar; 7],
    has_color: bool,
    has_alpha: bool,
}

fn vertex_layout(path: &Path, el: &Element) -> Result<VertexLayout, InputError> {
    let names: [&[&str]; 7] = [
        &["x"],
        &["y"],
        &["z"],
        &["red", "r", "diffuse_red"],
        &["green", "g", "diffuse_green"],
        &["blue", "b", "diffuse_blue"],
        &["alpha", "a", "diffuse_alpha"],
    ];
    let mut slot = vec![None; el.props.len()];
    let mut ty = [Scalar::F32; 7];
    let mut found = [false; 7];
    for (pi, p) in el.props.iter().enumerate() {
        let Some(s) = names.iter().position(|n| n.contains(&p.name.as_str())) else {
            continue;
        };
        if found[s] {
            continue;
        }
        match p.kind {
            Kind::Scalar(t) => {
                slot[pi] = Some(s);
                ty[s] = t;
                found[s] = true;
            }
            Kind::List { .. } if s < R => {
                return Err(malformed(
                    path,
                    format!("vertex property {:?} is a list, expected a scalar", p.name),
                ));
            }
            Kind::List { .. } => {}
        }
    }
    for (s, n) in ["x", "y", "z"].iter().enumerate() {
        if !found[s] {
            return Err(malformed(
                path,
                format!("the vertex element has no {n:?} property"),
            ));
        }
    }
    Ok(VertexLayout {
        slot,
        ty,
        has_color: found[R] && found[R + 1] && found[R + 2],
        has_alpha: found[A],
    })
}

impl VertexLayout {
    #[inline]
    fn color(&self, vals: &[f64; 7]) -> [u8; 4] {
        let a = if self.has_alpha {
            self.ty[A].to_channel(vals[A])
        } else {
            255
        };
        [
            self.ty[R].to_channel(vals[R]),
            self.ty[R + 1].to_channel(vals[R + 1]),
            self.ty[R + 2].to_channel(vals[R + 2]),
            a,
        ]
    }

    #[inline]
    fn emit(&self, vals: &[f64; 7], out: &mut Emitter<'_, '_>) -> Result<(), InputError> {
        let p = [vals[X], vals[X + 1], vals[X + 2]];
        out.push(p, self.has_color.then(|| self.color(vals)))
    }
}

pub(crate) fn stream(
    path: &Path,
    progress: ReadProgress<'_>,
    sink: Sink<'_>,
) -> Result<FileSummary, InputError> {
    let file_len = super::file_len(path)?;
    let head = super::stream::read_header(path, file_len, b"end_header")?;
    let header = parse_header(path, &head)?;
    drop(head);
    let vi = header
        .elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| malformed(path, "the PLY header declares no `vertex` element"))?;
    let layout = vertex_layout(path, &header.elements[vi])?;
    let mut sink = sink;
    let mut out = Emitter::new(&mut sink, layout.has_color, false);
    let el = &header.elements[vi];
    out.reserve(el.count.min(file_len / 4 + 1))?;
    match header.encoding {
        Encoding::Ascii => stream_ascii(path, file_len, &header, vi, &layout, progress, &mut out)?,
        e => {
            let mut src = Src::open(path, header.data_start as u64, file_len)?;
            stream_binary(
                &mut src,
                &header,
                vi,
                &layout,
                e == Encoding::BinaryBe,
                progress,
                &mut out,
            )?
        }
    }
    progress(file_len, file_len);
    out.finish()
}

fn truncated(path: &Path, el: &Element, index: u64, offset: u64) -> InputError {
    malformed(
        path,
        format!(
            "truncated: element {:?} declares {} instances but the data ends in instance {} \
             (byte offset {offset})",
            el.name, el.count, index
        ),
    )
}

/// A binary PLY body read sequentially: the position and the file length are
/// known, so every bounds check is arithmetic, as on a whole buffer.
struct Src<'p> {
    path: &'p Path,
    r: std::io::BufReader<std::fs::File>,
    pos: u64,
    len: u64,
}

impl<'p> Src<'p> {
    fn open(path: &'p Path, pos: u64, len: u64) -> Result<Self, InputError> {
        use std::io::{Seek, SeekFrom};
        let mut f = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
        f.seek(SeekFrom::Start(pos))
            .map_err(|e| io_error(path, e))?;
        Ok(Src {
            path,
            r: std::io::BufReader::with_capacity(1 << 20, f),
            pos,
            len,
        })
    }

    /// Move to `pos` (forward or back).
    fn goto(&mut self, pos: u64) -> Result<(), InputError> {
        let delta = pos as i128 - self.pos as i128;
        if delta != 0 {
            self.r
                .seek_relative(delta as i64)
                .map_err(|e| io_error(self.path, e))?;
            self.pos = pos;
        }
        Ok(())
    }

    /// Read `buf.len()` bytes at the current position (the caller checked they exist).
    fn read(&mut self, buf: &mut [u8]) -> Result<(), InputError> {
        use std::io::Read;
        self.r.read_exact(buf).map_err(|e| io_error(self.path, e))?;
        self.pos += buf.len() as u64;
        Ok(())
    }

    /// One value of type `s` at `pos`, `None` when the data ends inside it.
    fn scalar(&mut self, pos: u64, s: Scalar, be: bool) -> Result<Option<f64>, InputError> {
        let n = s.size() as u64;
        if pos + n > self.len {
            return Ok(None);
        }
        self.goto(pos)?;
        let mut b = [0u8; 8];
        self.read(&mut b[..n as usize])?;
        Ok(Some(s.read(&b, be)))
    }
}

/// Skip one binary instance of `el` at `pos`; `None` when the data ends inside it.
fn skip_binary(
    src: &mut Src<'_>,
    el: &Element,
    mut pos: u64,
    be: bool,
) -> Result<Option<Result<u64, String>>, InputError> {
    for p in &el.props {
        match p.kind {
            Kind::Scalar(s) => pos += s.size() as u64,
            Kind::List { count, item } => {
                let Some(n) = src.scalar(pos, count, be)? else {
                    return Ok(None);
                };
                if n < 0.0 {
                    return Ok(Some(Err(format!(
                        "negative list length {n} in property {:?}",
                        p.name
                    ))));
                }
                pos += count.size() as u64 + n as u64 * item.size() as u64;
            }
        }
        if pos > src.len {
            return Ok(None);
        }
    }
    Ok(Some(Ok(pos)))
}

fn skip_binary_element(
    src: &mut Src<'_>,
    el: &Element,
    pos: u64,
    be: bool,
) -> Result<u64, InputError> {
    let path = src.path;
    let len = src.len;
    if let Some(stride) = el.fixed_stride() {
        let need = (stride as u128) * u128::from(el.count);
        let have = u128::from(len - pos.min(len));
        if need > have {
            let index = if stride == 0 {
                0
            } else {
                (have / stride as u128) as u64
            };
            return Err(truncated(path, el, index, len));
        }
        return Ok(pos + need as u64);
    }
    let mut pos = pos;
    for i in 0..el.count {
        match skip_binary(src, el, pos, be)? {
            None => return Err(truncated(path, el, i, len)),
            Some(Err(what)) => {
                return Err(malformed(
                    path,
                    format!(
                        "element {:?} instance {i} (byte offset {pos}): {what}",
                        el.name
                    ),
                ));
            }
            Some(Ok(next)) => pos = next,
        }
    }
    Ok(pos)
}

/// Bytes of fixed-stride records decoded per block, at most (and at most a
/// quarter batch of records: the decoded block is copied into the batch).
const BLOCK_RECORD_BYTES: usize = 16 << 20;

fn stream_binary(
    src: &mut Src<'_>,
    header: &Header,
    vi: usize,
    layout: &VertexLayout,
    be: bool,
    progress: ReadProgress<'_>,
    out: &mut Emitter<'_, '_>,
) -> Result<(), InputError> {
    let path = src.path;
    let mut pos = header.data_start as u64;
    for el in &header.elements[..vi] {
        pos = skip_binary_element(src, el, pos, be)?;
    }
    let el = &header.elements[vi];
    let total = src.len;
    if let Some(stride) = el.fixed_stride() {
        let end = skip_binary_element(src, el, pos, be)?;
        // Byte offset of each slot's property within an instance.
        let mut offsets: Vec<(usize, usize, Scalar)> = Vec::new();
        let mut off = 0;
        for (pi, p) in el.props.iter().enumerate() {
            if let (Kind::Scalar(s), Some(slot)) = (p.kind, layout.slot[pi]) {
                offsets.push((slot, off, s));
            }
            if let Kind::Scalar(s) = p.kind {
                off += s.size();
            }
        }
        let decode = |inst: &[u8]| {
            let mut vals = [0.0f64; 7];
            for &(slot, off, s) in &offsets {
                vals[slot] = s.read(&inst[off..], be);
            }
            vals
        };
        // Fixed stride: blocks of records decoded in parallel straight into the
        // batch's vectors (rayon's indexed collect writes each instance in place).
        let per_block = (BLOCK_RECORD_BYTES / stride.max(1)).clamp(1, BATCH_POINTS / 4) as u64;
        let mut buf = Vec::new();
        src.goto(pos)?;
        let mut left = el.count;
        while left > 0 {
            let n = per_block.min(left);
            buf.resize(n as usize * stride, 0);
            src.read(&mut buf)?;
            left -= n;
            let positions: Vec<[f64; 3]> = buf
                .par_chunks_exact(stride)
                .with_min_len(4096)
                .map(|inst| {
                    let v = decode(inst);
                    [v[X], v[X + 1], v[X + 2]]
                })
                .collect();
            let colors: Vec<[u8; 4]> = if layout.has_color {
                buf.par_chunks_exact(stride)
                    .with_min_len(4096)
                    .map(|inst| layout.color(&decode(inst)))
                    .collect()
            } else {
                Vec::new()
            };
            out.extend(Points::from_unfiltered(positions, colors))?;
            progress(src.pos, total);
        }
        pos = end;
    } else {
        // Lists inside the vertex element: variable stride, walk sequentially.
        let mut vals = [0.0f64; 7];
        for i in 0..el.count {
            let start = pos;
            for (pi, p) in el.props.iter().enumerate() {
                match p.kind {
                    Kind::Scalar(s) => {
                        let Some(v) = src.scalar(pos, s, be)? else {
                            return Err(truncated(path, el, i, total));
                        };
                        if let Some(slot) = layout.slot[pi] {
                            vals[slot] = v;
                        }
                        pos += s.size() as u64;
                    }
                    Kind::List { .. } => {
                        let single = Element {
                            name: String::new(),
                            count: 1,
                            props: vec![p.clone()],
                        };
                        match skip_binary(src, &single, pos, be)? {
                            None => return Err(truncated(path, el, i, total)),
                            Some(Err(what)) => {
                                return Err(malformed(
                                    path,
                                    format!("vertex {i} (byte offset {start}): {what}"),
                                ));
                            }
                            Some(Ok(next)) => pos = next,
                        }
                    }
                }
            }
            layout.emit(&vals, out)?;
            if i % (1 << 20) == 0 {
                progress(pos, total);
            }
        }
    }
    for el in &header.elements[vi + 1..] {
        pos = skip_binary_element(src, el, pos, be)?;
    }
    Ok(())
}

/// Pass over the `el.count` non-blank lines of `el`.
fn skip_ascii_element(
    path: &Path,
    el: &Element,
    blocks: &mut TextBlocks,
    file_len: u64,
) -> Result<(), InputError> {
    blocks
        .skip_nonblank(path, el.count)?
        .map_err(|found| truncated(path, el, found, file_len))
}

/// Parse the vertex lines of one block.
fn parse_ascii_block(
    el: &Element,
    layout: &VertexLayout,
    block: &TextBlock,
) -> Result<Points, (usize, String)> {
    let data = &block.data;
    let mut out = Points::with_capacity(data.len() / 24, layout.has_color);
    let mut vals = [0.0f64; 7];
    for (at, line) in text_util::lines(data) {
        if text_util::is_blank(line) {
            continue;
        }
        let mut toks = text_util::ws_tokens(line);
        for (pi, p) in el.props.iter().enumerate() {
            let Some(tok) = toks.next() else {
                return Err((at, format!("vertex line ends before property {:?}", p.name)));
            };
            match p.kind {
                Kind::Scalar(_) => {
                    if let Some(slot) = layout.slot[pi] {
                        vals[slot] = text_util::parse_f64(tok).ok_or_else(|| {
                            (
                                at,
                                format!(
                                    "property {:?}: not a number: {:?}",
                                    p.name,
                                    text_util::show(tok)
                                ),
                            )
                        })?;
                    }
                }
                Kind::List { .. } => {
                    let n = text_util::parse_uint(tok).ok_or_else(|| {
                        (
                            at,
                            format!("list {:?}: bad length {:?}", p.name, text_util::show(tok)),
                        )
                    })?;
                    for _ in 0..n {
                        if toks.next().is_none() {
                            return Err((
                                at,
                                format!("list {:?} shorter than its length {n}", p.name),
                            ));
                        }
                    }
                }
            }
        }
        let p = [vals[X], vals[X + 1], vals[X + 2]];
        out.push(p, layout.has_color.then(|| layout.color(&vals)));
    }
    Ok(out)
}

fn stream_ascii(
    path: &Path,
    file_len: u64,
    header: &Header,
    vi: usize,
    layout: &VertexLayout,
    progress: ReadProgress<'_>,
    out: &mut Emitter<'_, '_>,
) -> Result<(), InputError> {
    // The header ends with a line end, so the data starts on the line after it
    // (the header is ASCII text: its lines are counted in the bytes before).
    let head = super::read_head(path, header.data_start)?;
    let first_line = memchr::memchr_iter(b'\n', &head).count() as u64 + 1;
    drop(head);
    let mut blocks = TextBlocks::open(path, header.data_start as u64, first_line, BLOCK_BYTES)?;
    for el in &header.elements[..vi] {
        skip_ascii_element(path, el, &mut blocks, file_len)?;
    }
    let el = &header.elements[vi];
    let mut left = el.count;
    while left > 0 {
        // A wave of blocks, the last one cut after the element's last line.
        let mut wave = Vec::new();
        let mut eof = false;
        for _ in 0..text_util::wave_len() {
            let Some(mut b) = blocks.next(path)? else {
                eof = true;
                break;
            };
            let c = text_util::count_nonblank(&b.data);
            if c >= left {
                let end = text_util::nth_nonblank_end(&b.data, left).unwrap_or(b.data.len());
                let rest = TextBlock {
                    data: b.data[end..].to_vec(),
                    offset: b.offset + end as u64,
                    line: b.line_at(end),
                };
                b.data.truncate(end);
                blocks.unread(rest, 0);
                left = 0;
                wave.push(b);
                break;
            }
            left -= c;
            wave.push(b);
        }
        // Truncation is reported before what the partial last line would give.
        if eof && left > 0 {
            return Err(truncated(path, el, el.count - left, file_len));
        }
        text_util::parse_wave(
            path,
            &wave,
            |b| parse_ascii_block(el, layout, b),
            |p| out.extend(p),
            progress,
            file_len,
        )?;
    }
    for el in &header.elements[vi + 1..] {
        skip_ascii_element(path, el, &mut blocks, file_len)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_decoding_both_endians() {
        let v = 1234.5f32;
        assert_eq!(Scalar::F32.read(&v.to_le_bytes(), false), 1234.5);
        assert_eq!(Scalar::F32.read(&v.to_be_bytes(), true), 1234.5);
        assert_eq!(Scalar::I16.read(&(-7i16).to_be_bytes(), true), -7.0);
        assert_eq!(
            Scalar::U32.read(&u32::MAX.to_le_bytes(), false),
            f64::from(u32::MAX)
        );
        assert_eq!(Scalar::I8.read(&[0xFF], false), -1.0);
    }

    #[test]
    fn channel_mapping() {
        assert_eq!(Scalar::U8.to_channel(200.0), 200);
        assert_eq!(Scalar::F32.to_channel(1.0), 255);
        assert_eq!(Scalar::F32.to_channel(0.5), 128);
        assert_eq!(Scalar::F64.to_channel(-3.0), 0);
        assert_eq!(Scalar::U16.to_channel(65535.0), 255);
        assert_eq!(Scalar::U16.to_channel(256.0), 1);
        assert_eq!(Scalar::I32.to_channel(1000.0), 255);
    }
}
