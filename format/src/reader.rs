//! Zero-copy validating reader over `&[u8]`.
//!
//! [`SplatFile::parse`] checks, in this order and with checked arithmetic,
//! everything that makes the in-place views safe to use: magic, major
//! version, lengths, header checksum, header fields, section placement
//! (alignment, bounds, overlaps, holes, zero padding), section lengths
//! against the counts, the chunk table checksum and every chunk record, and
//! the metadata. Its cost is proportional to the chunk count (plus the
//! metadata length), never to the vertex bytes. [`SplatFile::verify`] then
//! hashes everything else.

use crate::spec::{
    FLAG_COLOR_PER_SPLAT, FLAG_COLOR_PER_VERTEX, HEADER_BYTES, HEADER_CHECKSUM_RANGE, KNOWN_FLAGS,
    MAGIC, MAX_SECTIONS, SECTION_ALIGN, SECTION_CHUNK_TABLE, SECTION_COLORS, SECTION_ENTRY_BYTES,
    SECTION_METADATA, SECTION_VERTICES, VERSION_MAJOR, VERSION_MINOR, align_up, header_checksum,
    section_name,
};
use crate::{ChunkRecord, ColorMode, FormatError, SPLAT_BYTES, VERTS_PER_SPLAT, Vertex};
use std::ops::Range;
use xxhash_rust::xxh3::{Xxh3, xxh3_64};

/// One entry of the section table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SectionInfo {
    /// Section kind (see [`crate::spec`]).
    pub kind: u32,
    /// Absolute byte offset.
    pub offset: u64,
    /// Length in bytes (without padding).
    pub length: u64,
    /// Stored checksum (xxh3-64 of the section, or 0 for sections covered by chunk checksums).
    pub checksum: u64,
}

impl SectionInfo {
    /// Human name of the kind.
    pub fn name(&self) -> &'static str {
        section_name(self.kind)
    }
    /// Whether the section carries its own checksum (everything but vertices and colours).
    pub fn has_own_checksum(&self) -> bool {
        !matches!(self.kind, SECTION_VERTICES | SECTION_COLORS)
    }
    fn range(&self) -> Range<usize> {
        // Validated by `parse` to lie inside the buffer.
        self.offset as usize..(self.offset + self.length) as usize
    }
}

/// A parsed, structurally validated `.osplat` file borrowing its bytes.
#[derive(Clone, Debug)]
pub struct SplatFile<'a> {
    bytes: &'a [u8],
    version: (u16, u16),
    flags: u32,
    color_mode: ColorMode,
    splat_count: u64,
    max_chunk_splats: u32,
    origin: [f64; 3],
    bounds: ([f32; 3], [f32; 3]),
    sections: Vec<SectionInfo>,
    chunk_table: &'a [u8],
    chunks: &'a [ChunkRecord],
    vertices: &'a [u8],
    colors: &'a [u8],
    metadata: &'a str,
}

/// One splat decoded to f32 (local frame), for export and tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecodedSplat {
    /// Vertex positions (`[0]` centre).
    pub positions: [[f32; 3]; 9],
    /// Unit vertex normals.
    pub normals: [[f32; 3]; 9],
    /// Colours, when the file has them (per-splat colour is repeated 9 times).
    pub colors: Option<[[u8; 4]; 9]>,
}

/// An owned byte buffer with 8-byte alignment, for parsing a file that is
/// read into memory (or embedded) rather than memory-mapped.
#[derive(Clone, Debug, Default)]
pub struct AlignedBytes {
    words: Vec<u64>,
    len: usize,
}

