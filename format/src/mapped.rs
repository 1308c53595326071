//! [`MappedSplatFile`]: an opened `.osplat` file, its mapping and its validated
//! layout kept together, so a file is validated once per opening by construction.

use crate::mmap::MappedFile;
use crate::{Attribute, DecodedNode, FormatError, Layout, NodeRecord, SplatFile, SplatRecord};
use std::ops::Range;
use std::path::Path;

/// A memory-mapped `.osplat` file ([`MappedFile`], with its `SIGBUS` handling)
/// and the [`Layout`] validated from its bytes when it was opened.
///
/// Everything a reader needs comes from it without computing an offset: the
/// node table, each node's block range, records and attribute records, and the
/// per-node checks. [`file`](Self::file) gives the whole [`SplatFile`] view, in
/// O(1). It is `Send + Sync`: share it in an `Arc` between a render thread and
/// a loader thread.
///
/// The bytes are the file's as long as nobody changes it while it is mapped:
/// a file truncated meanwhile reads as zeros past its new end (the checksums of
/// [`check_node`](Self::check_node) fail) and [`check_intact`](Self::check_intact)
/// says so; the layout (every range) stays the one validated, so no read goes
/// outside the mapping.
pub struct MappedSplatFile {
    map: MappedFile,
    layout: Layout,
}

impl std::fmt::Debug for MappedSplatFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MappedSplatFile")
            .field("path", &self.map.path())
            .field("layout", &self.layout)
            .finish()
    }
}

impl MappedSplatFile {
    /// Map `path` and validate it ([`Layout::validate`]). Errors from the
    /// validation carry no path (callers name the file, as for [`SplatFile::parse`]);
    /// a file that shrank while it was validated is [`FormatError::Shrunk`].
    pub fn open(path: &Path) -> Result<Self, FormatError> {
        Self::new(MappedFile::open(path)?)
    }

    /// Validate the file of `map`.
    pub fn new(map: MappedFile) -> Result<Self, FormatError> {
        let validated = Layout::validate(map.bytes());
        // A file truncated meanwhile read zeros: that is the error, whatever the
        // validation made of them.
        map.check_intact()?;
        Ok(Self {
            layout: validated?,
            map,
        })
    }

    /// The view of the whole file (O(1)).
    pub fn file(&self) -> SplatFile<'_> {
        SplatFile::over(self.map.bytes(), std::borrow::Cow::Borrowed(&self.layout))
    }
    /// The validated layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    /// The mapping.
    pub fn mapping(&self) -> &MappedFile {
        &self.map
    }
    /// The path that was opened.
    pub fn path(&self) -> &Path {
        self.map.path()
    }
    /// The mapped bytes.
    pub fn bytes(&self) -> &[u8] {
        self.map.bytes()
    }
    /// Whether the bytes read so far are still the file's
    /// ([`MappedFile::check_intact`]): call it after reading, before trusting.
    pub fn check_intact(&self) -> Result<(), FormatError> {
        self.map.check_intact()
    }
    /// The node table, in file order (root first), in place in the mapping.
    pub fn nodes(&self) -> &[NodeRecord] {
        self.file().nodes()
    }
    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.layout.node_count()
    }
    /// Splats in node `i`, as validated (the layout's, so it always matches
    /// the lengths of [`node_records`](Self::node_records) and
    /// [`node_attribute_bytes`](Self::node_attribute_bytes), even if the mapped
    /// node table changed since).
    pub fn node_splats(&self, i: usize) -> usize {
        self.layout.block_splats(i)
    }
    /// The byte range of node `i`'s data block in the file.
    pub fn node_block_range(&self, i: usize) -> Range<usize> {
        self.layout.block_range(i)
    }
    /// Node `i`'s whole data block: its splat records, then its attribute records.
    pub fn node_block(&self, i: usize) -> &[u8] {
        &self.map.bytes()[self.layout.block_range(i)]
    }
    /// Node `i`'s splat records as bytes (what a player uploads).
    pub fn node_record_bytes(&self, i: usize) -> &[u8] {
        self.file().node_record_bytes(i)
    }
    /// Node `i`'s splat records.
    pub fn node_records(&self, i: usize) -> &[SplatRecord] {
        self.file().node_records(i)
    }
    /// Node `i`'s attribute records ([`attribute_stride`](Self::attribute_stride) bytes a splat).
    pub fn node_attribute_bytes(&self, i: usize) -> &[u8] {
        self.file().node_attribute_bytes(i)
    }
    /// Declared attributes.
    pub fn attributes(&self) -> &[Attribute] {
        self.layout.attributes()
    }
    /// Bytes of one splat's attribute record.
    pub fn attribute_stride(&self) -> usize {
        self.layout.header().attribute_stride
    }
    /// [`SplatFile::node_decoded`]: node `i`'s records and attribute records,
    /// whatever its encoding (borrowed for a raw node, decoded for a packed one).
    pub fn node_decoded(&self, i: usize) -> Result<DecodedNode<'_>, FormatError> {
        self.file().node_decoded(i)
    }
    /// [`SplatFile::checked_node`]: [`check_node`](Self::check_node), then the
    /// node's records and attribute records.
    pub fn checked_node(&self, i: usize) -> Result<DecodedNode<'_>, FormatError> {
        self.file().checked_node(i)
    }
    /// Whether node `i` is packed.
    pub fn is_packed(&self, i: usize) -> bool {
        self.layout.is_packed(i)
    }
    /// [`SplatFile::check_node`]: node `i`'s checksum and scales, at memory speed.
    pub fn check_node(&self, i: usize) -> Result<(), FormatError> {
        self.file().check_node(i)
    }
    /// [`SplatFile::verify_node`]: node `i` in full (checksum, finite fields, bounds).
    pub fn verify_node(&self, i: usize) -> Result<(), FormatError> {
        self.file().verify_node(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_can_be_shared_between_threads() {
        fn shared<T: Send + Sync>() {}
        shared::<MappedSplatFile>();
        shared::<std::sync::Arc<MappedSplatFile>>();
    }
}
