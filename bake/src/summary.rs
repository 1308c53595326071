//! What a bake reports: the `--json` summary and the file's metadata.

use serde::Serialize;
use std::fmt::Write as _;

/// Time, throughput and peak memory of one stage.
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageStat {
    /// Stage name: read, prepare, neighbours, normals, orientation, fit, write.
    pub name: String,
    /// Wall time in seconds.
    pub seconds: f64,
    /// Items processed (points, or edges for orientation).
    pub items: u64,
    /// Items per second.
    pub items_per_second: f64,
    /// Peak resident memory (VmHWM) in bytes at the end of the stage, when known.
    pub peak_bytes: Option<u64>,
    /// Whether the peak was reset at the start of the stage (else it is the process peak so far).
    pub peak_is_per_stage: bool,
}

impl StageStat {
    /// A stage of `items` in `seconds` (its rate 0 when no time was measured).
    pub fn new(
        name: String,
        seconds: f64,
        items: u64,
        peak_bytes: Option<u64>,
        peak_is_per_stage: bool,
    ) -> Self {
        Self {
            name,
            seconds,
            items,
            items_per_second: if seconds > 0.0 {
                items as f64 / seconds
            } else {
                0.0
            },
            peak_bytes,
            peak_is_per_stage,
        }
    }
}

/// Point counts: read, skipped, repaired, used.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PointCounts {
    /// Points delivered by the readers.
    pub read: u64,
    /// Skipped for NaN/Inf coordinates or an invalid flag (readers and baker together).
    pub skipped_invalid: u64,
    /// Exact duplicates merged.
    pub duplicates_merged: u64,
    /// Isolated outliers removed.
    pub outliers_removed: u64,
    /// Neighbourhoods on a line (flat splat, arbitrary perpendicular normal).
    pub degenerate_collinear: u64,
    /// Neighbourhoods without spread (flat splat, default frame).
    pub degenerate_coincident: u64,
    /// Splats whose result was non-finite and replaced by a flat splat.
    pub nonfinite_repaired: u64,
    /// Points without a known scanner position when other points have one.
    pub no_viewpoint: u64,
    /// Points baked into splats.
    pub used: u64,
}

/// Fit statistics.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct FitCounts {
    /// Splats with a cubic lift.
    pub cubic: u64,
    /// Fell back to quadratic.
    pub quadratic: u64,
    /// Fell back to linear.
    pub linear: u64,
    /// Flat (degree 0): degenerate, flat mode, or every degree rejected.
    pub flat: u64,
    /// Degree attempts rejected as ill-conditioned.
    pub ill_conditioned: u64,
    /// Degree attempts rejected for an excessive lift.
    pub lift_rejected: u64,
    /// Sectors with no neighbour (filled from the other sectors).
    pub empty_sectors: u64,
    /// ω values raised to the lower bound.
    pub omega_clamped_min: u64,
    /// ω values lowered to the upper bound.
    pub omega_clamped_max: u64,
    /// Viewpoint orientation: splats refitted in the flipped frame because their fitted
    /// centre normal (tilted by the MLS gradient) faced away from the viewpoint.
    pub viewpoint_flipped: u64,
}

/// `$a.f += $b.f` for each field `f` named (the sums of counts over tiles).
macro_rules! add_fields {
    ($a:expr, $b:expr; $($f:ident),+ $(,)?) => { $( $a.$f += $b.$f; )+ };
}
pub(crate) use add_fields;

impl FitCounts {
    /// Add another bake's (or tile's) counts.
    pub(crate) fn add(&mut self, o: &FitCounts) {
        add_fields!(self, o; cubic, quadratic, linear, flat, ill_conditioned, lift_rejected,
            empty_sectors, omega_clamped_min, omega_clamped_max, viewpoint_flipped);
    }
}

