//! One test per kind of malformed file: each gives its own typed error, never a panic.

mod common;
use common::{entry, get_u64, put_u32, put_u64, reseal, small_file};
use octasplat_format::{AlignedBytes, ColorMode, FormatError, SectionInfo, SplatFile};

/// A valid per-vertex-coloured file of 3 chunks (12 splats, chunks of 5) and its section table.
fn valid() -> (Vec<u8>, Vec<SectionInfo>) {
    let dir = tempfile::tempdir().unwrap();
    let b = small_file(dir.path(), ColorMode::PerVertex, 12, 5);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.chunk_count(), 3);
    let s = f.sections().to_vec();
    assert_eq!(s.iter().map(|s| s.kind).collect::<Vec<_>>(), [1, 2, 3, 4]);
    (b, s)
}

fn parse(b: &[u8]) -> Result<(), FormatError> {
    let a = AlignedBytes::from_slice(b);
    SplatFile::parse(a.bytes()).map(|_| ())
}

fn parse_verify(b: &[u8]) -> Result<(), FormatError> {
    let a = AlignedBytes::from_slice(b);
    SplatFile::parse(a.bytes())?.verify()
}

const VERTS: usize = 0;
const COLORS: usize = 1;
const TABLE: usize = 2;
const META: usize = 3;

#[test]
fn empty() {
    assert!(matches!(parse(&[]), Err(FormatError::Empty)));
}

#[test]
fn wrong_magic() {
    let (mut b, _) = valid();
    b[1] = b'X';
    assert!(matches!(parse(&b), Err(FormatError::BadMagic { .. })));
    assert!(matches!(
        parse(b"PK\x03\x04 zip file"),
        Err(FormatError::BadMagic { .. })
    ));
    assert!(matches!(
        parse(b"ply\nformat ascii 1.0\n"),
        Err(FormatError::BadMagic { .. })
    ));
}

