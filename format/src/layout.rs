//! Validation of an `.osplat` v2 file into an owned [`Layout`]: where every
//! piece of the file lies, checked once.
//!
//! [`Layout::validate`] runs one validator per part of the file, in file order,
//! each returning an owned piece of the layout: the header ([`Header`]), the
//! section table ([`SectionInfo`]s and which is which), the attribute table
//! ([`Attribute`]s), the node table (its byte range and every node's data block
//! range) and the metadata. Nothing here borrows the bytes: a
//! [`SplatFile`](crate::SplatFile) is then a view over the bytes and a layout,
//! made in O(1) ([`SplatFile::view`](crate::SplatFile::view)), and
//! [`MappedSplatFile`](crate::MappedSplatFile) keeps a mapping and its layout
//! together. The work is proportional to the node count (plus the attribute
//! table and the metadata); node data checksums are left to
//! [`SplatFile::verify`](crate::SplatFile::verify).

use crate::spec::*;
use crate::{AttrType, AttributeRecord, FormatError, NodeRecord, RECORD_BYTES, UpAxis};
use std::ops::Range;
use xxhash_rust::xxh3::xxh3_64;

/// One section-table entry, as read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SectionInfo {
    /// Section kind.
    pub kind: u32,
    /// Absolute offset.
    pub offset: u64,
    /// Length in bytes.
    pub length: u64,
    /// Stored checksum (zero for node data).
    pub checksum: u64,
}

impl SectionInfo {
    /// Human name of the kind.
    pub fn name(&self) -> &'static str {
        section_name(self.kind)
    }
    /// Whether the section carries its own checksum (all but node data).
    pub fn has_own_checksum(&self) -> bool {
        self.kind != SECTION_NODE_DATA
    }
    /// Its byte range in the file.
    pub fn range(&self) -> Range<usize> {
        self.offset as usize..(self.offset + self.length) as usize
    }
}

/// One declared attribute, as read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Attribute {
    /// Its name.
    pub name: String,
    /// Component type.
    pub ty: AttrType,
    /// Components per splat.
    pub count: u8,
    /// Byte offset within a splat's attribute record.
    pub offset: usize,
}

impl Attribute {
    /// Bytes per splat.
    pub fn size(&self) -> usize {
        self.ty.size() * self.count as usize
    }
}

/// The validated header fields (SPEC.md, *Header*).
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// `(major, minor)`.
    pub version: (u16, u16),
    /// Bytes of the header: the section table starts here.
    pub header_bytes: u32,
    /// Header flags (none defined in v2.0).
    pub flags: u32,
    /// Sections in the section table.
    pub section_count: u32,
    /// The file's length in bytes (as declared, and as read).
    pub file_len: u64,
    /// Total splats over all nodes (all levels).
    pub splat_count: u64,
    /// Number of nodes.
    pub node_count: u32,
    /// Most splats in any node.
    pub max_node_splats: u32,
    /// Origin of the local frame: world = origin + local.
    pub origin: [f64; 3],
    /// Bounds of all nodes (local frame).
    pub bounds: ([f32; 3], [f32; 3]),
    /// Bytes of one splat's attribute record.
    pub attribute_stride: usize,
    /// Number of levels (the root's level + 1).
    pub level_count: u32,
    /// The model's up axis.
    pub up_axis: UpAxis,
    /// Declared attributes.
    pub attribute_count: u32,
}

impl Header {
    /// Whether reserved bytes, flag bits and section kinds are checked: only for
    /// the minors this reader knows (a newer minor may give them a meaning).
    pub fn strict(&self) -> bool {
        strict(self.version.1)
    }
    /// Where the section table ends (and the first section may start).
    pub fn table_end(&self) -> usize {
        self.header_bytes as usize + self.section_count as usize * SECTION_ENTRY_BYTES
    }
}

/// Where the known sections are in the section table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SectionIndex {
    /// The node table's entry.
    pub node_table: usize,
    /// The node data's entry.
    pub node_data: usize,
    /// The metadata's entry.
    pub metadata: usize,
    /// The attribute table's entry, if the file has one.
    pub attributes: Option<usize>,
}

