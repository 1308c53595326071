//! What every consumer of a file gets from the format crate (issue 25): node data
//! whose splats decode to NaN or infinite values is refused by `verify_node`
//! (checksum or not), a declared attribute stride beyond what a player can bind is
//! refused by `parse`, and a mapped file truncated while it is read is an error
//! naming it, never SIGBUS.

use common::*;
use octasplat_format::mmap::MappedFile;
use octasplat_format::{AlignedBytes, FormatError, RECORD_BYTES, SplatFile, spec::NODE_BYTES};
use octasplat_testkit as common;

/// Byte offset of the node table.
fn node_table(b: &[u8]) -> usize {
    section(b, 1).expect("node table").0
}

/// Recompute node `i`'s checksum (over its block), then the node table's and the header's.
fn fix_node_checksum(b: &mut [u8], i: usize) {
    let a = AlignedBytes::from_slice(b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    let sum = xxhash_rust::xxh3::xxh3_64(f.node_block(i));
    let at = node_table(b) + i * NODE_BYTES + 80;
    b[at..at + 8].copy_from_slice(&sum.to_le_bytes());
    fix_node_table_checksum(b);
}

/// A splat of node `i` none of whose ring vertices lies on the node's bounds
/// (so a NaN there leaves the bounds check of the old code unchanged).
fn interior_splat(f: &SplatFile<'_>, i: usize) -> usize {
    let n = f.nodes()[i];
    f.node_splats(i)
        .position(|s| {
            s.vertices()[1..]
                .iter()
                .all(|v| (0..3).all(|a| v[a] > n.bounds_min[a] && v[a] < n.bounds_max[a]))
        })
        .expect("an interior splat")
}

#[test]
fn verify_rejects_a_nan_scale_even_with_a_matching_checksum() {
    let mut b = tree_bytes(400, 64, false, 7);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    f.verify().unwrap();
    // The last node is a leaf (level 0).
    let i = f.node_count() - 1;
    let n = f.nodes()[i];
    let j = interior_splat(&f, i);
    let rec = n.data_offset as usize + j * RECORD_BYTES;
    // Scale bits 114..126 all ones: exponent 255, mantissa non-zero: NaN.
    for bit in 114..126 {
        b[rec + bit / 8] |= 1 << (bit % 8);
    }
    fix_node_checksum(&mut b, i);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    let err = f.verify_node(i).unwrap_err();
    match &err {
        FormatError::NonFinite {
            node, level, splat, ..
        } => {
            assert_eq!((*node, *level), (i, 0));
            assert_eq!(*splat, n.first_splat + j as u64);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains(&format!("node {i} (level 0)")) && msg.contains("NaN"),
        "{msg}"
    );
    assert!(f.verify().is_err());
}

#[test]
fn verify_rejects_an_infinite_scale() {
    let mut b = tree_bytes(400, 64, false, 8);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    let i = f.node_count() - 1;
    let rec = f.nodes()[i].data_offset as usize + interior_splat(&f, i) * RECORD_BYTES;
    // Exponent 255, mantissa 0: +inf.
    for bit in 114..126 {
        let set = bit >= 118;
        if set {
            b[rec + bit / 8] |= 1 << (bit % 8);
        } else {
            b[rec + bit / 8] &= !(1 << (bit % 8));
        }
    }
    fix_node_checksum(&mut b, i);
    let a = AlignedBytes::from_slice(&b);
    let f = SplatFile::parse(a.bytes()).unwrap();
    assert!(
        matches!(f.verify_node(i), Err(FormatError::NonFinite { .. })),
        "{:?}",
        f.verify_node(i)
    );
}

#[test]
fn verify_rejects_nan_in_an_f32_attribute() {
    use octasplat_format::{AttrType, AttributeDesc, SplatWriter, UpAxis, WriterOptions};
    let (_dir, p) = octasplat_testkit::temp_path("w.osplat");
    let options = WriterOptions {
        origin: [0.0; 3],
        up_axis: UpAxis::PosZ,
        attributes: vec![AttributeDesc {
            name: "weight".into(),
            ty: AttrType::F32,
            count: 2,
        }],
        metadata: "{}".into(),
    };
    let splats = random_splats(3, 8, 1.0, 0.02);
    let mut attrs: Vec<u8> = Vec::new();
    for k in 0..8 {
        let v = if k == 5 { [1.0, f32::NAN] } else { [1.0, 2.0] };
        for x in v {
            attrs.extend_from_slice(&f32::to_le_bytes(x));
        }
    }
    let mut w = SplatWriter::create(&p, options).unwrap();
    w.add_node(0, 0.01, &splats, &attrs, &[]).unwrap();
    w.finish().unwrap();
    let m = MappedFile::open(&p).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    let err = f.verify().unwrap_err().to_string();
    assert!(
        err.contains("node 0 (level 0): splat 5: attribute `weight` component 1 is NaN"),
        "{err}"
    );
}

#[test]
fn a_mapped_file_truncated_while_read_is_an_error_naming_it() {
    let (_dir, p) = octasplat_testkit::temp_path("shrinking.osplat");
    std::fs::write(&p, tree_bytes(20_000, 512, true, 9)).unwrap();
    let m = MappedFile::open(&p).unwrap();
    let f = SplatFile::parse(m.bytes()).unwrap();
    f.verify().unwrap();
    m.check_intact().unwrap();
    let len = m.bytes().len() as u64;
    std::fs::OpenOptions::new()
        .write(true)
        .open(&p)
        .unwrap()
        .set_len(len / 3)
        .unwrap();
    // Reading the pages past the new end would raise SIGBUS: they read as zeros,
    // so the nodes there fail their checksums, and the mapping says why.
    let bad = (0..f.node_count())
        .filter(|&i| f.verify_node(i).is_err())
        .count();
    assert!(bad > 0);
    match m.check_intact() {
        Err(e @ FormatError::Shrunk { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("shrinking.osplat") && msg.contains("shrank while being read"),
                "{msg}"
            );
        }
        other => panic!("expected Shrunk, got {other:?}"),
    }
}

#[test]
fn parse_refuses_an_attribute_stride_over_the_spec_limit() {
    let mut b = tree_bytes(40, 8, true, 5);
    // 2308 bytes: more than wgpu's 2048-byte vertex stride; the SPEC allows 252.
    b[98..100].copy_from_slice(&2308u16.to_le_bytes());
    fix_header_checksum(&mut b);
    let a = AlignedBytes::from_slice(&b);
    match SplatFile::parse(a.bytes()) {
        Err(
            e @ FormatError::InvalidHeader {
                field: "attribute_stride",
                ..
            },
        ) => {
            assert!(e.to_string().contains("2308 bytes, at most 252"), "{e}");
        }
        other => panic!("expected an attribute_stride error, got {other:?}"),
    }
}
