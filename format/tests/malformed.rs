//! One test per kind of malformed file: each gives its own typed error, never a panic.

use common::*;
use octasplat_format::{AlignedBytes, FormatError, SplatFile};
use octasplat_testkit as common;

/// An edit given the attribute table's offset.
type AttrEdit = Box<dyn Fn(&mut Vec<u8>, usize)>;

fn put_u16(b: &mut [u8], o: usize, v: u16) {
    b[o..o + 2].copy_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut [u8], o: usize, v: u32) {
    b[o..o + 4].copy_from_slice(&v.to_le_bytes());
}
fn put_u64(b: &mut [u8], o: usize, v: u64) {
    b[o..o + 8].copy_from_slice(&v.to_le_bytes());
}
fn put_f32(b: &mut [u8], o: usize, v: f32) {
    b[o..o + 4].copy_from_slice(&v.to_le_bytes());
}
fn get_u64(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}

/// A value written at a byte offset (little-endian), or a `u64` there incremented.
#[derive(Clone, Copy, Debug)]
enum Put {
    U8(u8),
    U16(u16),
    U32(u32),
    U64(u64),
    F32(f32),
    AddU64(u64),
}

impl Put {
    fn write(self, b: &mut [u8], o: usize) {
        match self {
            Put::U8(v) => b[o] = v,
            Put::U16(v) => put_u16(b, o, v),
            Put::U32(v) => put_u32(b, o, v),
            Put::U64(v) => put_u64(b, o, v),
            Put::F32(v) => put_f32(b, o, v),
            Put::AddU64(d) => put_u64(b, o, get_u64(b, o) + d),
        }
    }
}

/// Section table entry `i`'s byte offset.
fn entry(i: usize) -> usize {
    128 + 32 * i
}
const ATTRS: usize = 0;
const META: usize = 1;
const NODES: usize = 2;
const DATA: usize = 3;

/// A valid file: 40 splats, leaves of 8 (5 leaves, 2 parents, a root), with attributes.
fn valid() -> Vec<u8> {
    let b = tree_bytes(40, 8, true, 1);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.node_count(), 8);
    let kinds: Vec<u32> = f.sections().iter().map(|s| s.kind).collect();
    assert_eq!(kinds, [3, 4, 1, 2]);
    b
}

fn node_table(b: &[u8]) -> usize {
    get_u64(b, entry(NODES) + 8) as usize
}
/// Byte offset of field `o` of node `i`.
fn node(b: &[u8], i: usize, o: usize) -> usize {
    node_table(b) + 96 * i + o
}

fn parse(b: &[u8]) -> Result<(), FormatError> {
    let a = AlignedBytes::from_slice(b);
    SplatFile::parse(a.bytes()).map(|_| ())
}
fn parse_verify(b: &[u8]) -> Result<(), FormatError> {
    let a = AlignedBytes::from_slice(b);
    SplatFile::parse(a.bytes())?.verify()
}

/// Assert that `b` is refused for a reserved byte that is not zero.
fn assert_reserved_nonzero(b: &[u8]) {
    let r = parse(b);
    assert!(
        matches!(r, Err(FormatError::ReservedNonZero { .. })),
        "{r:?}"
    );
}

/// Edit the node table, re-seal its checksum and the header's, and parse.
fn node_edit(edit: impl FnOnce(&mut Vec<u8>)) -> Result<(), FormatError> {
    let mut b = valid();
    edit(&mut b);
    fix_node_table_checksum(&mut b);
    parse_verify(&b)
}

/// Edit the header or section table, re-seal the header checksum, and parse.
fn header_edit(edit: impl FnOnce(&mut Vec<u8>)) -> Result<(), FormatError> {
    let mut b = valid();
    edit(&mut b);
    fix_header_checksum(&mut b);
    parse_verify(&b)
}

#[test]
fn empty_and_wrong_magic() {
    assert!(matches!(parse(&[]), Err(FormatError::Empty)));
    let mut b = valid();
    b[1] = b'X';
    assert!(matches!(parse(&b), Err(FormatError::BadMagic { .. })));
    assert!(matches!(
        parse(b"ply\nformat ascii 1.0\n"),
        Err(FormatError::BadMagic { .. })
    ));
}

