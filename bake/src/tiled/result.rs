//! The tile result file: what `octabake tile` writes and `merge` reads. Its
//! sections (the splat rows of every node, the orientation votes grouped by owner
//! tile, the points handed up to the merge's levels) are followed by a JSON footer,
//! the footer's length and xxh3-64, and the marker [`MAGIC`]. The footer holds an
//! xxh3-64 per node, per vote range and of the handed-up points, each checked before
//! the rows are used ([`read_rows`], [`verify_result`]).

use super::TiledError;
use crate::summary::FitCounts;
use bytemuck::{Pod, Zeroable};
use octasplat_format::Splat;
use serde::{Deserialize, Serialize};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

/// `kind` of a tile result's footer.
pub(crate) const TILE_KIND: &str = "octabake-tile";
/// Layout of a tile result, in its footer (`layout`; absent, 1, before votes were
/// grouped by owner tile). A result of another layout is not this version's: `tile`
/// bakes it again and `merge` counts it as not baked, never reads it.
pub(crate) const TILE_LAYOUT: u32 = 3;
/// The last 8 bytes of a tile result (layout 3: after the footer's length, its xxh3-64).
pub(crate) const MAGIC: &[u8; 8] = b"OCTATIL3";
/// The last 8 bytes of a tile result of layout 1 or 2.
const OLD_MAGIC: &[u8; 8] = b"OCTATILE";
/// Largest footer read (bytes): far above a tile's node list.
const FOOTER_MAX: u64 = 1 << 30;

/// A splat as stored in a tile result: the unquantized octagon and its point.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct SplatRow {
    /// [`Splat`] as 51 floats (centre, frame, ω, lifts, normals).
    pub s: [f32; 51],
    /// The tile-local component of the point (dense index).
    pub comp: u32,
    /// Colour.
    pub rgba: [u8; 4],
    /// Intensity.
    pub intensity: u16,
    /// Classification.
    pub class: u8,
    /// Return number.
    pub ret: u8,
    /// Global point id.
    pub id: u64,
}
const _: () = assert!(std::mem::size_of::<SplatRow>() == 224);

/// A halo point whose frame this tile computed exactly: its oriented normal here.
/// The vote section is sorted by (owner tile, id), with each owner's rows named by
/// [`Footer::vote_owners`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct VoteRow {
    /// Global point id.
    pub id: u64,
    /// Oriented normal in this tile.
    pub n: [f32; 3],
    /// Tile-local component (dense index).
    pub comp: u32,
}

/// A point of the levels the merge bakes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct TopRow {
    /// Local position.
    pub pos: [f32; 3],
    /// Its level-0 splat's centre normal (tile orientation).
    pub refn: [f32; 3],
    /// Tile-local component.
    pub comp: u32,
    /// Colour.
    pub rgba: [u8; 4],
    /// Intensity.
    pub intensity: u16,
    /// Classification.
    pub class: u8,
    /// Return number.
    pub ret: u8,
    /// Zero.
    pub pad: u32,
    /// Global point id.
    pub id: u64,
}
const _: () = assert!(std::mem::size_of::<TopRow>() == 48);

pub(crate) fn splat_to_row(s: &Splat) -> [f32; 51] {
    let mut o = [0f32; 51];
    o[0..3].copy_from_slice(&s.centre);
    for a in 0..3 {
        o[3 + 3 * a..6 + 3 * a].copy_from_slice(&s.frame[a]);
    }
    o[12..16].copy_from_slice(&s.omega);
    o[16..24].copy_from_slice(&s.lift);
    for v in 0..9 {
        o[24 + 3 * v..27 + 3 * v].copy_from_slice(&s.normals[v]);
    }
    o
}

pub(crate) fn row_to_splat(o: &[f32; 51]) -> Splat {
    let v3 = |i: usize| [o[i], o[i + 1], o[i + 2]];
    let mut s = Splat {
        centre: v3(0),
        frame: [v3(3), v3(6), v3(9)],
        ..Splat::default()
    };
    s.omega.copy_from_slice(&o[12..16]);
    s.lift.copy_from_slice(&o[16..24]);
    for v in 0..9 {
        s.normals[v] = v3(24 + 3 * v);
    }
    s
}

/// A node of a tile's hierarchy.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct NodeRec {
    pub level: u8,
    pub geometric_error: f32,
    /// Its splats: rows `start..start + len` of the splat section.
    pub start: u64,
    pub len: u64,
    /// Children: indices into the tile's node list.
    pub children: Vec<u32>,
    /// xxh3-64 of its rows.
    pub xxh3: u64,
}

