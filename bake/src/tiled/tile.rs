//! `octabake tile`: bake one tile with its halo into a tile result.

use super::spool::{NO_VIEWPOINT, PointRec, for_each_chunk, read_all};
use super::{Manifest, TiledError, WorkDir, point_level};
use crate::fit::{FitInfo, FitParams, flipped, splat_of};
use crate::knn::{self, Neighbours};
use crate::lod::{self, Cell};
use crate::normals::{Frame, Kind};
use crate::summary::FitCounts;
use crate::{BakeError, BakeOptions, Orient};
use bytemuck::{Pod, Zeroable};
use octasplat_format::Splat;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::Path;
use std::time::Instant;

/// The level-0 halo starts at the first width of its doubling at least this many
/// times the tile's median k-th-neighbour distance (see `bake_tile_inner`).
const HALO_START: f64 = 2.5;
/// Own points whose k-th-neighbour distance is measured for that median.
const HALO_SAMPLE: usize = 1000;

/// `kind` of a tile result's footer.
const TILE_KIND: &str = "octabake-tile";
/// Layout of a tile result, in its footer (`layout`; absent, 1, before votes were
/// grouped by owner tile). A result of another layout is not this version's: `tile`
/// bakes it again and `merge` counts it as not baked, never reads it.
pub(crate) const TILE_LAYOUT: u32 = 3;
/// The last 8 bytes of a tile result (layout 3: after the footer's length, its xxh3-64).
const MAGIC: &[u8; 8] = b"OCTATIL3";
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

/// Largest angle between the normals of an edge inside a piece.
const PIECE_ANGLE_DEG: f32 = 20.0;

/// The MST's edge cost.
fn edge_cost(a: &Frame, b: &Frame) -> f32 {
    if a.kind != Kind::Surface || b.kind != Kind::Surface {
        return 1.0;
    }
    (1.0 - dot(a.n, b.n).abs()).clamp(0.0, 1.0)
}

/// Pieces of confident orientation: components of the k-NN graph over the
/// non-outlier points with exact frames, joined by edges whose normals agree
/// within [`PIECE_ANGLE_DEG`]. Label: the piece's lowest index; `NONE` elsewhere.
fn pieces(nb: &Neighbours, frames: &[Frame], exact: &[bool]) -> Vec<u32> {
    let n = frames.len();
    let usable = |i: usize| !nb.outlier[i] && exact[i];
    let limit = 1.0 - PIECE_ANGLE_DEG.to_radians().cos();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            let g = p[p[x as usize] as usize];
            p[x as usize] = g;
            x = g;
        }
        x
    }
    for i in 0..n {
        if !usable(i) {
            continue;
        }
        for (j, _) in nb.of(i) {
            if usable(j) && edge_cost(&frames[i], &frames[j]) < limit {
                let (a, b) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                if a != b {
                    let (lo, hi) = (a.min(b), a.max(b));
                    parent[hi as usize] = lo;
                }
            }
        }
    }
    (0..n)
        .map(|i| {
            if usable(i) {
                find(&mut parent, i as u32)
            } else {
                knn::NONE
            }
        })
        .collect()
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
    /// Seconds in: gather (reading the tile and its halo), neighbours, normals,
    /// orientation, fit, coarse levels. With MST orientation the MST runs beside the
    /// level-0 fit: orientation is the pieces plus the MST's own time, fit the wall
    /// time of both together, so the two overlap.
    pub seconds: [f64; 6],
}

fn layout_1() -> u32 {
    1
}

