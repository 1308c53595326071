//! Streaming, atomic, deterministic writer.

use crate::atomic::AtomicFile;
use crate::spec::{
    FLAG_COLOR_PER_SPLAT, FLAG_COLOR_PER_VERTEX, HEADER_BYTES, MAGIC, SECTION_CHUNK_TABLE,
    SECTION_COLORS, SECTION_ENTRY_BYTES, SECTION_METADATA, SECTION_VERTICES, VERSION_MAJOR,
    VERSION_MINOR, align_up, header_checksum,
};
use crate::{ChunkRecord, ColorMode, FormatError, SPLAT_BYTES, Splat, VERTS_PER_SPLAT, Vertex};
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use xxhash_rust::xxh3::{Xxh3, xxh3_64};

/// Options of a file being written.
#[derive(Clone, Debug)]
pub struct WriterOptions {
    /// Maximum splats per chunk (default 4096).
    pub chunk_size: u32,
    /// f64 origin of the local frame (world = origin + local).
    pub origin: [f64; 3],
    /// Colour stream to write.
    pub color_mode: ColorMode,
}

impl Default for WriterOptions {
    fn default() -> Self {
        Self {
            chunk_size: 4096,
            origin: [0.0; 3],
            color_mode: ColorMode::None,
        }
    }
}

/// What a finished write produced.
#[derive(Clone, Debug)]
pub struct WriteSummary {
    /// Final path.
    pub path: PathBuf,
    /// Total file size in bytes.
    pub file_bytes: u64,
    /// Splats written.
    pub splat_count: u64,
    /// Chunks written.
    pub chunk_count: u64,
}

/// Streaming writer: memory bounded by one chunk (plus the 64-byte chunk
/// table entries, one per chunk). Writes to a temporary file beside `path`;
/// `finish` fsyncs and renames. Dropping without `finish` removes the
/// temporary file. The same splats, colours, options and metadata always
/// give the same bytes.
///
/// Colours (when the colour mode has them) are spilled to an anonymous
/// temporary file in the same directory while the vertex section streams,
/// and copied behind it by `finish`.
pub struct SplatWriter {
    out: AtomicFile,
    options: WriterOptions,
    color_spill: Option<BufWriter<File>>,
    pending: Vec<Splat>,
    pending_colors: Vec<[u8; 4]>,
    pending_bounds: Option<([f32; 3], [f32; 3])>,
    chunks: Vec<ChunkRecord>,
    flushed_splats: u64,
    vertex_offset: u64,
    vertex_bytes: u64,
    color_bytes: u64,
    scratch: Vec<Vertex>,
    section_count: u32,
}

fn section_count(mode: ColorMode) -> u32 {
    if mode == ColorMode::None { 3 } else { 4 }
}

fn union(a: ([f32; 3], [f32; 3]), b: ([f32; 3], [f32; 3])) -> ([f32; 3], [f32; 3]) {
    (
        [0, 1, 2].map(|i| a.0[i].min(b.0[i])),
        [0, 1, 2].map(|i| a.1[i].max(b.1[i])),
    )
}

impl SplatWriter {
    /// Start writing `path`.
    pub fn create(path: &Path, options: WriterOptions) -> Result<Self, FormatError> {
        if options.chunk_size == 0 {
            return Err(FormatError::InvalidOptions {
                reason: "chunk_size must be at least 1".into(),
            });
        }
        if options.origin.iter().any(|c| !c.is_finite()) {
            return Err(FormatError::InvalidOptions {
                reason: format!("origin {:?} is not finite", options.origin),
            });
        }
        let mut out = AtomicFile::create(path)?;
        let sections = section_count(options.color_mode);
        let table_end = (HEADER_BYTES + sections as usize * SECTION_ENTRY_BYTES) as u64;
        let vertex_offset = align_up(table_end).unwrap_or(table_end);
        // Placeholder for the header, section table and padding; rewritten by `finish`.
        out.write_all(&vec![0u8; vertex_offset as usize])
            .map_err(|e| out.error(e))?;
        let color_spill = if options.color_mode == ColorMode::None {
            None
        } else {
            let dir = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            let f = tempfile::tempfile_in(dir).map_err(|e| out.error(e))?;
            Some(BufWriter::with_capacity(1 << 20, f))
        };
        let cap = options.chunk_size.min(1 << 16) as usize;
        Ok(Self {
            out,
            color_spill,
            pending: Vec::with_capacity(cap),
            pending_colors: Vec::with_capacity(cap * options.color_mode.colors_per_splat()),
            pending_bounds: None,
            chunks: Vec::new(),
            flushed_splats: 0,
            vertex_offset,
            vertex_bytes: 0,
            color_bytes: 0,
            scratch: Vec::with_capacity(cap * VERTS_PER_SPLAT),
            section_count: sections,
            options,
        })
    }

