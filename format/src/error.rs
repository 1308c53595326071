//! Typed errors of the format crate.

use std::path::PathBuf;

/// Everything that can be wrong with an `.osplat` file or its writing.
///
/// Reader errors say what is wrong and where (byte offset, section, node);
/// they carry no path because the reader parses `&[u8]`: callers that opened
/// a file add its name (see `octabake verify`).
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// An I/O error on `path`.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An output path that must not be written: it is an input of the same run (by
    /// device and inode, through any spelling), or not a regular file (a device, a
    /// directory, a FIFO), which the rename of an atomic write would replace.
    #[error("{path}: refusing to write the output here: {why}")]
    RefusedOutput {
        /// The output path as given.
        path: PathBuf,
        /// Why (names the input it would overwrite, or the kind of file it is).
        why: String,
    },
    /// The input has no bytes at all.
    #[error("empty file (0 bytes): not an .osplat file")]
    Empty,
    /// The first bytes are not the `.osplat` magic.
    #[error("not an .osplat file: magic bytes {found:02x?} (expected 89 4f 53 50 4c 41 54 0a)")]
    BadMagic {
        /// The bytes found at offset 0 (up to 8).
        found: Vec<u8>,
    },
    /// The major version is not one this reader knows.
    #[error(
        "unsupported .osplat major version {major}.{minor} (this reader reads 2.x, and {supported}.x: files with packed nodes)"
    )]
    UnsupportedVersion {
        /// Major version in the file.
        major: u16,
        /// Minor version in the file.
        minor: u16,
        /// The major version this reader supports.
        supported: u16,
    },
    /// The input is shorter than the header, section table or declared file length.
    #[error("truncated file: {what} needs {expected} bytes, the file has {actual}")]
    Truncated {
        /// What needed the bytes ("header", "section table", "declared file length").
        what: &'static str,
        /// Bytes needed.
        expected: u64,
        /// Bytes present.
        actual: u64,
    },
    /// The input is longer than the file length declared in the header.
    #[error(
        "{extra} trailing bytes after the declared file length {expected} (the file has {actual})"
    )]
    TrailingBytes {
        /// Declared file length.
        expected: u64,
        /// Bytes present.
        actual: u64,
        /// `actual - expected`.
        extra: u64,
    },
    /// The header checksum does not match the header and section table.
    #[error(
        "header checksum mismatch (stored {stored:#018x}, computed {computed:#018x}): header or section table corrupted"
    )]
    HeaderChecksum {
        /// Stored value.
        stored: u64,
        /// Computed value.
        computed: u64,
    },
    /// A header field has an invalid value.
    #[error("invalid header field `{field}` at byte {offset}: {reason}")]
    InvalidHeader {
        /// Field name as in SPEC.md.
        field: &'static str,
        /// Byte offset of the field.
        offset: usize,
        /// What is wrong.
        reason: String,
    },
    /// A reserved field, flag bit or padding byte that must be zero is not.
    #[error("non-zero reserved bytes: {location}")]
    ReservedNonZero {
        /// Where (field name and byte offset, or node index).
        location: String,
    },
    /// A section's offset is not a multiple of the section alignment.
    #[error("section {index} ({name}) at offset {offset} is not aligned to {align} bytes")]
    SectionMisaligned {
        /// Index in the section table.
        index: usize,
        /// Section name.
        name: &'static str,
        /// Its offset.
        offset: u64,
        /// Required alignment.
        align: usize,
    },
    /// A section extends past the end of the file.
    #[error(
        "section {index} ({name}) spans bytes {offset}..{end} but the file has {file_len} bytes"
    )]
    SectionOutOfBounds {
        /// Index in the section table.
        index: usize,
        /// Section name.
        name: &'static str,
        /// Its offset.
        offset: u64,
        /// Its end (saturating).
        end: u64,
        /// The file length.
        file_len: u64,
    },
    /// A section starts before the previous one (or the header + table) ends.
    #[error(
        "section {index} ({name}) at offset {offset} overlaps {previous}, which ends at {previous_end}"
    )]
    SectionOverlap {
        /// Index in the section table.
        index: usize,
        /// Section name.
        name: &'static str,
        /// Its offset.
        offset: u64,
        /// What it overlaps ("section 1 (metadata)", "header and section table").
        previous: String,
        /// Where that ends.
        previous_end: u64,
    },
    /// Bytes between two sections (or after the last one) that no section claims,
    /// beyond the alignment padding.
    #[error(
        "hole in the file: bytes {start}..{end} belong to no section (only padding to {align} bytes is allowed)"
    )]
    Hole {
        /// Start of the unclaimed bytes.
        start: u64,
        /// End of the unclaimed bytes.
        end: u64,
        /// Section alignment.
        align: usize,
    },
    /// A required section is missing.
    #[error("missing required section: {name}")]
    MissingSection {
        /// Section name.
        name: &'static str,
    },
    /// A section kind appears more than once.
    #[error("section {index}: duplicate {name} section")]
    DuplicateSection {
        /// Index in the section table.
        index: usize,
        /// Section name.
        name: &'static str,
    },
    /// A section kind this version does not define, in a file of this minor version.
    #[error("section {index}: unknown section kind {kind} in a v{major}.{minor} file")]
    UnknownSection {
        /// Index in the section table.
        index: usize,
        /// The kind found.
        kind: u32,
        /// File major version.
        major: u16,
        /// File minor version.
        minor: u16,
    },
    /// A section's length disagrees with the header's counts.
    #[error("section {index} ({name}) has {actual} bytes, expected {expected}")]
    SectionLength {
        /// Index in the section table.
        index: usize,
        /// Section name.
        name: &'static str,
        /// Expected bytes.
        expected: u64,
        /// Bytes declared.
        actual: u64,
    },
    /// A section's checksum does not match its bytes.
    #[error(
        "section {index} ({name}) checksum mismatch (stored {stored:#018x}, computed {computed:#018x})"
    )]
    SectionChecksum {
        /// Index in the section table.
        index: usize,
        /// Section name.
        name: &'static str,
        /// Stored value.
        stored: u64,
        /// Computed value.
        computed: u64,
    },
    /// A packed node's stored bytes do not decode (SPEC.md, *Packed nodes*).
    #[error("node {node} (level {level}): {source}")]
    PackedNode {
        /// Node index.
        node: usize,
        /// Its level.
        level: u8,
        /// What is wrong with its block (boxed: it is the largest error).
        source: Box<crate::PackedError>,
    },
    /// A node record is inconsistent (structure checked by `parse`, content by `verify`).
    #[error("node {node}: {reason}")]
    InvalidNode {
        /// Node index.
        node: usize,
        /// What is wrong.
        reason: String,
    },
    /// A node's data (splat and attribute records) does not match its checksum.
    #[error(
        "node {node} (level {level}, splats {first_splat}..{end_splat}, bytes at {offset}) checksum mismatch (stored {stored:#018x}, computed {computed:#018x})"
    )]
    NodeChecksum {
        /// Node index.
        node: usize,
        /// Its level.
        level: u8,
        /// Its first splat.
        first_splat: u64,
        /// One past its last splat.
        end_splat: u64,
        /// Byte offset of its data block.
        offset: u64,
        /// Stored value.
        stored: u64,
        /// Computed value.
        computed: u64,
    },
    /// A decoded field of a splat record, or a component of an `f32` attribute, is
    /// NaN or infinite (a record can hold such bit patterns, e.g. a scale whose
    /// exponent bits are all ones, and still match its checksum).
    #[error(
        "node {node} (level {level}): splat {splat}: {field} is {value}, expected a finite number"
    )]
    NonFinite {
        /// Node index.
        node: usize,
        /// Its level.
        level: u8,
        /// The splat's index in the file (all levels, file order).
        splat: u64,
        /// The field ("scale", "centre", "vertex 3", "attribute `x` component 0").
        field: String,
        /// The value found (NaN, inf or -inf).
        value: f32,
    },
    /// The mapped file became shorter while it was being read (another program
    /// truncated or rewrote it in place): what was read is not the file.
    #[error(
        "{}: the file shrank while being read (mapped {mapped} bytes, now {now}): another program truncated or rewrote it in place; read it again once it is complete",
        path.display()
    )]
    Shrunk {
        /// The file.
        path: PathBuf,
        /// Bytes mapped.
        mapped: u64,
        /// Its length now (0 when it cannot be read any more).
        now: u64,
    },
    /// An attribute-table entry is invalid.
    #[error("attribute {index}: {reason}")]
    InvalidAttribute {
        /// Index in the attribute table.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A file of an older major version that this reader does not open.
    #[error(
        "this is an .osplat v{major}.{minor} file; this octasplat reads v2 files only. Re-bake it from its source scan: `octabake bake SCAN -o OUT.osplat`{sources}"
    )]
    OldVersion {
        /// Major version in the file.
        major: u16,
        /// Minor version in the file.
        minor: u16,
        /// The source files named in its metadata, when they could be read (", sources: a.ply, b.laz").
        sources: String,
    },
    /// The metadata section is not a UTF-8 JSON object.
    #[error("invalid metadata: {reason}")]
    InvalidMetadata {
        /// What is wrong.
        reason: String,
    },
    /// The byte buffer is not 8-byte aligned, so records cannot be used in place.
    #[error(
        "buffer at address {address:#x} is not {align}-byte aligned; use AlignedBytes or a memory map"
    )]
    BufferMisaligned {
        /// Buffer address.
        address: usize,
        /// Required alignment.
        align: usize,
    },
    /// The writer got a splat it cannot encode.
    #[error("splat {splat}: {reason}")]
    InvalidSplat {
        /// Index the splat would have had in its node.
        splat: u64,
        /// What is wrong.
        reason: &'static str,
    },
    /// The nodes given to the writer do not form one tree.
    #[error("invalid hierarchy: {reason}")]
    InvalidHierarchy {
        /// What is wrong.
        reason: String,
    },
    /// Writer options are invalid.
    #[error("invalid writer options: {reason}")]
    InvalidOptions {
        /// What is wrong.
        reason: String,
    },
}