/// A node of the tile's top level (`merge_level − 1`), with the points it hands up.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct TopNode {
    pub node: u32,
    pub prefix: u64,
    pub depth: u8,
    /// Its points for the merge: rows `start..start + len` of the top section.
    pub start: u64,
    pub len: u64,
}

/// The highest point of a tile-local component.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub(crate) struct Seed {
    pub z: f32,
    pub id: u64,
    /// z of its oriented normal in this tile.
    pub nz: f32,
}

/// The cheapest k-NN edge between two touching pieces of a tile: its MST cost
/// (`1 − |nᵢ·nⱼ|`, 1 for a degenerate end) and whether its ends' oriented normals agree.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub(crate) struct Link {
    pub a: u32,
    pub b: u32,
    pub cost: f32,
    pub agree: bool,
}

/// The votes of a tile about the points of one other tile (their owner):
/// rows `start..start + len` of the vote section.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct VoteRange {
    pub owner: u32,
    pub start: u64,
    pub len: u64,
    /// xxh3-64 of its rows.
    pub xxh3: u64,
}

/// Counts of one tile's own points.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct TileCounts {
    pub points: u64,
    pub duplicates_merged: u64,
    pub outliers: u64,
    pub degenerate_collinear: u64,
    pub degenerate_coincident: u64,
    pub nonfinite_repaired: u64,
    pub used: u64,
    pub coarse_splats: u64,
}

impl TileCounts {
    /// Add another tile's counts.
    pub fn add(&mut self, o: &TileCounts) {
        crate::summary::add_fields!(self, o; points, duplicates_merged, outliers,
            degenerate_collinear, degenerate_coincident, nonfinite_repaired, used, coarse_splats);
    }
}

/// The footer of a tile result (JSON), followed by its length (u64 LE) and [`MAGIC`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct Footer {
    pub kind: String,
    /// [`TILE_LAYOUT`].
    #[serde(default = "layout_1")]
    pub layout: u32,
    pub manifest: u64,
    pub index: usize,
    pub nodes: Vec<NodeRec>,
    pub top_nodes: Vec<TopNode>,
    /// Per tile-local component: its highest own point (`None` for halo-only ones).
    pub seeds: Vec<Option<Seed>>,
    /// MST orientation: the cheapest edge between each pair of touching pieces.
    #[serde(default)]
    pub links: Vec<Link>,
    /// Section byte offsets and row counts.
    pub splats_at: u64,
    pub splats: u64,
    pub votes_at: u64,
    pub votes: u64,
    /// The vote section per owner tile, in owner order (layout 2).
    #[serde(default)]
    pub vote_owners: Vec<VoteRange>,
    pub top_at: u64,
    pub top: u64,
    /// xxh3-64 of the top section.
    pub top_xxh3: u64,
    pub counts: TileCounts,
    pub fit: FitCounts,
    /// Halo width used per level (local units), and halo points per level.
    pub widths: Vec<f64>,
    pub halo: Vec<u64>,
    /// The tile's stage timings.
    pub seconds: TileSeconds,
}

/// Seconds a tile spent per stage (in its footer as an array in this order). With
/// MST orientation the MST runs beside the level-0 fit: `orientation` is the pieces
/// plus the MST's own time, `fit` the wall time of both together, so the two overlap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(from = "[f64; 6]", into = "[f64; 6]")]
pub(crate) struct TileSeconds {
    /// Gathering: reading the tile's points and its halo.
    pub read: f64,
    /// k-NN (of every halo tried), exactness, outliers.
    pub neighbours: f64,
    /// Covariance frames.
    pub normals: f64,
    /// Pieces, the level-0 leaves and the MST.
    pub orientation: f64,
    /// The level-0 fit, its signs, seeds, links and votes.
    pub fit: f64,
    /// The coarse levels inside the tile.
    pub coarse: f64,
}

impl TileSeconds {
    /// The stage names, in footer order (the summary prints them so).
    pub const NAMES: [&'static str; 6] = [
        "tile read",
        "neighbours",
        "normals",
        "orientation",
        "fit",
        "coarse",
    ];