#[test]
fn versions() {
    for major in [0u16, 4, 0xFFFF] {
        let r = header_edit(|b| put_u16(b, 8, major));
        assert!(
            matches!(r, Err(FormatError::UnsupportedVersion { major: m, supported: 3, .. }) if m == major),
            "{r:?}"
        );
    }
    // A v1 file gets one error saying how to re-bake it.
    let r = header_edit(|b| put_u16(b, 8, 1));
    let e = r.unwrap_err();
    assert!(matches!(e, FormatError::OldVersion { major: 1, .. }));
    assert!(e.to_string().contains("octabake bake"), "{e}");
}

#[test]
fn newer_minor_is_read_and_its_extensions_ignored() {
    let mut b = valid();
    put_u16(&mut b, 10, 3);
    b[110] = 0xAB; // a header field a v2.3 writer might use
    put_u32(&mut b, 16, 0x100); // an unknown flag bit
    put_u32(&mut b, entry(META) + 4, 5); // section reserved field
    fix_header_checksum(&mut b);
    let o = node(&b, 2, 45);
    b[o] = 1; // node flags
    fix_node_table_checksum(&mut b);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    f.verify().unwrap();
    assert_eq!(f.version(), (2, 3));
    // The same edits in a v2.0 file are errors.
    put_u16(&mut b, 10, 0);
    fix_header_checksum(&mut b);
    assert_reserved_nonzero(&b);
}