/// Everything [`Layout::validate`] established about a file's bytes: its
/// header, section table, attributes, where its node table and every node's
/// data block lie, and its metadata text. Owned, so it can be kept beside the
/// bytes it describes (a [`MappedSplatFile`](crate::MappedSplatFile)) and
/// viewed in O(1) ([`SplatFile::view`](crate::SplatFile::view)).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    header: Header,
    sections: Vec<SectionInfo>,
    index: SectionIndex,
    attributes: Vec<Attribute>,
    node_table: Range<usize>,
    blocks: Vec<Range<usize>>,
    /// Splats of every node, and whether it is packed (bit 31), as validated.
    splats: Vec<u32>,
    metadata: String,
}

impl Layout {
    /// Validate the structure of `bytes` in time proportional to the node count
    /// (plus the attribute table and metadata); no checksums of node data (see
    /// [`SplatFile::verify`](crate::SplatFile::verify)). The first error found,
    /// in file order, is returned.
    ///
    /// `bytes` must start at an 8-byte aligned address (a memory map, or
    /// [`AlignedBytes`](crate::AlignedBytes)); otherwise [`FormatError::BufferMisaligned`].
    pub fn validate(bytes: &[u8]) -> Result<Self, FormatError> {
        let header = validate_header(bytes)?;
        let sections = validate_section_table(bytes, &header)?;
        let index = index_sections(&sections, &header)?;
        let attributes = validate_attributes(bytes, &header, &sections, index.attributes)?;
        let (node_table, blocks, splats) = validate_nodes(bytes, &header, &sections, &index)?;
        let metadata = validate_metadata(bytes, &sections[index.metadata])?;
        Ok(Self {
            header,
            sections,
            index,
            attributes,
            node_table,
            blocks,
            splats,
            metadata,
        })
    }
    /// The header.
    pub fn header(&self) -> &Header {
        &self.header
    }
    /// The section table.
    pub fn sections(&self) -> &[SectionInfo] {
        &self.sections
    }
    /// Where the known sections are in [`sections`](Self::sections).
    pub fn section_index(&self) -> SectionIndex {
        self.index
    }
    /// Declared attributes.
    pub fn attributes(&self) -> &[Attribute] {
        &self.attributes
    }
    /// The node table's byte range.
    pub fn node_table_range(&self) -> Range<usize> {
        self.node_table.clone()
    }
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.blocks.len()
    }
    /// The byte range of node `i`'s data block (its splat records, then its
    /// attribute records). Panics if `i` is not a node.
    pub fn block_range(&self, i: usize) -> Range<usize> {
        self.blocks[i].clone()
    }
    /// Splats in node `i` (as validated).
    pub fn block_splats(&self, i: usize) -> usize {
        (self.splats[i] & !PACKED_BIT) as usize
    }
    /// Whether node `i` is packed (as validated): its block is a packed block
    /// ([`crate::packed`]), not records.
    pub fn is_packed(&self, i: usize) -> bool {
        self.splats[i] & PACKED_BIT != 0
    }
    /// Whether any node is packed (a v3 file).
    pub fn has_packed(&self) -> bool {
        self.header.version.0 == VERSION_MAJOR_PACKED
    }
    /// The metadata JSON text (UTF-8; whether it is JSON is checked by
    /// [`SplatFile::verify_sections`](crate::SplatFile::verify_sections)).
    pub fn metadata(&self) -> &str {
        &self.metadata
    }
}

/// Bit 31 of [`Layout`]'s per-node splat counts: the node is packed.
const PACKED_BIT: u32 = 1 << 31;

/// Whether a file of this minor is checked strictly (a minor this reader knows).
fn strict(minor: u16) -> bool {
    let newer_minor = minor > VERSION_MINOR;
    !newer_minor
}