    /// Each stage with its name, in footer order.
    pub fn named(&self) -> [(&'static str, f64); 6] {
        let s: [f64; 6] = (*self).into();
        std::array::from_fn(|i| (Self::NAMES[i], s[i]))
    }

    /// The sum of two tiles' timings, stage by stage.
    pub fn add(&mut self, o: &TileSeconds) {
        let (a, b): ([f64; 6], [f64; 6]) = ((*self).into(), (*o).into());
        *self = std::array::from_fn(|i| a[i] + b[i]).into();
    }
}

impl From<[f64; 6]> for TileSeconds {
    fn from(s: [f64; 6]) -> Self {
        let [read, neighbours, normals, orientation, fit, coarse] = s;
        Self {
            read,
            neighbours,
            normals,
            orientation,
            fit,
            coarse,
        }
    }
}

impl From<TileSeconds> for [f64; 6] {
    fn from(s: TileSeconds) -> Self {
        [
            s.read,
            s.neighbours,
            s.normals,
            s.orientation,
            s.fit,
            s.coarse,
        ]
    }
}

fn layout_1() -> u32 {
    1
}

/// Read and check a tile result's footer: its end marker, length and checksum, and
/// every offset, count and index in it against the file and each other (the rows'
/// own checksums are checked as they are read, [`read_rows`]).
pub(crate) fn read_footer(path: &Path) -> Result<Footer, TiledError> {
    let bad = |reason: String| TiledError::BadResult {
        path: path.to_path_buf(),
        reason,
    };
    let io = |e| TiledError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let mut f = super::fs::open_regular(path)?;
    let len = f.metadata().map_err(io)?.len();
    if len < 24 {
        return Err(bad("too short".into()));
    }
    let mut tail = [0u8; 24];
    f.seek(SeekFrom::Start(len - 24)).map_err(io)?;
    f.read_exact(&mut tail).map_err(io)?;
    if &tail[16..] != MAGIC {
        if &tail[16..] == OLD_MAGIC {
            // Layouts 1 and 2 ended in the footer's length and this marker.
            return Err(TiledError::OtherLayout {
                path: path.to_path_buf(),
                layout: 2,
            });
        }
        return Err(bad("no end marker (an interrupted write?)".into()));
    }
    let flen = u64::from_le_bytes(tail[..8].try_into().expect("8 bytes"));
    let fsum = u64::from_le_bytes(tail[8..16].try_into().expect("8 bytes"));
    if flen > len - 24 || flen > FOOTER_MAX {
        return Err(bad("footer length out of range".into()));
    }
    let mut text = vec![0u8; flen as usize];
    f.seek(SeekFrom::Start(len - 24 - flen)).map_err(io)?;
    f.read_exact(&mut text).map_err(io)?;
    if xxhash_rust::xxh3::xxh3_64(&text) != fsum {
        return Err(bad("the footer's checksum does not match".into()));
    }
    // Kind and layout first: a result of another layout is refused, not misread.
    #[derive(Deserialize)]
    struct Head {
        kind: String,
        #[serde(default = "layout_1")]
        layout: u32,
    }
    let head: Head = serde_json::from_slice(&text).map_err(|e| bad(format!("footer: {e}")))?;
    if head.kind != TILE_KIND {
        return Err(bad("not a tile result".into()));
    }
    if head.layout != TILE_LAYOUT {
        return Err(TiledError::OtherLayout {
            path: path.to_path_buf(),
            layout: head.layout,
        });
    }
    let footer: Footer = serde_json::from_slice(&text).map_err(|e| bad(format!("footer: {e}")))?;
    let end = |at: u64, n: u64, size: u64| at.checked_add(n.checked_mul(size)?);
    let body = len - 24 - flen;
    for (at, n, size) in [
        (footer.splats_at, footer.splats, 224),
        (footer.votes_at, footer.votes, 24),
        (footer.top_at, footer.top, 48),
    ] {
        if end(at, n, size).is_none_or(|e| e > body) {
            return Err(bad("a section lies outside the file".into()));
        }
    }
    // The owner ranges tile the vote section, owners strictly increasing.
    let mut next = 0u64;
    for (i, r) in footer.vote_owners.iter().enumerate() {
        let ordered = i == 0 || footer.vote_owners[i - 1].owner < r.owner;
        if !ordered || r.start != next || r.len == 0 || r.owner as usize == footer.index {
            return Err(bad("vote ranges out of order".into()));
        }
        next += r.len;
    }
    if next != footer.votes {
        return Err(bad("vote ranges do not cover the votes".into()));
    }
    // Nodes: rows inside the splat section, children before their parents.
    for (i, n) in footer.nodes.iter().enumerate() {
        if n.start.checked_add(n.len).is_none_or(|e| e > footer.splats)
            || n.children.iter().any(|&c| c as usize >= i)
            || !n.geometric_error.is_finite()
        {
            return Err(bad(format!("node {i} out of range")));
        }
    }
    let comps = footer.seeds.len() as u64;
    for (i, t) in footer.top_nodes.iter().enumerate() {
        if t.node as usize >= footer.nodes.len()
            || t.start.checked_add(t.len).is_none_or(|e| e > footer.top)
        {
            return Err(bad(format!("top node {i} out of range")));
        }
    }
    if footer
        .links
        .iter()
        .any(|l| u64::from(l.a) >= comps || u64::from(l.b) >= comps || !l.cost.is_finite())
    {
        return Err(bad("a link between pieces the tile does not have".into()));
    }
    Ok(footer)
}

/// Read `n` rows of type `T` at byte `at` of `path`, whose xxh3-64 must be `xxh3`
/// (`None`: not checked, for tests).
pub(crate) fn read_rows<T: Pod>(
    path: &Path,
    at: u64,
    n: u64,
    xxh3: Option<u64>,
) -> Result<Vec<T>, TiledError> {
    let io = |e| TiledError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let mut f = super::fs::open_regular(path)?;
    let len = f.metadata().map_err(io)?.len();
    let bytes = n.checked_mul(std::mem::size_of::<T>() as u64);
    if bytes
        .and_then(|b| b.checked_add(at))
        .is_none_or(|e| e > len)
    {
        return Err(TiledError::BadResult {
            path: path.to_path_buf(),
            reason: "rows outside the file".into(),
        });
    }
    f.seek(SeekFrom::Start(at)).map_err(io)?;
    let mut v = vec![T::zeroed(); n as usize];
    f.read_exact(bytemuck::cast_slice_mut(&mut v)).map_err(io)?;
    if let Some(want) = xxh3
        && xxhash_rust::xxh3::xxh3_64(bytemuck::cast_slice(&v)) != want
    {
        return Err(TiledError::BadResult {
            path: path.to_path_buf(),
            reason: format!("rows at byte {at}: their checksum does not match"),
        });
    }
    Ok(v)
}

/// Check every checksum of the tile result `path` (its footer `f` already read).
pub(crate) fn verify_result(path: &Path, f: &Footer) -> Result<(), TiledError> {
    let file = super::fs::open_regular(path)?;
    let io = |e| TiledError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    let bad = |what: String| TiledError::BadResult {
        path: path.to_path_buf(),
        reason: format!("{what}: its checksum does not match"),
    };
    for (i, n) in f.nodes.iter().enumerate() {
        if hash_rows(&file, f.splats_at + n.start * 224, n.len, 224).map_err(io)? != n.xxh3 {
            return Err(bad(format!("node {i}")));
        }
    }
    for r in &f.vote_owners {
        if hash_rows(&file, f.votes_at + r.start * 24, r.len, 24).map_err(io)? != r.xxh3 {
            return Err(bad(format!("the votes about tile {}", r.owner)));
        }
    }
    if hash_rows(&file, f.top_at, f.top, 48).map_err(io)? != f.top_xxh3 {
        return Err(bad("the points handed up".into()));
    }
    Ok(())
}

/// The xxh3-64 of `n` rows of `size` bytes at byte `at` of `file` (read back).
pub(crate) fn hash_rows(file: &std::fs::File, at: u64, n: u64, size: u64) -> std::io::Result<u64> {
    use std::os::unix::fs::FileExt;
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    let mut buf = vec![0u8; 1 << 20];
    let (mut pos, end) = (at, at + n * size);
    while pos < end {
        let k = ((end - pos) as usize).min(buf.len());
        file.read_exact_at(&mut buf[..k], pos)?;
        h.update(&buf[..k]);
        pos += k as u64;
    }
    Ok(h.digest())
}

/// Write `footer`, its length and checksum and the end marker after the sections.
pub(crate) fn write_footer(out: &mut impl Write, footer: &Footer) -> std::io::Result<()> {
    let text = serde_json::to_vec(footer).expect("a footer serializes");
    out.write_all(&text)?;
    out.write_all(&(text.len() as u64).to_le_bytes())?;
    out.write_all(&xxhash_rust::xxh3::xxh3_64(&text).to_le_bytes())?;
    out.write_all(MAGIC)
}
