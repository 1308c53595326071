//! The zero-copy v2 reader over `&[u8]`: [`SplatFile`], a view over the
//! bytes and their validated [`Layout`] (see `layout.rs` for the validation),
//! and the checks of node data ([`SplatFile::verify`], [`SplatFile::check_node`]).

use crate::layout::{Attribute, Layout, SectionInfo, checksummed, node_bad};
use crate::{AttrType, FormatError, NodeRecord, RECORD_BYTES, Splat, SplatRecord, UpAxis};
use std::borrow::Cow;
use std::ops::Range;
use xxhash_rust::xxh3::xxh3_64;

/// Nodes, splats and geometric error of one level.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelSummary {
    /// The level (0 finest).
    pub level: u8,
    /// Nodes of this level.
    pub nodes: u64,
    /// Splats in them.
    pub splats: u64,
    /// Smallest geometric error of its nodes.
    pub error_min: f32,
    /// Largest geometric error of its nodes.
    pub error_max: f32,
}

/// A structurally valid `.osplat` v2 file: a view over its bytes and its
/// validated [`Layout`] (owned after [`parse`](Self::parse), borrowed after
/// [`view`](Self::view), which is O(1)).
#[derive(Clone, Debug)]
pub struct SplatFile<'a> {
    bytes: &'a [u8],
    layout: Cow<'a, Layout>,
    nodes: &'a [NodeRecord],
}

/// A node's splat records and attribute records, whatever its encoding: borrowed
/// from the file for a raw node, decoded for a packed one
/// ([`SplatFile::node_decoded`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DecodedNode<'a> {
    /// The 56-byte records (what a player uploads).
    pub records: Cow<'a, [SplatRecord]>,
    /// The attribute records (`attribute_stride` bytes a splat).
    pub attributes: Cow<'a, [u8]>,
}

impl DecodedNode<'_> {
    /// The records as bytes.
    pub fn record_bytes(&self) -> &[u8] {
        bytemuck::cast_slice(&self.records)
    }
}

/// An owned byte buffer with 8-byte alignment, for parsing a file that is
/// read into memory (or embedded) rather than memory-mapped.
#[derive(Clone, Debug, Default)]
pub struct AlignedBytes {
    words: Vec<u64>,
    len: usize,
}

impl AlignedBytes {
    /// Copy `bytes` into an aligned buffer.
    pub fn from_slice(bytes: &[u8]) -> Self {
        let mut words = vec![0u64; bytes.len().div_ceil(8)];
        bytemuck::cast_slice_mut::<u64, u8>(&mut words)[..bytes.len()].copy_from_slice(bytes);
        Self {
            words,
            len: bytes.len(),
        }
    }
    /// Read a whole file into an aligned buffer.
    pub fn read(path: &std::path::Path) -> Result<Self, FormatError> {
        use std::io::Read;
        let io_err = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut f = std::fs::File::open(path).map_err(io_err)?;
        let len = f.metadata().map_err(io_err)?.len();
        let len = usize::try_from(len)
            .map_err(|_| io_err(std::io::Error::other("file does not fit in memory")))?;
        let mut words = vec![0u64; len.div_ceil(8)];
        f.read_exact(&mut bytemuck::cast_slice_mut::<u64, u8>(&mut words)[..len])
            .map_err(io_err)?;
        Ok(Self { words, len })
    }
    /// The bytes.
    pub fn bytes(&self) -> &[u8] {
        &bytemuck::cast_slice::<u64, u8>(&self.words)[..self.len]
    }
    /// The bytes, to change in place (mutation tests).
    pub fn bytes_mut(&mut self) -> &mut [u8] {
        &mut bytemuck::cast_slice_mut::<u64, u8>(&mut self.words)[..self.len]
    }
}