pub(crate) fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
pub(crate) fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().expect("4 bytes"))
}
pub(crate) fn u64_at(b: &[u8], o: usize) -> u64 {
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

fn reserved(location: String) -> FormatError {
    FormatError::ReservedNonZero { location }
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

fn truncated(what: &'static str, expected: u64, actual: u64) -> FormatError {
    FormatError::Truncated {
        what,
        expected,
        actual,
    }
}

pub(crate) fn node_bad(node: usize, reason: String) -> FormatError {
    FormatError::InvalidNode { node, reason }
}

/// The source names of a v1 file's metadata, for the re-bake hint (best effort).
fn v1_sources(bytes: &[u8]) -> String {
    let get = || -> Option<String> {
        let count = u32_at(bytes.get(..24)?, 20) as usize;
        for i in 0..count.min(16) {
            let o = 128 + 32 * i;
            let e = bytes.get(o..o + 32)?;
            if u32_at(e, 0) == 4 {
                let (off, len) = (u64_at(e, 8) as usize, u64_at(e, 16) as usize);
                let meta = bytes.get(off..off.checked_add(len)?)?;
                let v: serde_json::Value = serde_json::from_slice(meta).ok()?;
                let names: Vec<String> = v
                    .get("sources")?
                    .as_array()?
                    .iter()
                    .filter_map(|s| {
                        s.as_str()
                            .map(str::to_string)
                            .or_else(|| s.get("path")?.as_str().map(str::to_string))
                            .or_else(|| s.get("file")?.as_str().map(str::to_string))
                    })
                    .collect();
                if !names.is_empty() {
                    return Some(format!(" (its sources: {})", names.join(", ")));
                }
            }
        }
        None
    };
    get().unwrap_or_default()
}

/// Magic, major version, the header's and section table's presence and the
/// header checksum: after this, the header and section table are what the writer
/// wrote. Returns the version, `header_bytes` and the section count.
fn validate_preamble(bytes: &[u8]) -> Result<((u16, u16), u32, u32), FormatError> {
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
        if major == 1 {
            let sources = v1_sources(bytes);
            return Err(FormatError::OldVersion {
                major,
                minor,
                sources,
            });
        }
        if major != VERSION_MAJOR && major != VERSION_MAJOR_PACKED {
            let supported = VERSION_MAJOR_PACKED;
            return Err(FormatError::UnsupportedVersion {
                major,
                minor,
                supported,
            });
        }
    }
    if bytes.len() < HEADER_BYTES {
        return Err(truncated("header", HEADER_BYTES as u64, len));
    }
    let version = (u16_at(bytes, 8), u16_at(bytes, 10));
    let header_bytes = u32_at(bytes, 12);
    let header_ok = if strict(version.1) {
        header_bytes as usize == HEADER_BYTES
    } else {
        header_bytes as usize >= HEADER_BYTES && header_bytes.is_multiple_of(8)
    };
    if !header_ok {
        let (major, minor) = version;
        let reason = format!("{header_bytes} (expected {HEADER_BYTES} for v{major}.{minor})");
        return Err(bad_header("header_bytes", 12, reason));
    }
    let section_count = u32_at(bytes, 20);
    if section_count > MAX_SECTIONS {
        let reason = format!("{section_count} exceeds the maximum {MAX_SECTIONS}");
        return Err(bad_header("section_count", 20, reason));
    }
    // Both factors are small (checked above), so this cannot overflow.
    let table_end = header_bytes as u64 + u64::from(section_count) * SECTION_ENTRY_BYTES as u64;
    if len < table_end {
        return Err(truncated("section table", table_end, len));
    }
    let stored = u64_at(bytes, HEADER_CHECKSUM_RANGE.start);
    let computed = header_checksum(bytes, table_end as usize);
    if stored != computed {
        return Err(FormatError::HeaderChecksum { stored, computed });
    }
    Ok((version, header_bytes, section_count))
}

/// The header: [`validate_preamble`], then the file length and every field.
fn validate_header(bytes: &[u8]) -> Result<Header, FormatError> {
    let (version, header_bytes, section_count) = validate_preamble(bytes)?;
    let strict = strict(version.1);
    let len = bytes.len() as u64;
    let file_len = u64_at(bytes, 24);
    if len < file_len {
        return Err(truncated("declared file length", file_len, len));
    }
    if len > file_len {
        let (expected, actual, extra) = (file_len, len, len - file_len);
        return Err(FormatError::TrailingBytes {
            expected,
            actual,
            extra,
        });
    }
    let flags = u32_at(bytes, 16);
    if strict && flags & !KNOWN_FLAGS != 0 {
        return Err(reserved(format!(
            "header flags {flags:#x}: bits {:#x} are undefined in v2.0 (byte 16)",
            flags & !KNOWN_FLAGS
        )));
    }
    let splat_count = u64_at(bytes, 32);
    let node_count = u32_at(bytes, 40);
    let max_node_splats = u32_at(bytes, 44);
    if node_count == 0 {
        return Err(bad_header("node_count", 40, "must be at least 1"));
    }
    if max_node_splats == 0 || max_node_splats > MAX_NODE_SPLATS {
        let reason = format!("{max_node_splats}, expected 1..={MAX_NODE_SPLATS}");
        return Err(bad_header("max_node_splats", 44, reason));
    }
    let origin = [0, 1, 2].map(|a| f64_at(bytes, 48 + 8 * a));
    if origin.iter().any(|c| !c.is_finite()) {
        let reason = format!("{origin:?} is not finite");
        return Err(bad_header("origin", 48, reason));
    }
    let bounds = (
        [0, 1, 2].map(|a| f32_at(bytes, 72 + 4 * a)),
        [0, 1, 2].map(|a| f32_at(bytes, 84 + 4 * a)),
    );
    bounds_valid(bounds.0, bounds.1).map_err(|r| bad_header("bounds", 72, r))?;
    let (attribute_stride, level_count, up_axis, attribute_count) =
        validate_header_tail(bytes, strict)?;
    Ok(Header {
        version,
        header_bytes,
        flags,
        section_count,
        file_len,
        splat_count,
        node_count,
        max_node_splats,
        origin,
        bounds,
        attribute_stride,
        level_count,
        up_axis,
        attribute_count,
    })
}

/// The header from `record_bytes` on: the attribute stride, the level count,
/// the up axis, the attribute count and the reserved bytes.
fn validate_header_tail(
    bytes: &[u8],
    strict: bool,
) -> Result<(usize, u32, UpAxis, u32), FormatError> {
    let record_bytes = u16_at(bytes, 96);
    if record_bytes as usize != RECORD_BYTES {
        let reason = format!("{record_bytes}, expected {RECORD_BYTES}");
        return Err(bad_header("record_bytes", 96, reason));
    }
    let stride = u16_at(bytes, 98) as usize;
    if stride > MAX_ATTRIBUTE_STRIDE as usize {
        // A player binds the attribute records as a vertex buffer (SPEC.md,
        // *Fetching the fields on the GPU*): the writer never exceeds this.
        let reason = format!(
            "{stride} bytes, at most {MAX_ATTRIBUTE_STRIDE} (the attribute records are bound as one vertex buffer)"
        );
        return Err(bad_header("attribute_stride", 98, reason));
    }
    let level_count = u32::from(bytes[100]);
    if level_count == 0 || level_count > MAX_LEVELS {
        let reason = format!("{level_count}, expected 1..={MAX_LEVELS}");
        return Err(bad_header("level_count", 100, reason));
    }
    let up_axis = match UpAxis::from_code(bytes[101]) {
        Some(u) => u,
        None if !strict => UpAxis::Unknown,
        None => {
            let reason = format!("{}, expected 0..=6", bytes[101]);
            return Err(bad_header("up_axis", 101, reason));
        }
    };
    let attribute_count = u32_at(bytes, 104);
    if attribute_count > MAX_ATTRIBUTES {
        let reason = format!("{attribute_count}, at most {MAX_ATTRIBUTES}");
        return Err(bad_header("attribute_count", 104, reason));
    }
    if strict {
        check_zero(bytes, 102..104, || "header reserved field".into())?;
        check_zero(bytes, 108..120, || "header reserved field".into())?;
    }
    Ok((stride, level_count, up_axis, attribute_count))
}

/// The section table's entries and their placement: aligned, inside the file,
/// in file order without overlap, holes or non-zero padding, covering the file
/// to its end.
fn validate_section_table(bytes: &[u8], h: &Header) -> Result<Vec<SectionInfo>, FormatError> {
    let mut sections = Vec::with_capacity(h.section_count as usize);
    let mut prev_end = h.table_end() as u64;
    let mut prev_name = String::from("header and section table");
    for index in 0..h.section_count as usize {
        let o = h.header_bytes as usize + index * SECTION_ENTRY_BYTES;
        let s = read_section(bytes, h, index, o)?;
        let name = s.name();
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
            let (start, end, align) = (prev_end, s.offset, SECTION_ALIGN);
            return Err(FormatError::Hole { start, end, align });
        }
        check_zero(bytes, prev_end as usize..s.offset as usize, || {
            format!("padding before section {index} ({name})")
        })?;
        if s.checksum != 0 && !s.has_own_checksum() {
            return Err(reserved(format!(
                "section {index} ({name}) checksum field must be 0 (byte {})",
                o + 24
            )));
        }
        prev_end = s.offset + s.length;
        prev_name = format!("section {index} ({name})");
        sections.push(s);
    }
    if prev_end != h.file_len {
        let (start, end, align) = (prev_end, h.file_len, SECTION_ALIGN);
        return Err(FormatError::Hole { start, end, align });
    }
    Ok(sections)
}

