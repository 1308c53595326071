//! Node selection as a pure function: this module owns the level-of-detail
//! rule of the streaming player ([`crate::Lod`]), over plain data and without a
//! GPU. From a node table ([`SelectNode`]), a camera ([`SelectCamera`]), the
//! budgets ([`Budgets`]) and which nodes are resident or damaged, [`select`]
//! returns the nodes to draw and the nodes to load next, in priority order
//! ([`Selection`]).
//!
//! The rule: starting from the root, a node is refined while its geometric
//! error projects to more than [`Budgets::sse_px`] pixels (highest projected
//! error first); children outside the view frustum are culled; a refinement
//! is taken only when it fits the splat budget and the byte budget (each node
//! charged its data plus [`Budgets::node_overhead`]); the visible children
//! replace their parent only once all of them are resident (until then the
//! parent is drawn and the missing children are wanted); a damaged child
//! keeps its parent drawn. Wanted nodes are ordered by screen-space error
//! (highest first), then distance (nearest first), then the order found.
//!
//! `--level L` is the other rule of the same function ([`Policy::Level`],
//! [`select_cut_into`]): every node of [`level_cut`]`(L)` is wanted until
//! resident and drawn where it meets the frustum, in file order, whatever the
//! budgets; whether the cut fits in the byte budget is asked once, before
//! streaming ([`level_fit`], [`crate::lod::level_vram`]), so nothing of it is
//! ever dropped silently.
//!
//! Inputs and outputs are `serde` data so that another implementation (the
//! web player) can be checked against this one: `octaplay FILE
//! --dump-selection OUT.json` writes a [`SelectionDump`] ([`dump_selection`]).

use crate::PlayerError;
use crate::camera::CameraSpec;
use crate::lod::FileIndex;
use crate::render::{aabb_in_frustum, frustum_planes};
use glam::{Mat4, Vec3};
use octasplat_format::{NodeRecord, RECORD_BYTES};
use serde::{Deserialize, Serialize};
use std::collections::BinaryHeap;
use std::path::Path;

/// What the selection needs of one node of the file's node table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SelectNode {
    /// Level: 0 is the finest (informative; the rule does not use it).
    pub level: u8,
    /// Minimum corner of the node's bounds (local frame).
    pub bounds_min: [f32; 3],
    /// Maximum corner of the node's bounds.
    pub bounds_max: [f32; 3],
    /// The spacing the node's splats are sized for (local units).
    pub geometric_error: f32,
    /// Splats in the node.
    pub splat_count: u32,
    /// Index of the first child; children are contiguous.
    pub first_child: u32,
    /// Number of children (0 for a leaf).
    pub child_count: u16,
    /// Bytes of the node's data on the GPU (records and attribute buffer),
    /// without [`Budgets::node_overhead`].
    pub bytes: u64,
}

impl SelectNode {
    /// The entry of `n`, whose attributes take `attr_stride` bytes per splat
    /// on the GPU (`None`: no attribute buffer): records of
    /// [`RECORD_BYTES`] per splat, attributes rounded up to 4 bytes.
    pub fn of(n: &NodeRecord, attr_stride: Option<u64>) -> Self {
        let count = u64::from(n.splat_count);
        let attrs = attr_stride.map_or(0, |s| (count * s).next_multiple_of(4));
        Self {
            level: n.level,
            bounds_min: n.bounds_min,
            bounds_max: n.bounds_max,
            geometric_error: n.geometric_error,
            splat_count: n.splat_count,
            first_child: n.first_child,
            child_count: n.child_count,
            bytes: count * RECORD_BYTES as u64 + attrs,
        }
    }

    /// The indices of the node's children.
    pub fn children(&self) -> std::ops::Range<usize> {
        let f = self.first_child as usize;
        f..f + self.child_count as usize
    }
}