/// What `bake_tile` did.
#[derive(Clone, Debug, PartialEq)]
pub enum TileOutcome {
    /// The tile was baked now.
    Baked {
        /// Its points.
        points: u64,
        /// Its halo points at level 0.
        halo: u64,
        /// Level-0 halo width as a fraction of the tile's size.
        halo_width: f64,
        /// Wall time.
        seconds: f64,
    },
    /// A finished result of this plan was already there.
    Skipped,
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
fn hash_rows(file: &std::fs::File, at: u64, n: u64, size: u64) -> std::io::Result<u64> {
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

/// The points a tile bakes at one level: its own and its halo, Morton-sorted, deduplicated.
struct PointSet {
    pos: Vec<[f32; 3]>,
    id: Vec<u64>,
    /// The tile whose point file each point came from (this tile for its own points).
    owner: Vec<u32>,
    /// The own points: a contiguous range (the tile is a Morton range).
    own: Range<usize>,
    /// Per own point (in `own` order), its index into the caller's own list.
    own_src: Vec<u32>,
    /// The halo box (local) and whether it covers the whole cloud.
    lo: [f64; 3],
    hi: [f64; 3],
    covered: bool,
    duplicates_own: u64,
}

impl PointSet {
    fn halo(&self) -> usize {
        self.pos.len() - self.own.len()
    }
}

/// Gather the set: `own` (local position, id; already Morton-ordered when `sorted`)
/// plus every point of the other tiles of level ≥ `level` inside the tile's box
/// grown by `w`.
fn gather(
    wd: &WorkDir,
    m: &Manifest,
    index: usize,
    own: &[([f32; 3], u64)],
    w: f64,
    level: u8,
) -> Result<PointSet, BakeError> {
    let t = &m.tiles[index];
    let lo = [0, 1, 2].map(|a| t.lo[a] - w);
    let hi = [0, 1, 2].map(|a| t.hi[a] + w);
    let covered = (0..3).all(|a| lo[a] <= f64::from(m.lmin[a]) && hi[a] >= f64::from(m.lmax[a]));
    let key = |p: [f32; 3]| octasplat_format::morton::key(p, m.lmin, m.lmax);
    // (key, position, id, own index or u32::MAX, owner tile)
    let mut all: Vec<(u64, [f32; 3], u64, u32, u32)> = own
        .iter()
        .enumerate()
        .map(|(i, &(p, id))| (key(p), p, id, i as u32, index as u32))
        .collect();
    let inside = |p: [f32; 3]| (0..3).all(|a| f64::from(p[a]) >= lo[a] && f64::from(p[a]) <= hi[a]);
    for (j, o) in m.tiles.iter().enumerate() {
        if j == index || (0..3).any(|a| o.hi[a] < lo[a] || o.lo[a] > hi[a]) {
            continue;
        }
        let path = wd.tile_points(j);
        for_each_chunk(&path, Some(m.tile_expect(j)), |c| {
            in_cell(m, j, &path, c)?;
            for r in c {
                let p = local(m, r.pos);
                if inside(p) && (level == 0 || point_level(p) >= level) {
                    all.push((key(p), p, r.id, u32::MAX, j as u32));
                }
            }
            Ok(())
        })?;
    }
    all.par_sort_unstable_by(|a, b| {
        a.0.cmp(&b.0)
            .then_with(|| a.1[0].total_cmp(&b.1[0]))
            .then_with(|| a.1[1].total_cmp(&b.1[1]))
            .then_with(|| a.1[2].total_cmp(&b.1[2]))
            .then_with(|| a.2.cmp(&b.2))
    });
    let mut set = PointSet {
        pos: Vec::with_capacity(all.len()),
        id: Vec::with_capacity(all.len()),
        owner: Vec::with_capacity(all.len()),
        own: 0..0,
        own_src: Vec::with_capacity(own.len()),
        lo,
        hi,
        covered,
        duplicates_own: 0,
    };
    let (mut first, mut last) = (usize::MAX, 0);
    for e in &all {
        if set.pos.last() == Some(&e.1) {
            if e.3 != u32::MAX {
                set.duplicates_own += 1;
            }
            continue;
        }
        if e.3 != u32::MAX {
            first = first.min(set.pos.len());
            last = set.pos.len() + 1;
            set.own_src.push(e.3);
        }
        set.pos.push(e.1);
        set.id.push(e.2);
        set.owner.push(e.4);
    }
    set.own = if first == usize::MAX {
        0..0
    } else {
        first..last
    };
    debug_assert_eq!(
        set.own.len(),
        set.own_src.len(),
        "own points are contiguous"
    );
    Ok(set)
}

/// Every record of tile `t`'s point file `path` is a finite point inside the tile's
/// cell with an id below the plan's point count, as the plan wrote it.
fn in_cell(m: &Manifest, t: usize, path: &Path, recs: &[PointRec]) -> Result<(), TiledError> {
    let tile = &m.tiles[t];
    let (start, end) = (tile.key_start(), tile.key_end());
    let ids = m.points + m.far_outliers;
    for r in recs {
        let p = local(m, r.pos);
        let k = octasplat_format::morton::key(p, m.lmin, m.lmax);
        if !p.iter().all(|c| c.is_finite()) || k < start || k >= end || r.id >= ids {
            return Err(TiledError::BadPoints {
                path: path.to_path_buf(),
                reason: format!("point {} lies outside tile {t}'s cell", r.id),
            });
        }
    }
    Ok(())
}

fn local(m: &Manifest, p: [f64; 3]) -> [f32; 3] {
    [0, 1, 2].map(|a| (p[a] - m.origin[a]) as f32)
}

/// Per point: its k-NN within the set is the k-NN within the whole cloud (its k-th
/// neighbour ball lies inside the halo box, or the box covers the cloud).
fn exact_knn(set: &PointSet, nb: &Neighbours, k: usize, tol: f64) -> Vec<bool> {
    if set.covered {
        return vec![true; set.pos.len()];
    }
    (0..set.pos.len())
        .into_par_iter()
        .map(|i| {
            if nb.k < k {
                return false;
            }
            let s = i * nb.k;
            let last = nb.idx[s + nb.k - 1];
            if last == knn::NONE {
                return false;
            }
            let r = f64::from(nb.dist[s + nb.k - 1]) * (1.0 + 1e-6) + tol;
            let p = set.pos[i];
            (0..3).all(|a| f64::from(p[a]) - set.lo[a] >= r && set.hi[a] - f64::from(p[a]) >= r)
        })
        .collect()
}

/// `e[i]` and every raw neighbour of `i` satisfies `e`.
fn spread(e: &[bool], nb: &Neighbours) -> Vec<bool> {
    (0..e.len())
        .into_par_iter()
        .map(|i| {
            e[i] && nb.idx[i * nb.k..(i + 1) * nb.k]
                .iter()
                .all(|&j| j == knn::NONE || e[j as usize])
        })
        .collect()
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The orientation the manifest asks for, `Auto` resolved.
pub(crate) fn orient_used(m: &Manifest) -> Orient {
    let missing = if m.options.viewpoint.is_some() {
        0
    } else {
        m.no_viewpoint
    };
    match m.options.orient {
        Orient::Auto if missing == 0 && m.points > 0 => Orient::Viewpoint,
        Orient::Auto => Orient::Mst,
        o => o,
    }
}

pub(crate) fn fit_params(o: &BakeOptions) -> FitParams {
    FitParams {
        flat: o.flat,
        include_center: o.fit_includes_center,
        project_center: o.project_center,
        omega_min: o.omega_min,
        omega_max: o.omega_max,
        select_degree: o.select_degree,
        curvature_axes: o.axes == crate::Axes::Curvature,
    }
}

pub(crate) fn tally(f: &mut FitCounts, info: &FitInfo) {
    match info.degree {
        3 => f.cubic += 1,
        2 => f.quadratic += 1,
        1 => f.linear += 1,
        _ => f.flat += 1,
    }
    f.ill_conditioned += info.ill_conditioned as u64;
    f.lift_rejected += info.lift_rejected as u64;
    f.empty_sectors += info.empty_sectors as u64;
    f.omega_clamped_min += info.clamped_min as u64;
    f.omega_clamped_max += info.clamped_max as u64;
    f.viewpoint_flipped += info.viewpoint_flipped as u64;
}

/// What the level-0 fit of a tile produced.
struct Level0 {
    nodes: Vec<NodeRec>,
    /// Per used own point (index into `used`): its level-0 splat's centre normal.
    refn: Vec<[f32; 3]>,
    fit: FitCounts,
    repaired: u64,
    /// Rows written.
    rows: u64,
}

/// Turn over, in place, the rows `i` of the (flushed) result `file` with `flip[i]`:
/// chunks read, flipped and written back on every core.
fn flip_rows(file: &std::fs::File, flip: &[bool]) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    const CHUNK: usize = 1 << 14;
    const ROW: usize = std::mem::size_of::<SplatRow>();
    flip.par_chunks(CHUNK).enumerate().try_for_each(|(c, f)| {
        if !f.iter().any(|&x| x) {
            return Ok(());
        }
        let at = (c * CHUNK * ROW) as u64;
        let mut rows = vec![SplatRow::zeroed(); f.len()];
        file.read_exact_at(bytemuck::cast_slice_mut(&mut rows), at)?;
        for (r, &x) in rows.iter_mut().zip(f) {
            if x {
                r.s = splat_to_row(&flipped(&row_to_splat(&r.s)));
            }
        }
        file.write_all_at(bytemuck::cast_slice(&rows), at)
    })
}

/// A coarse splat of point `j` of `p`, centred on the point, with `r` (the level-0
/// splat's centre normal of the same point) as its normal and centre vertex normal.
pub(crate) fn coarse_splat(
    p: &[[f32; 3]],
    nb: &Neighbours,
    frame: &Frame,
    j: usize,
    r: [f32; 3],
    params: &FitParams,
) -> Splat {
    // The splat's normal is the level-0 normal of its point (fine-scale and
    // already oriented); the coarse neighbours give its axes, extents and lift.
    let fine = Frame {
        n: r,
        k1: frame.k1,
        kind: frame.kind,
    };
    let use_fine = r.iter().all(|c| c.is_finite()) && dot(r, r) > 0.5;
    let frame = if use_fine { &fine } else { frame };
    let fl = dot(frame.n, r) < 0.0;
    // The centre stays on the point, where `r` was measured: projected onto the coarse
    // MLS surface it would move up to a coarse extent away from it (onto the other
    // side of a thin part, even), and `r` would no longer be the normal there.
    let params = FitParams {
        project_center: false,
        ..*params
    };
    let (mut s, _) = splat_of(p, nb, frame, fl, j, &params);
    if use_fine {
        // The centre is shaded with the level-0 normal too: the coarse polynomial's
        // gradient there is a smoothed estimate of it (measured 4.4° / 9.8° from the
        // bunny's mesh at levels 1 / 2 against 1.9° for level 0's; QUALITY.md).
        s.normals[0] = r;
    }
    if dot(s.normals[0], r) < 0.0 {
        let t = flipped(&s);
        if dot(t.normals[0], r) > dot(s.normals[0], r) {
            return t;
        }
    }
    s
}

/// For each node (`cells`, ranges into `list`), the points it hands to the next
/// level: those of `list` whose level is at least `level`, or its first point when
/// none is (so every node is covered by its parent).
pub(crate) fn hand_up(
    cells: &[Cell],
    list: &[u32],
    pos_of: impl Fn(u32) -> [f32; 3],
    level: u8,
) -> (Vec<u32>, Vec<usize>) {
    let mut out = Vec::new();
    let mut counts = Vec::with_capacity(cells.len());
    for c in cells {
        let before = out.len();
        out.extend(
            list[c.points.clone()]
                .iter()
                .copied()
                .filter(|&i| point_level(pos_of(i)) >= level),
        );
        if out.len() == before && !c.points.is_empty() {
            out.push(list[c.points.start]);
        }
        counts.push(out.len() - before);
    }
    (out, counts)
}

/// Bake tile `index` of the plan in `work` into its result (atomically). A finished
/// result of the same plan is kept as is (`Skipped`); running two copies at once
/// gives the same bytes. `progress(points)` reports level-0 points fitted (then, at
/// once, those merged as duplicates or removed as outliers): they add up to the tile's
/// points.
pub fn bake_tile(
    work: &Path,
    index: usize,
    base: &BakeOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<TileOutcome, BakeError> {
    let wd = WorkDir::new(work);
    let _lock = wd.lock(super::fs::LockMode::Shared)?;
    let m = wd.load()?;
    for input in &m.inputs {
        super::plan::unchanged(input)?;
    }
    if index >= m.tiles.len() {
        return Err(BakeError::InvalidOption(format!(
            "--index {index}: the plan in {} has {} tiles (0..{})",
            work.display(),
            m.tiles.len(),
            m.tiles.len().saturating_sub(1)
        )));
    }
    let res = wd.tile_result(index);
    let hash = m.hash();
    // A finished result is kept only when every row it holds is as its tile wrote it:
    // anything else (damaged, another plan's, another layout) is baked again.
    if let Ok(f) = read_footer(&res)
        && f.manifest == hash
        && f.index == index
        && verify_result(&res, &f).is_ok()
    {
        return Ok(TileOutcome::Skipped);
    }
    let opts = m.options.to_options(base);
    crate::pipeline::with_pool(opts.threads, || {
        bake_tile_inner(&wd, &m, hash, index, &opts, &res, progress)
    })
}

#[allow(clippy::too_many_arguments)]
fn bake_tile_inner(
    wd: &WorkDir,
    m: &Manifest,
    hash: u64,
    index: usize,
    opts: &BakeOptions,
    res: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<TileOutcome, BakeError> {
    let t0 = Instant::now();
    let tile = &m.tiles[index];
    let pts_path = wd.tile_points(index);
    let recs: Vec<PointRec> = read_all(&pts_path, Some(m.tile_expect(index)))?;
    in_cell(m, index, &pts_path, &recs)?;
    let own_in: Vec<([f32; 3], u64)> = recs.iter().map(|r| (local(m, r.pos), r.id)).collect();
    let ext = (0..3)
        .map(|a| f64::from(m.lmax[a]) - f64::from(m.lmin[a]))
        .fold(0.0, f64::max);
    let side = (0..3).map(|a| tile.hi[a] - tile.lo[a]).fold(0.0, f64::max);
    let tol = 1e-7 * ext.max(1e-30);
    let k = opts.k;
    // Level 0: grow the halo (doubling) until every own point's splat inputs are
    // complete. The first width assumes a flat sheet across the cell; two hops of
    // k-NN reach about 3 k-th-neighbour distances beyond a point (the widths that
    // sufficed were 2.8–4.5 times the own points' median on the torus, bunny, Igea
    // and Autzen), so the widths of the doubling below HALO_START times that median
    // are skipped: each would cost a k-NN of the whole set only to fail. The width
    // it stops at, hence the tile, is the same unless the median overshoots it.
    let mut w = (6.0 * side / (recs.len().max(1) as f64).sqrt()).max(tol);
    let own_pos: Vec<[f32; 3]> = own_in.iter().map(|o| o.0).collect();
    let start = HALO_START * f64::from(knn::median_kth_distance(&own_pos, k, HALO_SAMPLE));
    drop(own_pos);
    while w < start {
        w *= 2.0;
    }
    let mut secs = [0f64; 6];
    let mut clock = Instant::now();
    let mut lap = |i: usize, secs: &mut [f64; 6]| {
        secs[i] += clock.elapsed().as_secs_f64();
        clock = Instant::now();
    };
    let (set, mut nb, e2) = loop {
        let set = gather(wd, m, index, &own_in, w, 0)?;
        lap(0, &mut secs);
        let nb = knn::neighbours_raw(&set.pos, k, &|_| {});
        let e0 = exact_knn(&set, &nb, k, tol);
        let e1 = spread(&e0, &nb);
        let e2 = spread(&e1, &nb);
        // A halo too narrow costs its k-NN: counted as neighbours, not as reading.
        lap(1, &mut secs);
        if set.own.clone().all(|i| e2[i]) {
            break (set, nb, e2);
        }
        w *= 2.0;
    };
    let mut widths = vec![w];
    let mut halo = vec![set.halo() as u64];
    knn::remove_outliers(&mut nb, opts.outlier_ratio);
    lap(1, &mut secs);
    let frames = crate::normals::frames(&set.pos, &nb, opts.centroid, &|_| {});
    lap(2, &mut secs);
    let orient = orient_used(m);
    let n = set.pos.len();
    // Each own point's viewpoint (local), for viewpoint orientation.
    let user_vp = opts
        .viewpoint
        .map(|v| [0, 1, 2].map(|a| v[a] - m.origin[a]));
    let vp_of = |src: u32| {
        let r = &recs[src as usize];
        if r.vp == NO_VIEWPOINT {
            user_vp
        } else {
            m.viewpoints
                .get(r.vp as usize)
                .map(|v| [0, 1, 2].map(|a| v[a] - m.origin[a]))
                .or(user_vp)
        }
    };
    // With MST orientation the merge decides how pieces join, not the tile: a tile's
    // MST only sees part of the surface, so where the global tree would route around
    // an ambiguous band (overlapping scans, thin parts) it may have to cross it. So
    // the tile keeps only its confident orientation (pieces joined by edges whose
    // normals agree within PIECE_ANGLE_DEG) and hands the merge, per pair of
    // touching pieces, the cheapest edge between them: the merge runs Kruskal over
    // pieces, votes and these links together, as the in-core MST runs over edges.
    let label = if orient == Orient::Mst {
        pieces(&nb, &frames, &e2)
    } else {
        crate::orient::labels(&nb)
    };
    // Dense component ids, in order of first appearance.
    let mut dense: HashMap<u32, u32> = HashMap::new();
    let mut comp = vec![u32::MAX; n];
    for i in 0..n {
        if label[i] != knn::NONE {
            let d = dense.len() as u32;
            comp[i] = *dense.entry(label[i]).or_insert(d);
        }
    }
    let mut counts = TileCounts {
        points: recs.len() as u64,
        duplicates_merged: set.duplicates_own,
        ..Default::default()
    };
    let io_res = |e| TiledError::Io {
        path: res.to_path_buf(),
        source: e,
    };
    // The temporaries of this tile's killed writers (their locks are free; a copy
    // running now, on any node, keeps its own).
    super::fs::sweep_temps(&wd.tiles_dir(), res.file_name().and_then(|n| n.to_str()));
    // Read and write: the MST orientation turns rows over in place (`flip_rows`).
    let mut tmp = super::fs::TempFile::create(res)?;
    let mut out = BufWriter::with_capacity(1 << 20, tmp.take());
    let write_rows = |out: &mut BufWriter<std::fs::File>, rows: &[SplatRow], n: &mut u64| {
        *n += rows.len() as u64;
        out.write_all(bytemuck::cast_slice(rows))
    };
    let params = fit_params(opts);
    let max = opts.node_splats as usize;
    // The used own points (indices into the set), in Morton order.
    let used: Vec<u32> = set
        .own
        .clone()
        .filter(|&i| !nb.outlier[i])
        .map(|i| i as u32)
        .collect();
    let keys: Vec<u64> = used
        .iter()
        .map(|&i| octasplat_format::morton::key(set.pos[i as usize], m.lmin, m.lmax))
        .collect();
    let leaves = lod::leaves(&keys, max);
    drop(keys);
    counts.used = used.len() as u64;
    let rec_of = |i: u32| &recs[set.own_src[i as usize - set.own.start] as usize];
    // The stored row of own point `i`'s splat `s` (any level).
    let row_of = |i: u32, s: &Splat| {
        let rec = rec_of(i);
        SplatRow {
            s: splat_to_row(s),
            comp: comp[i as usize],
            rgba: rec.rgba,
            intensity: rec.intensity,
            class: rec.class,
            ret: rec.ret,
            id: set.id[i as usize],
        }
    };
    // Level 0, each splat fitted with its point's sign (`flip`) when that is known,
    // else as its covariance frame has it (the MST's signs are applied afterwards).
    let level0 =
        |flip: Option<&[bool]>, out: &mut BufWriter<std::fs::File>| -> Result<Level0, TiledError> {
            let mut l = Level0 {
                nodes: Vec::new(),
                refn: vec![[0.0; 3]; used.len()],
                fit: FitCounts::default(),
                repaired: 0,
                rows: 0,
            };
            for leaf in &leaves {
                let pts = &used[leaf.points.clone()];
                let fitted: Vec<(Splat, FitInfo)> = pts
                    .par_iter()
                    .map(|&i| {
                        let i = i as usize;
                        let f = flip.is_some_and(|f| f[i]);
                        let (s, mut info) = splat_of(&set.pos, &nb, &frames[i], f, i, &params);
                        let src = set.own_src[i - set.own.start];
                        if orient == Orient::Viewpoint
                            && let Some(v) = vp_of(src)
                            && crate::pipeline::faces_away(&s, v)
                        {
                            info.viewpoint_flipped = true;
                            return (flipped(&s), info);
                        }
                        (s, info)
                    })
                    .collect();
                let mut rows = Vec::with_capacity(pts.len());
                for ((s, info), (&i, r)) in fitted
                    .iter()
                    .zip(pts.iter().zip(&mut l.refn[leaf.points.clone()]))
                {
                    tally(&mut l.fit, info);
                    l.repaired += info.repaired as u64;
                    *r = s.normals[0];
                    rows.push(row_of(i, s));
                }
                let err = crate::pipeline::geometric_error(
                    pts.iter().map(|&i| nb.h[i as usize]),
                    &fitted.iter().map(|f| f.0).collect::<Vec<_>>(),
                );
                l.nodes.push(NodeRec {
                    level: 0,
                    geometric_error: err,
                    start: l.rows,
                    len: rows.len() as u64,
                    children: Vec::new(),
                    xxh3: 0,
                });
                write_rows(out, &rows, &mut l.rows).map_err(io_res)?;
                progress(pts.len() as u64);
            }
            Ok(l)
        };
    lap(3, &mut secs);
    let (flip, l0) = match orient {
        // The MST (one core, most of it sequential) runs beside the level-0 fit, which
        // takes the other cores; the rows whose sign the MST turns over are then
        // rewritten in place (`fit::flipped` is the fit with the other sign).
        Orient::Mst => {
            let (mst, l0) = rayon::join(
                || {
                    let t = Instant::now();
                    let o = crate::orient::mst(&set.pos, &nb, &frames, &|_| {});
                    (o.flip, t.elapsed().as_secs_f64())
                },
                || level0(None, &mut out),
            );
            let ((flip, mst_seconds), mut l0) = (mst, l0?);
            secs[3] += mst_seconds;
            out.flush().map_err(io_res)?;
            let row_flip: Vec<bool> = leaves
                .iter()
                .flat_map(|leaf| used[leaf.points.clone()].iter())
                .map(|&i| flip[i as usize])
                .collect();
            flip_rows(out.get_ref(), &row_flip).map_err(io_res)?;
            for (r, &f) in l0.refn.iter_mut().zip(&row_flip) {
                if f {
                    *r = r.map(|c| -c);
                }
            }
            (flip, l0)
        }
        Orient::Viewpoint => {
            let mut vps: Vec<Option<[f64; 3]>> = vec![None; n];
            for (t, i) in set.own.clone().enumerate() {
                vps[i] = vp_of(set.own_src[t]);
            }
            let flip = crate::orient::towards(&set.pos, &frames, &vps);
            let l0 = level0(Some(&flip), &mut out)?;
            (flip, l0)
        }
        Orient::None | Orient::Auto => {
            let flip = vec![false; n];
            let l0 = level0(Some(&flip), &mut out)?;
            (flip, l0)
        }
    };
    let Level0 {
        mut nodes,
        refn,
        fit,
        repaired,
        rows: mut rows_written,
    } = l0;
    counts.nonfinite_repaired += repaired;
    let mut seeds: Vec<Option<Seed>> = vec![None; dense.len()];
    let oriented = |i: usize| {
        let f = frames[i].n;
        if flip[i] { [-f[0], -f[1], -f[2]] } else { f }
    };
    for i in set.own.clone() {
        if nb.outlier[i] {
            counts.outliers += 1;
            continue;
        }
        match frames[i].kind {
            Kind::Collinear => counts.degenerate_collinear += 1,
            Kind::Coincident => counts.degenerate_coincident += 1,
            Kind::Surface => {}
        }
        let c = comp[i] as usize;
        let z = set.pos[i][2];
        let better = seeds[c].is_none_or(|s| z > s.z || (z == s.z && set.id[i] < s.id));
        if better {
            seeds[c] = Some(Seed {
                z,
                id: set.id[i],
                nz: oriented(i)[2],
            });
        }
    }
    // Links between touching pieces: the cheapest edge (MST cost) and its sign.
    let mut links: Vec<Link> = Vec::new();
    if orient == Orient::Mst {
        let mut best: HashMap<(u32, u32), (f32, bool)> = HashMap::new();
        for i in 0..n {
            if comp[i] == u32::MAX {
                continue;
            }
            for (j, _) in nb.of(i) {
                let (a, b) = (comp[i], comp[j]);
                if b == u32::MAX || a == b {
                    continue;
                }
                let cost = edge_cost(&frames[i], &frames[j]);
                let agree = dot(oriented(i), oriented(j)) > 0.0;
                let key = (a.min(b), a.max(b));
                let e = best.entry(key).or_insert((cost, agree));
                if cost < e.0 {
                    *e = (cost, agree);
                }
            }
        }
        links = best
            .into_iter()
            .map(|((a, b), (cost, agree))| Link { a, b, cost, agree })
            .collect();
        links.sort_unstable_by_key(|l| (l.a, l.b));
    }
    // Votes: halo points whose frame is exact here, grouped by the tile that owns the
    // point (sorted by owner, then id), so the merge reads the votes about one tile's
    // points at a time.
    let mut voters: Vec<(u32, VoteRow)> = (0..n)
        .filter(|&i| !set.own.contains(&i) && e2[i] && !nb.outlier[i])
        .map(|i| {
            let row = VoteRow {
                id: set.id[i],
                n: oriented(i),
                comp: comp[i],
            };
            (set.owner[i], row)
        })
        .collect();
    drop(e2);
    voters.sort_unstable_by_key(|(owner, r)| (*owner, r.id));
    let mut vote_owners: Vec<VoteRange> = Vec::new();
    for (i, (owner, _)) in voters.iter().enumerate() {
        match vote_owners.last_mut() {
            Some(r) if r.owner == *owner => r.len += 1,
            _ => vote_owners.push(VoteRange {
                owner: *owner,
                start: i as u64,
                len: 1,
                xxh3: 0,
            }),
        }
    }
    let votes: Vec<VoteRow> = voters.into_iter().map(|(_, r)| r).collect();
    for r in &mut vote_owners {
        let rows = &votes[r.start as usize..(r.start + r.len) as usize];
        r.xxh3 = xxhash_rust::xxh3::xxh3_64(bytemuck::cast_slice(rows));
    }
    // The tile's points that get no splat (merged duplicates, outliers) are done too:
    // the reports add up to the tile's points.
    progress((recs.len() as u64).saturating_sub(used.len() as u64));
    let halo0 = set.halo() as u64;
    lap(4, &mut secs);
    // The level-0 neighbours are no longer needed.
    drop(nb);
    drop(frames);
    // Coarse levels inside the tile: 1 .. merge_level.
    // `list`: the current level's points, as indices into `used`.
    let mut cells: Vec<Cell> = leaves;
    let mut list: Vec<u32> = (0..used.len() as u32).collect();
    let mut ids: Vec<u32> = (0..nodes.len() as u32).collect();
    let upos = |j: u32| set.pos[used[j as usize] as usize];
    for level in 1..m.merge_level {
        let (next, per_node) = hand_up(&cells, &list, upos, level);
        let groups = lod::parents_counted(&cells, &per_node, max);
        let own_l: Vec<([f32; 3], u64)> = next
            .iter()
            .map(|&j| (upos(j), set.id[used[j as usize] as usize]))
            .collect();
        let mut wl = w * f64::from(1u32 << level);
        let (cset, cnb) = loop {
            let cset = gather(wd, m, index, &own_l, wl, level)?;
            let cnb = knn::neighbours_raw(&cset.pos, k, &|_| {});
            let e0 = exact_knn(&cset, &cnb, k, tol);
            if cset.own.clone().all(|i| e0[i]) {
                break (cset, cnb);
            }
            wl *= 2.0;
        };
        widths.push(wl);
        halo.push(cset.halo() as u64);
        let cframes = crate::normals::frames(&cset.pos, &cnb, opts.centroid, &|_| {});
        // Own coarse point t (index into `next`) sits at set index cset.own.start + its rank.
        // `own_src` maps set order back to `own_l` order (both are Morton order: identity).
        let mut nids = Vec::with_capacity(groups.len());
        for (cell, children) in &groups {
            let range = cell.points.clone();
            let splats: Vec<Splat> = range
                .clone()
                .into_par_iter()
                .map(|t| {
                    let ci = cset.own.start + t;
                    debug_assert_eq!(cset.own_src[t] as usize, t);
                    let r = refn[next[t] as usize];
                    coarse_splat(&cset.pos, &cnb, &cframes[ci], ci, r, &params)
                })
                .collect();
            let err = crate::pipeline::geometric_error(
                range.clone().map(|t| cnb.h[cset.own.start + t]),
                &splats,
            );
            let rows: Vec<SplatRow> = range
                .clone()
                .zip(&splats)
                .map(|(t, s)| row_of(used[next[t] as usize], s))
                .collect();
            counts.coarse_splats += rows.len() as u64;
            nodes.push(NodeRec {
                level,
                geometric_error: err,
                start: rows_written,
                len: rows.len() as u64,
                children: ids[children.clone()].to_vec(),
                xxh3: 0,
            });
            write_rows(&mut out, &rows, &mut rows_written).map_err(io_res)?;
            nids.push((nodes.len() - 1) as u32);
        }
        ids = nids;
        cells = groups.into_iter().map(|(c, _)| c).collect();
        list = next;
    }
    lap(5, &mut secs);
    // The points handed to the merge.
    let (top_pts, per_node) = hand_up(&cells, &list, upos, m.merge_level);
    let mut top_nodes = Vec::with_capacity(cells.len());
    let mut at = 0u64;
    for ((c, &cnt), &node) in cells.iter().zip(&per_node).zip(&ids) {
        top_nodes.push(TopNode {
            node,
            prefix: c.prefix,
            depth: c.depth,
            start: at,
            len: cnt as u64,
        });
        at += cnt as u64;
    }
    let top: Vec<TopRow> = top_pts
        .iter()
        .map(|&j| {
            let i = used[j as usize];
            let rec = rec_of(i);
            TopRow {
                pos: set.pos[i as usize],
                refn: refn[j as usize],
                comp: comp[i as usize],
                rgba: rec.rgba,
                intensity: rec.intensity,
                class: rec.class,
                ret: rec.ret,
                pad: 0,
                id: set.id[i as usize],
            }
        })
        .collect();
    let splats_total = rows_written;
    let votes_at = splats_total * 224;
    out.write_all(bytemuck::cast_slice(&votes))
        .map_err(io_res)?;
    let top_at = votes_at + votes.len() as u64 * 24;
    out.write_all(bytemuck::cast_slice(&top)).map_err(io_res)?;
    let top_xxh3 = xxhash_rust::xxh3::xxh3_64(bytemuck::cast_slice(&top));
    // Each node's checksum over its rows as they are on disk (the MST's flips rewrote
    // some in place).
    out.flush().map_err(io_res)?;
    for n in &mut nodes {
        n.xxh3 = hash_rows(out.get_ref(), n.start * 224, n.len, 224).map_err(io_res)?;
    }
    let footer = Footer {
        kind: TILE_KIND.into(),
        layout: TILE_LAYOUT,
        manifest: hash,
        index,
        nodes,
        top_nodes,
        seeds,
        links,
        splats_at: 0,
        splats: splats_total,
        votes_at,
        votes: votes.len() as u64,
        vote_owners,
        top_at,
        top: top.len() as u64,
        top_xxh3,
        counts,
        fit,
        widths,
        halo,
        seconds: secs,
    };
    let text = serde_json::to_vec(&footer).expect("a footer serializes");
    out.write_all(&text).map_err(io_res)?;
    out.write_all(&(text.len() as u64).to_le_bytes())
        .map_err(io_res)?;
    out.write_all(&xxhash_rust::xxh3::xxh3_64(&text).to_le_bytes())
        .map_err(io_res)?;
    out.write_all(MAGIC).map_err(io_res)?;
    let file = out.into_inner().map_err(|e| io_res(e.into_error()))?;
    tmp.persist_file(file, res, true)?;
    Ok(TileOutcome::Baked {
        points: recs.len() as u64,
        halo: halo0,
        halo_width: w / side.max(1e-30),
        seconds: t0.elapsed().as_secs_f64(),
    })
}
