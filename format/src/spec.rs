//! Byte-layout constants of `.osplat` v2 (see `format/SPEC.md`, which is normative).

/// The 8 magic bytes at offset 0: `\x89 O S P L A T \n`. The high-bit first
/// byte catches 7-bit transfers, the trailing LF catches newline conversion.
pub const MAGIC: [u8; 8] = *b"\x89OSPLAT\n";
/// Major version this crate reads and writes. A reader refuses any other major.
pub const VERSION_MAJOR: u16 = 2;
/// Major version of a file with packed nodes (SPEC.md, *Packed nodes*): a reader
/// that cannot decode packed nodes cannot ignore them, so they take a new major,
/// which a v2 reader refuses by name (`unsupported .osplat major version 3.0`). A
/// file without packed nodes is written as v2.0, byte for byte as before.
pub const VERSION_MAJOR_PACKED: u16 = 3;
/// Node flag (v3): the node's block is packed ([`crate::packed`]); the node's
/// `reserved` field holds the block's length.
pub const NODE_FLAG_PACKED: u8 = 1 << 1;
/// Minor version this crate writes. Files with a newer minor are read; what a
/// newer minor adds (flag bits, reserved fields, section kinds) is ignored.
pub const VERSION_MINOR: u16 = 0;
/// Size of the v2.0 header, and the minimum `header_bytes` of any v2.x file.
pub const HEADER_BYTES: usize = 128;
/// Size of one section-table entry.
pub const SECTION_ENTRY_BYTES: usize = 32;
/// Alignment of every section's offset and of every node's data block.
pub const SECTION_ALIGN: usize = 64;
/// Most section-table entries a reader accepts (bounds the parse work on hostile input).
pub const MAX_SECTIONS: u32 = 256;
/// Byte range of the header checksum field (treated as zero while hashing).
pub const HEADER_CHECKSUM_RANGE: std::ops::Range<usize> = 120..128;
/// Bytes of one node record.
pub const NODE_BYTES: usize = 96;
/// Bytes of one attribute-table entry.
pub const ATTRIBUTE_BYTES: usize = 32;
/// Most attributes a file may declare (with the 4 record attributes, 16 GPU vertex attributes).
pub const MAX_ATTRIBUTES: u32 = 12;
/// Most bytes of one splat's attribute record.
pub const MAX_ATTRIBUTE_STRIDE: u32 = 252;
/// Most splats one node may hold (keeps one node's GPU buffer small and its parse bounded).
pub const MAX_NODE_SPLATS: u32 = 1 << 20;
/// Most levels (`level` is a byte).
pub const MAX_LEVELS: u32 = 64;

/// Section kind: the node table ([`crate::NodeRecord`] × node count).
pub const SECTION_NODE_TABLE: u32 = 1;
/// Section kind: every node's data block, in node order.
pub const SECTION_NODE_DATA: u32 = 2;
/// Section kind: the attribute table ([`crate::AttributeRecord`] × attribute count).
pub const SECTION_ATTRIBUTES: u32 = 3;
/// Section kind: UTF-8 JSON metadata object.
pub const SECTION_METADATA: u32 = 4;

/// The flag bits v2.0 defines (none); others must be zero in a v2.0 file.
pub const KNOWN_FLAGS: u32 = 0;

/// Human name of a section kind, for messages.
pub fn section_name(kind: u32) -> &'static str {
    match kind {
        SECTION_NODE_TABLE => "node table",
        SECTION_NODE_DATA => "node data",
        SECTION_ATTRIBUTES => "attribute table",
        SECTION_METADATA => "metadata",
        _ => "unknown",
    }
}

/// `n` rounded up to a multiple of [`SECTION_ALIGN`], `None` on overflow.
pub fn align_up(n: u64) -> Option<u64> {
    let a = SECTION_ALIGN as u64;
    n.checked_add(a - 1).map(|v| v / a * a)
}

/// xxh3-64 of the header and section table with the checksum field zeroed.
/// `head` must hold at least `table_end` bytes.
pub fn header_checksum(head: &[u8], table_end: usize) -> u64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    h.update(&head[..HEADER_CHECKSUM_RANGE.start]);
    h.update(&[0u8; 8]);
    h.update(&head[HEADER_CHECKSUM_RANGE.end..table_end]);
    h.digest()
}