/// The table of `nodes` ([`SelectNode::of`] for each).
pub fn node_table(nodes: &[NodeRecord], attr_stride: Option<u64>) -> Vec<SelectNode> {
    nodes
        .iter()
        .map(|n| SelectNode::of(n, attr_stride))
        .collect()
}

/// The view the selection is made for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SelectCamera {
    /// Eye position (local frame).
    pub eye: [f32; 3],
    /// View-projection matrix, column-major (wgpu clip space, depth 0..1):
    /// [`crate::Camera::view_proj`] for the file's bounds.
    pub view_proj: [f32; 16],
    /// Vertical field of view, degrees.
    pub fov_y_deg: f32,
    /// Viewport height, pixels.
    pub height_px: u32,
}

impl SelectCamera {
    /// The view of `camera` at `aspect` (width / height) in a viewport
    /// `height_px` high, for a file whose nodes lie within `bounds`.
    pub fn new(camera: &crate::Camera, aspect: f32, height_px: u32, bounds: (Vec3, Vec3)) -> Self {
        Self {
            eye: camera.eye.into(),
            view_proj: camera.view_proj(aspect, bounds.0, bounds.1).to_cols_array(),
            fov_y_deg: camera.fov_y_deg,
            height_px,
        }
    }

    /// Pixels per unit of geometric error at unit distance.
    fn px_per_unit(&self) -> f32 {
        self.height_px as f32 / (2.0 * (self.fov_y_deg.to_radians() * 0.5).tan())
    }
}

/// The budgets a selection keeps within.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Budgets {
    /// Most splats drawn (the root is drawn even when it alone exceeds it).
    pub splats: u64,
    /// Most bytes of the nodes the selection uses (drawn, their ancestors,
    /// children loading), each charged [`SelectNode::bytes`] plus
    /// [`Budgets::node_overhead`].
    pub bytes: u64,
    /// Bytes charged per node beyond its data ([`crate::lod::node_overhead_bytes`]).
    pub node_overhead: u64,
    /// Screen-space error threshold, pixels: a node is refined while its
    /// geometric error projects to more than this.
    pub sse_px: f32,
}

/// A node the selection wants loaded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wanted {
    /// Node index.
    pub node: u32,
    /// Its priority: the projected error of the node, at least its parent's
    /// (pixels; infinite, `null` in JSON, when the eye is inside its box).
    #[serde(with = "inf_as_null")]
    pub sse_px: f32,
    /// Distance from the eye to the node's box (0 inside).
    pub distance: f32,
}

/// What [`select`] decided.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// The nodes to draw, in draw order (all resident).
    pub draw: Vec<u32>,
    /// The nodes to load, not resident and not damaged: highest screen-space
    /// error first, then nearest, then in the order found.
    pub wanted: Vec<Wanted>,
    /// The resident nodes the selection uses (drawn, or ancestors and
    /// siblings of drawn nodes): not to be evicted for this view.
    pub touched: Vec<u32>,
    /// Nodes skipped because they lie outside the frustum (children of
    /// refined nodes, or the root).
    pub culled_nodes: usize,
    /// Splats of the drawn nodes.
    pub drawn_splats: u64,
    /// Bytes charged for the nodes the selection uses (0 when the root is
    /// culled or not resident).
    pub working_set_bytes: u64,
}

impl Selection {
    /// Empty it for the next selection, keeping its buffers.
    fn clear(&mut self) {
        self.draw.clear();
        self.wanted.clear();
        self.touched.clear();
        self.culled_nodes = 0;
        self.drawn_splats = 0;
        self.working_set_bytes = 0;
    }
}

/// Distance from `p` to the box (0 inside).
fn box_distance(p: Vec3, lo: Vec3, hi: Vec3) -> f32 {
    (lo - p).max(p - hi).max(Vec3::ZERO).length()
}

/// Heap key: screen-space error (total order), then the lower node index first.
struct Key(f32, u32);
impl PartialEq for Key {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0).then(o.1.cmp(&self.1))
    }
}