/// Section table entry `index` (at byte `o`): its reserved field, alignment and
/// extent.
fn read_section(
    bytes: &[u8],
    h: &Header,
    index: usize,
    o: usize,
) -> Result<SectionInfo, FormatError> {
    let s = SectionInfo {
        kind: u32_at(bytes, o),
        offset: u64_at(bytes, o + 8),
        length: u64_at(bytes, o + 16),
        checksum: u64_at(bytes, o + 24),
    };
    let name = s.name();
    if h.strict() {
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
    match s.offset.checked_add(s.length) {
        Some(end) if end <= h.file_len => Ok(s),
        end => Err(FormatError::SectionOutOfBounds {
            index,
            name,
            offset: s.offset,
            end: end.unwrap_or(u64::MAX),
            file_len: h.file_len,
        }),
    }
}

/// Section kinds: each at most once (known or not), none empty, no unknown kinds
/// in a file this reader's minor describes; the required ones present, and the
/// node table as long as the header's node count says.
fn index_sections(sections: &[SectionInfo], h: &Header) -> Result<SectionIndex, FormatError> {
    for (i, s) in sections.iter().enumerate() {
        if sections[..i].iter().any(|p| p.kind == s.kind) {
            let (index, name) = (i, s.name());
            return Err(FormatError::DuplicateSection { index, name });
        }
        if s.length == 0 {
            section_length(sections, i, Some(1))?;
        }
        if h.strict() && !(1..=4).contains(&s.kind) {
            return Err(FormatError::UnknownSection {
                index: i,
                kind: s.kind,
                major: h.version.0,
                minor: h.version.1,
            });
        }
    }
    let find = |kind: u32| sections.iter().position(|s| s.kind == kind);
    let required = |kind: u32| {
        find(kind).ok_or(FormatError::MissingSection {
            name: section_name(kind),
        })
    };
    let index = SectionIndex {
        node_table: required(SECTION_NODE_TABLE)?,
        node_data: required(SECTION_NODE_DATA)?,
        metadata: required(SECTION_METADATA)?,
        attributes: find(SECTION_ATTRIBUTES),
    };
    let table_len = u64::from(h.node_count).checked_mul(NODE_BYTES as u64);
    section_length(sections, index.node_table, table_len)?;
    Ok(index)
}

/// `Ok` when section `index` has `expected` bytes (`None`: a length that
/// overflowed, never right).
fn section_length(
    sections: &[SectionInfo],
    index: usize,
    expected: Option<u64>,
) -> Result<(), FormatError> {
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
}

/// The bytes of section `index` once its own checksum matches.
pub(crate) fn checksummed<'b>(
    bytes: &'b [u8],
    sections: &[SectionInfo],
    index: usize,
) -> Result<&'b [u8], FormatError> {
    let s = &sections[index];
    let b = &bytes[s.range()];
    let computed = xxh3_64(b);
    if computed != s.checksum {
        return Err(FormatError::SectionChecksum {
            index,
            name: s.name(),
            stored: s.checksum,
            computed,
        });
    }
    Ok(b)
}