impl AlignedBytes {
    /// Copy `bytes` into an aligned buffer.
    pub fn from_slice(bytes: &[u8]) -> Self {
        let mut words = vec![0u64; bytes.len().div_ceil(8)];
        bytemuck::cast_slice_mut::<u64, u8>(&mut words)[..bytes.len()].copy_from_slice(bytes);
        Self {
            words,
            len: bytes.len(),
        }
    }
    /// Read a whole file into an aligned buffer.
    pub fn read(path: &std::path::Path) -> Result<Self, FormatError> {
        use std::io::Read;
        let io_err = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut f = std::fs::File::open(path).map_err(io_err)?;
        let len = f.metadata().map_err(io_err)?.len();
        let len = usize::try_from(len)
            .map_err(|_| io_err(std::io::Error::other("file does not fit in memory")))?;
        let mut words = vec![0u64; len.div_ceil(8)];
        f.read_exact(&mut bytemuck::cast_slice_mut::<u64, u8>(&mut words)[..len])
            .map_err(io_err)?;
        Ok(Self { words, len })
    }
    /// The bytes.
    pub fn bytes(&self) -> &[u8] {
        &bytemuck::cast_slice::<u64, u8>(&self.words)[..self.len]
    }
}

fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"))
}
fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"))
}
fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"))
}
fn f64_at(b: &[u8], o: usize) -> f64 {
    f64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"))
}

fn check_zero(
    bytes: &[u8],
    range: Range<usize>,
    what: impl FnOnce() -> String,
) -> Result<(), FormatError> {
    if let Some(i) = bytes[range.clone()].iter().position(|&b| b != 0) {
        return Err(FormatError::ReservedNonZero {
            location: format!("{} (byte {})", what(), range.start + i),
        });
    }
    Ok(())
}

fn bounds_valid(min: [f32; 3], max: [f32; 3]) -> Result<(), String> {
    for a in 0..3 {
        if !min[a].is_finite() || !max[a].is_finite() {
            return Err(format!("bounds {min:?}..{max:?} are not finite"));
        }
        if min[a] > max[a] {
            return Err(format!("bounds min {min:?} exceed max {max:?} on axis {a}"));
        }
        if !(max[a] - min[a]).is_finite() {
            return Err(format!(
                "bounds {min:?}..{max:?} have an extent overflowing f32"
            ));
        }
    }
    Ok(())
}

fn bad_header(field: &'static str, offset: usize, reason: impl Into<String>) -> FormatError {
    FormatError::InvalidHeader {
        field,
        offset,
        reason: reason.into(),
    }
}