/// Select the nodes to draw and to load for `camera` within `budgets`;
/// `resident[i]` says node `i` is loaded, `damaged[i]` that it can never be
/// (missing entries are false). See the module docs for the rule.
pub fn select(
    nodes: &[SelectNode],
    camera: &SelectCamera,
    budgets: &Budgets,
    resident: &[bool],
    damaged: &[bool],
) -> Selection {
    let mut out = Selection::default();
    select_into(nodes, camera, budgets, resident, damaged, &mut out);
    out
}

/// [`select`] into `out` (its buffers reused). An empty `nodes` selects nothing.
pub fn select_into(
    nodes: &[SelectNode],
    camera: &SelectCamera,
    budgets: &Budgets,
    resident: &[bool],
    damaged: &[bool],
    out: &mut Selection,
) {
    out.clear();
    if nodes.is_empty() {
        return;
    }
    let is_resident = |i: usize| resident.get(i).copied().unwrap_or(false);
    let is_damaged = |i: usize| damaged.get(i).copied().unwrap_or(false);
    // Saturating: a table read from JSON may hold any sizes.
    let bytes = |i: usize| nodes[i].bytes.saturating_add(budgets.node_overhead);
    let planes = frustum_planes(&Mat4::from_cols_array(&camera.view_proj));
    let in_frustum = |i: usize| {
        let n = &nodes[i];
        aabb_in_frustum(&planes, n.bounds_min.into(), n.bounds_max.into())
    };
    let k = camera.px_per_unit();
    let eye = Vec3::from(camera.eye);
    let sse_of = |n: &SelectNode| {
        let d = box_distance(eye, n.bounds_min.into(), n.bounds_max.into());
        let s = if d <= 0.0 {
            f32::INFINITY
        } else {
            n.geometric_error * k / d
        };
        (s, d)
    };
    // Children are visited once each (the table is a tree), so a node is wanted at most once.
    let want = |out: &mut Selection, i: usize, sse: f32, distance: f32| {
        if !is_damaged(i) {
            out.wanted.push(Wanted {
                node: i as u32,
                sse_px: sse,
                distance,
            });
        }
    };
    let root_dist = sse_of(&nodes[0]);
    if !in_frustum(0) {
        out.culled_nodes = 1;
    } else if !is_resident(0) {
        want(out, 0, root_dist.0, root_dist.1);
    } else {
        out.touched.push(0);
        let mut splats = u64::from(nodes[0].splat_count);
        let mut working = bytes(0);
        let mut heap = BinaryHeap::new();
        if nodes[0].child_count > 0 {
            heap.push(Key(root_dist.0, 0));
        } else {
            out.draw.push(0);
        }
        let mut visible = Vec::new();
        while let Some(Key(sse, i)) = heap.pop() {
            let i = i as usize;
            let n = nodes[i];
            if sse <= budgets.sse_px {
                out.draw.push(i as u32);
                continue;
            }
            visible.clear();
            // Children beyond the table (not in a validated file) are never visible.
            for c in n.children().filter(|&c| c < nodes.len()) {
                if in_frustum(c) {
                    visible.push(c);
                }
            }
            let kid_splats: u64 = visible
                .iter()
                .map(|&c| u64::from(nodes[c].splat_count))
                .sum();
            let kid_bytes = visible
                .iter()
                .fold(0u64, |a, &c| a.saturating_add(bytes(c)));
            if visible.iter().any(|&c| is_damaged(c)) {
                // A damaged child can never replace its parent: keep the parent.
                out.draw.push(i as u32);
                continue;
            }
            let own = u64::from(n.splat_count);
            let all_resident = visible.iter().all(|&c| is_resident(c));
            // While the children load the parent is drawn: reserve the larger.
            let cost = if all_resident {
                kid_splats
            } else {
                kid_splats.max(own)
            };
            if splats - own + cost > budgets.splats
                || working.saturating_add(kid_bytes) > budgets.bytes
            {
                out.draw.push(i as u32);
                continue;
            }
            splats = splats - own + cost;
            working += kid_bytes;
            out.culled_nodes += n.child_count as usize - visible.len();
            for &c in &visible {
                if is_resident(c) {
                    out.touched.push(c as u32);
                } else {
                    let (s, d) = sse_of(&nodes[c]);
                    want(out, c, s.max(sse), d);
                }
            }
            if all_resident {
                for &c in &visible {
                    if nodes[c].child_count > 0 {
                        heap.push(Key(sse_of(&nodes[c]).0, c as u32));
                    } else {
                        out.draw.push(c as u32);
                    }
                }
            } else {
                out.draw.push(i as u32);
            }
        }
        out.working_set_bytes = working;
    }
    out.drawn_splats = out
        .draw
        .iter()
        .map(|&i| u64::from(nodes[i as usize].splat_count))
        .sum();
    // Highest error first, then nearest; a stable sort keeps the order found on ties.
    out.wanted.sort_by(|a, b| {
        b.sse_px
            .total_cmp(&a.sse_px)
            .then(a.distance.total_cmp(&b.distance))
    });
}

