//! Validate, then view: `Layout::validate` once, `SplatFile::view` in O(1) and
//! `MappedSplatFile` (a mapping and its layout) answer exactly what
//! `SplatFile::parse` answers, and what the bytes say when read by hand from
//! SPEC.md (the committed test vector and a freshly written file); a mapped file
//! that shrinks is still an error naming it.

use common::*;
use octasplat_format::spec::{NODE_BYTES, SECTION_ENTRY_BYTES};
use octasplat_format::{
    AlignedBytes, FormatError, Layout, MappedSplatFile, NodeRecord, RECORD_BYTES, SplatFile,
};
use octasplat_testkit as common;
use std::ops::Range;
use std::path::{Path, PathBuf};

fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes(b[o..o + 2].try_into().unwrap())
}
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}
fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}

/// Everything a reader answers about a file, as plain data.
#[derive(Debug, PartialEq)]
struct Answers {
    version: (u16, u16),
    splat_count: u64,
    max_node_splats: u32,
    level_count: u32,
    stride: usize,
    file_len: u64,
    /// (kind, offset, length, checksum) per section.
    sections: Vec<(u32, u64, u64, u64)>,
    nodes: Vec<NodeRecord>,
    blocks: Vec<Range<usize>>,
    metadata: String,
}

/// The answers read straight from the bytes by SPEC.md's offsets, with the
/// block ranges of the reader before `Layout` (data offset + splats × (56 + stride)).
fn by_hand(b: &[u8]) -> Answers {
    let stride = u16_at(b, 98) as usize;
    let sections: Vec<_> = (0..u32_at(b, 20) as usize)
        .map(|i| {
            let e = 128 + i * SECTION_ENTRY_BYTES;
            (
                u32_at(b, e),
                u64_at(b, e + 8),
                u64_at(b, e + 16),
                u64_at(b, e + 24),
            )
        })
        .collect();
    let range = |kind: u32| {
        let s = sections.iter().find(|s| s.0 == kind).unwrap();
        s.1 as usize..(s.1 + s.2) as usize
    };
    let table = &b[range(1)];
    let nodes: Vec<NodeRecord> = table
        .chunks_exact(NODE_BYTES)
        .map(bytemuck::pod_read_unaligned)
        .collect();
    let blocks = nodes
        .iter()
        .map(|n| {
            let start = n.data_offset as usize;
            start..start + n.splat_count as usize * (RECORD_BYTES + stride)
        })
        .collect();
    let metadata = String::from_utf8(b[range(4)].to_vec()).unwrap();
    Answers {
        version: (u16_at(b, 8), u16_at(b, 10)),
        splat_count: u64_at(b, 32),
        max_node_splats: u32_at(b, 44),
        level_count: u32::from(b[100]),
        stride,
        file_len: u64_at(b, 24),
        sections,
        nodes,
        blocks,
        metadata,
    }
}

fn answers(f: &SplatFile<'_>) -> Answers {
    let base = f.bytes().as_ptr() as usize;
    Answers {
        version: f.version(),
        splat_count: f.splat_count(),
        max_node_splats: f.max_node_splats(),
        level_count: f.level_count(),
        stride: f.attribute_stride(),
        file_len: f.file_len(),
        sections: f
            .sections()
            .iter()
            .map(|s| (s.kind, s.offset, s.length, s.checksum))
            .collect(),
        nodes: f.nodes().to_vec(),
        blocks: (0..f.node_count())
            .map(|i| {
                let b = f.node_block(i);
                let start = b.as_ptr() as usize - base;
                assert_eq!(f.node_block_range(i), start..start + b.len());
                start..start + b.len()
            })
            .collect(),
        metadata: f.metadata().to_string(),
    }
}

/// Every way of reading `path` gives the same answers as `parse` and as the bytes.
fn same_answers_every_way(path: &Path) {
    let bytes = AlignedBytes::read(path).unwrap();
    let want = by_hand(bytes.bytes());
    let parsed = SplatFile::parse(bytes.bytes()).unwrap();
    assert_eq!(answers(&parsed), want);
    let layout = Layout::validate(bytes.bytes()).unwrap();
    assert_eq!(&layout, parsed.layout());
    let viewed = SplatFile::view(bytes.bytes(), &layout).unwrap();
    assert_eq!(answers(&viewed), want);
    let mapped = MappedSplatFile::open(path).unwrap();
    assert_eq!(mapped.layout(), &layout);
    assert_eq!(answers(&mapped.file()), want);
    assert_eq!(mapped.nodes(), parsed.nodes());
    assert_eq!(mapped.node_count(), parsed.node_count());
    assert_eq!(mapped.attributes(), parsed.attributes());
    assert_eq!(mapped.attribute_stride(), parsed.attribute_stride());
    for i in 0..parsed.node_count() {
        assert_eq!(mapped.node_block_range(i), want.blocks[i]);
        assert_eq!(mapped.node_block(i), parsed.node_block(i));
        assert_eq!(mapped.node_record_bytes(i), parsed.node_record_bytes(i));
        assert_eq!(mapped.node_records(i), parsed.node_records(i));
        assert_eq!(
            mapped.node_attribute_bytes(i),
            parsed.node_attribute_bytes(i)
        );
        let splats = parsed.nodes()[i].splat_count as usize;
        assert_eq!(mapped.node_records(i).len(), splats);
        assert_eq!(mapped.node_splats(i), splats);
        let stride = parsed.attribute_stride();
        assert_eq!(mapped.node_attribute_bytes(i).len(), splats * stride);
        mapped.check_node(i).unwrap();
        mapped.verify_node(i).unwrap();
    }
    assert_eq!(viewed.levels(), parsed.levels());
    assert_eq!(viewed.parents(), parsed.parents());
    for level in 0..=parsed.level_count() as u8 {
        assert_eq!(viewed.level_cut(level), parsed.level_cut(level));
    }
    assert_eq!(
        (viewed.origin(), viewed.bounds()),
        (parsed.origin(), parsed.bounds())
    );
    assert_eq!(viewed.up_axis(), parsed.up_axis());
    viewed.verify().unwrap();
    mapped.file().verify().unwrap();
}