/// The first NaN or infinite field of a decoded splat (geometry and vertices), if any.
fn non_finite(s: &Splat, vertices: &[[f32; 3]]) -> Option<(String, f32)> {
    let bad = |v: &[f32]| v.iter().copied().find(|x| !x.is_finite());
    // omega is a fraction of the scale: a NaN or infinite scale shows there first.
    let fields: [(&str, &[f32]); 6] = [
        ("scale (its extents)", &s.omega),
        ("ring lift", &s.lift),
        ("centre", &s.centre),
        ("frame κ1", &s.frame[0]),
        ("frame κ2", &s.frame[1]),
        ("frame n", &s.frame[2]),
    ];
    for (name, v) in fields {
        if let Some(x) = bad(v) {
            return Some((name.to_string(), x));
        }
    }
    for (k, v) in vertices.iter().enumerate() {
        if let Some(x) = bad(v) {
            return Some((format!("vertex {k}"), x));
        }
    }
    None
}

impl<'a> SplatFile<'a> {
    /// Parse and validate the structure in time proportional to the node count
    /// (plus the attribute table); no checksums of node data (see [`verify`](Self::verify)):
    /// [`Layout::validate`], then a view over `bytes` and the layout it returned.
    ///
    /// `bytes` must start at an 8-byte aligned address (a memory map, or
    /// [`AlignedBytes`]); otherwise [`FormatError::BufferMisaligned`].
    pub fn parse(bytes: &'a [u8]) -> Result<Self, FormatError> {
        let layout = Layout::validate(bytes)?;
        Ok(Self::over(bytes, Cow::Owned(layout)))
    }

    /// The view of `bytes` that `layout` was validated from
    /// ([`Layout::validate`]), in O(1): nothing is validated again. Errors when
    /// `bytes` cannot be those bytes: another length than the layout's file, or
    /// not 8-byte aligned.
    pub fn view(bytes: &'a [u8], layout: &'a Layout) -> Result<Self, FormatError> {
        let (len, file_len) = (bytes.len() as u64, layout.header().file_len);
        if len < file_len {
            return Err(FormatError::Truncated {
                what: "declared file length",
                expected: file_len,
                actual: len,
            });
        }
        if len > file_len {
            return Err(FormatError::TrailingBytes {
                expected: file_len,
                actual: len,
                extra: len - file_len,
            });
        }
        let (address, align) = (bytes.as_ptr() as usize, align_of::<NodeRecord>());
        if !address.is_multiple_of(align) {
            return Err(FormatError::BufferMisaligned { address, align });
        }
        Ok(Self::over(bytes, Cow::Borrowed(layout)))
    }

    /// The view of `bytes` with `layout`, validated from them (same length,
    /// aligned).
    pub(crate) fn over(bytes: &'a [u8], layout: Cow<'a, Layout>) -> Self {
        let nodes = bytemuck::cast_slice(&bytes[layout.node_table_range()]);
        Self {
            bytes,
            layout,
            nodes,
        }
    }