/// The selection once every node it wants is resident: [`select`] again and
/// again, each time making the wanted nodes resident, until it wants none
/// (what streaming converges to when nothing is evicted). Returns the
/// resident set reached, the final selection and the number of selections
/// made.
pub fn select_converged(
    nodes: &[SelectNode],
    camera: &SelectCamera,
    budgets: &Budgets,
) -> (Vec<bool>, Selection, usize) {
    select_converged_policy(nodes, camera, budgets, Policy::Budgets)
}

/// [`select_converged`] under `policy` ([`select_policy_into`]).
pub fn select_converged_policy(
    nodes: &[SelectNode],
    camera: &SelectCamera,
    budgets: &Budgets,
    policy: Policy,
) -> (Vec<bool>, Selection, usize) {
    let mut resident = vec![false; nodes.len()];
    let mut sel = Selection::default();
    // Each round makes at least one more node resident.
    for round in 1..=nodes.len() + 1 {
        select_policy_into(nodes, camera, budgets, policy, &resident, &[], &mut sel);
        if sel.wanted.is_empty() {
            return (resident, sel, round);
        }
        for w in &sel.wanted {
            resident[w.node as usize] = true;
        }
    }
    (resident, sel, nodes.len() + 1)
}

/// Which rule chooses the nodes: the level of detail within the budgets, or
/// one level's cut whole (`octaplay --level L`). Both go through
/// [`select_policy_into`]; the streaming player ([`crate::Lod`]) and
/// `--dump-selection` take it as given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Policy {
    /// Refine by screen-space error within [`Budgets`] ([`select_into`]).
    #[default]
    Budgets,
    /// Want and draw every node of [`level_cut`]`(level)` ([`select_cut_into`]);
    /// the splat budget and the threshold do not apply, and the byte budget is
    /// checked once, before streaming, by [`level_fit`].
    Level {
        /// The level (0 is the finest).
        level: u8,
    },
}

/// The nodes that show `level` alone, ascending: every node of level ≤
/// `level` whose parent has a level above it (a complete cut of the tree with
/// replacement refinement; level 0 is every leaf; a level above the root's is
/// the root). The same rule as [`octasplat_format::SplatFile::level_cut`],
/// over the plain node table.
pub fn level_cut(nodes: &[SelectNode], level: u8) -> Vec<u32> {
    let parents = parents(nodes);
    (0..nodes.len())
        .filter(|&i| {
            nodes[i].level <= level && parents[i].is_none_or(|p| nodes[p as usize].level > level)
        })
        .map(|i| i as u32)
        .collect()
}

/// Each node's parent (`None` for the root and for nodes no entry names as a
/// child); children beyond the table are ignored.
pub fn parents(nodes: &[SelectNode]) -> Vec<Option<u32>> {
    let mut p = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n.children().filter(|&c| c < nodes.len()) {
            p[c] = Some(i as u32);
        }
    }
    p
}