impl<'a> SplatFile<'a> {
    /// Parse and validate the structure in time proportional to the chunk count. No checksums of chunk data.
    ///
    /// `bytes` must start at an 8-byte aligned address (a memory map, or
    /// [`AlignedBytes`]); otherwise [`FormatError::BufferMisaligned`].
    pub fn parse(bytes: &'a [u8]) -> Result<Self, FormatError> {
        let len = bytes.len() as u64;
        if bytes.is_empty() {
            return Err(FormatError::Empty);
        }
        let m = bytes.len().min(MAGIC.len());
        if bytes[..m] != MAGIC[..m] {
            return Err(FormatError::BadMagic {
                found: bytes[..m].to_vec(),
            });
        }
        if bytes.len() >= 12 {
            let (major, minor) = (u16_at(bytes, 8), u16_at(bytes, 10));
            if major != VERSION_MAJOR {
                return Err(FormatError::UnsupportedVersion {
                    major,
                    minor,
                    supported: VERSION_MAJOR,
                });
            }
        }
        if bytes.len() < HEADER_BYTES {
            return Err(FormatError::Truncated {
                what: "header",
                expected: HEADER_BYTES as u64,
                actual: len,
            });
        }
        let version = (u16_at(bytes, 8), u16_at(bytes, 10));
        // Reserved bytes, flag bits and section kinds are only checked for the
        // minors this reader knows; a newer minor may give them a meaning.
        let newer_minor = version.1 > VERSION_MINOR;
        let strict = !newer_minor;
        let header_bytes = u32_at(bytes, 12);
        let header_ok = if strict {
            header_bytes as usize == HEADER_BYTES
        } else {
            header_bytes as usize >= HEADER_BYTES && header_bytes.is_multiple_of(8)
        };
        if !header_ok {
            return Err(bad_header(
                "header_bytes",
                12,
                format!(
                    "{header_bytes} (expected {HEADER_BYTES} for v{}.{})",
                    version.0, version.1
                ),
            ));
        }
        let section_count = u32_at(bytes, 20);
        if section_count > MAX_SECTIONS {
            return Err(bad_header(
                "section_count",
                20,
                format!("{section_count} exceeds the maximum {MAX_SECTIONS}"),
            ));
        }
        // Both factors are small (checked above), so this cannot overflow.
        let table_end = header_bytes as u64 + u64::from(section_count) * SECTION_ENTRY_BYTES as u64;
        if len < table_end {
            return Err(FormatError::Truncated {
                what: "section table",
                expected: table_end,
                actual: len,
            });
        }
        let table_end = table_end as usize;
        let stored = u64_at(bytes, HEADER_CHECKSUM_RANGE.start);
        let computed = header_checksum(bytes, table_end);
        if stored != computed {
            return Err(FormatError::HeaderChecksum { stored, computed });
        }
        // From here on the header and section table are what the writer wrote.
        let file_len = u64_at(bytes, 24);
        if len < file_len {
            return Err(FormatError::Truncated {
                what: "declared file length",
                expected: file_len,
                actual: len,
            });
        }
        if len > file_len {
            return Err(FormatError::TrailingBytes {
                expected: file_len,
                actual: len,
                extra: len - file_len,
            });
        }
        let flags = u32_at(bytes, 16);
        if strict && flags & !KNOWN_FLAGS != 0 {
            return Err(FormatError::ReservedNonZero {
                location: format!(
                    "header flags {flags:#x}: bits {:#x} are undefined in v1.0 (byte 16)",
                    flags & !KNOWN_FLAGS
                ),
            });
        }
        let color_mode = match (
            flags & FLAG_COLOR_PER_SPLAT != 0,
            flags & FLAG_COLOR_PER_VERTEX != 0,
        ) {
            (false, false) => ColorMode::None,
            (true, false) => ColorMode::PerSplat,
            (false, true) => ColorMode::PerVertex,
            (true, true) => {
                return Err(bad_header(
                    "flags",
                    16,
                    "both per-splat and per-vertex colour flags are set",
                ));
            }
        };
        let splat_count = u64_at(bytes, 32);
        let chunk_count = u64_at(bytes, 40);
        let max_chunk_splats = u32_at(bytes, 48);
        if max_chunk_splats == 0 {
            return Err(bad_header("max_chunk_splats", 48, "must be at least 1"));
        }
        if strict {
            check_zero(bytes, 52..56, || "header reserved field".into())?;
            check_zero(bytes, 104..120, || "header reserved field".into())?;
        }
        let origin = [0, 1, 2].map(|a| f64_at(bytes, 56 + 8 * a));
        if origin.iter().any(|c| !c.is_finite()) {
            return Err(bad_header(
                "origin",
                56,
                format!("{origin:?} is not finite"),
            ));
        }
        let bounds = (
            [0, 1, 2].map(|a| f32_at(bytes, 80 + 4 * a)),
            [0, 1, 2].map(|a| f32_at(bytes, 92 + 4 * a)),
        );
        bounds_valid(bounds.0, bounds.1).map_err(|r| bad_header("bounds", 80, r))?;
        if chunk_count > splat_count {
            return Err(bad_header(
                "chunk_count",
                40,
                format!("{chunk_count} chunks for {splat_count} splats"),
            ));
        }
        if splat_count > chunk_count.saturating_mul(u64::from(max_chunk_splats)) {
            return Err(bad_header(
                "splat_count",
                32,
                format!(
                    "{splat_count} splats do not fit in {chunk_count} chunks of at most {max_chunk_splats}"
                ),
            ));
        }

        // Section table: placement.
        let mut sections = Vec::with_capacity(section_count as usize);
        let mut prev_end = table_end as u64;
        let mut prev_name = String::from("header and section table");
        for index in 0..section_count as usize {
            let o = header_bytes as usize + index * SECTION_ENTRY_BYTES;
            let s = SectionInfo {
                kind: u32_at(bytes, o),
                offset: u64_at(bytes, o + 8),
                length: u64_at(bytes, o + 16),
                checksum: u64_at(bytes, o + 24),
            };
            let name = s.name();
            if strict {
                check_zero(bytes, o + 4..o + 8, || {
                    format!("section {index} ({name}) reserved field")
                })?;
            }
            if !s.offset.is_multiple_of(SECTION_ALIGN as u64) {
                return Err(FormatError::SectionMisaligned {
                    index,
                    name,
                    offset: s.offset,
                    align: SECTION_ALIGN,
                });
            }
            let end = s.offset.checked_add(s.length);
            match end {
                Some(end) if end <= file_len => {}
                _ => {
                    return Err(FormatError::SectionOutOfBounds {
                        index,
                        name,
                        offset: s.offset,
                        end: end.unwrap_or(u64::MAX),
                        file_len,
                    });
                }
            }
            if s.offset < prev_end {
                return Err(FormatError::SectionOverlap {
                    index,
                    name,
                    offset: s.offset,
                    previous: prev_name,
                    previous_end: prev_end,
                });
            }
            // prev_end <= file_len, so this cannot overflow u64 in practice; be checked anyway.
            let expected = align_up(prev_end).unwrap_or(u64::MAX);
            if s.offset > expected {
                return Err(FormatError::Hole {
                    start: prev_end,
                    end: s.offset,
                    align: SECTION_ALIGN,
                });
            }
            check_zero(bytes, prev_end as usize..s.offset as usize, || {
                format!("padding before section {index} ({name})")
            })?;
            if s.checksum != 0 && !s.has_own_checksum() {
                return Err(FormatError::ReservedNonZero {
                    location: format!(
                        "section {index} ({name}) checksum field must be 0 (byte {})",
                        o + 24
                    ),
                });
            }
            prev_end = s.offset + s.length;
            prev_name = format!("section {index} ({name})");
            sections.push(s);
        }
        if prev_end != file_len {
            return Err(FormatError::Hole {
                start: prev_end,
                end: file_len,
                align: SECTION_ALIGN,
            });
        }

        // Section kinds.
        let find = |kind: u32| -> Result<Option<usize>, FormatError> {
            let mut found = None;
            for (i, s) in sections.iter().enumerate() {
                if s.kind == kind {
                    if found.is_some() {
                        return Err(FormatError::DuplicateSection {
                            index: i,
                            name: section_name(kind),
                        });
                    }
                    found = Some(i);
                }
            }
            Ok(found)
        };
        let required = |i: Option<usize>, kind: u32| {
            i.ok_or(FormatError::MissingSection {
                name: section_name(kind),
            })
        };
        if strict
            && let Some((index, s)) = sections.iter().enumerate().find(|(_, s)| {
                !matches!(
                    s.kind,
                    SECTION_VERTICES | SECTION_COLORS | SECTION_CHUNK_TABLE | SECTION_METADATA
                )
            })
        {
            return Err(FormatError::UnknownSection {
                index,
                kind: s.kind,
                major: version.0,
                minor: version.1,
            });
        }
        let vi = required(find(SECTION_VERTICES)?, SECTION_VERTICES)?;
        let ti = required(find(SECTION_CHUNK_TABLE)?, SECTION_CHUNK_TABLE)?;
        let mi = required(find(SECTION_METADATA)?, SECTION_METADATA)?;
        let ci = find(SECTION_COLORS)?;
        match (color_mode, ci) {
            (ColorMode::None, Some(index)) => {
                return Err(bad_header(
                    "flags",
                    16,
                    format!("no colour flag is set but section {index} holds colours"),
                ));
            }
            (ColorMode::PerSplat | ColorMode::PerVertex, None) => {
                return Err(FormatError::MissingSection {
                    name: section_name(SECTION_COLORS),
                });
            }
            _ => {}
        }

        // Section lengths against the counts.
        let check_len = |index: usize, expected: Option<u64>| -> Result<(), FormatError> {
            let s = &sections[index];
            match expected {
                Some(e) if e == s.length => Ok(()),
                _ => Err(FormatError::SectionLength {
                    index,
                    name: s.name(),
                    expected: expected.unwrap_or(u64::MAX),
                    actual: s.length,
                }),
            }
        };
        check_len(vi, splat_count.checked_mul(SPLAT_BYTES as u64))?;
        check_len(ti, chunk_count.checked_mul(size_of::<ChunkRecord>() as u64))?;
        if let Some(ci) = ci {
            check_len(
                ci,
                splat_count.checked_mul(color_mode.bytes_per_splat() as u64),
            )?;
        }

        // Chunk table: checksum, then every record.
        let chunk_table = &bytes[sections[ti].range()];
        let computed = xxh3_64(chunk_table);
        if computed != sections[ti].checksum {
            return Err(FormatError::SectionChecksum {
                index: ti,
                name: section_name(SECTION_CHUNK_TABLE),
                stored: sections[ti].checksum,
                computed,
            });
        }
        let address = bytes.as_ptr() as usize;
        let align = align_of::<ChunkRecord>();
        if !address.is_multiple_of(align) {
            return Err(FormatError::BufferMisaligned { address, align });
        }
        let chunks: &[ChunkRecord] =
            bytemuck::try_cast_slice(chunk_table).map_err(|e| FormatError::InvalidChunk {
                chunk: 0,
                reason: format!("chunk table cannot be viewed in place: {e}"),
            })?;
        let vertex_base = sections[vi].offset;
        let mut next_splat = 0u64;
        let mut union: Option<([f32; 3], [f32; 3])> = None;
        for (chunk, c) in chunks.iter().enumerate() {
            let bad = |reason: String| FormatError::InvalidChunk { chunk, reason };
            if strict && (c.reserved0 != 0 || c.reserved1 != 0) {
                return Err(FormatError::ReservedNonZero {
                    location: format!(
                        "chunk {chunk} reserved field (chunk table entry at byte {})",
                        sections[ti].offset + chunk as u64 * 64
                    ),
                });
            }
            if c.splat_count == 0 || c.splat_count > max_chunk_splats {
                return Err(bad(format!(
                    "splat count {} outside 1..={max_chunk_splats}",
                    c.splat_count
                )));
            }
            if c.first_splat != next_splat {
                return Err(bad(format!(
                    "first splat {} but the previous chunks end at {next_splat}",
                    c.first_splat
                )));
            }
            // next_splat <= splat_count, checked below, so these do not overflow.
            let expected_offset = next_splat
                .checked_mul(SPLAT_BYTES as u64)
                .and_then(|b| b.checked_add(vertex_base));
            if expected_offset != Some(c.vertex_offset) {
                return Err(bad(format!(
                    "vertex offset {} but its splats start at byte {}",
                    c.vertex_offset,
                    expected_offset.unwrap_or(u64::MAX)
                )));
            }
            next_splat = match next_splat.checked_add(u64::from(c.splat_count)) {
                Some(n) if n <= splat_count => n,
                _ => {
                    return Err(bad(format!(
                        "splats {}..{} exceed the file's {splat_count} splats",
                        c.first_splat,
                        c.first_splat.saturating_add(u64::from(c.splat_count))
                    )));
                }
            };
            bounds_valid(c.bounds_min, c.bounds_max).map_err(bad)?;
            let b = (c.bounds_min, c.bounds_max);
            union = Some(match union {
                None => b,
                Some(u) => (
                    [0, 1, 2].map(|a| u.0[a].min(b.0[a])),
                    [0, 1, 2].map(|a| u.1[a].max(b.1[a])),
                ),
            });
        }
        if next_splat != splat_count {
            return Err(bad_header(
                "splat_count",
                32,
                format!("{splat_count} but the chunks hold {next_splat}"),
            ));
        }
        let union = union.unwrap_or(([0.0; 3], [0.0; 3]));
        if union != bounds {
            return Err(bad_header(
                "bounds",
                80,
                format!(
                    "{:?}..{:?} but the union of the chunk bounds is {:?}..{:?}",
                    bounds.0, bounds.1, union.0, union.1
                ),
            ));
        }

        // Metadata.
        let metadata = std::str::from_utf8(&bytes[sections[mi].range()]).map_err(|e| {
            FormatError::InvalidMetadata {
                reason: format!("not UTF-8 at byte {} of the section: {e}", e.valid_up_to()),
            }
        })?;

        Ok(Self {
            bytes,
            version,
            flags,
            color_mode,
            splat_count,
            max_chunk_splats,
            origin,
            bounds,
            chunk_table,
            chunks,
            vertices: &bytes[sections[vi].range()],
            colors: ci.map_or(&[][..], |ci| &bytes[sections[ci].range()]),
            metadata,
            sections,
        })
    }

