//! The streaming, atomic, deterministic v2 writer.
//!
//! Nodes arrive in any order a bake produces them (leaves first, typically),
//! each with its splats; the writer encodes each node at once and spools its
//! data block to an unlinked temporary file, keeping only the node records in
//! memory (about 120 bytes per node). [`SplatWriter::finish`] orders the tree
//! root first, breadth first, writes the header, tables and metadata, copies
//! the data blocks from the spool in that order, then fsyncs and renames.
//! Memory is therefore bounded by the node count, not the splat count.

use crate::atomic::AtomicFile;
use crate::spec::*;
use crate::{
    AttrType, AttributeRecord, FormatError, NodeRecord, RECORD_BYTES, Splat, SplatRecord, UpAxis,
};
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::Path;

/// One optional per-splat attribute to declare.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AttributeDesc {
    /// Name: 1–15 characters of `[a-z0-9_]` (see [`crate::attr`] for the well-known ones).
    pub name: String,
    /// Component type.
    pub ty: AttrType,
    /// Components per splat (1..=64).
    pub count: u8,
}

/// What a file is written with.
#[derive(Clone, Debug, Default)]
pub struct WriterOptions {
    /// Origin of the local frame in world coordinates: world = origin + local.
    pub origin: [f64; 3],
    /// The model's up axis.
    pub up_axis: UpAxis,
    /// Per-splat attributes, laid out in this order.
    pub attributes: Vec<AttributeDesc>,
    /// Metadata: a JSON object (empty string: `{}`).
    pub metadata: String,
}

/// A node added to a [`SplatWriter`], to be named as a child of a later node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub u32);

/// What [`SplatWriter::finish`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct WriteSummary {
    /// Total splats.
    pub splat_count: u64,
    /// Nodes.
    pub node_count: u32,
    /// Levels (root level + 1).
    pub level_count: u32,
    /// Bytes of the file.
    pub file_len: u64,
    /// Bounds of the whole model (local frame).
    pub bounds: ([f32; 3], [f32; 3]),
}

struct PendingNode {
    record: NodeRecord,
    spool_offset: u64,
    block_len: u64,
    children: Vec<u32>,
    has_parent: bool,
}

/// Writes one `.osplat` v2 file. See the module docs.
pub struct SplatWriter {
    out: AtomicFile,
    options: WriterOptions,
    metadata: Vec<u8>,
    attributes: Vec<AttributeRecord>,
    stride: usize,
    spool: io::BufWriter<File>,
    spool_len: u64,
    nodes: Vec<PendingNode>,
}

/// Attribute records for `descs`, with their offsets, and the stride.
fn layout(descs: &[AttributeDesc]) -> Result<(Vec<AttributeRecord>, usize), FormatError> {
    let bad = |reason: String| FormatError::InvalidOptions { reason };
    if descs.len() > MAX_ATTRIBUTES as usize {
        return Err(bad(format!(
            "{} attributes, at most {MAX_ATTRIBUTES}",
            descs.len()
        )));
    }
    let mut out = Vec::new();
    let mut end = 0usize;
    for (i, d) in descs.iter().enumerate() {
        if d.name.is_empty()
            || d.name.len() > 15
            || !d
                .name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
        {
            return Err(bad(format!(
                "attribute name {:?}: 1-15 characters of [a-z0-9_]",
                d.name
            )));
        }
        if descs[..i].iter().any(|o| o.name == d.name) {
            return Err(bad(format!("attribute {:?} declared twice", d.name)));
        }
        if !(1..=64).contains(&d.count) {
            return Err(bad(format!(
                "attribute {:?}: count {} not in 1..=64",
                d.name, d.count
            )));
        }
        let size = d.ty.size();
        let offset = end.div_ceil(size) * size;
        end = offset + size * d.count as usize;
        let mut name = [0u8; 16];
        name[..d.name.len()].copy_from_slice(d.name.as_bytes());
        out.push(AttributeRecord {
            name,
            ty: d.ty.code(),
            count: d.count,
            offset: offset as u16,
            reserved: [0; 12],
        });
    }
    let stride = end.div_ceil(4) * 4;
    if stride > MAX_ATTRIBUTE_STRIDE as usize {
        return Err(bad(format!(
            "attribute record of {stride} bytes, at most {MAX_ATTRIBUTE_STRIDE}"
        )));
    }
    Ok((out, stride))
}