#[test]
fn the_test_vector_reads_the_same_every_way() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/vector.osplat");
    same_answers_every_way(&path);
}

#[test]
fn a_freshly_written_file_reads_the_same_every_way() {
    let dir = tempfile::tempdir().unwrap();
    for (attributes, leaf) in [(true, 64), (false, 100)] {
        let p = dir.path().join("fresh.osplat");
        std::fs::write(&p, tree_bytes(3000, leaf, attributes, 21)).unwrap();
        let f = AlignedBytes::read(&p).unwrap();
        assert!(SplatFile::parse(f.bytes()).unwrap().node_count() > 20);
        same_answers_every_way(&p);
    }
}

#[test]
fn a_view_refuses_bytes_the_layout_was_not_validated_from() {
    let b = tree_bytes(500, 64, true, 3);
    let a = AlignedBytes::from_slice(&b);
    let layout = Layout::validate(a.bytes()).unwrap();
    let short = AlignedBytes::from_slice(&b[..b.len() - 64]);
    let err = SplatFile::view(short.bytes(), &layout).unwrap_err();
    assert!(matches!(err, FormatError::Truncated { .. }), "{err}");
    let mut long = b.clone();
    long.extend_from_slice(&[0; 8]);
    let long = AlignedBytes::from_slice(&long);
    let err = SplatFile::view(long.bytes(), &layout).unwrap_err();
    assert!(
        matches!(err, FormatError::TrailingBytes { extra: 8, .. }),
        "{err}"
    );
    // One byte in: the same length, but not 8-byte aligned.
    let mut shifted = vec![0u8];
    shifted.extend_from_slice(&b);
    let shifted = AlignedBytes::from_slice(&shifted);
    let err = SplatFile::view(&shifted.bytes()[1..], &layout).unwrap_err();
    assert!(matches!(err, FormatError::BufferMisaligned { .. }), "{err}");
}

#[test]
fn a_bad_file_does_not_open_and_the_error_is_validations() {
    let (dir, p) = octasplat_testkit::temp_path("bad.osplat");
    let mut b = tree_bytes(500, 64, false, 4);
    b[200] ^= 0x40; // in the section table: the header checksum fails
    std::fs::write(&p, &b).unwrap();
    let a = AlignedBytes::from_slice(&b);
    let want = SplatFile::parse(a.bytes()).unwrap_err().to_string();
    let got = MappedSplatFile::open(&p).unwrap_err().to_string();
    assert_eq!(got, want);
    assert!(got.contains("header checksum mismatch"), "{got}");
    let missing = MappedSplatFile::open(&dir.path().join("none.osplat")).unwrap_err();
    assert!(missing.to_string().contains("none.osplat"), "{missing}");
}

#[test]
fn a_mapped_splat_file_that_shrinks_reports_it_and_reads_only_its_ranges() {
    let (_dir, p) = octasplat_testkit::temp_path("shrinking.osplat");
    std::fs::write(&p, tree_bytes(20_000, 512, true, 9)).unwrap();
    let file = std::sync::Arc::new(MappedSplatFile::open(&p).unwrap());
    let ranges: Vec<_> = (0..file.node_count())
        .map(|i| file.node_block_range(i))
        .collect();
    let len = file.bytes().len() as u64;
    let shrink = |f: std::fs::File| f.set_len(len / 3);
    std::fs::File::options()
        .write(true)
        .open(&p)
        .and_then(shrink)
        .unwrap();
    // On another thread, as a player's loader reads: the nodes past the new end
    // read zeros and fail, the ranges stay the validated ones.
    let f = file.clone();
    let bad = std::thread::spawn(move || {
        (0..f.node_count())
            .filter(|&i| f.check_node(i).is_err())
            .count()
    })
    .join()
    .unwrap();
    let past: usize = ranges.iter().filter(|r| r.end as u64 > len / 3).count();
    assert!(
        bad >= past && past > 0,
        "{bad} nodes failed, {past} lie past the end"
    );
    for (i, r) in ranges.iter().enumerate() {
        assert_eq!(&file.node_block_range(i), r);
        assert_eq!(file.node_block(i).len(), r.len());
    }
    let err = file.check_intact().unwrap_err();
    let shrunk = matches!(err, FormatError::Shrunk { .. });
    assert!(
        shrunk && err.to_string().contains("shrinking.osplat"),
        "{err}"
    );
    // Opened again, the short file is refused by validation.
    let err = MappedSplatFile::open(&p).unwrap_err();
    assert!(matches!(err, FormatError::Truncated { .. }), "{err}");
}
