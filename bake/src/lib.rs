//! octabake: raw point scans to curved octagonal splats.
//!
//! The pipeline of `../shared/ALGORITHM.md`, stage by stage:
//!
//! 1. **prepare** ([`tiled`] plan and tile, [`prepare`]): non-finite points and far
//!    outliers skipped, a local f64 origin
//!    (the bounding-box centre) subtracted before anything becomes f32, points
//!    sorted by [`octasplat_format::morton::key`] (so the k-NN queries, the
//!    fit blocks and the written chunks are spatially coherent), exact
//!    duplicates merged.
//! 2. **neighbours** ([`knn`]): exact k-NN with a kiddo k-d tree, kernel width
//!    `h` = distance to the 7th neighbour, isolated outliers removed.
//! 3. **normals** ([`normals`]): Gaussian-weighted covariance, eigen frame,
//!    degenerate neighbourhoods detected.
//! 4. **orientation** ([`orient`]): MST (Kruskal over the symmetric k-NN graph)
//!    per connected component, or towards a viewpoint.
//! 5. **fit** ([`fit`]): cubic MLS with h-scaling, conditioning check and
//!    lower-degree fallback, ω1…ω4 with bounds, the eight curved vertices and
//!    their normals (eqs. 4 and 5).
//! 6. **hierarchy** ([`lod`]): leaves are octree cells of at most
//!    [`Recipe::node_splats`] splats; each coarser node re-runs stages 2–5 on
//!    every 4th point of its children (twice the spacing), so every level alone
//!    covers the surface (replacement refinement).
//! 7. **write**: node by node through [`octasplat_format::SplatWriter`], colour as
//!    the `rgba8` attribute.
//!
//! Every stage is a deterministic parallel map (rayon) or a sequential step, so
//! the output is byte-identical for any number of threads.

// `!(x > 0.0)` is deliberate throughout: it is true for NaN too, which is exactly the
// case the guards exist for. Index loops are the clearest way to write the small dense
// linear algebra (Cholesky, covariance) here.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod fit;
pub mod io;
pub mod knn;
pub mod normals;
pub mod orient;
pub mod prepare;
pub mod progress;
mod summary;

pub mod lod;
mod output;
mod params;
mod pipeline;
mod stage;
pub mod tiled;
mod union_find;

pub use output::{merge_to_file, merge_to_memory, up_axis_of};
pub use params::{
    BakeOptions, BakeParams, Cancel, MemoryBudget, ProgressReport, ProgressSink, Recipe, RunOptions,
};
pub use pipeline::{bake_cloud, bake_cloud_to_file, bake_files, default_work};
pub use stage::{Baked, BakedNode, MAX_NODE_SPLATS, MIN_NODE_SPLATS};
pub use summary::{BakeSummary, FitCounts, PointCounts, StageStat};

/// The largest side of a cloud's box (in its own units) the bake accepts: its fits
/// work in f32 on powers of local offsets up to the sixth over a neighbourhood, and a
/// cloud this large already squares to 1e30 of f32's 3.4e38 (measured: the bunny
/// scaled to a side of 9e14 bakes and verifies, as it does at 1.5e-13; scaled to
/// 1.5e29 its splats were NaN).
pub const MAX_EXTENT: f64 = 1e15;

use std::path::PathBuf;

/// How normals get a consistent sign.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Orient {
    /// Viewpoint when every point has a known scanner position (or `--viewpoint`
    /// is given), otherwise the minimal spanning tree.
    #[default]
    Auto,
    /// Minimal spanning tree over the k-NN graph, per connected component,
    /// seeded at the component's highest point (normal towards +z there).
    Mst,
    /// Towards the point's scanner position (or the `--viewpoint`).
    Viewpoint,
    /// Leave the eigenvector signs as they come (for tests and comparisons).
    None,
}

/// Where a splat's tangent axes κ1, κ2 (and so its octagon's orientation) come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axes {
    /// The covariance's two largest eigenvectors (the paper).
    #[default]
    Covariance,
    /// The principal curvature directions of a quadratic MLS fit in the covariance frame.
    Curvature,
}

/// Everything that can make a bake fail. Every variant names the file(s) concerned.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// An input could not be read.
    #[error(transparent)]
    Input(#[from] io::InputError),
    /// The output could not be written.
    #[error("{path}: cannot write the splat file: {source}")]
    Output {
        /// The output file.
        path: PathBuf,
        /// The format crate's error.
        source: octasplat_format::FormatError,
    },
    /// Not enough usable points to bake.
    #[error(
        "{sources}: too few usable points: {found} (after skipping invalid and merging duplicates), need at least {needed}"
    )]
    TooFewPoints {
        /// The input file(s).
        sources: String,
        /// Usable points found.
        found: usize,
        /// Minimum needed.
        needed: usize,
    },
    /// Viewpoint orientation was asked for but some points have no known scanner position.
    #[error(
        "{sources}: --orient viewpoint: {missing} points have no known scanner position; pass --viewpoint X,Y,Z or use --orient mst"
    )]
    NoViewpoint {
        /// The input file(s).
        sources: String,
        /// Points without a viewpoint.
        missing: usize,
    },
    /// The cloud is larger than the bake computes in f32.
    #[error(
        "{sources}: the cloud spans {extent:e} units, more than the {max:e} the bake computes \
         in f32 (squared distances would overflow): check the file's scale factor or units, \
         or rescale the points",
        max = MAX_EXTENT
    )]
    ScaleOutOfRange {
        /// The input file(s).
        sources: String,
        /// The largest side of the cloud's box.
        extent: f64,
    },
    /// Input coordinates too far from the cloud's centre for the f32 local frame.
    #[error(
        "{sources}: {count} points lie beyond the f32 range (±3.4e38) from the cloud's centre \
         {origin:?} (coordinates too large: check the file's scale, offset, byte order)"
    )]
    OutOfRange {
        /// The input file(s).
        sources: String,
        /// Points out of range.
        count: usize,
        /// The local origin (f64 world).
        origin: [f64; 3],
    },
    /// The bake produced no splat at all (every point an outlier or degenerate).
    #[error(
        "{sources}: no splats: of {points} points read, {outliers} were removed as outliers \
         and none gave a splat (is the cloud's extent far too small, or are all points one \
         spot?); nothing was written"
    )]
    NoSplats {
        /// The input file(s).
        sources: String,
        /// Points read.
        points: u64,
        /// Points removed as outliers.
        outliers: u64,
    },
    /// The tiled bake's work directory.
    #[error(transparent)]
    Tiled(#[from] tiled::TiledError),
    /// The bake was cancelled ([`RunOptions::cancel`]); nothing was written.
    #[error("the bake was cancelled; nothing was written")]
    Cancelled,
    /// An option is out of range.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// The worker thread pool could not be built.
    #[error("cannot start {threads} worker threads: {message}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// Why.
        message: String,
    },
}