/// The attribute table (section `section`, if any): its length and checksum,
/// every entry, and the header's attribute stride against where they end.
fn validate_attributes(
    bytes: &[u8],
    h: &Header,
    sections: &[SectionInfo],
    section: Option<usize>,
) -> Result<Vec<Attribute>, FormatError> {
    let stride = h.attribute_stride;
    let mut attributes = Vec::new();
    match (section, h.attribute_count) {
        (None, 0) => {}
        (None, n) => {
            let reason = format!("{n} attributes but no attribute table section");
            return Err(bad_header("attribute_count", 104, reason));
        }
        (Some(ai), n) => {
            section_length(sections, ai, Some(u64::from(n) * ATTRIBUTE_BYTES as u64))?;
            let table = checksummed(bytes, sections, ai)?;
            let mut end = 0usize;
            for (index, r) in table.chunks_exact(ATTRIBUTE_BYTES).enumerate() {
                let r: AttributeRecord = bytemuck::pod_read_unaligned(r);
                let a = validate_attribute(index, &r, end, h.strict(), &attributes)?;
                end = a.offset + a.size();
                attributes.push(a);
            }
            let expected = end.div_ceil(4) * 4;
            if stride != expected {
                let reason =
                    format!("{stride}, but the attributes end at byte {end} (expected {expected})");
                return Err(bad_header("attribute_stride", 98, reason));
            }
        }
    }
    if attributes.is_empty() && stride != 0 {
        let reason = format!("{stride} without attributes (expected 0)");
        return Err(bad_header("attribute_stride", 98, reason));
    }
    Ok(attributes)
}