/// What a whole cut costs ([`level_fit`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CutCost {
    /// Nodes in the cut.
    pub nodes: usize,
    /// Splats in the cut.
    pub splats: u64,
    /// Bytes of the cut's data on the GPU ([`SelectNode::bytes`] summed).
    pub data_bytes: u64,
    /// Bytes charged per node beyond its data ([`Budgets::node_overhead`]).
    pub node_overhead: u64,
}

impl CutCost {
    /// The bytes charged for the whole cut: its data and every node's overhead.
    pub fn total_bytes(&self) -> u64 {
        self.data_bytes
            .saturating_add((self.nodes as u64).saturating_mul(self.node_overhead))
    }
}

/// The cost of `cut` with `node_overhead` bytes charged per node.
pub fn level_fit(nodes: &[SelectNode], cut: &[u32], node_overhead: u64) -> CutCost {
    let mut c = CutCost {
        nodes: cut.len(),
        splats: 0,
        data_bytes: 0,
        node_overhead,
    };
    for &i in cut {
        let n = &nodes[i as usize];
        c.splats += u64::from(n.splat_count);
        c.data_bytes = c.data_bytes.saturating_add(n.bytes);
    }
    c
}

/// [`select_into`] or [`select_cut_into`] (with [`level_cut`]) by `policy`.
/// A caller that selects every frame under [`Policy::Level`] keeps the cut
/// and calls [`select_cut_into`] itself.
pub fn select_policy_into(
    nodes: &[SelectNode],
    camera: &SelectCamera,
    budgets: &Budgets,
    policy: Policy,
    resident: &[bool],
    damaged: &[bool],
    out: &mut Selection,
) {
    match policy {
        Policy::Budgets => select_into(nodes, camera, budgets, resident, damaged, out),
        Policy::Level { level } => {
            let cut = level_cut(nodes, level);
            select_cut_into(
                nodes,
                camera,
                &cut,
                budgets.node_overhead,
                resident,
                damaged,
                out,
            );
        }
    }
}