    /// Verify every checksum; the error names the first bad chunk or section.
    ///
    /// Order: the sections with their own checksum (chunk table, metadata,
    /// any section of a newer minor) in file order, then every chunk's
    /// vertex and colour bytes in chunk order. Together with the checks of
    /// [`parse`](Self::parse) (header checksum, zero padding and reserved
    /// fields) this covers every byte of the file.
    pub fn verify(&self) -> Result<(), FormatError> {
        for (index, s) in self.sections.iter().enumerate() {
            if !s.has_own_checksum() {
                continue;
            }
            let computed = xxh3_64(&self.bytes[s.range()]);
            if computed != s.checksum {
                return Err(FormatError::SectionChecksum {
                    index,
                    name: s.name(),
                    stored: s.checksum,
                    computed,
                });
            }
        }
        for (chunk, c) in self.chunks.iter().enumerate() {
            let mut h = Xxh3::new();
            h.update(self.chunk_vertex_bytes(chunk));
            h.update(self.chunk_color_bytes(chunk));
            let computed = h.digest();
            if computed != c.checksum {
                return Err(FormatError::ChunkChecksum {
                    chunk,
                    first_splat: c.first_splat,
                    end_splat: c.first_splat + u64::from(c.splat_count),
                    offset: c.vertex_offset,
                    stored: c.checksum,
                    computed,
                });
            }
        }
        Ok(())
    }

