//! What every stage of the bake shares: the bake's result types ([`Baked`],
//! [`BakedNode`]), the node hand-over between the stages and the output sinks
//! ([`NodeOut`], [`NodeSink`]), the options' validation, the worker pool and the
//! geometric error of a node. It depends on no stage, so `tiled`, `output` and
//! `pipeline` depend on it and never on each other in a circle.

use crate::BakeError;
use crate::summary::BakeSummary;
use octasplat_format::Splat;

/// Smallest `--node-splats`.
pub const MIN_NODE_SPLATS: u32 = 256;
/// Largest `--node-splats` (the format's limit).
pub const MAX_NODE_SPLATS: u32 = octasplat_format::spec::MAX_NODE_SPLATS;

/// One node of the hierarchy as the bake produces it.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedNode {
    /// Level: 0 finest.
    pub level: u8,
    /// The spacing its splats are sized for: the median kernel width `h` of its
    /// points among that level's points (local units).
    pub geometric_error: f32,
    /// Its splats: a range of [`Baked::splats`] (level 0) or [`Baked::coarse`].
    pub splats: std::ops::Range<usize>,
    /// Its children, as indices into [`Baked::nodes`] (added before it).
    pub children: Vec<usize>,
}

/// An in-memory bake.
#[derive(Clone, Debug, Default)]
pub struct Baked {
    /// Level-0 splats (one per used point), in Morton order, local frame.
    pub splats: Vec<Splat>,
    /// One colour per level-0 splat, when the cloud had colour.
    pub colors: Option<Vec<[u8; 4]>>,
    /// The splats of the coarser levels, node by node in [`Baked::nodes`] order.
    pub coarse: Vec<Splat>,
    /// One colour per coarse splat (the colour of the point it was made from).
    pub coarse_colors: Option<Vec<[u8; 4]>>,
    /// The hierarchy, in the order the nodes were made (and handed to the file
    /// writer): every leaf first, then level by level; the last node is the root.
    pub nodes: Vec<BakedNode>,
    /// f64 origin of the local frame (world = origin + local).
    pub origin: [f64; 3],
    /// Statistics.
    pub summary: BakeSummary,
}

impl Baked {
    /// The splats of node `i` (an index into [`Baked::nodes`]).
    pub fn node_splats(&self, i: usize) -> &[Splat] {
        let n = &self.nodes[i];
        if n.level == 0 {
            &self.splats[n.splats.clone()]
        } else {
            &self.coarse[n.splats.clone()]
        }
    }

    /// The colours of node `i`'s splats, when the cloud had colour.
    pub fn node_colors(&self, i: usize) -> Option<&[[u8; 4]]> {
        let n = &self.nodes[i];
        if n.level == 0 {
            self.colors.as_deref().map(|c| &c[n.splats.clone()])
        } else {
            self.coarse_colors.as_deref().map(|c| &c[n.splats.clone()])
        }
    }

    /// The nodes in the order a `.osplat` file stores them (root first, breadth
    /// first, children in the order they were given): entry `k` is the index into
    /// [`Baked::nodes`] of the file's node `k`.
    pub fn file_order(&self) -> Vec<usize> {
        let Some(root) = self.nodes.len().checked_sub(1) else {
            return Vec::new();
        };
        let mut order = vec![root];
        let mut i = 0;
        while i < order.len() {
            order.extend_from_slice(&self.nodes[order[i]].children);
            i += 1;
        }
        order
    }
}

/// One finished node, handed to the sink.
pub(crate) struct NodeOut {
    pub level: u8,
    pub geometric_error: f32,
    pub splats: Vec<Splat>,
    pub colors: Option<Vec<[u8; 4]>>,
    /// Intensity, classification and return number per splat, when the cloud has them.
    pub lidar: Option<Vec<(u16, u8, u8)>>,
    /// Sink ids (the order nodes were handed over) of the children.
    pub children: Vec<u32>,
}

/// Where finished nodes go, in order: the file writer or memory.
pub(crate) type NodeSink<'a> = dyn FnMut(NodeOut) -> Result<(), BakeError> + Send + 'a;

/// Whether the splat's centre normal points away from `v` (local frame).
pub(crate) fn faces_away(s: &Splat, v: [f64; 3]) -> bool {
    let (p, n) = (s.centre, s.normals[0]);
    (0..3)
        .map(|a| (v[a] - f64::from(p[a])) * f64::from(n[a]))
        .sum::<f64>()
        < 0.0
}

pub(crate) fn with_pool<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> Result<T, BakeError> + Send,
) -> Result<T, BakeError> {
    match threads {
        None => f(),
        Some(t) => rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .map_err(|e| BakeError::Threads {
                threads: t,
                message: e.to_string(),
            })?
            .install(f),
    }
}

/// The median of `v` (the upper one for an even count); `None` when empty.
fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    let m = v.len() / 2;
    Some(*v.select_nth_unstable_by(m, f32::total_cmp).1)
}

/// A node's geometric error: the median `h` of its points, or (if that is not a
/// positive finite number) the median largest ω of its splats, or 1e-6.
pub(crate) fn geometric_error(h: impl Iterator<Item = f32>, splats: &[Splat]) -> f32 {
    let ok = |x: &f32| x.is_finite() && *x > 0.0;
    median(h.collect())
        .filter(ok)
        .or_else(|| {
            median(
                splats
                    .iter()
                    .map(|s| s.omega.iter().fold(0f32, |a, &b| a.max(b)))
                    .collect(),
            )
            .filter(ok)
        })
        .unwrap_or(1e-6)
}