/// `cut` (ascending) with every damaged node replaced by its nearest
/// ancestor not known to be damaged, which stands in for all of its
/// descendants in the cut (replacement refinement: it covers them, so no
/// hole and no overlap); a damaged node without such an ancestor is dropped.
/// Ascending. Without damaged nodes it is `cut` itself.
pub fn intact_cut(nodes: &[SelectNode], cut: &[u32], damaged: &[bool]) -> Vec<u32> {
    let is_damaged = |i: u32| damaged.get(i as usize).copied().unwrap_or(false);
    if !cut.iter().any(|&i| is_damaged(i)) {
        return cut.to_vec();
    }
    let parents = parents(nodes);
    let mut stand_in = vec![false; nodes.len()];
    for &i in cut.iter().filter(|&&i| is_damaged(i)) {
        let mut p = parents[i as usize];
        while let Some(a) = p {
            if !is_damaged(a) {
                stand_in[a as usize] = true;
                break;
            }
            p = parents[a as usize];
        }
    }
    let under_stand_in = |i: u32| {
        let mut p = parents[i as usize];
        while let Some(a) = p {
            if stand_in[a as usize] {
                return true;
            }
            p = parents[a as usize];
        }
        false
    };
    let mut out: Vec<u32> = cut
        .iter()
        .copied()
        .chain((0..nodes.len() as u32).filter(|&a| stand_in[a as usize]))
        .filter(|&i| !is_damaged(i) && !under_stand_in(i))
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// The [`Policy::Level`] rule over a cut ([`level_cut`], ascending): every
/// node of the cut ([`intact_cut`] where nodes are damaged) is wanted until
/// it is resident (in the order of [`Selection::wanted`]: highest
/// screen-space error, then nearest), and every resident one that meets the
/// view frustum is drawn, in ascending node order (file order, whatever the
/// camera; the others count in [`Selection::culled_nodes`]). Every resident
/// node of the cut is touched (kept resident while the camera moves), and
/// [`Selection::working_set_bytes`] is the whole cut's cost. Nothing of the
/// cut is ever dropped for a budget: whether it fits is [`level_fit`]'s
/// question, asked once before streaming.
pub fn select_cut_into(
    nodes: &[SelectNode],
    camera: &SelectCamera,
    cut: &[u32],
    node_overhead: u64,
    resident: &[bool],
    damaged: &[bool],
    out: &mut Selection,
) {
    out.clear();
    let is_resident = |i: u32| resident.get(i as usize).copied().unwrap_or(false);
    let intact;
    let cut = if damaged.iter().any(|&d| d) {
        intact = intact_cut(nodes, cut, damaged);
        &intact[..]
    } else {
        cut
    };
    let planes = frustum_planes(&Mat4::from_cols_array(&camera.view_proj));
    let k = camera.px_per_unit();
    let eye = Vec3::from(camera.eye);
    for &i in cut {
        let n = &nodes[i as usize];
        out.working_set_bytes = out
            .working_set_bytes
            .saturating_add(n.bytes.saturating_add(node_overhead));
        let visible = aabb_in_frustum(&planes, n.bounds_min.into(), n.bounds_max.into());
        if !visible {
            out.culled_nodes += 1;
        }
        if is_resident(i) {
            out.touched.push(i);
            if visible {
                out.draw.push(i);
                out.drawn_splats += u64::from(n.splat_count);
            }
        } else {
            let d = box_distance(eye, n.bounds_min.into(), n.bounds_max.into());
            let sse = if d <= 0.0 {
                f32::INFINITY
            } else {
                n.geometric_error * k / d
            };
            out.wanted.push(Wanted {
                node: i,
                sse_px: sse,
                distance: d,
            });
        }
    }
    out.wanted.sort_by(|a, b| {
        b.sse_px
            .total_cmp(&a.sse_px)
            .then(a.distance.total_cmp(&b.distance))
    });
}

/// `f32` in JSON with infinity as `null` (JSON has no infinity).
mod inf_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f32(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
        Ok(Option::<f32>::deserialize(d)?.unwrap_or(f32::INFINITY))
    }
}

/// The camera of a [`SelectionDump`]: the look-at camera (local frame) and
/// the image size it was resolved for, and the [`SelectCamera`] made of it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DumpCamera {
    /// Eye position (local frame).
    pub eye: [f32; 3],
    /// Point looked at (local frame).
    pub target: [f32; 3],
    /// Up direction.
    pub up: [f32; 3],
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// What [`select`] was given.
    pub select: SelectCamera,
}

/// A selection for a file and a camera, as `octaplay --dump-selection` writes
/// it: the inputs of [`select`] and, for the resident set where every wanted
/// node is resident ([`select_converged`]), its outputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SelectionDump {
    /// `"octasplat-selection"`.
    pub format: String,
    /// Version of this layout, 1.
    pub version: u32,
    /// The file, as given.
    pub file: String,
    /// World = origin + local.
    pub origin: [f64; 3],
    /// The camera.
    pub camera: DumpCamera,
    /// The budgets.
    pub budgets: Budgets,
    /// The rule the selection followed (absent in dumps written before
    /// `--level` could be dumped: [`Policy::Budgets`]).
    #[serde(default)]
    pub policy: Policy,
    /// The node table, by node index.
    pub nodes: Vec<SelectNode>,
    /// The resident nodes the selection below was made with, ascending.
    pub resident: Vec<u32>,
    /// Selections made to reach it (each made the nodes it wanted resident).
    pub rounds: usize,
    /// The selection (its `wanted` list is empty).
    pub selection: Selection,
}