#[test]
fn truncated_and_trailing() {
    let b = valid();
    let mut cuts = vec![1, 8, 11, 12, 127, 128, 129, 128 + 4 * 32 - 1];
    for i in 0..4 {
        let off = get_u64(&b, entry(i) + 8) as usize;
        let len = get_u64(&b, entry(i) + 16) as usize;
        cuts.extend([off - 1, off, off + 1, off + len - 1]);
    }
    cuts.sort();
    cuts.dedup();
    for cut in cuts {
        match parse(&b[..cut]) {
            Err(FormatError::Truncated { actual, .. }) => assert_eq!(actual, cut as u64),
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
    let mut t = b.clone();
    t.extend_from_slice(&[0; 3]);
    assert!(matches!(
        parse(&t),
        Err(FormatError::TrailingBytes { extra: 3, .. })
    ));
}

#[test]
fn too_many_sections() {
    let mut b = valid();
    put_u32(&mut b, 20, 100_000);
    assert!(matches!(
        parse(&b),
        Err(FormatError::InvalidHeader {
            field: "section_count",
            ..
        })
    ));
}

#[test]
fn header_checksum() {
    let mut b = valid();
    b[40] ^= 1;
    assert!(matches!(parse(&b), Err(FormatError::HeaderChecksum { .. })));
}

#[test]
fn section_placement() {
    let b = valid();
    let len = b.len() as u64;
    let meta = get_u64(&b, entry(META) + 8);
    // Outside the file.
    let r = header_edit(|b| put_u64(b, entry(META) + 8, (len + 64) / 64 * 64));
    assert!(
        matches!(r, Err(FormatError::SectionOutOfBounds { .. })),
        "{r:?}"
    );
    let r = header_edit(|b| put_u64(b, entry(META) + 16, u64::MAX - 10));
    assert!(
        matches!(r, Err(FormatError::SectionOutOfBounds { .. })),
        "{r:?}"
    );
    // Misaligned.
    let r = header_edit(|b| put_u64(b, entry(META) + 8, meta + 8));
    assert!(
        matches!(r, Err(FormatError::SectionMisaligned { .. })),
        "{r:?}"
    );
    // Overlapping the previous section.
    let r = header_edit(|b| put_u64(b, entry(META) + 8, 128));
    assert!(
        matches!(r, Err(FormatError::SectionOverlap { .. })),
        "{r:?}"
    );
    // A hole: the metadata claims fewer bytes than are there.
    let r = header_edit(|b| {
        let l = get_u64(b, entry(META) + 16);
        put_u64(b, entry(META) + 16, l - 64.min(l - 1));
    });
    assert!(
        matches!(
            r,
            Err(FormatError::Hole { .. } | FormatError::ReservedNonZero { .. })
        ),
        "{r:?}"
    );
    // Zero-length sections are refused (v1 allowed two to share an offset).
    let r = header_edit(|b| put_u64(b, entry(ATTRS) + 16, 0));
    assert!(r.is_err(), "{r:?}");
}

#[test]
fn section_kinds() {
    // Duplicate kind, known and unknown.
    let r = header_edit(|b| put_u32(b, entry(ATTRS), 4));
    assert!(
        matches!(r, Err(FormatError::DuplicateSection { .. })),
        "{r:?}"
    );
    let r = header_edit(|b| put_u32(b, entry(ATTRS), 9));
    assert!(
        matches!(r, Err(FormatError::UnknownSection { kind: 9, .. })),
        "{r:?}"
    );
    let r = header_edit(|b| {
        put_u16(b, 10, 1);
        put_u32(b, entry(ATTRS), 9);
        put_u32(b, entry(META), 9);
    });
    assert!(
        matches!(r, Err(FormatError::DuplicateSection { .. })),
        "{r:?}"
    );
    // A missing required section (node data renamed to an unknown kind of a newer minor).
    let r = header_edit(|b| {
        put_u16(b, 10, 1);
        put_u32(b, entry(DATA), 9);
    });
    assert!(
        matches!(r, Err(FormatError::MissingSection { .. })),
        "{r:?}"
    );
}

#[test]
fn section_checksums() {
    // Node table.
    let mut b = valid();
    let o = node(&b, 0, 12);
    b[o] ^= 0x40;
    assert!(matches!(
        parse(&b),
        Err(FormatError::SectionChecksum { .. })
    ));
    // Metadata: found by verify.
    let mut b = valid();
    let m = get_u64(&b, entry(META) + 8) as usize;
    b[m + 3] ^= 1;
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    assert!(matches!(
        f.verify(),
        Err(FormatError::SectionChecksum { .. })
    ));
}

#[test]
fn node_checksum_names_the_node() {
    let mut b = valid();
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    let n = f.nodes()[5];
    b[n.data_offset as usize + 10] ^= 4;
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    match f.verify() {
        Err(e @ FormatError::NodeChecksum { node: 5, .. }) => {
            assert!(e.to_string().contains("node 5 (level 0"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn header_fields() {
    // (field, header offset, the values refused there)
    let cases: &[(&str, usize, &[Put])] = &[
        ("node_count", 40, &[Put::U32(0), Put::U32(9)]),
        (
            "max_node_splats",
            44,
            &[Put::U32(0), Put::U32(9), Put::U32(u32::MAX)],
        ),
        ("splat_count", 32, &[Put::U64(41)]),
        ("origin x", 48, &[Put::U64(f64::NAN.to_bits())]),
        ("bounds min x", 72, &[Put::F32(-1e9)]),
        ("bounds max x (inverted)", 84, &[Put::F32(-1e9)]),
        ("record_bytes", 96, &[Put::U16(108)]),
        ("attribute_stride", 98, &[Put::U16(12)]),
        ("level_count", 100, &[Put::U8(0), Put::U8(4)]),
        ("up_axis", 101, &[Put::U8(9)]),
        ("attribute_count", 104, &[Put::U32(3), Put::U32(u32::MAX)]),
        ("reserved", 108, &[Put::U8(1)]),
        ("header_bytes", 12, &[Put::U32(136)]),
    ];
    for &(what, o, puts) in cases {
        for &put in puts {
            let r = header_edit(|b| put.write(b, o));
            assert!(r.is_err(), "{what} = {put:?}: accepted");
        }
    }
}

#[test]
fn node_records() {
    // (what, node, field offset, value written there)
    let cases: &[(&str, usize, usize, Put)] = &[
        ("splat_count 0", 3, 28, Put::U32(0)),
        ("splat_count +1", 3, 28, Put::U32(9)),
        ("level above parent", 3, 44, Put::U8(2)),
        ("root level", 0, 44, Put::U8(1)),
        ("geometric error 0", 1, 12, Put::F32(0.0)),
        ("geometric error NaN", 1, 12, Put::F32(f32::NAN)),
        ("bounds inverted", 4, 0, Put::F32(1e9)),
        ("quant box NaN", 4, 48, Put::F32(f32::NAN)),
        ("first child", 0, 60, Put::U32(2)),
        ("self child", 0, 60, Put::U32(0)),
        ("child count", 0, 46, Put::U16(3)),
        ("child count huge", 0, 46, Put::U16(u16::MAX)),
        ("leaf with first child", 7, 60, Put::U32(5)),
        ("first splat", 2, 64, Put::U64(1)),
        ("data offset", 2, 72, Put::AddU64(64)),
        ("data offset huge", 2, 72, Put::U64(u64::MAX - 3)),
        ("reserved", 2, 88, Put::U8(1)),
        ("flags", 2, 45, Put::U8(1)),
    ];
    for &(what, i, field, put) in cases {
        let r = node_edit(|b| {
            let o = node(b, i, field);
            put.write(b, o)
        });
        assert!(r.is_err(), "{what}: accepted");
    }
    // Bounds that are not the decoded vertices' min/max are caught by verify.
    let r = node_edit(|b| {
        let o = node(b, 4, 16);
        let v = f32::from_le_bytes(b[o..o + 4].try_into().unwrap());
        put_f32(b, o, v + 0.5);
        // Keep the header bounds the union of the node bounds.
        let h = f32::from_le_bytes(b[84..88].try_into().unwrap());
        put_f32(b, 84, h.max(v + 0.5));
    });
    assert!(
        matches!(r, Err(FormatError::InvalidNode { node: 4, .. })),
        "{r:?}"
    );
}

#[test]
fn attribute_table() {
    let attrs = |b: &Vec<u8>| get_u64(b, entry(ATTRS) + 8) as usize;
    let fix = |b: &mut Vec<u8>| {
        let (o, l) = section(b, 3).unwrap();
        let sum = xxhash_rust::xxh3::xxh3_64(&b[o..o + l]);
        b[entry(ATTRS) + 24..entry(ATTRS) + 32].copy_from_slice(&sum.to_le_bytes());
        fix_header_checksum(b);
    };
    let cases: Vec<(&str, AttrEdit)> = vec![
        ("uppercase name", Box::new(|b, a| b[a] = b'R')),
        ("empty name", Box::new(|b, a| b[a..a + 16].fill(0))),
        (
            "duplicate name",
            Box::new(|b, a| {
                let n: Vec<u8> = b[a..a + 16].to_vec();
                b[a + 32..a + 48].copy_from_slice(&n)
            }),
        ),
        ("type", Box::new(|b, a| b[a + 16] = 0)),
        ("type 200", Box::new(|b, a| b[a + 16] = 200)),
        ("count", Box::new(|b, a| b[a + 17] = 0)),
        ("count 255", Box::new(|b, a| b[a + 17] = 255)),
        ("offset", Box::new(|b, a| put_u16(b, a + 32 + 18, 5))),
        ("reserved", Box::new(|b, a| b[a + 25] = 1)),
    ];
    for (what, edit) in cases {
        let mut b = valid();
        let a = attrs(&b);
        edit(&mut b, a);
        fix(&mut b);
        let r = parse(&b);
        assert!(
            matches!(
                r,
                Err(FormatError::InvalidAttribute { .. })
                    | Err(FormatError::ReservedNonZero { .. })
            ),
            "{what}: {r:?}"
        );
    }
}

#[test]
fn padding_must_be_zero() {
    let b = tree_bytes(40, 8, false, 1);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    let n = f.nodes();
    // Between two node blocks.
    let i = (0..n.len() - 1)
        .find(|&i| !(n[i].splat_count as usize * (56 + f.attribute_stride())).is_multiple_of(64))
        .expect("a node followed by padding");
    let end = n[i].data_offset as usize + n[i].splat_count as usize * (56 + f.attribute_stride());
    assert!(end < n[i + 1].data_offset as usize);
    let mut m = b.clone();
    m[end] = 1;
    assert_reserved_nonzero(&m);
    // After the section table.
    let mut m = b.clone();
    m[128 + 32 * f.sections().len()] = 1;
    assert_reserved_nonzero(&m);
}

#[test]
fn misaligned_buffer() {
    let b = valid();
    let a = AlignedBytes::from_slice(&[&[0u8][..], &b].concat());
    let r = SplatFile::parse(&a.bytes()[1..]);
    assert!(
        matches!(r, Err(FormatError::BufferMisaligned { .. })),
        "{r:?}"
    );
}