    /// Splats accepted so far.
    pub fn splat_count(&self) -> u64 {
        self.flushed_splats + self.pending.len() as u64
    }

    /// Append one splat; `colors` must match the colour mode
    /// (1 entry per splat for `PerSplat`, 9 for `PerVertex`, empty for `None`).
    ///
    /// A splat with a NaN/infinite position or normal, a zero normal, the
    /// wrong number of colours, or one that would make its chunk's extent
    /// overflow f32 is rejected with an error and not written; the writer
    /// stays usable.
    pub fn push(&mut self, splat: &Splat, colors: &[[u8; 4]]) -> Result<(), FormatError> {
        let index = self.splat_count();
        let mode = self.options.color_mode;
        if colors.len() != mode.colors_per_splat() {
            return Err(FormatError::ColorCount {
                splat: index,
                mode,
                expected: mode.colors_per_splat(),
                got: colors.len(),
            });
        }
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for v in 0..VERTS_PER_SPLAT {
            let p = splat.positions[v];
            if p.iter().any(|c| !c.is_finite()) {
                return Err(FormatError::NonFinite {
                    splat: index,
                    vertex: v,
                    what: "position",
                    value: p,
                });
            }
            let n = splat.normals[v];
            if n.iter().any(|c| !c.is_finite()) {
                return Err(FormatError::NonFinite {
                    splat: index,
                    vertex: v,
                    what: "normal",
                    value: n,
                });
            }
            if n.iter().all(|&c| c == 0.0) {
                return Err(FormatError::ZeroNormal {
                    splat: index,
                    vertex: v,
                });
            }
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let bounds = match self.pending_bounds {
            Some(b) => union(b, (lo, hi)),
            None => (lo, hi),
        };
        if (0..3).any(|a| !(bounds.1[a] - bounds.0[a]).is_finite()) {
            return Err(FormatError::BoundsOverflow {
                chunk: self.chunks.len(),
                min: bounds.0,
                max: bounds.1,
            });
        }
        self.pending_bounds = Some(bounds);
        self.pending.push(*splat);
        self.pending_colors.extend_from_slice(colors);
        if self.pending.len() >= self.options.chunk_size as usize {
            self.flush_chunk()?;
        }
        Ok(())
    }

    fn flush_chunk(&mut self) -> Result<(), FormatError> {
        let Some((min, max)) = self.pending_bounds.take() else {
            return Ok(());
        };
        self.scratch.clear();
        for s in &self.pending {
            for v in 0..VERTS_PER_SPLAT {
                self.scratch
                    .push(Vertex::encode(s.positions[v], s.normals[v], min, max));
            }
        }
        let vbytes: &[u8] = bytemuck::cast_slice(&self.scratch);
        let cbytes: &[u8] = bytemuck::cast_slice(&self.pending_colors);
        let mut h = Xxh3::new();
        h.update(vbytes);
        h.update(cbytes);
        let count = self.pending.len() as u64;
        self.chunks.push(ChunkRecord {
            bounds_min: min,
            splat_count: count as u32,
            bounds_max: max,
            reserved0: 0,
            first_splat: self.flushed_splats,
            vertex_offset: self.vertex_offset + self.flushed_splats * SPLAT_BYTES as u64,
            checksum: h.digest(),
            reserved1: 0,
        });
        if let Err(e) = self.out.write_all(vbytes) {
            return Err(self.out.error(e));
        }
        if let Some(spill) = &mut self.color_spill
            && let Err(e) = spill.write_all(cbytes)
        {
            return Err(self.out.error(e));
        }
        self.vertex_bytes += vbytes.len() as u64;
        self.color_bytes += cbytes.len() as u64;
        self.flushed_splats += count;
        self.pending.clear();
        self.pending_colors.clear();
        Ok(())
    }

    /// Write the chunk table and the metadata JSON, fsync, rename into place.
    ///
    /// `metadata_json` must be a JSON object (tool version, sources, counts,
    /// bake parameters); anything else is an [`FormatError::InvalidMetadata`].
    pub fn finish(mut self, metadata_json: &str) -> Result<WriteSummary, FormatError> {
        match serde_json::from_str::<serde_json::Value>(metadata_json) {
            Ok(serde_json::Value::Object(_)) => {}
            Ok(_) => {
                return Err(FormatError::InvalidMetadata {
                    reason: "metadata must be a JSON object".into(),
                });
            }
            Err(e) => {
                return Err(FormatError::InvalidMetadata {
                    reason: format!("not valid JSON: {e}"),
                });
            }
        }
        self.flush_chunk()?;
        let r = self.write_tail(metadata_json);
        let file_len = r.map_err(|e| self.out.error(e))?;
        let summary = WriteSummary {
            path: self.out.path().to_path_buf(),
            file_bytes: file_len,
            splat_count: self.flushed_splats,
            chunk_count: self.chunks.len() as u64,
        };
        let committed = self.out.commit()?;
        debug_assert_eq!(committed, file_len);
        Ok(summary)
    }

    /// Everything after the vertex section, then the header; returns the file length.
    fn write_tail(&mut self, metadata: &str) -> io::Result<u64> {
        let mut pos = self.vertex_offset + self.vertex_bytes;
        // (kind, offset, length, checksum) in file order.
        let mut sections: Vec<(u32, u64, u64, u64)> =
            vec![(SECTION_VERTICES, self.vertex_offset, self.vertex_bytes, 0)];
        let pad_to_align = |out: &mut AtomicFile, pos: &mut u64| -> io::Result<()> {
            let aligned = align_up(*pos).ok_or_else(|| io::Error::other("file too large"))?;
            out.write_all(&vec![0u8; (aligned - *pos) as usize])?;
            *pos = aligned;
            Ok(())
        };
        if let Some(spill) = self.color_spill.take() {
            pad_to_align(&mut self.out, &mut pos)?;
            let mut f = spill.into_inner().map_err(|e| e.into_error())?;
            f.seek(SeekFrom::Start(0))?;
            let copied = io::copy(&mut f, &mut self.out)?;
            if copied != self.color_bytes {
                return Err(io::Error::other(format!(
                    "colour spill file: copied {copied} bytes, expected {}",
                    self.color_bytes
                )));
            }
            sections.push((SECTION_COLORS, pos, copied, 0));
            pos += copied;
        }
        pad_to_align(&mut self.out, &mut pos)?;
        let table: &[u8] = bytemuck::cast_slice(&self.chunks);
        self.out.write_all(table)?;
        sections.push((SECTION_CHUNK_TABLE, pos, table.len() as u64, xxh3_64(table)));
        pos += table.len() as u64;
        pad_to_align(&mut self.out, &mut pos)?;
        let meta = metadata.as_bytes();
        self.out.write_all(meta)?;
        sections.push((SECTION_METADATA, pos, meta.len() as u64, xxh3_64(meta)));
        pos += meta.len() as u64;
        let file_len = pos;
        debug_assert_eq!(sections.len() as u32, self.section_count);

        let bounds = self
            .chunks
            .iter()
            .map(|c| (c.bounds_min, c.bounds_max))
            .reduce(union)
            .unwrap_or(([0.0; 3], [0.0; 3]));
        let flags = match self.options.color_mode {
            ColorMode::None => 0,
            ColorMode::PerSplat => FLAG_COLOR_PER_SPLAT,
            ColorMode::PerVertex => FLAG_COLOR_PER_VERTEX,
        };
        let table_end = HEADER_BYTES + sections.len() * SECTION_ENTRY_BYTES;
        let mut head = vec![0u8; table_end];
        head[0..8].copy_from_slice(&MAGIC);
        head[8..10].copy_from_slice(&VERSION_MAJOR.to_le_bytes());
        head[10..12].copy_from_slice(&VERSION_MINOR.to_le_bytes());
        head[12..16].copy_from_slice(&(HEADER_BYTES as u32).to_le_bytes());
        head[16..20].copy_from_slice(&flags.to_le_bytes());
        head[20..24].copy_from_slice(&(sections.len() as u32).to_le_bytes());
        head[24..32].copy_from_slice(&file_len.to_le_bytes());
        head[32..40].copy_from_slice(&self.flushed_splats.to_le_bytes());
        head[40..48].copy_from_slice(&(self.chunks.len() as u64).to_le_bytes());
        head[48..52].copy_from_slice(&self.options.chunk_size.to_le_bytes());
        // 52..56 reserved.
        for a in 0..3 {
            let o = 56 + 8 * a;
            head[o..o + 8].copy_from_slice(&self.options.origin[a].to_le_bytes());
            let o = 80 + 4 * a;
            head[o..o + 4].copy_from_slice(&bounds.0[a].to_le_bytes());
            let o = 92 + 4 * a;
            head[o..o + 4].copy_from_slice(&bounds.1[a].to_le_bytes());
        }
        // 104..120 reserved.
        for (i, &(kind, off, len, sum)) in sections.iter().enumerate() {
            let o = HEADER_BYTES + i * SECTION_ENTRY_BYTES;
            head[o..o + 4].copy_from_slice(&kind.to_le_bytes());
            // o+4..o+8 reserved.
            head[o + 8..o + 16].copy_from_slice(&off.to_le_bytes());
            head[o + 16..o + 24].copy_from_slice(&len.to_le_bytes());
            head[o + 24..o + 32].copy_from_slice(&sum.to_le_bytes());
        }
        let sum = header_checksum(&head, table_end);
        head[120..128].copy_from_slice(&sum.to_le_bytes());
        self.out.seek(SeekFrom::Start(0))?;
        self.out.write_all(&head)?;
        self.out.flush()?;
        Ok(file_len)
    }
}