/// What to dump: the image size, the camera and the budgets, as on the
/// command line (`None`: the defaults of a CPU adapter, since no GPU is
/// opened: [`crate::lod::AdapterClass::Cpu`]'s splat budget and node
/// overhead, and [`crate::lod::default_vram`] with wgpu's default buffer
/// limit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DumpOptions {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The camera (world coordinates; the home view where not given).
    pub world_camera: CameraSpec,
    /// Splat budget.
    pub budget: Option<u64>,
    /// Byte budget.
    pub vram: Option<u64>,
    /// Screen-space error threshold, pixels.
    pub sse_px: f32,
    /// Dump [`Policy::Level`] for this level instead of [`Policy::Budgets`].
    pub level: Option<u8>,
}

/// The [`SelectionDump`] of `file` for `opts`, without a GPU.
pub fn selection_dump(file: &Path, opts: &DumpOptions) -> Result<SelectionDump, PlayerError> {
    use crate::lod::{AdapterClass, default_vram, node_overhead_bytes};
    if opts.width == 0 || opts.height == 0 {
        return Err(crate::OptionError::EmptyImage {
            width: opts.width,
            height: opts.height,
        }
        .into());
    }
    if !(opts.sse_px.is_finite() && opts.sse_px > 0.0) {
        return Err(crate::OptionError::Sse(opts.sse_px).into());
    }
    let index = FileIndex::open(file)?;
    let aspect = opts.width as f32 / opts.height as f32;
    let camera = opts.world_camera.resolve(&index, aspect)?;
    let nodes = index.select_nodes();
    let class = AdapterClass::Cpu;
    let splats = opts.budget.unwrap_or(class.default_budget()).max(1);
    let node_overhead = node_overhead_bytes(class);
    let (policy, bytes) = match opts.level {
        Some(level) => {
            let cut = level_cut(&nodes, level);
            if opts.budget.is_some() {
                return Err(crate::OptionError::BudgetWithLevel(level).into());
            }
            let vram = crate::lod::level_vram(&nodes, &cut, level, node_overhead, opts.vram, file)?;
            (Policy::Level { level }, vram)
        }
        None => (
            Policy::Budgets,
            opts.vram.unwrap_or_else(|| {
                default_vram(
                    splats,
                    index.bytes_per_splat(),
                    wgpu::Limits::default().max_buffer_size,
                )
            }),
        ),
    };
    let budgets = Budgets {
        splats,
        bytes,
        node_overhead,
        sse_px: opts.sse_px,
    };
    let select_camera = SelectCamera::new(&camera, aspect, opts.height, index.bounds);
    let (resident, selection, rounds) =
        select_converged_policy(&nodes, &select_camera, &budgets, policy);
    Ok(SelectionDump {
        format: "octasplat-selection".into(),
        version: 1,
        file: file.display().to_string(),
        origin: index.origin,
        camera: DumpCamera {
            eye: camera.eye.into(),
            target: camera.target.into(),
            up: camera.up.into(),
            width: opts.width,
            height: opts.height,
            select: select_camera,
        },
        budgets,
        policy,
        nodes,
        resident: (0..resident.len() as u32)
            .filter(|&i| resident[i as usize])
            .collect(),
        rounds,
        selection,
    })
}

/// Write the [`selection_dump`] of `file` for `opts` to `out` as JSON
/// (atomically; an existing directory or device at `out`, or the input
/// itself, is refused).
pub fn dump_selection(file: &Path, out: &Path, opts: &DumpOptions) -> Result<(), PlayerError> {
    octasplat_format::atomic::refuse_overwrite(out, &[file]).map_err(PlayerError::Output)?;
    let dump = selection_dump(file, opts)?;
    let mut f = octasplat_format::atomic::AtomicFile::create(out).map_err(PlayerError::Output)?;
    serde_json::to_writer_pretty(&mut f, &dump)
        .map_err(|e| PlayerError::Output(f.error(std::io::Error::other(e))))?;
    std::io::Write::write_all(&mut f, b"\n").map_err(|e| PlayerError::Output(f.error(e)))?;
    f.commit().map_err(PlayerError::Output)?;
    Ok(())
}