/// The summary of a bake (what `--json` prints).
#[derive(Clone, Debug, Default, Serialize)]
pub struct BakeSummary {
    /// "octabake".
    pub tool: String,
    /// Crate version.
    pub version: String,
    /// Input files.
    pub inputs: Vec<String>,
    /// Output file, when written.
    pub output: Option<String>,
    /// f64 origin of the local frame.
    pub origin: [f64; 3],
    /// Parameters.
    pub params: crate::params::BakeParams,
    /// Point counts.
    pub points: PointCounts,
    /// Connected components of the k-NN graph.
    pub components: u64,
    /// Fit statistics.
    pub fit: FitCounts,
    /// Per-stage statistics.
    pub stages: Vec<StageStat>,
    /// Total wall time.
    pub total_seconds: f64,
    /// Process peak memory (VmHWM) at the end, bytes.
    pub peak_bytes: Option<u64>,
    /// Output file size.
    pub output_bytes: Option<u64>,
    /// Output nodes (all levels).
    pub nodes: Option<u64>,
    /// Levels of the hierarchy (the root's level + 1).
    pub levels: Option<u32>,
    /// Splats written over all levels.
    pub splats_written: Option<u64>,
    /// Output bytes per splat.
    pub bytes_per_splat: Option<f64>,
    /// Tiles of the bake.
    pub tiles: Option<u64>,
    /// Orientation votes the merge read (halo points whose frame a tile computed exactly).
    pub merge_votes: Option<u64>,
    /// The most votes the merge held at once: those about one tile's points, from every
    /// tile that has them in its halo (the merge reads them owner tile by owner tile).
    pub merge_votes_peak: Option<u64>,
}

fn mib(b: Option<u64>) -> String {
    b.map(|b| format!("{:.1} MiB", b as f64 / (1024.0 * 1024.0)))
        .unwrap_or_else(|| "n/a".into())
}

impl BakeSummary {
    /// Human-readable summary.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        let p = &self.points;
        let f = &self.fit;
        let _ = writeln!(
            s,
            "{} {}: {}",
            self.tool,
            self.version,
            self.inputs.join(", ")
        );
        let _ = writeln!(
            s,
            "points: {} read, {} used; skipped {} invalid; merged {} duplicates; removed {} outliers",
            p.read, p.used, p.skipped_invalid, p.duplicates_merged, p.outliers_removed
        );
        let _ = writeln!(
            s,
            "degenerate: {} collinear, {} coincident; {} non-finite repaired; {} without viewpoint",
            p.degenerate_collinear, p.degenerate_coincident, p.nonfinite_repaired, p.no_viewpoint
        );
        let _ = writeln!(
            s,
            "orientation: {} ({} connected components, {} splats refitted to face their viewpoint); k = {}",
            self.params.orient_used, self.components, f.viewpoint_flipped, self.params.recipe.k
        );
        let _ = writeln!(
            s,
            "fit: {} cubic, {} quadratic, {} linear, {} flat; {} ill-conditioned, {} lift-rejected attempts",
            f.cubic, f.quadratic, f.linear, f.flat, f.ill_conditioned, f.lift_rejected
        );
        let _ = writeln!(
            s,
            "omega: {} empty sectors, {} raised to {}h, {} lowered to {}h",
            f.empty_sectors,
            f.omega_clamped_min,
            self.params.recipe.omega_min,
            f.omega_clamped_max,
            self.params.recipe.omega_max
        );
        for st in &self.stages {
            let _ = writeln!(
                s,
                "  {:<12} {:>8.3} s  {:>12.0} /s  peak {}",
                st.name,
                st.seconds,
                st.items_per_second,
                mib(st.peak_bytes)
            );
        }
        let _ = writeln!(
            s,
            "total {:.3} s, peak {}",
            self.total_seconds,
            mib(self.peak_bytes)
        );
        if let (Some(out), Some(b)) = (&self.output, self.output_bytes) {
            let _ = writeln!(
                s,
                "wrote {out}: {b} bytes, {} splats in {} nodes over {} levels, {:.1} bytes/splat",
                self.splats_written.unwrap_or(0),
                self.nodes.unwrap_or(0),
                self.levels.unwrap_or(0),
                self.bytes_per_splat.unwrap_or(0.0)
            );
        }
        s
    }
}