/// Attribute table entry `index`, the attributes before it ending at byte `end`
/// of a splat's attribute record: its name (and that it is new), type, count,
/// reserved bytes and offset.
fn validate_attribute(
    index: usize,
    r: &AttributeRecord,
    end: usize,
    strict: bool,
    declared: &[Attribute],
) -> Result<Attribute, FormatError> {
    let bad = |reason: String| FormatError::InvalidAttribute { index, reason };
    let len = r.name.iter().position(|&b| b == 0).unwrap_or(16);
    let name = &r.name[..len];
    if len == 0
        || len > 15
        || r.name[len..].iter().any(|&b| b != 0)
        || !name
            .iter()
            .all(|&b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
    {
        return Err(bad(format!(
            "name {:?}: expected 1-15 characters of [a-z0-9_], NUL-padded",
            String::from_utf8_lossy(&r.name)
        )));
    }
    let name = String::from_utf8_lossy(name).into_owned();
    if declared.iter().any(|a| a.name == name) {
        return Err(bad(format!("name {name:?} declared twice")));
    }
    let ty = AttrType::from_code(r.ty)
        .ok_or_else(|| bad(format!("type code {}, expected 1..=7", r.ty)))?;
    if !(1..=64).contains(&r.count) {
        return Err(bad(format!("count {}, expected 1..=64", r.count)));
    }
    if strict && r.reserved.iter().any(|&b| b != 0) {
        return Err(reserved(format!("attribute {index} reserved field")));
    }
    // Laid out in table order with natural alignment, exactly.
    let offset = end.div_ceil(ty.size()) * ty.size();
    if r.offset as usize != offset {
        return Err(bad(format!(
            "offset {}, expected {offset} (table order, natural alignment)",
            r.offset
        )));
    }
    Ok(Attribute {
        name,
        ty,
        count: r.count,
        offset,
    })
}

/// The node table's byte range, every node's block range and every node's splat
/// count (with [`PACKED_BIT`]).
type NodeRanges = (Range<usize>, Vec<Range<usize>>, Vec<u32>);

/// The node table: its checksum, that it can be viewed in place, then every
/// node ([`NodeWalk`]) and the totals. Returns the table's byte range and every
/// node's block range.
fn validate_nodes(
    bytes: &[u8],
    h: &Header,
    sections: &[SectionInfo],
    index: &SectionIndex,
) -> Result<NodeRanges, FormatError> {
    let node_table = checksummed(bytes, sections, index.node_table)?;
    let address = bytes.as_ptr() as usize;
    let align = align_of::<NodeRecord>();
    if !address.is_multiple_of(align) {
        return Err(FormatError::BufferMisaligned { address, align });
    }
    let nodes: &[NodeRecord] =
        bytemuck::try_cast_slice(node_table).map_err(|e| FormatError::InvalidNode {
            node: 0,
            reason: format!("node table cannot be viewed in place: {e}"),
        })?;
    let table = &sections[index.node_table];
    let mut walk = NodeWalk::new(h, &sections[index.node_data], nodes.len());
    let v3 = h.version.0 == VERSION_MAJOR_PACKED;
    for (i, n) in nodes.iter().enumerate() {
        // In v3 the packed flag and the packed length are checked for every
        // minor: a reader cannot ignore them.
        let (flags, reserved_field) = if v3 {
            (
                n.flags & !NODE_FLAG_PACKED,
                if n.is_packed() { 0 } else { n.reserved },
            )
        } else {
            (n.flags, n.reserved)
        };
        if (h.strict() && (flags != 0 || reserved_field != 0)) || (v3 && reserved_field != 0) {
            return Err(reserved(format!(
                "node {i} flags or reserved field (node table entry at byte {})",
                table.offset + (i * NODE_BYTES) as u64
            )));
        }
        walk.node_fields(h, i, n)?;
        walk.tree(h, i, n)?;
        walk.data(bytes, i, n)?;
    }
    walk.finish(h, index.node_data)?;
    if v3 && !walk.splats.iter().any(|&s| s & PACKED_BIT != 0) {
        return Err(node_bad(
            0,
            "a v3 file without packed nodes (such a file is written as v2.0)".into(),
        ));
    }
    Ok((table.range(), walk.blocks, walk.splats))
}

/// The state of the walk over the node table (parents come first).
struct NodeWalk {
    /// The node data section.
    data: SectionInfo,
    /// Bytes of one splat in a node block.
    block_bytes: u64,
    /// The next node that is not yet a child.
    next_child: u64,
    /// The next splat not yet in a node.
    next_splat: u64,
    /// Where the previous node's block ends.
    data_end: u64,
    /// Most splats in a node so far.
    most: u32,
    /// The union of the node bounds so far.
    union: Option<([f32; 3], [f32; 3])>,
    /// `parent_level[i]` for `i > 0`, filled as children are met.
    parent_level: Vec<u8>,
    /// Every node's block range so far.
    blocks: Vec<Range<usize>>,
    /// Every node's splat count, with [`PACKED_BIT`] for a packed node.
    splats: Vec<u32>,
    /// Whether the file is v3 (packed nodes allowed).
    v3: bool,
}

impl NodeWalk {
    fn new(h: &Header, data: &SectionInfo, nodes: usize) -> Self {
        Self {
            data: *data,
            block_bytes: (RECORD_BYTES + h.attribute_stride) as u64,
            next_child: 1,
            next_splat: 0,
            data_end: data.offset,
            most: 0,
            union: None,
            parent_level: vec![u8::MAX; nodes],
            blocks: Vec::with_capacity(nodes),
            splats: Vec::with_capacity(nodes),
            v3: h.version.0 == VERSION_MAJOR_PACKED,
        }
    }

    /// Node `i`'s own fields: splat count, level (against the file's and its
    /// parent's), geometric error, bounds and quantization box.
    #[inline]
    fn node_fields(&mut self, h: &Header, i: usize, n: &NodeRecord) -> Result<(), FormatError> {
        let bad = |reason: String| node_bad(i, reason);
        let (max_node_splats, level_count) = (h.max_node_splats, h.level_count);
        if n.splat_count == 0 || n.splat_count > max_node_splats {
            return Err(bad(format!(
                "splat count {} outside 1..={max_node_splats}",
                n.splat_count
            )));
        }
        self.most = self.most.max(n.splat_count);
        if u32::from(n.level) >= level_count {
            return Err(bad(format!(
                "level {} but the file has {level_count} levels",
                n.level
            )));
        }
        if i == 0 && u32::from(n.level) + 1 != level_count {
            return Err(bad(format!(
                "the root has level {} but the file has {level_count} levels",
                n.level
            )));
        }
        if i > 0 && n.level >= self.parent_level[i] {
            return Err(bad(format!(
                "level {} is not below its parent's level {}",
                n.level, self.parent_level[i]
            )));
        }
        if !(n.geometric_error.is_finite() && n.geometric_error > 0.0) {
            return Err(bad(format!(
                "geometric error {} is not finite and positive",
                n.geometric_error
            )));
        }
        bounds_valid(n.bounds_min, n.bounds_max).map_err(|r| bad(format!("bounds: {r}")))?;
        bounds_valid(n.quant_min, n.quant_max).map_err(|r| bad(format!("quantization box: {r}")))
    }

    /// Node `i`'s place in the tree: its children follow their parents,
    /// contiguous and in order; its splats follow the previous node's.
    #[inline]
    fn tree(&mut self, h: &Header, i: usize, n: &NodeRecord) -> Result<(), FormatError> {
        let bad = |reason: String| node_bad(i, reason);
        let node_count = h.node_count;
        if n.child_count == 0 {
            if n.first_child != 0 {
                return Err(bad(format!(
                    "first child {} but no children (expected 0)",
                    n.first_child
                )));
            }
        } else {
            if u64::from(n.first_child) != self.next_child || n.first_child as usize <= i {
                return Err(bad(format!(
                    "first child {}, expected {} (children follow their parents, contiguous, in order)",
                    n.first_child, self.next_child
                )));
            }
            let end = self.next_child + u64::from(n.child_count);
            if end > u64::from(node_count) {
                return Err(bad(format!(
                    "children {}..{end} exceed the {node_count} nodes",
                    n.first_child
                )));
            }
            self.parent_level[self.next_child as usize..end as usize].fill(n.level);
            self.next_child = end;
        }
        if n.first_splat != self.next_splat {
            return Err(bad(format!(
                "first splat {}, but the previous nodes end at {}",
                n.first_splat, self.next_splat
            )));
        }
        self.next_splat += u64::from(n.splat_count);
        if self.next_splat > h.splat_count {
            return Err(bad(format!(
                "splats {}..{} exceed the file's {}",
                n.first_splat, self.next_splat, h.splat_count
            )));
        }
        Ok(())
    }

    /// Node `i`'s data block: right after the previous one (64-aligned, zero
    /// padding), inside the node data section. Adds its bounds to the union.
    #[inline]
    fn data(&mut self, bytes: &[u8], i: usize, n: &NodeRecord) -> Result<(), FormatError> {
        let bad = |reason: String| node_bad(i, reason);
        let expected = align_up(self.data_end).unwrap_or(u64::MAX);
        if n.data_offset != expected {
            return Err(bad(format!(
                "data offset {}, expected {expected}",
                n.data_offset
            )));
        }
        let packed = self.v3 && n.is_packed();
        let raw_len = u64::from(n.splat_count) * self.block_bytes;
        let len = if packed {
            // A packed block holds at least its header and is never larger than
            // the raw block (a writer keeps such a node raw).
            let most = raw_len;
            if n.reserved < crate::packed::PACKED_HEADER_BYTES as u64 || n.reserved > most {
                return Err(bad(format!(
                    "packed block length {} outside {}..={most}",
                    n.reserved,
                    crate::packed::PACKED_HEADER_BYTES
                )));
            }
            n.reserved
        } else {
            raw_len
        };
        let end = n.data_offset.saturating_add(len);
        let data_end = self.data.offset + self.data.length;
        if end > data_end {
            return Err(bad(format!(
                "data {}..{end} run past the node data section, which ends at {data_end}",
                n.data_offset
            )));
        }
        check_zero(
            bytes,
            self.data_end as usize..n.data_offset as usize,
            || format!("padding before node {i}'s data"),
        )?;
        self.data_end = end;
        self.blocks.push(n.data_offset as usize..end as usize);
        self.splats
            .push(n.splat_count | if packed { PACKED_BIT } else { 0 });
        let u = self.union.get_or_insert((n.bounds_min, n.bounds_max));
        for a in 0..3 {
            u.0[a] = u.0[a].min(n.bounds_min[a]);
            u.1[a] = u.1[a].max(n.bounds_max[a]);
        }
        Ok(())
    }

    /// The totals: the tree reaches every node; the header's splat count, most
    /// splats in a node and bounds are the nodes'; the blocks fill the node
    /// data section (entry `data_index`).
    fn finish(&self, h: &Header, data_index: usize) -> Result<(), FormatError> {
        let node_count = h.node_count;
        if self.next_child != u64::from(node_count) {
            return Err(node_bad(
                0,
                format!(
                    "the tree reaches {} of {node_count} nodes (every node but the root must be a child)",
                    self.next_child
                ),
            ));
        }
        if self.next_splat != h.splat_count {
            let reason = format!("{}, but the nodes hold {}", h.splat_count, self.next_splat);
            return Err(bad_header("splat_count", 32, reason));
        }
        if self.most != h.max_node_splats {
            let reason = format!(
                "{}, but the largest node holds {}",
                h.max_node_splats, self.most
            );
            return Err(bad_header("max_node_splats", 44, reason));
        }
        let d = &self.data;
        if self.data_end != d.offset + d.length {
            return Err(FormatError::SectionLength {
                index: data_index,
                name: d.name(),
                expected: self.data_end - d.offset,
                actual: d.length,
            });
        }
        let union = self.union.unwrap_or(h.bounds);
        if union != h.bounds {
            let (b, u) = (h.bounds, union);
            let reason = format!(
                "{:?}..{:?}, but the union of the node bounds is {:?}..{:?}",
                b.0, b.1, u.0, u.1
            );
            return Err(bad_header("bounds", 72, reason));
        }
        Ok(())
    }
}

/// The metadata section: UTF-8 here; its checksum and JSON in
/// [`SplatFile::verify_sections`](crate::SplatFile::verify_sections).
fn validate_metadata(bytes: &[u8], section: &SectionInfo) -> Result<String, FormatError> {
    match std::str::from_utf8(&bytes[section.range()]) {
        Ok(text) => Ok(text.to_owned()),
        Err(e) => Err(FormatError::InvalidMetadata {
            reason: format!("not UTF-8 at byte {} of the section: {e}", e.valid_up_to()),
        }),
    }
}
