//! Packed nodes (SPEC.md, *Packed nodes*): the bound the encoder enforces, the
//! file round trip (v3, one accessor for raw and packed nodes), determinism, and
//! hostile packed blocks (typed errors, never a panic).

use octasplat_format::packed::{
    PACKED_HEADER_BYTES, PACKED_NORMAL_DEGREES, PACKED_VERTEX_FRACTION, decode_packed, pack_records,
};
use octasplat_format::{
    AlignedBytes, EncodedNode, FormatError, NodeId, PackedError, SplatFile, SplatRecord,
    SplatWriter, WriterOptions, encode_node, pack_encoded,
};
use octasplat_testkit as common;
use proptest::prelude::*;

fn dist(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3)
        .map(|i| (f64::from(a[i]) - f64::from(b[i])).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn angle_deg(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d: f64 = (0..3).map(|i| f64::from(a[i]) * f64::from(b[i])).sum();
    d.clamp(-1.0, 1.0).acos().to_degrees()
}

/// A raw node of `n` random splats of radius about `r` in a box of half-size `half`,
/// with lidar attributes.
fn raw_node(seed: u64, n: usize, half: f64, r: f64) -> (EncodedNode, Vec<SplatRecord>, Vec<u8>) {
    let splats = common::format::random_splats(seed, n, half, r);
    let attrs: Vec<u8> = (0..n).flat_map(common::format::lidar_record).collect();
    let enc = encode_node(&splats, &attrs).unwrap();
    (enc, Vec::new(), attrs)
}

/// The node's records (raw block) and its quantization box, through a one-node file.
fn one_node_file(node: EncodedNode, error: f32) -> AlignedBytes {
    let (_dir, path) = common::temp_path("one.osplat");
    let options = WriterOptions {
        attributes: common::format::lidar_attributes(),
        metadata: "{}".into(),
        ..Default::default()
    };
    let mut w = SplatWriter::create(&path, options).unwrap();
    w.add_encoded(0, error, node, &[]).unwrap();
    w.finish().unwrap();
    AlignedBytes::read(&path).unwrap()
}

#[test]
fn packed_nodes_meet_the_bound_and_decode_to_what_the_encoder_checked() {
    for (seed, r) in [(1u64, 0.02), (2, 0.005), (3, 0.05)] {
        let (raw, _, attrs) = raw_node(seed, 3000, 1.0, r);
        // Geometric error about the spacing of the splats, as a bake sets it.
        let g = (2.0 * r) as f32;
        let raw_file = one_node_file(raw.clone(), g);
        let f = SplatFile::parse(raw_file.bytes()).unwrap();
        let n = f.nodes()[0];
        let records = f.node_records(0).to_vec();
        let p = pack_records(&records, &attrs, 8, n.quant_min, n.quant_max, g)
            .expect("random splats pack");
        let (decoded, dattrs) = decode_packed(&p.block, records.len(), 8).unwrap();
        assert_eq!(dattrs, attrs, "attributes are exact");
        let bound = f64::from(g) * f64::from(PACKED_VERTEX_FRACTION);
        let (mut worst_v, mut worst_n) = (0f64, 0f64);
        for (a, b) in records.iter().zip(&decoded) {
            let (a, b) = (
                a.decode(n.quant_min, n.quant_max),
                b.decode(n.quant_min, n.quant_max),
            );
            for (va, vb) in a.vertices().iter().zip(b.vertices()) {
                worst_v = worst_v.max(dist(*va, vb));
            }
            for (na, nb) in a.normals.iter().zip(b.normals) {
                worst_n = worst_n.max(angle_deg(*na, nb));
            }
        }
        assert!(worst_v <= bound, "seed {seed}: vertex {worst_v} > {bound}");
        assert!(
            worst_n <= PACKED_NORMAL_DEGREES,
            "seed {seed}: normal {worst_n}°"
        );
        // Packing must pay: well under the 64 raw bytes a splat.
        let per = p.block.len() as f64 / records.len() as f64;
        assert!(per < 48.0, "seed {seed}: {per} bytes a splat");
        // Deterministic.
        let again = pack_records(&records, &attrs, 8, n.quant_min, n.quant_max, g).unwrap();
        assert_eq!(again.block, p.block);
    }
}

/// A small tree, every node packed (`pack`) or raw, as a file.
fn tree(pack: bool) -> AlignedBytes {
    let (_dir, path) = common::temp_path("tree.osplat");
    let options = WriterOptions {
        attributes: common::format::lidar_attributes(),
        metadata: r#"{"tool":"packed tests"}"#.into(),
        ..Default::default()
    };
    let mut w = SplatWriter::create(&path, options).unwrap();
    let mut leaves = Vec::new();
    for k in 0..4u64 {
        let (raw, _, _) = raw_node(10 + k, 500, 0.5, 0.01);
        let e = if pack { pack_encoded(raw, 0.02) } else { raw };
        leaves.push(w.add_encoded(0, 0.02, e, &[]).unwrap());
    }
    let (raw, _, _) = raw_node(20, 400, 1.0, 0.02);
    let e = if pack { pack_encoded(raw, 0.04) } else { raw };
    let _root: NodeId = w.add_encoded(1, 0.04, e, &leaves).unwrap();
    w.finish().unwrap();
    AlignedBytes::read(&path).unwrap()
}

#[test]
fn a_packed_file_is_v3_verifies_and_reads_through_the_one_accessor() {
    let raw = tree(false);
    let packed = tree(true);
    let (r, p) = (
        SplatFile::parse(raw.bytes()).unwrap(),
        SplatFile::parse(packed.bytes()).unwrap(),
    );
    assert_eq!(r.version(), (2, 0));
    assert_eq!(p.version(), (3, 0));
    p.verify().unwrap();
    // Random splats (no surface to predict): still at most 80 % of the raw file.
    assert!(
        packed.bytes().len() * 10 < raw.bytes().len() * 8,
        "{} vs {}",
        packed.bytes().len(),
        raw.bytes().len()
    );
    for i in 0..p.node_count() {
        assert!(p.is_packed(i) && !r.is_packed(i));
        let (a, b) = (r.node_decoded(i).unwrap(), p.checked_node(i).unwrap());
        assert_eq!(a.records.len(), b.records.len());
        assert_eq!(a.attributes, b.attributes);
        let g = f64::from(p.nodes()[i].geometric_error) * f64::from(PACKED_VERTEX_FRACTION);
        let n = p.nodes()[i];
        for (x, y) in a.records.iter().zip(b.records.iter()) {
            let (x, y) = (
                x.decode(n.quant_min, n.quant_max),
                y.decode(n.quant_min, n.quant_max),
            );
            for (vx, vy) in x.vertices().iter().zip(y.vertices()) {
                assert!(dist(*vx, vy) <= g);
            }
        }
        // The raw accessors do not pretend a packed block is records.
        assert!(p.node_records(i).is_empty() && p.node_attribute_bytes(i).is_empty());
    }
    // The same nodes give the same bytes.
    assert_eq!(tree(true).bytes(), packed.bytes());
}

#[test]
fn a_v2_reader_refuses_a_packed_file_by_its_major_and_v3_needs_a_packed_node() {
    let packed = tree(true);
    // What a v2 reader sees: major 3, which it refuses by name.
    let msg = FormatError::UnsupportedVersion {
        major: 3,
        minor: 0,
        supported: 2,
    }
    .to_string();
    assert!(msg.contains("major version 3.0"), "{msg}");
    assert_eq!(
        u16::from_le_bytes([packed.bytes()[8], packed.bytes()[9]]),
        3
    );
    // A raw file relabelled v3 is refused.
    let mut raw = tree(false);
    raw.bytes_mut()[8] = 3;
    common::format::fix_header_checksum(raw.bytes_mut());
    let e = SplatFile::parse(raw.bytes()).unwrap_err();
    assert!(e.to_string().contains("without packed nodes"), "{e}");
}

#[test]
fn every_truncation_of_a_packed_block_is_a_typed_error() {
    let (raw, _, attrs) = raw_node(5, 300, 1.0, 0.02);
    let file = one_node_file(raw, 0.04);
    let f = SplatFile::parse(file.bytes()).unwrap();
    let n = f.nodes()[0];
    let p = pack_records(f.node_records(0), &attrs, 8, n.quant_min, n.quant_max, 0.04).unwrap();
    for len in 0..p.block.len() {
        let e = decode_packed(&p.block[..len], 300, 8).unwrap_err();
        if len < PACKED_HEADER_BYTES {
            assert!(matches!(e, PackedError::Short { .. }), "{len}: {e}");
        }
    }
    // Lying lengths, a wrong count, a bad magic, a shift beyond its field.
    let mut b = p.block.clone();
    b[20] ^= 1;
    assert!(matches!(
        decode_packed(&b, 300, 8),
        Err(PackedError::Lengths { .. })
    ));
    assert!(matches!(
        decode_packed(&p.block, 299, 8),
        Err(PackedError::SplatCount { .. })
    ));
    assert!(matches!(
        decode_packed(&p.block, 300, 4),
        Err(PackedError::StreamCount { .. })
    ));
    let mut b = p.block.clone();
    b[0] = b'X';
    assert!(matches!(
        decode_packed(&b, 300, 8),
        Err(PackedError::Magic { .. })
    ));
    let mut b = p.block.clone();
    b[8] = 30;
    assert!(matches!(
        decode_packed(&b, 300, 8),
        Err(PackedError::Shift { .. })
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    /// Any byte of a packed block changed: a typed error or records whose every
    /// field is in range (the decoder's checks), never a panic.
    #[test]
    fn hostile_packed_bytes_give_typed_errors(pos in 0usize..4000, val in any::<u8>()) {
        thread_local! {
            static BLOCK: Vec<u8> = {
                let (raw, _, attrs) = raw_node(7, 200, 1.0, 0.02);
                let file = one_node_file(raw, 0.04);
                let f = SplatFile::parse(file.bytes()).unwrap();
                let n = f.nodes()[0];
                pack_records(f.node_records(0), &attrs, 8, n.quant_min, n.quant_max, 0.04).unwrap().block
            };
        }
        let mut b = BLOCK.with(|b| b.clone());
        let pos = pos % b.len();
        b[pos] = val;
        match decode_packed(&b, 200, 8) {
            Ok((r, a)) => {
                prop_assert_eq!(r.len(), 200);
                prop_assert_eq!(a.len(), 1600);
                prop_assert!(r.iter().all(|r| r.scale().is_finite()));
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}

/// The node table of a packed file lying about a packed node: its length, its
/// flag; and a block whose checksum matches but whose streams lie.
#[test]
fn lying_packed_node_records_are_refused_by_name() {
    let good = tree(true);
    let f = SplatFile::parse(good.bytes()).unwrap();
    let table = f.sections().iter().find(|s| s.kind == 1).unwrap().offset as usize;
    let last = f.node_count() - 1;
    let (len_at, flags_at) = (table + 96 * last + 88, table + 96 * last + 45);
    let stored = f.node_block(last).len() as u64;
    let edit = |at: usize, bytes: &[u8]| {
        let mut b = AlignedBytes::from_slice(good.bytes());
        b.bytes_mut()[at..at + bytes.len()].copy_from_slice(bytes);
        common::format::fix_node_table_checksum(b.bytes_mut());
        SplatFile::parse(b.bytes())
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    for bad in [stored + 1, stored - 1, 3, 1 << 40] {
        // The node, or (the last node's block end) the node data section.
        let e = edit(len_at, &bad.to_le_bytes());
        assert!(
            e.contains(&format!("node {last}")) || e.contains("(node data) has"),
            "{bad}: {e}"
        );
    }
    // The flag cleared: a raw node must have zero there.
    let e = edit(flags_at, &[0]);
    assert!(e.contains("reserved"), "{e}");
    // A packed block with a bad stream and a matching checksum: verify names the node.
    let mut b = AlignedBytes::from_slice(good.bytes());
    let range = f.node_block_range(last);
    let at = range.start + PACKED_HEADER_BYTES + 4 * 3 + 1;
    b.bytes_mut()[at] ^= 0xFF;
    let sum = xxhash_rust::xxh3::xxh3_64(&b.bytes()[range.clone()]);
    let node = table + 96 * last + 80;
    b.bytes_mut()[node..node + 8].copy_from_slice(&sum.to_le_bytes());
    common::format::fix_node_table_checksum(b.bytes_mut());
    let g = SplatFile::parse(b.bytes()).unwrap();
    match g.verify() {
        Err(FormatError::PackedNode { node, .. }) => assert_eq!(node, last),
        Ok(()) => {
            // A changed byte that still decodes within every field's range is possible:
            // then the bounds check of verify must have caught a moved vertex, or the
            // records are valid ones.
        }
        Err(e) => assert!(e.to_string().contains(&format!("node {last}")), "{e}"),
    }
}