#[test]
fn unknown_major_version() {
    let (b, _) = valid();
    for major in [0u16, 2, 0xFFFF] {
        let mut m = b.clone();
        m[8..10].copy_from_slice(&major.to_le_bytes());
        match parse(&m) {
            Err(FormatError::UnsupportedVersion {
                major: got,
                supported: 1,
                ..
            }) => assert_eq!(got, major),
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn newer_minor_is_read_and_its_extensions_ignored() {
    let (mut b, s) = valid();
    b[10..12].copy_from_slice(&7u16.to_le_bytes());
    b[110] = 0xAB; // a header field a v1.7 writer might use
    put_u32(&mut b, 16, 0x100 | 2); // an unknown flag bit beside per-vertex colour
    put_u32(&mut b, entry(VERTS, 4), 5); // section reserved field
    let _ = s;
    reseal(&mut b);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.version(), (1, 7));
    assert_eq!(f.color_mode(), ColorMode::PerVertex);
    // The same edits in a v1.0 file are errors.
    b[10..12].copy_from_slice(&0u16.to_le_bytes());
    reseal(&mut b);
    assert!(matches!(
        parse(&b),
        Err(FormatError::ReservedNonZero { .. })
    ));
}

#[test]
fn truncated_at_every_section_boundary() {
    let (b, s) = valid();
    let table_end = 128 + 4 * 32;
    let mut cuts = vec![1, 5, 8, 11, 12, 64, 127, 128, 129, table_end - 1, table_end];
    for x in &s {
        cuts.extend([
            x.offset as usize - 1,
            x.offset as usize,
            x.offset as usize + 1,
        ]);
        cuts.push((x.offset + x.length) as usize - 1);
        cuts.push((x.offset + x.length) as usize);
    }
    cuts.retain(|&c| c < b.len());
    cuts.sort();
    cuts.dedup();
    assert!(cuts.len() > 20);
    for cut in cuts {
        match parse(&b[..cut]) {
            Err(FormatError::Truncated { actual, .. }) => assert_eq!(actual, cut as u64),
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
}

#[test]
fn trailing_bytes() {
    let (mut b, _) = valid();
    let len = b.len() as u64;
    b.extend_from_slice(&[0; 3]);
    match parse(&b) {
        Err(FormatError::TrailingBytes {
            expected, extra: 3, ..
        }) => assert_eq!(expected, len),
        other => panic!("{other:?}"),
    }
}

#[test]
fn offsets_pointing_outside_the_file() {
    let (b, _) = valid();
    let len = b.len() as u64;
    // Offset beyond the end.
    let mut m = b.clone();
    put_u64(&mut m, entry(META, 8), (len + 64) / 64 * 64 + 64);
    reseal(&mut m);
    assert!(matches!(
        parse(&m),
        Err(FormatError::SectionOutOfBounds { index: META, .. })
    ));
    // Length that overflows u64 when added to the offset.
    let mut m = b.clone();
    put_u64(&mut m, entry(TABLE, 16), u64::MAX - 10);
    reseal(&mut m);
    assert!(matches!(
        parse(&m),
        Err(FormatError::SectionOutOfBounds { index: TABLE, .. })
    ));
    // A declared file length of u64::MAX with the real bytes: truncated, no allocation, no panic.
    let mut m = b.clone();
    put_u64(&mut m, 24, u64::MAX);
    reseal(&mut m);
    assert!(matches!(parse(&m), Err(FormatError::Truncated { .. })));
}

#[test]
fn overlapping_sections() {
    let (b, s) = valid();
    // The chunk table claims to start where the colours start.
    let mut m = b.clone();
    put_u64(&mut m, entry(TABLE, 8), s[COLORS].offset);
    reseal(&mut m);
    assert!(matches!(
        parse(&m),
        Err(FormatError::SectionOverlap { index: TABLE, .. })
    ));
    // The first section overlapping the header.
    let mut m = b.clone();
    put_u64(&mut m, entry(VERTS, 8), 192);
    reseal(&mut m);
    match parse(&m) {
        Err(FormatError::SectionOverlap {
            index: VERTS,
            previous,
            ..
        }) => {
            assert!(previous.contains("header"), "{previous}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn holes_between_and_after_sections() {
    let (b, s) = valid();
    // Insert 64 zero bytes before the metadata and move it there.
    let mo = s[META].offset as usize;
    let mut m = b[..mo].to_vec();
    m.extend_from_slice(&[0; 64]);
    m.extend_from_slice(&b[mo..]);
    put_u64(&mut m, entry(META, 8), (mo + 64) as u64);
    let l = m.len() as u64;
    put_u64(&mut m, 24, l);
    reseal(&mut m);
    assert!(
        matches!(parse(&m), Err(FormatError::Hole { .. })),
        "{:?}",
        parse(&m)
    );
    // Bytes after the last section that no section claims.
    let mut m = b.clone();
    m.extend_from_slice(&[0; 5]);
    let l = m.len() as u64;
    put_u64(&mut m, 24, l);
    reseal(&mut m);
    match parse(&m) {
        Err(FormatError::Hole { start, end, .. }) => {
            assert_eq!((start, end), (b.len() as u64, m.len() as u64))
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn misaligned_section() {
    let (mut b, s) = valid();
    put_u64(&mut b, entry(META, 8), s[META].offset + 8);
    reseal(&mut b);
    assert!(matches!(
        parse(&b),
        Err(FormatError::SectionMisaligned {
            index: META,
            align: 64,
            ..
        })
    ));
}

#[test]
fn bad_checksums() {
    let (b, s) = valid();
    // Header / section table bytes.
    for at in [17, 60, 130, entry(TABLE, 8) + 1] {
        let mut m = b.clone();
        m[at] ^= 0x10;
        assert!(
            matches!(parse(&m), Err(FormatError::HeaderChecksum { .. })),
            "byte {at}"
        );
    }
    // Chunk table: caught by parse, naming the section.
    let mut m = b.clone();
    m[s[TABLE].offset as usize + 70] ^= 1;
    assert!(matches!(
        parse(&m),
        Err(FormatError::SectionChecksum { index: TABLE, .. })
    ));
    // Metadata (still valid UTF-8): parse succeeds, verify names the section.
    let mut m = b.clone();
    let at = s[META].offset as usize + 3;
    m[at] = if m[at] == b'a' { b'b' } else { b'a' };
    parse(&m).unwrap();
    assert!(matches!(
        parse_verify(&m),
        Err(FormatError::SectionChecksum {
            index: META,
            name: "metadata",
            ..
        })
    ));
    // A vertex byte of each chunk, then a colour byte: verify names the chunk.
    for (chunk, splat) in [(0usize, 0usize), (1, 7), (2, 11)] {
        let mut m = b.clone();
        m[s[VERTS].offset as usize + splat * 108 + 50] ^= 0x80;
        parse(&m).unwrap();
        match parse_verify(&m) {
            Err(FormatError::ChunkChecksum { chunk: c, .. }) => assert_eq!(c, chunk),
            other => panic!("{other:?}"),
        }
        let mut m = b.clone();
        m[s[COLORS].offset as usize + splat * 36 + 2] ^= 0x01;
        match parse_verify(&m) {
            Err(FormatError::ChunkChecksum { chunk: c, .. }) => assert_eq!(c, chunk),
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn non_zero_reserved_fields_and_padding() {
    let (b, s) = valid();
    let table = s[TABLE].offset as usize;
    let padding_before_colors = (s[VERTS].offset + s[VERTS].length) as usize;
    assert!(
        padding_before_colors < s[COLORS].offset as usize,
        "the test file has padding"
    );
    let places = [
        ("header 52", 52),
        ("header 104", 104),
        ("header 119", 119),
        ("section reserved", entry(COLORS, 4)),
        ("vertex section checksum", entry(VERTS, 24)),
        ("chunk reserved0", table + 64 + 28),
        ("chunk reserved1", table + 128 + 56),
        ("padding between sections", padding_before_colors),
    ];
    for (what, at) in places {
        let mut m = b.clone();
        m[at] = 1;
        reseal(&mut m);
        assert!(
            matches!(parse(&m), Err(FormatError::ReservedNonZero { .. })),
            "{what}: {:?}",
            parse(&m)
        );
    }
    // Padding between the section table and the first section (3 sections: 224..256).
    let dir = tempfile::tempdir().unwrap();
    let mut m = small_file(dir.path(), ColorMode::None, 3, 2);
    parse(&m).unwrap();
    m[240] = 9;
    reseal(&mut m);
    assert!(
        matches!(parse(&m), Err(FormatError::ReservedNonZero { .. })),
        "{:?}",
        parse(&m)
    );
    // An undefined flag bit.
    let mut m = b.clone();
    m[16] |= 0x80;
    reseal(&mut m);
    assert!(matches!(
        parse(&m),
        Err(FormatError::ReservedNonZero { .. })
    ));
}

#[test]
fn inconsistent_header_and_sections() {
    let (b, s) = valid();
    let check = |edit: &dyn Fn(&mut Vec<u8>), ok: &dyn Fn(&FormatError) -> bool, what: &str| {
        let mut m = b.clone();
        edit(&mut m);
        reseal(&mut m);
        match parse(&m) {
            Err(e) if ok(&e) => {}
            other => panic!("{what}: {other:?}"),
        }
    };
    check(
        &|m| put_u32(m, 16, 3),
        &|e| matches!(e, FormatError::InvalidHeader { field: "flags", .. }),
        "both colour flags",
    );
    check(
        &|m| put_u32(m, 16, 0),
        &|e| matches!(e, FormatError::InvalidHeader { field: "flags", .. }),
        "colours without flag",
    );
    check(
        &|m| put_u32(m, 16, 1),
        &|e| matches!(e, FormatError::SectionLength { index: COLORS, .. }),
        "per-splat flag, per-vertex bytes",
    );
    check(
        &|m| put_u32(m, entry(META, 0), 99),
        &|e| matches!(e, FormatError::UnknownSection { kind: 99, .. }),
        "unknown kind",
    );
    check(
        &|m| put_u32(m, entry(COLORS, 0), 1),
        &|e| {
            matches!(
                e,
                FormatError::DuplicateSection {
                    index: COLORS,
                    name: "vertices"
                }
            )
        },
        "duplicate",
    );
    check(
        &|m| put_u32(m, 20, 1000),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader {
                    field: "section_count",
                    ..
                }
            )
        },
        "section count",
    );
    check(
        &|m| put_u32(m, 12, 136),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader {
                    field: "header_bytes",
                    ..
                }
            )
        },
        "header bytes",
    );
    check(
        &|m| put_u64(m, 32, 13),
        &|e| matches!(e, FormatError::SectionLength { index: VERTS, .. }),
        "splat count",
    );
    check(
        &|m| put_u64(m, 40, 4),
        &|e| matches!(e, FormatError::SectionLength { index: TABLE, .. }),
        "chunk count",
    );
    check(
        &|m| put_u32(m, 48, 0),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader {
                    field: "max_chunk_splats",
                    ..
                }
            )
        },
        "max chunk 0",
    );
    check(
        &|m| put_u32(m, 48, 4),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader { .. } | FormatError::InvalidChunk { .. }
            )
        },
        "max chunk 4 < 5",
    );
    check(
        &|m| m[56..64].copy_from_slice(&f64::NAN.to_le_bytes()),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader {
                    field: "origin",
                    ..
                }
            )
        },
        "origin NaN",
    );
    check(
        &|m| m[92..96].copy_from_slice(&1e6f32.to_le_bytes()),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader {
                    field: "bounds",
                    ..
                }
            )
        },
        "bounds != union",
    );
    check(
        &|m| m[80..84].copy_from_slice(&f32::INFINITY.to_le_bytes()),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader {
                    field: "bounds",
                    ..
                }
            )
        },
        "bounds inf",
    );
    // Chunk records.
    let t = s[TABLE].offset as usize;
    check(
        &|m| put_u32(m, t + 64 + 12, 0),
        &|e| matches!(e, FormatError::InvalidChunk { chunk: 1, .. }),
        "empty chunk",
    );
    check(
        &|m| put_u64(m, t + 64 + 32, 6),
        &|e| matches!(e, FormatError::InvalidChunk { chunk: 1, .. }),
        "first splat",
    );
    check(
        &|m| {
            let v = get_u64(m, t + 128 + 40);
            put_u64(m, t + 128 + 40, v + 4)
        },
        &|e| matches!(e, FormatError::InvalidChunk { chunk: 2, .. }),
        "vertex offset",
    );
    check(
        &|m| m[t..t + 4].copy_from_slice(&f32::NAN.to_le_bytes()),
        &|e| matches!(e, FormatError::InvalidChunk { chunk: 0, .. }),
        "chunk bounds NaN",
    );
    check(
        &|m| m[t + 16..t + 20].copy_from_slice(&(-1e30f32).to_le_bytes()),
        &|e| matches!(e, FormatError::InvalidChunk { chunk: 0, .. }),
        "chunk min > max",
    );
    check(
        &|m| put_u32(m, t + 128 + 12, 1),
        &|e| {
            matches!(
                e,
                FormatError::InvalidHeader {
                    field: "splat_count",
                    ..
                }
            )
        },
        "chunks hold fewer splats",
    );
    check(
        &|m| put_u32(m, t + 128 + 12, 3),
        &|e| matches!(e, FormatError::InvalidChunk { chunk: 2, .. }),
        "chunks hold more splats",
    );
    // Metadata that is not UTF-8.
    let mo = s[META].offset as usize;
    check(
        &|m| m[mo + 1] = 0xFF,
        &|e| matches!(e, FormatError::InvalidMetadata { .. }),
        "metadata utf-8",
    );
}

