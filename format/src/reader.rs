//! The zero-copy validating v2 reader over `&[u8]`.

use crate::spec::*;
use crate::{
    AttrType, AttributeRecord, FormatError, NodeRecord, RECORD_BYTES, Splat, SplatRecord, UpAxis,
};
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
    fn range(&self) -> Range<usize> {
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

/// Nodes, splats and geometric error of one level.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelSummary {
    /// The level (0 finest).
    pub level: u8,
    /// Nodes of this level.
    pub nodes: u64,
    /// Splats in them.
    pub splats: u64,
    /// Smallest geometric error of its nodes.
    pub error_min: f32,
    /// Largest geometric error of its nodes.
    pub error_max: f32,
}

/// A parsed, structurally valid `.osplat` v2 file over borrowed bytes.
#[derive(Clone, Debug)]
pub struct SplatFile<'a> {
    bytes: &'a [u8],
    version: (u16, u16),
    splat_count: u64,
    max_node_splats: u32,
    level_count: u32,
    up_axis: UpAxis,
    origin: [f64; 3],
    bounds: ([f32; 3], [f32; 3]),
    stride: usize,
    nodes: &'a [NodeRecord],
    attributes: Vec<Attribute>,
    metadata: &'a str,
    sections: Vec<SectionInfo>,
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
    /// The bytes, to change in place (mutation tests).
    pub fn bytes_mut(&mut self) -> &mut [u8] {
        &mut bytemuck::cast_slice_mut::<u64, u8>(&mut self.words)[..self.len]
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

/// The first NaN or infinite field of a decoded splat (geometry and vertices), if any.
fn non_finite(s: &Splat, vertices: &[[f32; 3]]) -> Option<(String, f32)> {
    let bad = |v: &[f32]| v.iter().copied().find(|x| !x.is_finite());
    // omega is a fraction of the scale: a NaN or infinite scale shows there first.
    let fields: [(&str, &[f32]); 6] = [
        ("scale (its extents)", &s.omega),
        ("ring lift", &s.lift),
        ("centre", &s.centre),
        ("frame κ1", &s.frame[0]),
        ("frame κ2", &s.frame[1]),
        ("frame n", &s.frame[2]),
    ];
    for (name, v) in fields {
        if let Some(x) = bad(v) {
            return Some((name.to_string(), x));
        }
    }
    for (k, v) in vertices.iter().enumerate() {
        if let Some(x) = bad(v) {
            return Some((format!("vertex {k}"), x));
        }
    }
    None
}

fn node_bad(node: usize, reason: String) -> FormatError {
    FormatError::InvalidNode { node, reason }
}

impl<'a> SplatFile<'a> {
    /// Parse and validate the structure in time proportional to the node count
    /// (plus the attribute table); no checksums of node data (see [`verify`](Self::verify)).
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
            if major == 1 {
                return Err(FormatError::OldVersion {
                    major,
                    minor,
                    sources: v1_sources(bytes),
                });
            }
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
                    "header flags {flags:#x}: bits {:#x} are undefined in v2.0 (byte 16)",
                    flags & !KNOWN_FLAGS
                ),
            });
        }
        let splat_count = u64_at(bytes, 32);
        let node_count = u32_at(bytes, 40);
        let max_node_splats = u32_at(bytes, 44);
        if node_count == 0 {
            return Err(bad_header("node_count", 40, "must be at least 1"));
        }
        if max_node_splats == 0 || max_node_splats > MAX_NODE_SPLATS {
            return Err(bad_header(
                "max_node_splats",
                44,
                format!("{max_node_splats}, expected 1..={MAX_NODE_SPLATS}"),
            ));
        }
        let origin = [0, 1, 2].map(|a| f64_at(bytes, 48 + 8 * a));
        if origin.iter().any(|c| !c.is_finite()) {
            return Err(bad_header(
                "origin",
                48,
                format!("{origin:?} is not finite"),
            ));
        }
        let bounds = (
            [0, 1, 2].map(|a| f32_at(bytes, 72 + 4 * a)),
            [0, 1, 2].map(|a| f32_at(bytes, 84 + 4 * a)),
        );
        bounds_valid(bounds.0, bounds.1).map_err(|r| bad_header("bounds", 72, r))?;
        let record_bytes = u16_at(bytes, 96);
        if record_bytes as usize != RECORD_BYTES {
            return Err(bad_header(
                "record_bytes",
                96,
                format!("{record_bytes}, expected {RECORD_BYTES}"),
            ));
        }
        let stride = u16_at(bytes, 98) as usize;
        if stride > MAX_ATTRIBUTE_STRIDE as usize {
            // A player binds the attribute records as a vertex buffer (SPEC.md,
            // *Fetching the fields on the GPU*): the writer never exceeds this.
            return Err(bad_header(
                "attribute_stride",
                98,
                format!(
                    "{stride} bytes, at most {MAX_ATTRIBUTE_STRIDE} (the attribute records are bound as one vertex buffer)"
                ),
            ));
        }
        let level_count = u32::from(bytes[100]);
        if level_count == 0 || level_count > MAX_LEVELS {
            return Err(bad_header(
                "level_count",
                100,
                format!("{level_count}, expected 1..={MAX_LEVELS}"),
            ));
        }
        let up_axis = match UpAxis::from_code(bytes[101]) {
            Some(u) => u,
            None if !strict => UpAxis::Unknown,
            None => {
                return Err(bad_header(
                    "up_axis",
                    101,
                    format!("{}, expected 0..=6", bytes[101]),
                ));
            }
        };
        let attribute_count = u32_at(bytes, 104);
        if attribute_count > MAX_ATTRIBUTES {
            return Err(bad_header(
                "attribute_count",
                104,
                format!("{attribute_count}, at most {MAX_ATTRIBUTES}"),
            ));
        }
        if strict {
            check_zero(bytes, 102..104, || "header reserved field".into())?;
            check_zero(bytes, 108..120, || "header reserved field".into())?;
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

        // Section kinds: each at most once (known or not), no unknown kinds in a
        // file this reader's minor describes.
        for (i, s) in sections.iter().enumerate() {
            if sections[..i].iter().any(|p| p.kind == s.kind) {
                return Err(FormatError::DuplicateSection {
                    index: i,
                    name: s.name(),
                });
            }
            if s.length == 0 {
                return Err(FormatError::SectionLength {
                    index: i,
                    name: s.name(),
                    expected: 1,
                    actual: 0,
                });
            }
            if strict && !(1..=4).contains(&s.kind) {
                return Err(FormatError::UnknownSection {
                    index: i,
                    kind: s.kind,
                    major: version.0,
                    minor: version.1,
                });
            }
        }
        let find = |kind: u32| sections.iter().position(|s| s.kind == kind);
        let required = |kind: u32| {
            find(kind).ok_or(FormatError::MissingSection {
                name: section_name(kind),
            })
        };
        let ti = required(SECTION_NODE_TABLE)?;
        let di = required(SECTION_NODE_DATA)?;
        let mi = required(SECTION_METADATA)?;
        let ai = find(SECTION_ATTRIBUTES);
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
        check_len(ti, u64::from(node_count).checked_mul(NODE_BYTES as u64))?;
        let own_checksum = |index: usize| -> Result<&'a [u8], FormatError> {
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
        };

        // Attribute table.
        let mut attributes = Vec::new();
        match (ai, attribute_count) {
            (None, 0) => {}
            (None, n) => {
                return Err(bad_header(
                    "attribute_count",
                    104,
                    format!("{n} attributes but no attribute table section"),
                ));
            }
            (Some(ai), n) => {
                check_len(ai, Some(u64::from(n) * ATTRIBUTE_BYTES as u64))?;
                let table = own_checksum(ai)?;
                let records: Vec<AttributeRecord> = table
                    .chunks_exact(ATTRIBUTE_BYTES)
                    .map(bytemuck::pod_read_unaligned)
                    .collect();
                let mut end = 0usize;
                for (index, r) in records.iter().enumerate() {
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
                    if attributes.iter().any(|a: &Attribute| a.name == name) {
                        return Err(bad(format!("name {name:?} declared twice")));
                    }
                    let ty = AttrType::from_code(r.ty)
                        .ok_or_else(|| bad(format!("type code {}, expected 1..=7", r.ty)))?;
                    if !(1..=64).contains(&r.count) {
                        return Err(bad(format!("count {}, expected 1..=64", r.count)));
                    }
                    if strict && r.reserved.iter().any(|&b| b != 0) {
                        return Err(FormatError::ReservedNonZero {
                            location: format!("attribute {index} reserved field"),
                        });
                    }
                    // Laid out in table order with natural alignment, exactly.
                    let offset = end.div_ceil(ty.size()) * ty.size();
                    if r.offset as usize != offset {
                        return Err(bad(format!(
                            "offset {}, expected {offset} (table order, natural alignment)",
                            r.offset
                        )));
                    }
                    end = offset + ty.size() * r.count as usize;
                    attributes.push(Attribute {
                        name,
                        ty,
                        count: r.count,
                        offset,
                    });
                }
                if stride != end.div_ceil(4) * 4 {
                    return Err(bad_header(
                        "attribute_stride",
                        98,
                        format!(
                            "{stride}, but the attributes end at byte {end} (expected {})",
                            end.div_ceil(4) * 4
                        ),
                    ));
                }
            }
        }
        if attributes.is_empty() && stride != 0 {
            return Err(bad_header(
                "attribute_stride",
                98,
                format!("{stride} without attributes (expected 0)"),
            ));
        }

        // Node table: checksum, then the tree, counts and data placement.
        let node_table = own_checksum(ti)?;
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
        let block_bytes = (RECORD_BYTES + stride) as u64;
        let data = &sections[di];
        let mut next_child = 1u64;
        let mut next_splat = 0u64;
        let mut next_offset = data.offset;
        let mut data_end = data.offset;
        let mut most = 0u32;
        let mut union = (bounds.0, bounds.1);
        let mut first_union = true;
        // parent_level[i] for i > 0, filled as children are met (parents come first).
        let mut parent_level = vec![u8::MAX; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            let bad = |reason: String| node_bad(i, reason);
            if strict && (n.flags != 0 || n.reserved != 0) {
                return Err(FormatError::ReservedNonZero {
                    location: format!(
                        "node {i} flags or reserved field (node table entry at byte {})",
                        sections[ti].offset + (i * NODE_BYTES) as u64
                    ),
                });
            }
            if n.splat_count == 0 || n.splat_count > max_node_splats {
                return Err(bad(format!(
                    "splat count {} outside 1..={max_node_splats}",
                    n.splat_count
                )));
            }
            most = most.max(n.splat_count);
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
            if i > 0 && n.level >= parent_level[i] {
                return Err(bad(format!(
                    "level {} is not below its parent's level {}",
                    n.level, parent_level[i]
                )));
            }
            if !(n.geometric_error.is_finite() && n.geometric_error > 0.0) {
                return Err(bad(format!(
                    "geometric error {} is not finite and positive",
                    n.geometric_error
                )));
            }
            bounds_valid(n.bounds_min, n.bounds_max).map_err(|r| bad(format!("bounds: {r}")))?;
            bounds_valid(n.quant_min, n.quant_max)
                .map_err(|r| bad(format!("quantization box: {r}")))?;
            if n.child_count == 0 {
                if n.first_child != 0 {
                    return Err(bad(format!(
                        "first child {} but no children (expected 0)",
                        n.first_child
                    )));
                }
            } else {
                if u64::from(n.first_child) != next_child || n.first_child as usize <= i {
                    return Err(bad(format!(
                        "first child {}, expected {next_child} (children follow their parents, contiguous, in order)",
                        n.first_child
                    )));
                }
                let end = next_child + u64::from(n.child_count);
                if end > u64::from(node_count) {
                    return Err(bad(format!(
                        "children {}..{end} exceed the {node_count} nodes",
                        n.first_child
                    )));
                }
                for c in next_child..end {
                    parent_level[c as usize] = n.level;
                }
                next_child = end;
            }
            if n.first_splat != next_splat {
                return Err(bad(format!(
                    "first splat {}, but the previous nodes end at {next_splat}",
                    n.first_splat
                )));
            }
            next_splat += u64::from(n.splat_count);
            if next_splat > splat_count {
                return Err(bad(format!(
                    "splats {}..{next_splat} exceed the file's {splat_count}",
                    n.first_splat
                )));
            }
            let expected = align_up(data_end).unwrap_or(u64::MAX).max(next_offset);
            if n.data_offset != expected {
                return Err(bad(format!(
                    "data offset {}, expected {expected}",
                    n.data_offset
                )));
            }
            let len = u64::from(n.splat_count) * block_bytes;
            let end = n.data_offset.saturating_add(len);
            if end > data.offset + data.length {
                return Err(bad(format!(
                    "data {}..{end} run past the node data section, which ends at {}",
                    n.data_offset,
                    data.offset + data.length
                )));
            }
            check_zero(bytes, data_end as usize..n.data_offset as usize, || {
                format!("padding before node {i}'s data")
            })?;
            data_end = end;
            next_offset = end;
            if first_union {
                union = (n.bounds_min, n.bounds_max);
                first_union = false;
            } else {
                for a in 0..3 {
                    union.0[a] = union.0[a].min(n.bounds_min[a]);
                    union.1[a] = union.1[a].max(n.bounds_max[a]);
                }
            }
        }
        if next_child != u64::from(node_count) {
            return Err(node_bad(
                0,
                format!(
                    "the tree reaches {next_child} of {node_count} nodes (every node but the root must be a child)"
                ),
            ));
        }
        if next_splat != splat_count {
            return Err(bad_header(
                "splat_count",
                32,
                format!("{splat_count}, but the nodes hold {next_splat}"),
            ));
        }
        if most != max_node_splats {
            return Err(bad_header(
                "max_node_splats",
                44,
                format!("{max_node_splats}, but the largest node holds {most}"),
            ));
        }
        if data_end != data.offset + data.length {
            return Err(FormatError::SectionLength {
                index: di,
                name: data.name(),
                expected: data_end - data.offset,
                actual: data.length,
            });
        }
        if union != bounds {
            return Err(bad_header(
                "bounds",
                72,
                format!(
                    "{:?}..{:?}, but the union of the node bounds is {:?}..{:?}",
                    bounds.0, bounds.1, union.0, union.1
                ),
            ));
        }

        // Metadata: UTF-8 here; its checksum and JSON in verify.
        let metadata = std::str::from_utf8(&bytes[sections[mi].range()]).map_err(|e| {
            FormatError::InvalidMetadata {
                reason: format!("not UTF-8 at byte {} of the section: {e}", e.valid_up_to()),
            }
        })?;

        Ok(Self {
            bytes,
            version,
            splat_count,
            max_node_splats,
            level_count,
            up_axis,
            origin,
            bounds,
            stride,
            nodes,
            attributes,
            metadata,
            sections,
        })
    }

    /// Verify every checksum and every node's content; the error names the
    /// first bad section (in file order) or node (in node order).
    ///
    /// With [`parse`](Self::parse) this covers every byte of the file. The
    /// per-node work is [`verify_node`](Self::verify_node), which callers may
    /// run in parallel.
    pub fn verify(&self) -> Result<(), FormatError> {
        self.verify_sections()?;
        for i in 0..self.nodes.len() {
            self.verify_node(i)?;
        }
        Ok(())
    }

    /// Verify the checksums of the sections that carry their own (metadata,
    /// and any section of a newer minor), and that the metadata is a JSON object.
    pub fn verify_sections(&self) -> Result<(), FormatError> {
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
        match serde_json::from_str::<serde_json::Value>(self.metadata) {
            Ok(serde_json::Value::Object(_)) => Ok(()),
            Ok(_) => Err(FormatError::InvalidMetadata {
                reason: "not a JSON object".into(),
            }),
            Err(e) => Err(FormatError::InvalidMetadata {
                reason: format!("not JSON: {e}"),
            }),
        }
    }

    /// Verify node `i`: its checksum; that every decoded field of its splats
    /// (centre, frame, extents, lifts, vertices) and every component of its `f32`
    /// attributes is finite; and that its bounds are exactly the min/max over its
    /// decoded vertices. Errors name the node and its level.
    pub fn verify_node(&self, i: usize) -> Result<(), FormatError> {
        self.node_checksum(i)?;
        let n = &self.nodes[i];
        let mut bmin = [f32::INFINITY; 3];
        let mut bmax = [f32::NEG_INFINITY; 3];
        for (j, r) in self.node_records(i).iter().enumerate() {
            let s = r.decode_geometry(n.quant_min, n.quant_max);
            let vertices = s.vertices();
            // `min`/`max` skip NaN, so the bounds check alone would pass NaN splats.
            if let Some((field, value)) = non_finite(&s, &vertices) {
                return Err(FormatError::NonFinite {
                    node: i,
                    level: n.level,
                    splat: n.first_splat + j as u64,
                    field,
                    value,
                });
            }
            for v in vertices {
                for a in 0..3 {
                    bmin[a] = bmin[a].min(v[a]);
                    bmax[a] = bmax[a].max(v[a]);
                }
            }
        }
        for a in self.attributes.iter().filter(|a| a.ty == AttrType::F32) {
            for j in 0..n.splat_count as usize {
                let b = self.splat_attribute(i, j, a);
                for (c, x) in b.chunks_exact(4).enumerate() {
                    let value = f32::from_le_bytes([x[0], x[1], x[2], x[3]]);
                    if !value.is_finite() {
                        return Err(FormatError::NonFinite {
                            node: i,
                            level: n.level,
                            splat: n.first_splat + j as u64,
                            field: format!("attribute `{}` component {c}", a.name),
                            value,
                        });
                    }
                }
            }
        }
        if (bmin, bmax) != (n.bounds_min, n.bounds_max) {
            return Err(node_bad(
                i,
                format!(
                    "bounds {:?}..{:?}, but its decoded vertices span {bmin:?}..{bmax:?}",
                    n.bounds_min, n.bounds_max
                ),
            ));
        }
        Ok(())
    }

    /// The part of [`verify_node`](Self::verify_node) a consumer that uploads the
    /// records as they are needs, at memory speed: node `i`'s checksum (xxh3, about
    /// 13 GiB/s on one core) and that no splat's scale field is NaN or infinite
    /// (every other field of a record decodes to a finite value from a finite scale
    /// and the node's finite box). It does not decode the splats, so it does not check
    /// the node's bounds against its vertices (`verify_node` does, at about 200 ns a
    /// splat).
    pub fn check_node(&self, i: usize) -> Result<(), FormatError> {
        self.node_checksum(i)?;
        let n = &self.nodes[i];
        for (j, r) in self.node_records(i).iter().enumerate() {
            let scale = r.scale();
            if !scale.is_finite() {
                return Err(FormatError::NonFinite {
                    node: i,
                    level: n.level,
                    splat: n.first_splat + j as u64,
                    field: "scale (its extents)".into(),
                    value: scale,
                });
            }
        }
        Ok(())
    }

    fn node_checksum(&self, i: usize) -> Result<(), FormatError> {
        let n = &self.nodes[i];
        let computed = xxh3_64(self.node_block(i));
        if computed != n.checksum {
            return Err(FormatError::NodeChecksum {
                node: i,
                level: n.level,
                first_splat: n.first_splat,
                end_splat: n.first_splat + u64::from(n.splat_count),
                offset: n.data_offset,
                stored: n.checksum,
                computed,
            });
        }
        Ok(())
    }

    /// `(major, minor)`.
    pub fn version(&self) -> (u16, u16) {
        self.version
    }
    /// Total splats over all nodes (all levels).
    pub fn splat_count(&self) -> u64 {
        self.splat_count
    }
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
    /// Most splats in any node.
    pub fn max_node_splats(&self) -> u32 {
        self.max_node_splats
    }
    /// Number of levels (the root's level + 1).
    pub fn level_count(&self) -> u32 {
        self.level_count
    }
    /// The model's up axis.
    pub fn up_axis(&self) -> UpAxis {
        self.up_axis
    }
    /// File length in bytes.
    pub fn file_len(&self) -> u64 {
        self.bytes.len() as u64
    }
    /// The section table.
    pub fn sections(&self) -> &[SectionInfo] {
        &self.sections
    }
    /// The node table, in file order (root first).
    pub fn nodes(&self) -> &'a [NodeRecord] {
        self.nodes
    }
    /// The raw node table bytes.
    pub fn node_table_bytes(&self) -> &'a [u8] {
        bytemuck::cast_slice(self.nodes)
    }
    /// Declared attributes.
    pub fn attributes(&self) -> &[Attribute] {
        &self.attributes
    }
    /// The attribute called `name`.
    pub fn attribute(&self, name: &str) -> Option<&Attribute> {
        self.attributes.iter().find(|a| a.name == name)
    }
    /// Bytes of one splat's attribute record.
    pub fn attribute_stride(&self) -> usize {
        self.stride
    }
    /// Node `i`'s whole data block: its splat records, then its attribute records.
    pub fn node_block(&self, i: usize) -> &'a [u8] {
        let n = &self.nodes[i];
        let start = n.data_offset as usize;
        let len = n.splat_count as usize * (RECORD_BYTES + self.stride);
        &self.bytes[start..start + len]
    }
    /// Node `i`'s splat records as bytes (what the player uploads).
    pub fn node_record_bytes(&self, i: usize) -> &'a [u8] {
        &self.node_block(i)[..self.nodes[i].splat_count as usize * RECORD_BYTES]
    }
    /// Node `i`'s splat records.
    pub fn node_records(&self, i: usize) -> &'a [SplatRecord] {
        bytemuck::cast_slice(self.node_record_bytes(i))
    }
    /// Node `i`'s attribute records (`attribute_stride()` bytes per splat).
    pub fn node_attribute_bytes(&self, i: usize) -> &'a [u8] {
        &self.node_block(i)[self.nodes[i].splat_count as usize * RECORD_BYTES..]
    }
    /// Node `i`'s splats, decoded.
    pub fn node_splats(&self, i: usize) -> impl Iterator<Item = Splat> + 'a {
        let n = self.nodes[i];
        self.node_records(i)
            .iter()
            .map(move |r| r.decode(n.quant_min, n.quant_max))
    }
    /// The bytes of attribute `a` for splat `j` of node `i`.
    pub fn splat_attribute(&self, i: usize, j: usize, a: &Attribute) -> &'a [u8] {
        let start = j * self.stride + a.offset;
        &self.node_attribute_bytes(i)[start..start + a.size()]
    }
    /// The metadata JSON text.
    pub fn metadata(&self) -> &'a str {
        self.metadata
    }
    /// Origin of the local frame: world = origin + local.
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }
    /// Bounds of all nodes (local frame).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        self.bounds
    }
    /// Parent of every node (`None` for the root).
    pub fn parents(&self) -> Vec<Option<u32>> {
        let mut p = vec![None; self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            for c in n.children() {
                p[c] = Some(i as u32);
            }
        }
        p
    }
    /// The nodes that show level `level` alone: every node of level ≤ `level`
    /// whose parent has a level above it (with replacement refinement, a
    /// complete cut of the tree). Level 0 is every leaf; a level above the
    /// root's is the root.
    pub fn level_cut(&self, level: u8) -> Vec<usize> {
        let parents = self.parents();
        (0..self.nodes.len())
            .filter(|&i| {
                self.nodes[i].level <= level
                    && parents[i].is_none_or(|p| self.nodes[p as usize].level > level)
            })
            .collect()
    }
    /// Per level: nodes, splats and geometric error range (finest first).
    pub fn levels(&self) -> Vec<LevelSummary> {
        let mut out: Vec<LevelSummary> = (0..self.level_count)
            .map(|l| LevelSummary {
                level: l as u8,
                nodes: 0,
                splats: 0,
                error_min: f32::INFINITY,
                error_max: 0.0,
            })
            .collect();
        for n in self.nodes {
            let s = &mut out[n.level as usize];
            s.nodes += 1;
            s.splats += u64::from(n.splat_count);
            s.error_min = s.error_min.min(n.geometric_error);
            s.error_max = s.error_max.max(n.geometric_error);
        }
        out
    }
}