/// The metadata must be a JSON object.
fn check_metadata(json: &str) -> Result<(), FormatError> {
    match serde_json::from_str::<serde_json::Value>(json) {
        Ok(serde_json::Value::Object(_)) => Ok(()),
        Ok(_) => Err(FormatError::InvalidMetadata {
            reason: "not a JSON object".into(),
        }),
        Err(e) => Err(FormatError::InvalidMetadata {
            reason: format!("not JSON: {e}"),
        }),
    }
}

impl SplatWriter {
    /// Start writing `path` (it appears only when [`finish`](Self::finish) succeeds).
    pub fn create(path: &Path, options: WriterOptions) -> Result<Self, FormatError> {
        let (attributes, stride) = layout(&options.attributes)?;
        let meta = if options.metadata.trim().is_empty() {
            "{}".to_string()
        } else {
            options.metadata.clone()
        };
        check_metadata(&meta)?;
        if !options.origin.iter().all(|c| c.is_finite()) {
            return Err(FormatError::InvalidOptions {
                reason: format!("origin {:?} is not finite", options.origin),
            });
        }
        let out = AtomicFile::create(path)?;
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        // Unlinked at once: nothing is left behind, whatever kills the process.
        let spool = tempfile::tempfile_in(dir).map_err(|source| FormatError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(Self {
            out,
            options,
            metadata: meta.into_bytes(),
            attributes,
            stride,
            spool: io::BufWriter::with_capacity(1 << 20, spool),
            spool_len: 0,
            nodes: Vec::new(),
        })
    }

    /// Replace the metadata given to [`create`](Self::create) (a JSON object),
    /// for what a bake only knows at its end (its statistics).
    pub fn set_metadata(&mut self, json: &str) -> Result<(), FormatError> {
        check_metadata(json)?;
        self.metadata = json.as_bytes().to_vec();
        Ok(())
    }

    /// Bytes of one splat's attribute record (0 without attributes).
    pub fn attribute_stride(&self) -> usize {
        self.stride
    }

    /// Byte offset of attribute `name` within a splat's attribute record.
    pub fn attribute_offset(&self, name: &str) -> Option<usize> {
        self.options
            .attributes
            .iter()
            .position(|d| d.name == name)
            .map(|i| self.attributes[i].offset as usize)
    }

    /// Nodes added so far.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Add a node: its level (0 finest), the spacing its splats are sized for,
    /// its splats (1 to [`MAX_NODE_SPLATS`]), their attribute records
    /// (`attribute_stride() × splats.len()` bytes) and its children, nodes
    /// added earlier that have no parent yet and a lower level.
    pub fn add_node(
        &mut self,
        level: u8,
        geometric_error: f32,
        splats: &[Splat],
        attributes: &[u8],
        children: &[NodeId],
    ) -> Result<NodeId, FormatError> {
        let id = self.nodes.len();
        if attributes.len() != self.stride * splats.len() {
            return Err(FormatError::InvalidOptions {
                reason: format!(
                    "node {id}: {} attribute bytes for {} splats of {} bytes",
                    attributes.len(),
                    splats.len(),
                    self.stride
                ),
            });
        }
        self.check_node(id, level, geometric_error, splats.len(), children)?;
        let enc = encode_node(splats, attributes)?;
        self.add_encoded_checked(id, level, geometric_error, enc, children)
    }

    /// Add a node encoded by [`encode_node`] (so that callers can encode nodes on
    /// several threads; this crate runs on one). The same checks as [`Self::add_node`].
    pub fn add_encoded(
        &mut self,
        level: u8,
        geometric_error: f32,
        node: EncodedNode,
        children: &[NodeId],
    ) -> Result<NodeId, FormatError> {
        let id = self.nodes.len();
        let stride = self.stride;
        if node.attributes != stride * node.splat_count as usize {
            return Err(FormatError::InvalidOptions {
                reason: format!(
                    "node {id}: {} attribute bytes for {} splats of {stride} bytes",
                    node.attributes, node.splat_count
                ),
            });
        }
        self.check_node(
            id,
            level,
            geometric_error,
            node.splat_count as usize,
            children,
        )?;
        self.add_encoded_checked(id, level, geometric_error, node, children)
    }

    fn add_encoded_checked(
        &mut self,
        id: usize,
        level: u8,
        geometric_error: f32,
        node: EncodedNode,
        children: &[NodeId],
    ) -> Result<NodeId, FormatError> {
        let block_len = node.block.len() as u64;
        self.spool
            .write_all(&node.block)
            .map_err(|e| self.out.error(e))?;
        let record = NodeRecord {
            bounds_min: node.bmin,
            geometric_error,
            bounds_max: node.bmax,
            splat_count: node.splat_count,
            quant_min: node.qmin,
            level,
            flags: if node.packed { NODE_FLAG_PACKED } else { 0 },
            child_count: children.len() as u16,
            quant_max: node.qmax,
            first_child: 0,
            first_splat: 0,
            data_offset: 0,
            checksum: node.checksum,
            reserved: if node.packed { block_len } else { 0 },
        };
        for c in children {
            self.nodes[c.0 as usize].has_parent = true;
        }
        self.nodes.push(PendingNode {
            record,
            spool_offset: self.spool_len,
            block_len,
            children: children.iter().map(|c| c.0).collect(),
            has_parent: false,
        });
        self.spool_len += block_len;
        Ok(NodeId(id as u32))
    }

    /// The checks of a node's level, error, count and children.
    fn check_node(
        &self,
        id: usize,
        level: u8,
        geometric_error: f32,
        count: usize,
        children: &[NodeId],
    ) -> Result<(), FormatError> {
        let bad = |reason: String| FormatError::InvalidHierarchy { reason };
        if u32::try_from(id).is_err() || id >= u32::MAX as usize - 1 {
            return Err(bad("too many nodes".into()));
        }
        if count == 0 || count > MAX_NODE_SPLATS as usize {
            return Err(bad(format!(
                "node {id} has {count} splats, expected 1..={MAX_NODE_SPLATS}"
            )));
        }
        if u32::from(level) >= MAX_LEVELS {
            return Err(bad(format!("level {level} is not below {MAX_LEVELS}")));
        }
        if !(geometric_error.is_finite() && geometric_error > 0.0) {
            return Err(bad(format!(
                "node {id}: geometric error {geometric_error} is not finite and positive"
            )));
        }
        if children.len() > u16::MAX as usize {
            return Err(bad(format!("node {id} has {} children", children.len())));
        }
        for (k, c) in children.iter().enumerate() {
            let Some(child) = self.nodes.get(c.0 as usize) else {
                return Err(bad(format!("node {id}: child {} does not exist", c.0)));
            };
            if child.has_parent || children[..k].contains(c) {
                return Err(bad(format!(
                    "node {id}: child {} already has a parent",
                    c.0
                )));
            }
            if child.record.level >= level {
                return Err(bad(format!(
                    "node {id} (level {level}): child {} has level {}, not below",
                    c.0, child.record.level
                )));
            }
        }
        Ok(())
    }

    /// The nodes in breadth-first order from the root (children contiguous,
    /// parents first); the hierarchy must have exactly one root.
    fn root_first(&self) -> Result<Vec<u32>, FormatError> {
        let roots: Vec<usize> = (0..self.nodes.len())
            .filter(|&i| !self.nodes[i].has_parent)
            .collect();
        if roots.len() != 1 {
            return Err(FormatError::InvalidHierarchy {
                reason: format!(
                    "{} nodes without a parent (expected exactly one root)",
                    roots.len()
                ),
            });
        }
        let mut order = vec![roots[0] as u32];
        let mut i = 0;
        while i < order.len() {
            let n = order[i] as usize;
            order.extend_from_slice(&self.nodes[n].children);
            i += 1;
        }
        debug_assert_eq!(order.len(), self.nodes.len());
        Ok(order)
    }

    /// The header and section table (`entries`: kind, offset, length and
    /// checksum of every section, in table order) with its checksum.
    fn head(&self, t: &Totals, entries: &[(u32, u64, u64, u64)]) -> Vec<u8> {
        let section_count = entries.len();
        let table_end = HEADER_BYTES + SECTION_ENTRY_BYTES * section_count;
        let (bmin, bmax) = t.bounds;
        let mut head = vec![0u8; table_end];
        head[0..8].copy_from_slice(&MAGIC);
        let major = if t.packed {
            VERSION_MAJOR_PACKED
        } else {
            VERSION_MAJOR
        };
        head[8..10].copy_from_slice(&major.to_le_bytes());
        head[10..12].copy_from_slice(&VERSION_MINOR.to_le_bytes());
        head[12..16].copy_from_slice(&(HEADER_BYTES as u32).to_le_bytes());
        head[16..20].copy_from_slice(&0u32.to_le_bytes());
        head[20..24].copy_from_slice(&(section_count as u32).to_le_bytes());
        head[24..32].copy_from_slice(&t.file_len.to_le_bytes());
        head[32..40].copy_from_slice(&t.splats.to_le_bytes());
        head[40..44].copy_from_slice(&t.nodes.to_le_bytes());
        head[44..48].copy_from_slice(&t.max_node.to_le_bytes());
        for a in 0..3 {
            head[48 + 8 * a..56 + 8 * a].copy_from_slice(&self.options.origin[a].to_le_bytes());
            head[72 + 4 * a..76 + 4 * a].copy_from_slice(&bmin[a].to_le_bytes());
            head[84 + 4 * a..88 + 4 * a].copy_from_slice(&bmax[a].to_le_bytes());
        }
        head[96..98].copy_from_slice(&(RECORD_BYTES as u16).to_le_bytes());
        head[98..100].copy_from_slice(&(self.stride as u16).to_le_bytes());
        head[100] = t.level_count as u8;
        head[101] = self.options.up_axis.code();
        head[104..108].copy_from_slice(&(self.attributes.len() as u32).to_le_bytes());
        for (i, (kind, off, len, sum)) in entries.iter().enumerate() {
            let e = HEADER_BYTES + SECTION_ENTRY_BYTES * i;
            head[e..e + 4].copy_from_slice(&kind.to_le_bytes());
            head[e + 8..e + 16].copy_from_slice(&off.to_le_bytes());
            head[e + 16..e + 24].copy_from_slice(&len.to_le_bytes());
            head[e + 24..e + 32].copy_from_slice(&sum.to_le_bytes());
        }
        let sum = header_checksum(&head, table_end);
        head[120..128].copy_from_slice(&sum.to_le_bytes());
        head
    }

    /// Order the tree root first, write the file and rename it into place.
    /// The hierarchy must have exactly one root (one node without a parent).
    pub fn finish(mut self) -> Result<WriteSummary, FormatError> {
        let bad = |reason: String| FormatError::InvalidHierarchy { reason };
        let order = self.root_first()?;
        let mut table: Vec<NodeRecord> = Vec::with_capacity(order.len());
        let mut next_child = 1u32;
        let mut first_splat = 0u64;
        let mut max_node = 0u32;
        let mut bmin = [f32::INFINITY; 3];
        let mut bmax = [f32::NEG_INFINITY; 3];
        for &n in &order {
            let p = &self.nodes[n as usize];
            let mut r = p.record;
            r.first_child = if p.children.is_empty() { 0 } else { next_child };
            next_child += p.children.len() as u32;
            r.first_splat = first_splat;
            first_splat += u64::from(r.splat_count);
            max_node = max_node.max(r.splat_count);
            for a in 0..3 {
                bmin[a] = bmin[a].min(r.bounds_min[a]);
                bmax[a] = bmax[a].max(r.bounds_max[a]);
            }
            table.push(r);
        }
        let level_count = u32::from(table[0].level) + 1;
        // Section placement: attribute table, metadata, node table, node data.
        let mut kinds = Vec::new();
        if !self.attributes.is_empty() {
            kinds.push((
                SECTION_ATTRIBUTES,
                bytemuck::cast_slice::<_, u8>(&self.attributes).to_vec(),
            ));
        }
        kinds.push((SECTION_METADATA, std::mem::take(&mut self.metadata)));
        let section_count = kinds.len() + 2;
        let table_end = HEADER_BYTES + SECTION_ENTRY_BYTES * section_count;
        let mut offset = align_up(table_end as u64).expect("small");
        let mut entries = Vec::new();
        for (kind, bytes) in &kinds {
            entries.push((
                *kind,
                offset,
                bytes.len() as u64,
                xxhash_rust::xxh3::xxh3_64(bytes),
            ));
            offset = align_up(offset + bytes.len() as u64).expect("small");
        }
        let node_table_offset = offset;
        let node_table_len = (NODE_BYTES * table.len()) as u64;
        let data_offset = align_up(node_table_offset + node_table_len)
            .ok_or_else(|| bad("file too large".into()))?;
        let mut at = data_offset;
        let mut data_end = data_offset;
        for (k, &n) in order.iter().enumerate() {
            table[k].data_offset = at;
            data_end = at + self.nodes[n as usize].block_len;
            at = align_up(data_end).ok_or_else(|| bad("file too large".into()))?;
        }
        let node_bytes = bytemuck::cast_slice::<_, u8>(&table);
        entries.push((
            SECTION_NODE_TABLE,
            node_table_offset,
            node_table_len,
            xxhash_rust::xxh3::xxh3_64(node_bytes),
        ));
        entries.push((SECTION_NODE_DATA, data_offset, data_end - data_offset, 0));
        let totals = Totals {
            file_len: data_end,
            splats: first_splat,
            nodes: table.len() as u32,
            max_node,
            bounds: (bmin, bmax),
            level_count,
            packed: table.iter().any(NodeRecord::is_packed),
        };
        let head = self.head(&totals, &entries);
        // Write it all out.
        let mut pos = 0u64;
        let pad_to = |out: &mut AtomicFile, pos: &mut u64, to: u64| -> io::Result<()> {
            const ZEROS: [u8; SECTION_ALIGN] = [0; SECTION_ALIGN];
            out.write_all(&ZEROS[..(to - *pos) as usize])?;
            *pos = to;
            Ok(())
        };
        let result = (|| -> io::Result<()> {
            self.out.write_all(&head)?;
            pos += head.len() as u64;
            for ((_, bytes), (_, off, _, _)) in kinds.iter().zip(&entries) {
                pad_to(&mut self.out, &mut pos, *off)?;
                self.out.write_all(bytes)?;
                pos += bytes.len() as u64;
            }
            pad_to(&mut self.out, &mut pos, node_table_offset)?;
            self.out.write_all(node_bytes)?;
            pos += node_table_len;
            let mut spool = self.spool.into_inner().map_err(|e| e.into_error())?;
            let mut block = Vec::new();
            for (k, &n) in order.iter().enumerate() {
                let p = &self.nodes[n as usize];
                pad_to(&mut self.out, &mut pos, table[k].data_offset)?;
                block.resize(p.block_len as usize, 0);
                spool.seek(SeekFrom::Start(p.spool_offset))?;
                spool.read_exact(&mut block)?;
                self.out.write_all(&block)?;
                pos += p.block_len;
            }
            Ok(())
        })();
        result.map_err(|e| self.out.error(e))?;
        debug_assert_eq!(pos, data_end);
        let file_len = self.out.commit()?;
        Ok(WriteSummary {
            splat_count: first_splat,
            node_count: table.len() as u32,
            level_count,
            file_len,
            bounds: (bmin, bmax),
        })
    }
}

/// What the header states about the node table.
struct Totals {
    /// The file's length.
    file_len: u64,
    /// Splats over all nodes.
    splats: u64,
    /// Nodes.
    nodes: u32,
    /// Most splats in a node.
    max_node: u32,
    /// The union of the node bounds.
    bounds: ([f32; 3], [f32; 3]),
    /// The root's level + 1.
    level_count: u32,
    /// Whether any node is packed (the file is v3).
    packed: bool,
}

impl std::fmt::Debug for SplatWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SplatWriter")
            .field("path", &self.out.path())
            .field("nodes", &self.nodes.len())
            .finish()
    }
}