    /// (major, minor) version of the file.
    pub fn version(&self) -> (u16, u16) {
        self.version
    }
    /// Header flags (see [`crate::spec`]).
    pub fn flags(&self) -> u32 {
        self.flags
    }
    /// Total splats.
    pub fn splat_count(&self) -> u64 {
        self.splat_count
    }
    /// Number of chunks.
    pub fn chunk_count(&self) -> usize {
        self.chunks.len()
    }
    /// The most splats any chunk may hold (the writer's `chunk_size`).
    pub fn max_chunk_splats(&self) -> u32 {
        self.max_chunk_splats
    }
    /// Total file length in bytes.
    pub fn file_len(&self) -> u64 {
        self.bytes.len() as u64
    }
    /// The section table, in file order.
    pub fn sections(&self) -> &[SectionInfo] {
        &self.sections
    }
    /// The chunk table.
    pub fn chunks(&self) -> &'a [ChunkRecord] {
        self.chunks
    }
    /// The chunk table's raw bytes (the player's per-instance vertex buffer).
    pub fn chunk_table_bytes(&self) -> &'a [u8] {
        self.chunk_table
    }
    /// The whole vertex section (all chunks, in order).
    pub fn vertex_bytes(&self) -> &'a [u8] {
        self.vertices
    }
    fn splat_range(&self, i: usize) -> Range<usize> {
        let c = &self.chunks[i];
        let first = c.first_splat as usize;
        first..first + c.splat_count as usize
    }
    /// Vertex records of chunk `i` (9 per splat).
    ///
    /// # Panics
    /// If `i >= chunk_count()`.
    pub fn chunk_vertices(&self, i: usize) -> &'a [Vertex] {
        // The vertex section is 4-aligned (64-aligned offset in an 8-aligned
        // buffer) and each chunk starts at a multiple of 108 bytes.
        bytemuck::cast_slice(self.chunk_vertex_bytes(i))
    }
    /// Raw vertex bytes of chunk `i` (what the player uploads).
    ///
    /// # Panics
    /// If `i >= chunk_count()`.
    pub fn chunk_vertex_bytes(&self, i: usize) -> &'a [u8] {
        let r = self.splat_range(i);
        &self.vertices[r.start * SPLAT_BYTES..r.end * SPLAT_BYTES]
    }
    /// Colour stream kind.
    pub fn color_mode(&self) -> ColorMode {
        self.color_mode
    }
    /// Raw colour bytes of chunk `i` (empty without colour).
    ///
    /// # Panics
    /// If `i >= chunk_count()`.
    pub fn chunk_color_bytes(&self, i: usize) -> &'a [u8] {
        let r = self.splat_range(i);
        let b = self.color_mode.bytes_per_splat();
        &self.colors[r.start * b..r.end * b]
    }
    /// RGBA8 colours of chunk `i`: one per splat or one per vertex as `color_mode` says.
    ///
    /// # Panics
    /// If `i >= chunk_count()`.
    pub fn chunk_colors(&self, i: usize) -> Option<&'a [[u8; 4]]> {
        if self.color_mode == ColorMode::None {
            return None;
        }
        Some(bytemuck::cast_slice(self.chunk_color_bytes(i)))
    }
    /// The metadata JSON text.
    pub fn metadata(&self) -> &'a str {
        self.metadata
    }
    /// The f64 origin of the local frame: world = origin + local.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }
    /// Bounds of all vertices (local frame).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        self.bounds
    }
    /// Index of the chunk holding splat `index`, or `None` if out of range.
    pub fn chunk_of_splat(&self, index: u64) -> Option<usize> {
        if index >= self.splat_count {
            return None;
        }
        Some(self.chunks.partition_point(|c| c.first_splat <= index) - 1)
    }
    /// Decode splat `j` of chunk `i`.
    ///
    /// # Panics
    /// If `i` or `j` is out of range.
    pub fn chunk_splat(&self, i: usize, j: usize) -> DecodedSplat {
        let c = &self.chunks[i];
        assert!(
            j < c.splat_count as usize,
            "splat {j} out of range for chunk {i}"
        );
        let verts = &self.chunk_vertices(i)[j * VERTS_PER_SPLAT..(j + 1) * VERTS_PER_SPLAT];
        let positions = std::array::from_fn(|v| verts[v].position(c.bounds_min, c.bounds_max));
        let normals = std::array::from_fn(|v| verts[v].decoded_normal());
        let colors = self.chunk_colors(i).map(|cols| match self.color_mode {
            ColorMode::PerVertex => std::array::from_fn(|v| cols[j * VERTS_PER_SPLAT + v]),
            _ => [cols[j]; VERTS_PER_SPLAT],
        });
        DecodedSplat {
            positions,
            normals,
            colors,
        }
    }
    /// Decode splat `index` (global index).
    ///
    /// # Panics
    /// If `index >= splat_count()`.
    pub fn splat(&self, index: u64) -> DecodedSplat {
        let i = self
            .chunk_of_splat(index)
            .unwrap_or_else(|| panic!("splat {index} out of range ({} splats)", self.splat_count));
        self.chunk_splat(i, (index - self.chunks[i].first_splat) as usize)
    }
}