#[test]
fn missing_sections() {
    let (b, s) = valid();
    // Drop the metadata section: one table entry fewer, everything moves up by 32 bytes... the
    // first section is 64-aligned so it stays put; only the table shrinks.
    let mut m = b[..(s[META].offset as usize)].to_vec();
    let end = (s[TABLE].offset + s[TABLE].length) as usize;
    m.truncate(end);
    put_u32(&mut m, 20, 3);
    m[entry(META, 0)..entry(META, 32)].fill(0);
    put_u64(&mut m, 24, end as u64);
    reseal(&mut m);
    assert!(
        matches!(
            parse(&m),
            Err(FormatError::MissingSection { name: "metadata" })
        ),
        "{:?}",
        parse(&m)
    );
}

#[test]
fn misaligned_buffer() {
    let (b, _) = valid();
    let mut shifted = vec![0u8; 4];
    shifted.extend_from_slice(&b);
    let a = AlignedBytes::from_slice(&shifted);
    assert!(matches!(
        SplatFile::parse(&a.bytes()[4..]),
        Err(FormatError::BufferMisaligned { align: 8, .. })
    ));
}

#[test]
fn errors_say_where() {
    let (b, s) = valid();
    let mut m = b.clone();
    m[s[VERTS].offset as usize + 7 * 108] ^= 1;
    let msg = parse_verify(&m).unwrap_err().to_string();
    assert!(
        msg.contains("chunk 1") && msg.contains("splats 5..10"),
        "{msg}"
    );
    let msg = parse(&b[..200]).unwrap_err().to_string();
    assert!(
        msg.contains("section table") && msg.contains("200"),
        "{msg}"
    );
}