    /// The whole file's bytes.
    pub fn bytes(&self) -> &'a [u8] {
        self.bytes
    }

    /// The validated layout this is a view of.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Verify every checksum and every node's content; the error names the
    /// first bad section (in file order) or node (in node order).
    ///
    /// With [`parse`](Self::parse) this covers every byte of the file. The
    /// per-node work is [`verify_node`](Self::verify_node), which callers may
    /// run in parallel.
    pub fn verify(&self) -> Result<(), FormatError> {
        self.verify_sections()?;
        for i in 0..self.nodes.len() {
            self.verify_node(i)?;
        }
        Ok(())
    }

    /// Verify the checksums of the sections that carry their own (metadata,
    /// and any section of a newer minor), and that the metadata is a JSON object.
    pub fn verify_sections(&self) -> Result<(), FormatError> {
        let sections = self.layout.sections();
        for (index, s) in sections.iter().enumerate() {
            if s.has_own_checksum() {
                checksummed(self.bytes, sections, index)?;
            }
        }
        match serde_json::from_str::<serde_json::Value>(self.metadata()) {
            Ok(serde_json::Value::Object(_)) => Ok(()),
            Ok(_) => Err(FormatError::InvalidMetadata {
                reason: "not a JSON object".into(),
            }),
            Err(e) => Err(FormatError::InvalidMetadata {
                reason: format!("not JSON: {e}"),
            }),
        }
    }

    /// Verify node `i`: its checksum; that every decoded field of its splats
    /// (centre, frame, extents, lifts, vertices) and every component of its `f32`
    /// attributes is finite; and that its bounds are exactly the min/max over its
    /// decoded vertices. Errors name the node and its level.
    pub fn verify_node(&self, i: usize) -> Result<(), FormatError> {
        self.node_checksum(i)?;
        let n = &self.nodes[i];
        let decoded = self.node_decoded(i)?;
        let mut bmin = [f32::INFINITY; 3];
        let mut bmax = [f32::NEG_INFINITY; 3];
        for (j, r) in decoded.records.iter().enumerate() {
            let s = r.decode_geometry(n.quant_min, n.quant_max);
            let vertices = s.vertices();
            // `min`/`max` skip NaN, so the bounds check alone would pass NaN splats.
            if let Some((field, value)) = non_finite(&s, &vertices) {
                return Err(FormatError::NonFinite {
                    node: i,
                    level: n.level,
                    splat: n.first_splat + j as u64,
                    field,
                    value,
                });
            }
            for v in vertices {
                for a in 0..3 {
                    bmin[a] = bmin[a].min(v[a]);
                    bmax[a] = bmax[a].max(v[a]);
                }
            }
        }
        for a in self.attributes().iter().filter(|a| a.ty == AttrType::F32) {
            for j in 0..self.layout.block_splats(i) {
                let start = j * self.attribute_stride() + a.offset;
                let b = &decoded.attributes[start..start + a.size()];
                for (c, x) in b.chunks_exact(4).enumerate() {
                    let value = f32::from_le_bytes([x[0], x[1], x[2], x[3]]);
                    if !value.is_finite() {
                        return Err(FormatError::NonFinite {
                            node: i,
                            level: n.level,
                            splat: n.first_splat + j as u64,
                            field: format!("attribute `{}` component {c}", a.name),
                            value,
                        });
                    }
                }
            }
        }
        if (bmin, bmax) != (n.bounds_min, n.bounds_max) {
            return Err(node_bad(
                i,
                format!(
                    "bounds {:?}..{:?}, but its decoded vertices span {bmin:?}..{bmax:?}",
                    n.bounds_min, n.bounds_max
                ),
            ));
        }
        Ok(())
    }

    /// The part of [`verify_node`](Self::verify_node) a consumer that uploads the
    /// records as they are needs, at memory speed: node `i`'s checksum (xxh3, about
    /// 13 GiB/s on one core) and that no splat's scale field is NaN or infinite
    /// (every other field of a record decodes to a finite value from a finite scale
    /// and the node's finite box). It does not decode the splats, so it does not check
    /// the node's bounds against its vertices (`verify_node` does, at about 200 ns a
    /// splat).
    ///
    /// A packed node is decoded (every stored value range-checked, SPEC.md,
    /// *Packed nodes*); [`checked_node`](Self::checked_node) does this check and
    /// returns the records, so a consumer decodes once.
    pub fn check_node(&self, i: usize) -> Result<(), FormatError> {
        self.checked_node(i).map(|_| ())
    }

    /// [`check_node`](Self::check_node), returning node `i`'s records and
    /// attribute records ([`node_decoded`](Self::node_decoded)).
    pub fn checked_node(&self, i: usize) -> Result<DecodedNode<'a>, FormatError> {
        self.node_checksum(i)?;
        let decoded = self.node_decoded(i)?;
        if self.layout.is_packed(i) {
            // The decoder refused every non-finite scale.
            return Ok(decoded);
        }
        let n = &self.nodes[i];
        for (j, r) in decoded.records.iter().enumerate() {
            let scale = r.scale();
            if !scale.is_finite() {
                return Err(FormatError::NonFinite {
                    node: i,
                    level: n.level,
                    splat: n.first_splat + j as u64,
                    field: "scale (its extents)".into(),
                    value: scale,
                });
            }
        }
        Ok(decoded)
    }

    /// Node `i`'s records and attribute records, whatever its encoding: the
    /// one accessor for every consumer (player, export, bindings). A raw node's
    /// are borrowed from the file (no copy, no check: see
    /// [`checked_node`](Self::checked_node)); a packed node's are decoded
    /// ([`crate::packed::decode_packed`]), which checks every stored byte but
    /// not the checksum.
    pub fn node_decoded(&self, i: usize) -> Result<DecodedNode<'a>, FormatError> {
        let splats = self.layout.block_splats(i);
        if !self.layout.is_packed(i) {
            let block = self.node_block(i);
            let (records, attributes) = block.split_at(splats * RECORD_BYTES);
            return Ok(DecodedNode {
                records: Cow::Borrowed(bytemuck::cast_slice(records)),
                attributes: Cow::Borrowed(attributes),
            });
        }
        let (records, attributes) =
            crate::packed::decode_packed(self.node_block(i), splats, self.attribute_stride())
                .map_err(|source| FormatError::PackedNode {
                    node: i,
                    level: self.nodes[i].level,
                    source: Box::new(source),
                })?;
        Ok(DecodedNode {
            records: Cow::Owned(records),
            attributes: Cow::Owned(attributes),
        })
    }

    /// Whether node `i` is packed (its block is not records: read it through
    /// [`node_decoded`](Self::node_decoded)).
    pub fn is_packed(&self, i: usize) -> bool {
        self.layout.is_packed(i)
    }

    fn node_checksum(&self, i: usize) -> Result<(), FormatError> {
        let n = &self.nodes[i];
        let computed = xxh3_64(self.node_block(i));
        if computed != n.checksum {
            return Err(FormatError::NodeChecksum {
                node: i,
                level: n.level,
                first_splat: n.first_splat,
                end_splat: n.first_splat + u64::from(n.splat_count),
                offset: n.data_offset,
                stored: n.checksum,
                computed,
            });
        }
        Ok(())
    }

    /// `(major, minor)`.
    pub fn version(&self) -> (u16, u16) {
        self.layout.header().version
    }
    /// Total splats over all nodes (all levels).
    pub fn splat_count(&self) -> u64 {
        self.layout.header().splat_count
    }
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }
    /// Most splats in any node.
    pub fn max_node_splats(&self) -> u32 {
        self.layout.header().max_node_splats
    }
    /// Number of levels (the root's level + 1).
    pub fn level_count(&self) -> u32 {
        self.layout.header().level_count
    }
    /// The model's up axis.
    pub fn up_axis(&self) -> UpAxis {
        self.layout.header().up_axis
    }
    /// File length in bytes.
    pub fn file_len(&self) -> u64 {
        self.bytes.len() as u64
    }
    /// The section table.
    pub fn sections(&self) -> &[SectionInfo] {
        self.layout.sections()
    }
    /// The node table, in file order (root first).
    pub fn nodes(&self) -> &'a [NodeRecord] {
        self.nodes
    }
    /// The raw node table bytes.
    pub fn node_table_bytes(&self) -> &'a [u8] {
        bytemuck::cast_slice(self.nodes)
    }
    /// Declared attributes.
    pub fn attributes(&self) -> &[Attribute] {
        self.layout.attributes()
    }
    /// The attribute called `name`.
    pub fn attribute(&self, name: &str) -> Option<&Attribute> {
        self.attributes().iter().find(|a| a.name == name)
    }
    /// Bytes of one splat's attribute record.
    pub fn attribute_stride(&self) -> usize {
        self.layout.header().attribute_stride
    }
    /// Node `i`'s whole data block as stored: its splat records, then its
    /// attribute records (a packed node: its packed block).
    pub fn node_block(&self, i: usize) -> &'a [u8] {
        let bytes: &'a [u8] = self.bytes;
        &bytes[self.layout.block_range(i)]
    }
    /// The byte range of node `i`'s data block in the file.
    pub fn node_block_range(&self, i: usize) -> Range<usize> {
        self.layout.block_range(i)
    }
    /// Node `i`'s splat records as bytes, in place, for a raw node; **empty for a
    /// packed node** (use [`node_decoded`](Self::node_decoded), which reads both).
    pub fn node_record_bytes(&self, i: usize) -> &'a [u8] {
        if self.layout.is_packed(i) {
            return &[];
        }
        &self.node_block(i)[..self.layout.block_splats(i) * RECORD_BYTES]
    }
    /// Node `i`'s splat records in place (raw nodes; empty for a packed node).
    pub fn node_records(&self, i: usize) -> &'a [SplatRecord] {
        if self.layout.is_packed(i) {
            // Not a cast of an empty byte slice, whose address may be unaligned.
            return &[];
        }
        bytemuck::cast_slice(self.node_record_bytes(i))
    }
    /// Node `i`'s attribute records (`attribute_stride()` bytes per splat).
    ///
    /// In place for a raw node; empty for a packed node (use
    /// [`node_decoded`](Self::node_decoded)).
    pub fn node_attribute_bytes(&self, i: usize) -> &'a [u8] {
        if self.layout.is_packed(i) {
            return &[];
        }
        &self.node_block(i)[self.layout.block_splats(i) * RECORD_BYTES..]
    }
    /// Node `i`'s splats, decoded (a raw node's; see
    /// [`node_decoded`](Self::node_decoded) for any node).
    pub fn node_splats(&self, i: usize) -> impl Iterator<Item = Splat> + 'a {
        let n = self.nodes[i];
        self.node_records(i)
            .iter()
            .map(move |r| r.decode(n.quant_min, n.quant_max))
    }
    /// The bytes of attribute `a` for splat `j` of raw node `i`, in place; `None`
    /// past the node's splats or for a packed node, whose attributes are not
    /// stored as records (use [`node_decoded`](Self::node_decoded)).
    pub fn splat_attribute(&self, i: usize, j: usize, a: &Attribute) -> Option<&'a [u8]> {
        let start = j * self.attribute_stride() + a.offset;
        self.node_attribute_bytes(i).get(start..start + a.size())
    }
    /// The metadata JSON text.
    pub fn metadata(&self) -> &str {
        self.layout.metadata()
    }
    /// Origin of the local frame: world = origin + local.
    pub fn origin(&self) -> [f64; 3] {
        self.layout.header().origin
    }
    /// Bounds of all nodes (local frame).
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        self.layout.header().bounds
    }
    /// Parent of every node (`None` for the root).
    pub fn parents(&self) -> Vec<Option<u32>> {
        let mut p = vec![None; self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            for c in n.children() {
                p[c] = Some(i as u32);
            }
        }
        p
    }
    /// The nodes that show level `level` alone: every node of level ≤ `level`
    /// whose parent has a level above it (with replacement refinement, a
    /// complete cut of the tree). Level 0 is every leaf; a level above the
    /// root's is the root.
    pub fn level_cut(&self, level: u8) -> Vec<usize> {
        let parents = self.parents();
        (0..self.nodes.len())
            .filter(|&i| {
                self.nodes[i].level <= level
                    && parents[i].is_none_or(|p| self.nodes[p as usize].level > level)
            })
            .collect()
    }
    /// Per level: nodes, splats and geometric error range (finest first).
    pub fn levels(&self) -> Vec<LevelSummary> {
        let mut out: Vec<LevelSummary> = (0..self.level_count())
            .map(|l| LevelSummary {
                level: l as u8,
                nodes: 0,
                splats: 0,
                error_min: f32::INFINITY,
                error_max: 0.0,
            })
            .collect();
        for n in self.nodes {
            let s = &mut out[n.level as usize];
            s.nodes += 1;
            s.splats += u64::from(n.splat_count);
            s.error_min = s.error_min.min(n.geometric_error);
            s.error_max = s.error_max.max(n.geometric_error);
        }
        out
    }
}
