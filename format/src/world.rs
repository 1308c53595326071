//! Reading a file by name as the tools do ([`open_file`], [`FileError`]: the
//! messages `octabake info/verify/export` and the Python bindings print), and a
//! node's splats decoded into world-coordinate columns ([`SplatFile::decode_world`],
//! [`SplatFile::attribute_column`]: what the Python bindings' `read` fills numpy
//! arrays with, in place).

use crate::mmap::MappedFile;
use crate::{Attribute, FormatError, MappedSplatFile, SplatFile, VERTS_PER_SPLAT};
use std::path::{Path, PathBuf};

/// An error reading a named `.osplat` file, worded as the tools report it: what was
/// being done and the file, with the format's error as its [`source`](std::error::Error::source).
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be opened or mapped.
    #[error("opening {}", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: FormatError,
    },
    /// The file's structure is invalid ([`crate::Layout::validate`]).
    #[error("{}: not a valid .osplat file", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The first error in file order.
        source: FormatError,
    },
    /// A section (metadata, tables) does not match its checksum.
    #[error("{}: corrupted", path.display())]
    Sections {
        /// The file.
        path: PathBuf,
        /// The first bad section.
        source: FormatError,
    },
    /// A node's data is damaged.
    #[error("{}: corrupted: node {node} (level {level}, splats {first_splat}..{end_splat})", path.display())]
    Node {
        /// The file.
        path: PathBuf,
        /// The node's index.
        node: usize,
        /// Its level.
        level: u8,
        /// Its first splat.
        first_splat: u64,
        /// One past its last splat.
        end_splat: u64,
        /// What is wrong with it.
        source: FormatError,
    },
    /// The file shrank while it was read (its pages past the new end read as zeros).
    #[error(transparent)]
    Shrunk(FormatError),
}

impl FileError {
    /// Node `i` of `f` (the file `path`) failed `source`.
    pub fn node(path: &Path, f: &SplatFile<'_>, i: usize, source: FormatError) -> Self {
        let n = &f.nodes()[i];
        Self::Node {
            path: path.to_path_buf(),
            node: i,
            level: n.level,
            first_splat: n.first_splat,
            end_splat: n.first_splat + u64::from(n.splat_count),
            source,
        }
    }
}

/// An error and its causes as the tools print them: the error, then each cause
/// that its parent's message does not already quote, as `\n  caused by: …`.
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut msg = e.to_string();
    let mut last = msg.clone();
    let mut cause = e.source();
    while let Some(c) = cause {
        let s = c.to_string();
        if !last.contains(&s) {
            msg += &format!("\n  caused by: {s}");
        }
        last = s;
        cause = c.source();
    }
    msg
}

/// Open `path` as the tools do: mapped ([`FileError::Open`]), validated
/// ([`FileError::Invalid`]) and its sections checked against their checksums
/// ([`FileError::Sections`]); a file that shrank meanwhile is [`FileError::Shrunk`].
pub fn open_file(path: &Path) -> Result<MappedSplatFile, FileError> {
    let map = MappedFile::open(path).map_err(|source| FileError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let f = MappedSplatFile::new(map).map_err(|source| match source {
        FormatError::Shrunk { .. } => FileError::Shrunk(source),
        source => FileError::Invalid {
            path: path.to_path_buf(),
            source,
        },
    })?;
    let sections = f.file().verify_sections();
    f.check_intact().map_err(FileError::Shrunk)?;
    sections.map_err(|source| FileError::Sections {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(f)
}

/// Caller-provided columns for one node's splats, each as long as the node has
/// splats: world coordinates (origin + local, in f64) and unit normals.
pub struct WorldColumns<'o> {
    /// Splat centres (vertex 0).
    pub centers: &'o mut [[f64; 3]],
    /// Splat normals (the centre's vertex normal).
    pub normals: &'o mut [[f32; 3]],
    /// The 9 vertices of each octagon ([`crate::Splat::vertices`]), when wanted.
    pub vertices: Option<&'o mut [[[f64; 3]; VERTS_PER_SPLAT]]>,
    /// The 9 vertex normals of each octagon, when wanted.
    pub vertex_normals: Option<&'o mut [[[f32; 3]; VERTS_PER_SPLAT]]>,
}

impl SplatFile<'_> {
    /// Check node `i` ([`SplatFile::check_node`]: its checksum and scales), then decode
    /// its splats into `out` in world coordinates (what `octabake export` writes).
    /// Nothing is written into `out` when the check fails.
    ///
    /// # Panics
    /// When a column's length is not the node's splat count (a caller's bug).
    pub fn decode_world(&self, i: usize, out: WorldColumns<'_>) -> Result<(), FormatError> {
        // Raw or packed: the records as a player uploads them, checked first.
        let decoded = self.checked_node(i)?;
        let n = self.layout().block_splats(i);
        let lengths_ok = out.centers.len() == n
            && out.normals.len() == n
            && out.vertices.as_ref().is_none_or(|v| v.len() == n)
            && out.vertex_normals.as_ref().is_none_or(|v| v.len() == n);
        assert!(
            lengths_ok,
            "decode_world: columns of node {i} must hold {n} splats"
        );
        let origin = self.origin();
        let world = |p: [f32; 3]| [0, 1, 2].map(|a| origin[a] + f64::from(p[a]));
        let rec = self.nodes()[i];
        let WorldColumns {
            centers,
            normals,
            mut vertices,
            mut vertex_normals,
        } = out;
        if vertices.is_none() && vertex_normals.is_none() {
            // The centres and normals alone: without the full decode.
            for (j, r) in decoded.records.iter().enumerate() {
                let (c, n) = r.decode_centre_normal(rec.quant_min, rec.quant_max);
                centers[j] = world(c);
                normals[j] = n;
            }
            return Ok(());
        }
        let splats = decoded
            .records
            .iter()
            .map(|r| r.decode(rec.quant_min, rec.quant_max));
        for (j, s) in splats.enumerate() {
            centers[j] = world(s.centre);
            normals[j] = s.normals[0];
            if let Some(v) = vertices.as_deref_mut() {
                v[j] = s.vertices().map(world);
            }
            if let Some(vn) = vertex_normals.as_deref_mut() {
                vn[j] = s.normals;
            }
        }
        Ok(())
    }

    /// Attribute `a` of node `i`'s splats, one after the other (`a.size()` bytes a
    /// splat) into `out` (the column; the node's data is checked by
    /// [`decode_world`](Self::decode_world) or [`check_node`](Self::check_node)).
    /// A packed node is decoded ([`node_decoded`](Self::node_decoded)); its error
    /// is returned and nothing is written.
    ///
    /// # Panics
    /// When `out` is not `a.size()` bytes for each of the node's splats.
    pub fn attribute_column(
        &self,
        i: usize,
        a: &Attribute,
        out: &mut [u8],
    ) -> Result<(), FormatError> {
        let size = a.size();
        let stride = self.attribute_stride();
        assert_eq!(out.len(), size * self.layout().block_splats(i));
        let decoded = self.node_decoded(i)?;
        let bytes = &decoded.attributes[..];
        for (dst, rec) in out.chunks_exact_mut(size).zip(bytes.chunks_exact(stride)) {
            dst.copy_from_slice(&rec[a.offset..a.offset + size]);
        }
        Ok(())
    }
}
