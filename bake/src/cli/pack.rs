//! `octabake pack IN.osplat -o OUT.osplat`: the same tree, every node packed
//! (format/SPEC.md, *Packed nodes*) where packing meets its bound and makes the
//! node smaller; packed nodes of the input are copied as they are.
//!
//! Bounded memory: nodes are read from the mapping and packed a batch at a time
//! (on every core), and the writer spools their blocks (only the node records
//! stay in memory). Deterministic: the output depends on the input bytes alone.
//! Atomic: the writer's output appears complete or not at all.

use anyhow::Context;
use octasplat_format::mmap::MappedFile;
use octasplat_format::{
    AttributeDesc, EncodedNode, NodeId, SplatFile, SplatWriter, WriterOptions, pack_encoded,
};
use rayon::prelude::*;
use std::path::Path;

/// Nodes packed at a time: bounds the memory to a batch of blocks (64 nodes of
/// at most 2^20 splats would be 4 GB; at the default 8 192 splats, 30 MB).
const BATCH: usize = 64;

/// Pack `input` into `output`; returns the line `octabake pack` prints.
pub fn pack(input: &Path, output: &Path) -> anyhow::Result<String> {
    let map = MappedFile::open(input).with_context(|| format!("opening {}", input.display()))?;
    let r = pack_of(input, &map, output);
    match (map.check_intact(), r) {
        (Err(e), _) => Err(anyhow::Error::new(e)),
        (Ok(()), r) => r,
    }
}

fn pack_of(input: &Path, map: &MappedFile, output: &Path) -> anyhow::Result<String> {
    let f = SplatFile::parse(map.bytes())
        .with_context(|| format!("{}: not a valid .osplat file", input.display()))?;
    f.verify_sections()
        .with_context(|| format!("{}: corrupted", input.display()))?;
    let options = WriterOptions {
        origin: f.origin(),
        up_axis: f.up_axis(),
        attributes: f
            .attributes()
            .iter()
            .map(|a| AttributeDesc {
                name: a.name.clone(),
                ty: a.ty,
                count: a.count,
            })
            .collect(),
        metadata: f.metadata().to_owned(),
    };
    let mut w = SplatWriter::create(output, options)
        .with_context(|| format!("creating {}", output.display()))?;
    let stride = f.attribute_stride();
    let nodes = f.nodes();
    let count = nodes.len();
    // The writer takes children before parents: the node table backwards. Node
    // i's writer id is count − 1 − i, so its children's ids are known.
    let id = |i: usize| NodeId((count - 1 - i) as u32);
    let order: Vec<usize> = (0..count).rev().collect();
    let (mut raw_bytes, mut packed_bytes, mut packed_nodes) = (0u64, 0u64, 0usize);
    for batch in order.chunks(BATCH) {
        let encoded: Vec<anyhow::Result<EncodedNode>> = batch
            .par_iter()
            .map(|&i| {
                let n = &nodes[i];
                // Checksum and stored bytes, before anything is made of them.
                f.check_node(i)
                    .with_context(|| format!("{}: corrupted", input.display()))?;
                let stored = EncodedNode::from_stored(n, f.node_block(i), stride);
                Ok(pack_encoded(stored, n.geometric_error))
            })
            .collect();
        for (&i, e) in batch.iter().zip(encoded) {
            let e = e?;
            let n = &nodes[i];
            raw_bytes +=
                u64::from(n.splat_count) * (octasplat_format::RECORD_BYTES + stride) as u64;
            packed_bytes += e.stored_len() as u64;
            packed_nodes += usize::from(e.is_packed());
            let children: Vec<NodeId> = n.children().map(id).collect();
            w.add_encoded(n.level, n.geometric_error, e, &children)
                .with_context(|| format!("packing node {i} of {}", input.display()))?;
        }
    }
    map.check_intact()?;
    let summary = w
        .finish()
        .with_context(|| format!("writing {}", output.display()))?;
    Ok(format!(
        "wrote {}: {} bytes, {} splats in {} nodes ({packed_nodes} packed), {:.2} bytes/splat; node blocks {:.2} -> {:.2} bytes/splat ({:.1}x smaller)",
        output.display(),
        summary.file_len,
        summary.splat_count,
        summary.node_count,
        summary.file_len as f64 / summary.splat_count.max(1) as f64,
        raw_bytes as f64 / summary.splat_count.max(1) as f64,
        packed_bytes as f64 / summary.splat_count.max(1) as f64,
        raw_bytes as f64 / packed_bytes.max(1) as f64,
    ))
}
