//! Byte-layout constants of `.osplat` v1 (see `format/SPEC.md`, which is normative).

/// The 8 magic bytes at offset 0: `\x89 O S P L A T \n`. The high-bit first
/// byte catches 7-bit transfers, the trailing LF catches newline conversion.
pub const MAGIC: [u8; 8] = *b"\x89OSPLAT\n";
/// Major version this crate reads and writes. A reader refuses any other major.
pub const VERSION_MAJOR: u16 = 1;
/// Minor version this crate writes. Files with a newer minor are read; what a
/// newer minor adds (flag bits, reserved fields, section kinds) is ignored.
pub const VERSION_MINOR: u16 = 0;
/// Size of the v1.0 header, and the minimum `header_bytes` of any v1.x file.
pub const HEADER_BYTES: usize = 128;
/// Size of one section-table entry.
pub const SECTION_ENTRY_BYTES: usize = 32;
/// Alignment of every section's offset (and of the end of the header + section table).
pub const SECTION_ALIGN: usize = 64;
/// Most section-table entries a reader accepts (bounds the parse work on hostile input).
pub const MAX_SECTIONS: u32 = 256;
/// Byte range of the header checksum field (treated as zero while hashing).
pub const HEADER_CHECKSUM_RANGE: std::ops::Range<usize> = 120..128;

/// Section kind: the vertex records of all chunks, chunk after chunk.
pub const SECTION_VERTICES: u32 = 1;
/// Section kind: RGBA8 colours of all chunks (present iff a colour flag is set).
pub const SECTION_COLORS: u32 = 2;
/// Section kind: the chunk table ([`crate::ChunkRecord`] × chunk count).
pub const SECTION_CHUNK_TABLE: u32 = 3;
/// Section kind: UTF-8 JSON metadata object.
pub const SECTION_METADATA: u32 = 4;

/// Header flag: one RGBA8 colour per splat.
pub const FLAG_COLOR_PER_SPLAT: u32 = 1 << 0;
/// Header flag: one RGBA8 colour per vertex.
pub const FLAG_COLOR_PER_VERTEX: u32 = 1 << 1;
/// The flag bits v1.0 defines; others must be zero in a v1.0 file.
pub const KNOWN_FLAGS: u32 = FLAG_COLOR_PER_SPLAT | FLAG_COLOR_PER_VERTEX;

/// Human name of a section kind, for messages.
pub fn section_name(kind: u32) -> &'static str {
    match kind {
        SECTION_VERTICES => "vertices",
        SECTION_COLORS => "colors",
        SECTION_CHUNK_TABLE => "chunk table",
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
/// `head` must hold at least `header_bytes + section_count × 32` bytes and
/// `table_end` is that sum.
pub fn header_checksum(head: &[u8], table_end: usize) -> u64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    h.update(&head[..HEADER_CHECKSUM_RANGE.start]);
    h.update(&[0u8; 8]);
    h.update(&head[HEADER_CHECKSUM_RANGE.end..table_end]);
    h.digest()
}