/// A node's block encoded ([`encode_node`]), ready for [`SplatWriter::add_encoded`].
#[derive(Clone, Debug)]
pub struct EncodedNode {
    block: Vec<u8>,
    checksum: u64,
    qmin: [f32; 3],
    qmax: [f32; 3],
    bmin: [f32; 3],
    bmax: [f32; 3],
    splat_count: u32,
    attributes: usize,
    packed: bool,
}

impl EncodedNode {
    /// A node's block as a file stores it (`record`'s quantization box, bounds
    /// and checksum, whether it is packed; `stride` bytes of attributes a
    /// splat), to write it again unchanged (`octabake pack` keeps packed nodes
    /// as they are). The checksum is computed again from `block`.
    pub fn from_stored(record: &NodeRecord, block: &[u8], stride: usize) -> Self {
        Self {
            block: block.to_vec(),
            checksum: xxhash_rust::xxh3::xxh3_64(block),
            qmin: record.quant_min,
            qmax: record.quant_max,
            bmin: record.bounds_min,
            bmax: record.bounds_max,
            splat_count: record.splat_count,
            attributes: record.splat_count as usize * stride,
            packed: record.is_packed(),
        }
    }
    /// Whether the block is packed.
    pub fn is_packed(&self) -> bool {
        self.packed
    }
    /// Bytes of the block as it will be stored.
    pub fn stored_len(&self) -> usize {
        self.block.len()
    }
    /// Splats in the node.
    pub fn splat_count(&self) -> u32 {
        self.splat_count
    }
}

/// The packed form of a raw node ([`crate::packed::pack_records`], its bound
/// from `geometric_error`, the error the node will be written with), with its
/// bounds over the decoded vertices; the node unchanged when it is packed
/// already, when the bound cannot be met, or when packing would not make it
/// smaller. Pure and deterministic; call it from any thread.
pub fn pack_encoded(node: EncodedNode, geometric_error: f32) -> EncodedNode {
    if node.packed {
        return node;
    }
    let n = node.splat_count as usize;
    let stride = node.attributes / n.max(1);
    let (records, attributes) = node.block.split_at(n * RECORD_BYTES);
    let records: Vec<SplatRecord> = records
        .chunks_exact(RECORD_BYTES)
        .map(bytemuck::pod_read_unaligned)
        .collect();
    match crate::packed::pack_records(
        &records,
        attributes,
        stride,
        node.qmin,
        node.qmax,
        geometric_error,
    ) {
        Some(p) if p.block.len() < node.block.len() => EncodedNode {
            checksum: xxhash_rust::xxh3::xxh3_64(&p.block),
            block: p.block,
            bmin: p.bounds_min,
            bmax: p.bounds_max,
            packed: true,
            ..node
        },
        _ => node,
    }
}

/// Encode a node's splats and attribute records into its data block: the
/// quantization box (the centres' bounds), the records, the exact bounds of the
/// decoded vertices and the block's checksum. Pure; call it from any thread.
pub fn encode_node(splats: &[Splat], attributes: &[u8]) -> Result<EncodedNode, FormatError> {
    let bad = |reason: String| FormatError::InvalidHierarchy { reason };
    if splats.is_empty() || splats.len() > MAX_NODE_SPLATS as usize {
        return Err(bad(format!(
            "a node has {} splats, expected 1..={MAX_NODE_SPLATS}",
            splats.len()
        )));
    }
    // Quantization box: the centres' bounds.
    let mut qmin = [f32::INFINITY; 3];
    let mut qmax = [f32::NEG_INFINITY; 3];
    for (i, s) in splats.iter().enumerate() {
        if let Some(reason) = s.invalid() {
            return Err(FormatError::InvalidSplat {
                splat: i as u64,
                reason,
            });
        }
        for a in 0..3 {
            qmin[a] = qmin[a].min(s.centre[a]);
            qmax[a] = qmax[a].max(s.centre[a]);
        }
    }
    if (0..3).any(|a| !(qmax[a] - qmin[a]).is_finite()) {
        return Err(bad(format!(
            "centres span {qmin:?}..{qmax:?}, an extent that overflows f32"
        )));
    }
    // Encode, then take the bounds over the decoded vertices.
    let mut block = Vec::with_capacity(splats.len() * RECORD_BYTES + attributes.len());
    let mut bmin = [f32::INFINITY; 3];
    let mut bmax = [f32::NEG_INFINITY; 3];
    for s in splats {
        let r = SplatRecord::encode(s, qmin, qmax);
        for v in r.decode_geometry(qmin, qmax).vertices() {
            for a in 0..3 {
                bmin[a] = bmin[a].min(v[a]);
                bmax[a] = bmax[a].max(v[a]);
            }
        }
        block.extend_from_slice(bytemuck::bytes_of(&r));
    }
    if (0..3)
        .any(|a| !(bmin[a].is_finite() && bmax[a].is_finite() && (bmax[a] - bmin[a]).is_finite()))
    {
        return Err(bad(format!(
            "vertex bounds {bmin:?}..{bmax:?} overflow f32"
        )));
    }
    block.extend_from_slice(attributes);
    let checksum = xxhash_rust::xxh3::xxh3_64(&block);
    Ok(EncodedNode {
        block,
        checksum,
        qmin,
        qmax,
        bmin,
        bmax,
        splat_count: splats.len() as u32,
        attributes: attributes.len(),
        packed: false,
    })
}
