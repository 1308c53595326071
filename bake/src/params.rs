//! The bake's one parameter model: [`Recipe`], everything that changes the output
//! bytes (validated once, stored verbatim in the manifest, compared with `==` when
//! a work directory is resumed, written into the file's metadata), apart from
//! [`RunOptions`], how a run goes (threads, progress, work directory and the
//! [`MemoryBudget`], which owns every memory formula of the bake).
//!
//! A new bake option is a field of [`Recipe`] (with its default and its check in
//! [`Recipe::validate`]) and its flag in `main.rs`; the metadata lists the recipe's
//! fields in its own (historical) order, and a test fails when one is missing there.

use crate::io::InputFormat;
use crate::{Axes, BakeError, MAX_NODE_SPLATS, MIN_NODE_SPLATS, Orient};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What changes the output bytes: every parameter a bake's splats depend on.
/// `Default` gives the measured defaults (see `bake/README.md`). Its serde form is the
/// manifest's `options` (field order and names are that form: keep them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Recipe {
    /// Neighbours per point (10..=64: the cubic fit has 10 coefficients).
    pub k: usize,
    /// Orientation method.
    pub orient: Orient,
    /// The viewpoint (world coordinates) of every point whose file gives no scanner
    /// position; points with a known scanner position (E57 poses, PCD `VIEWPOINT`) keep theirs.
    pub viewpoint: Option<[f64; 3]>,
    /// Flat splats: no polynomial lift, the splat's normal on all 9 vertices.
    pub flat: bool,
    /// Most splats per node of the hierarchy (256..=1 048 576): leaves are octree
    /// cells of at most this many points, and so is every coarser node.
    pub node_splats: u32,
    /// Input format override (`None`: from each file's extension); by name.
    #[serde(with = "format_name")]
    pub format: Option<InputFormat>,
    /// Centre the covariance at the weighted centroid instead of at the point (paper).
    pub centroid: bool,
    /// Where the splat axes κ1, κ2 come from (see [`Axes`]).
    pub axes: Axes,
    /// Let the point itself enter the MLS fit (weight 1, height 0).
    pub fit_includes_center: bool,
    /// Move the whole splat onto the MLS surface (centre `r + p(x0)·n`) instead of through `r`.
    pub project_center: bool,
    /// Choose the MLS degree per point by AICc (else: always the highest well-conditioned one).
    pub select_degree: bool,
    /// Lower bound of ω as a multiple of `h`.
    pub omega_min: f32,
    /// Upper bound of ω as a multiple of `h`.
    pub omega_max: f32,
    /// A point whose `h` exceeds this multiple of its neighbours' median `h` is an isolated outlier.
    pub outlier_ratio: f32,
    /// Pack the nodes (format/SPEC.md, *Packed nodes*: every vertex within 1/16 of its
    /// node's geometric error, normals within 2°, attributes exact; a v3 file). Absent
    /// from the manifest and the metadata when off, so unpacked bakes keep their bytes.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub pack: bool,
}

impl Default for Recipe {
    fn default() -> Self {
        Self {
            k: crate::fit::DEFAULT_K,
            orient: Orient::Auto,
            viewpoint: None,
            flat: false,
            node_splats: 8_192,
            format: None,
            centroid: crate::normals::DEFAULT_CENTROID,
            axes: Axes::default(),
            fit_includes_center: crate::fit::DEFAULT_FIT_INCLUDES_CENTER,
            project_center: crate::fit::DEFAULT_PROJECT_CENTER,
            select_degree: crate::fit::DEFAULT_SELECT_DEGREE,
            omega_min: crate::fit::DEFAULT_OMEGA_MIN,
            omega_max: crate::fit::DEFAULT_OMEGA_MAX,
            outlier_ratio: crate::knn::DEFAULT_OUTLIER_RATIO,
            pack: false,
        }
    }
}

impl Recipe {
    /// Check every parameter's range.
    pub fn validate(&self) -> Result<(), BakeError> {
        let bad = |m: String| Err(BakeError::InvalidOption(m));
        if !(10..=64).contains(&self.k) {
            return bad(format!(
                "--k {}: must be between 10 (a cubic has 10 coefficients) and 64",
                self.k
            ));
        }
        if !(MIN_NODE_SPLATS..=MAX_NODE_SPLATS).contains(&self.node_splats) {
            return bad(format!(
                "--node-splats {}: must be between {MIN_NODE_SPLATS} and {MAX_NODE_SPLATS}",
                self.node_splats
            ));
        }
        if !(self.omega_min > 0.0 && self.omega_max >= self.omega_min) {
            return bad(format!(
                "omega bounds {}..{} (units of h): need 0 < min <= max",
                self.omega_min, self.omega_max
            ));
        }
        if !(self.outlier_ratio > 1.0) {
            return bad("outlier ratio must exceed 1".into());
        }
        if let Some(v) = self.viewpoint
            && !v.iter().all(|c| c.is_finite())
        {
            return bad(format!("--viewpoint {v:?} is not finite"));
        }
        Ok(())
    }

    /// The fit's parameters.
    pub(crate) fn fit_params(&self) -> crate::fit::FitParams {
        crate::fit::FitParams {
            flat: self.flat,
            include_center: self.fit_includes_center,
            project_center: self.project_center,
            omega_min: self.omega_min,
            omega_max: self.omega_max,
            select_degree: self.select_degree,
            curvature_axes: self.axes == Axes::Curvature,
            weight_width: 1.0,
        }
    }
}

/// `Option<InputFormat>` as its name (`"ply"`, …) or `null`.
mod format_name {
    use super::InputFormat;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(f: &Option<InputFormat>, s: S) -> Result<S::Ok, S::Error> {
        match f {
            Some(f) => s.serialize_some(f.name()),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<InputFormat>, D::Error> {
        Option::<String>::deserialize(d)?
            .map(|n| n.parse().map_err(serde::de::Error::custom))
            .transpose()
    }
}

/// The memory a bake may use (`--memory`), and every figure derived from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryBudget(u64);

impl MemoryBudget {
    /// The smallest budget: 1 MiB.
    pub const MIN: u64 = 1 << 20;

    /// Memory a tile needs per point (own and halo), measured as VmHWM over 1 M-point
    /// tiles (BENCHMARKS.md, "tile memory"), rounded up.
    pub const BYTES_PER_POINT: u64 = 640;

    /// Memory not available to a tile's points: the process, thread stacks, buffers.
    pub const BASE_BYTES: u64 = 48 << 20;

    /// Smallest tile capacity (points), whatever the budget.
    pub const MIN_TILE_POINTS: u64 = 4096;

    /// A budget of `bytes` (at least [`MemoryBudget::MIN`]).
    pub fn new(bytes: u64) -> Result<Self, String> {
        if bytes < Self::MIN {
            return Err(format!("{bytes} bytes: at least 1M"));
        }
        Ok(Self(bytes))
    }

    /// Parse `--memory`: a size in the project's one grammar
    /// ([`octasplat_format::size::parse_bytes`]: `512M`, `8G`, `1.5GiB`, `2000000000`),
    /// at least 1 MiB.
    pub fn parse(s: &str) -> Result<Self, String> {
        let b = octasplat_format::size::parse_bytes(s)?;
        if b < Self::MIN {
            return Err(format!("{s:?}: at least 1M"));
        }
        Ok(Self(b))
    }

    /// The default: a quarter of the physical memory (the page cache, the tile files
    /// and other programs need the rest), at least 256 MiB.
    pub fn quarter_of_ram() -> Self {
        let total = std::fs::read_to_string("/proc/meminfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("MemTotal:"))
                    .and_then(|l| l.split_whitespace().nth(1))
                    .and_then(|v| v.parse::<u64>().ok())
            })
            .map_or(8 << 30, |kb| kb * 1024);
        Self((total / 4).max(256 << 20))
    }

    /// The budget in bytes.
    pub fn bytes(self) -> u64 {
        self.0
    }

    /// The points per tile that keep a bake under the budget: 3/4 of what is left
    /// after [`MemoryBudget::BASE_BYTES`] at [`MemoryBudget::BYTES_PER_POINT`] (the
    /// rest is for the halo).
    pub fn tile_capacity(self) -> u64 {
        Self::capacity_of(self.0)
    }

    /// [`MemoryBudget::tile_capacity`] of a budget of `bytes` (a manifest's record).
    pub fn capacity_of(bytes: u64) -> u64 {
        (bytes.saturating_sub(Self::BASE_BYTES) / Self::BYTES_PER_POINT * 3 / 4)
            .max(Self::MIN_TILE_POINTS)
    }

    /// What baking a tile of `points` points (and its halo) needs: the inverse of
    /// [`MemoryBudget::tile_capacity`].
    pub fn for_tile(points: u64) -> u64 {
        Self::BASE_BYTES + points * Self::BYTES_PER_POINT * 4 / 3
    }

    /// Most bytes the plan's histogram takes: a sixteenth of the budget, at least 1 MiB.
    pub fn histogram_bytes(self) -> u64 {
        (self.0 / 16).max(1 << 20)
    }

    /// The far-outlier sample's size: the sample holds up to twice this many points
    /// of `per_point` bytes, which are at most a thirty-second of the budget, but
    /// never fewer than `floor` nor more than `ceiling` points.
    pub(crate) fn sample_points(self, per_point: u64, floor: usize, ceiling: usize) -> usize {
        usize::try_from(self.0 / 32 / per_point)
            .unwrap_or(usize::MAX)
            .clamp(floor, ceiling)
    }
}

impl Default for MemoryBudget {
    fn default() -> Self {
        Self::quarter_of_ram()
    }
}

/// A switch another thread sets to stop a bake ([`RunOptions::cancel`]): the bake
/// checks it before each tile and each merged node and then fails with
/// [`BakeError::Cancelled`], leaving no output (a tile already started finishes first).
#[derive(Clone, Debug, Default)]
pub struct Cancel(std::sync::Arc<std::sync::atomic::AtomicBool>);

impl Cancel {
    /// Ask the bake to stop.
    pub fn cancel(&self) {
        self.0.store(true, std::sync::atomic::Ordering::SeqCst);
    }
    /// Whether it was asked.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(std::sync::atomic::Ordering::SeqCst)
    }
    /// [`BakeError::Cancelled`] when it was asked.
    pub fn check(&self) -> Result<(), BakeError> {
        if self.is_cancelled() {
            return Err(BakeError::Cancelled);
        }
        Ok(())
    }
}

/// One progress report ([`ProgressSink`]): what the bar on a terminal shows.
#[derive(Clone, Debug, PartialEq)]
pub struct ProgressReport {
    /// The stage: `plan`, `tiles` (`tile`) or `merge`.
    pub stage: &'static str,
    /// The share of the expected total time gone (0..=1; never moves back), when known.
    pub fraction: Option<f64>,
    /// The status line (tiles, points per second, ETA).
    pub line: String,
}

/// Where a bake's progress reports go besides stderr (a library caller's own
/// display, such as the Python bindings' tqdm bar): called from the bake's threads,
/// on every progress event and every 200 ms, so it must be quick.
#[derive(Clone)]
pub struct ProgressSink(pub std::sync::Arc<dyn Fn(&ProgressReport) + Send + Sync>);

impl std::fmt::Debug for ProgressSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ProgressSink(..)")
    }
}

/// How a run goes: none of it changes the output bytes.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// No progress on stderr (see [`crate::progress`]).
    pub quiet: bool,
    /// The memory the bake may use: it sets the tile size.
    pub memory: MemoryBudget,
    /// The tiled bake's work directory (`None`: a temporary one, removed at the end).
    /// A given one is kept, so a failed or killed bake resumes from it.
    pub work: Option<PathBuf>,
    /// Set from another thread to stop the bake.
    pub cancel: Cancel,
    /// Progress reports for the caller (`quiet` silences only stderr).
    pub report: Option<ProgressSink>,
}

impl RunOptions {
    /// Check the run's options.
    pub fn validate(&self) -> Result<(), BakeError> {
        if self.threads == Some(0) {
            return Err(BakeError::InvalidOption(
                "--threads must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// Every parameter of a bake: what it makes and how it runs.
#[derive(Clone, Debug, Default)]
pub struct BakeOptions {
    /// What changes the output bytes.
    pub recipe: Recipe,
    /// How the run goes.
    pub run: RunOptions,
}

impl BakeOptions {
    /// The defaults without progress on stderr (tests, benches, library callers).
    pub fn quiet() -> Self {
        Self {
            run: RunOptions {
                quiet: true,
                ..RunOptions::default()
            },
            ..Self::default()
        }
    }

    /// Both halves checked.
    pub fn validate(&self) -> Result<(), BakeError> {
        self.recipe.validate()?;
        self.run.validate()
    }
}

/// The recipe's fields and how the bake resolved them, as the summary (`--json`) and
/// the file's metadata report them (`params`): the serialized form is the metadata's,
/// byte for byte (its own field order, `orient_used`, `threads` and `h_neighbour`
/// beside the recipe's fields, no `format`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BakeParams {
    /// What the bake was asked to make.
    pub recipe: Recipe,
    /// The orientation actually used (`mst`, `viewpoint`, `none`).
    pub orient_used: String,
    /// Worker threads (0 in the file's metadata, which does not depend on it).
    pub threads: usize,
    /// Which neighbour gives h (1-based).
    pub h_neighbour: usize,
}

impl BakeParams {
    /// The parameters of a bake of `recipe` that oriented by `orient_used`.
    pub fn of(recipe: &Recipe, orient_used: Orient) -> Self {
        Self {
            recipe: recipe.clone(),
            orient_used: lower(orient_used),
            threads: rayon::current_num_threads(),
            h_neighbour: crate::knn::H_NEIGHBOUR + 1,
        }
    }
}

fn lower(o: Orient) -> String {
    format!("{o:?}").to_lowercase()
}

impl Serialize for BakeParams {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let r = &self.recipe;
        let mut m = s.serialize_struct("BakeParams", 16)?;
        m.serialize_field("k", &r.k)?;
        m.serialize_field("orient", &lower(r.orient))?;
        m.serialize_field("orient_used", &self.orient_used)?;
        m.serialize_field("viewpoint", &r.viewpoint)?;
        m.serialize_field("threads", &self.threads)?;
        m.serialize_field("flat", &r.flat)?;
        m.serialize_field("node_splats", &r.node_splats)?;
        m.serialize_field("centroid", &r.centroid)?;
        m.serialize_field("fit_includes_center", &r.fit_includes_center)?;
        m.serialize_field("project_center", &r.project_center)?;
        m.serialize_field("select_degree", &r.select_degree)?;
        m.serialize_field("axes", &r.axes)?;
        m.serialize_field("omega_min", &r.omega_min)?;
        m.serialize_field("omega_max", &r.omega_max)?;
        m.serialize_field("outlier_ratio", &r.outlier_ratio)?;
        m.serialize_field("h_neighbour", &self.h_neighbour)?;
        if r.pack {
            m.serialize_field("pack", &r.pack)?;
        }
        m.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recipe with every field off its default (and values that print long in f32).
    fn odd() -> Recipe {
        Recipe {
            k: 17,
            orient: Orient::Viewpoint,
            viewpoint: Some([1.5, -2.0, 1e-3]),
            flat: true,
            node_splats: 300,
            format: Some(InputFormat::Pcd),
            centroid: !Recipe::default().centroid,
            axes: Axes::Curvature,
            fit_includes_center: !Recipe::default().fit_includes_center,
            project_center: !Recipe::default().project_center,
            select_degree: !Recipe::default().select_degree,
            omega_min: 0.1,
            omega_max: 3.3,
            outlier_ratio: 2.7,
            pack: true,
        }
    }

    /// The manifest's `options` as `OptionsRecord` wrote them (manifest layout 3).
    #[test]
    fn the_manifest_form_is_the_options_record_byte_for_byte() {
        let got = serde_json::to_string(&odd()).unwrap();
        let want = format!(
            r#"{{"k":17,"orient":"viewpoint","viewpoint":[1.5,-2.0,0.001],"flat":true,"node_splats":300,"format":"pcd","centroid":{},"axes":"curvature","fit_includes_center":{},"project_center":{},"select_degree":{},"omega_min":0.1,"omega_max":3.3,"outlier_ratio":2.7,"pack":true}}"#,
            !Recipe::default().centroid,
            !Recipe::default().fit_includes_center,
            !Recipe::default().project_center,
            !Recipe::default().select_degree,
        );
        assert_eq!(got, want);
        assert_eq!(serde_json::from_str::<Recipe>(&got).unwrap(), odd());
        let none = serde_json::to_string(&Recipe::default()).unwrap();
        assert!(none.contains(r#""viewpoint":null"#) && none.contains(r#""format":null"#));
        assert_eq!(
            serde_json::from_str::<Recipe>(&none).unwrap(),
            Recipe::default()
        );
        // An unknown format name is an error, not a silent `None`.
        let bad = got.replace(r#""pcd""#, r#""tiff""#);
        assert!(serde_json::from_str::<Recipe>(&bad).is_err());
    }

    /// The metadata's `params` as `summary::BakeParams` wrote them (the file's bytes).
    #[test]
    fn the_metadata_form_is_the_old_bake_params_byte_for_byte() {
        let p = BakeParams {
            recipe: odd(),
            orient_used: "viewpoint".into(),
            threads: 0,
            h_neighbour: 7,
        };
        let got = serde_json::to_string(&p).unwrap();
        let d = Recipe::default();
        let want = format!(
            r#"{{"k":17,"orient":"viewpoint","orient_used":"viewpoint","viewpoint":[1.5,-2.0,0.001],"threads":0,"flat":true,"node_splats":300,"centroid":{},"fit_includes_center":{},"project_center":{},"select_degree":{},"axes":"curvature","omega_min":0.1,"omega_max":3.3,"outlier_ratio":2.7,"h_neighbour":7,"pack":true}}"#,
            !d.centroid, !d.fit_includes_center, !d.project_center, !d.select_degree,
        );
        assert_eq!(got, want);
    }

    /// Every recipe field but `format` (which names a reader, not a parameter of the
    /// splats, and was never in the metadata) is in the metadata: a new option that
    /// is not fails here.
    #[test]
    fn the_metadata_names_every_recipe_field() {
        let keys = |v: serde_json::Value| -> Vec<String> {
            v.as_object().unwrap().keys().cloned().collect()
        };
        let recipe = keys(serde_json::to_value(Recipe::default()).unwrap());
        let meta = keys(serde_json::to_value(BakeParams::default()).unwrap());
        for k in &recipe {
            assert!(
                k == "format" || meta.contains(k),
                "the metadata's params lack the recipe field {k:?}: add it to BakeParams' Serialize"
            );
        }
        assert_eq!(meta.len(), recipe.len() - 1 + 3, "{meta:?}");
    }

    #[test]
    fn memory_formulas() {
        let m = MemoryBudget::parse("1G").unwrap();
        assert_eq!(m.bytes(), 1 << 30);
        assert_eq!(m.tile_capacity(), ((1u64 << 30) - (48 << 20)) / 640 * 3 / 4);
        assert_eq!(MemoryBudget::parse("1M").unwrap().tile_capacity(), 4096);
        assert!(MemoryBudget::parse("1000K").is_err());
        assert!(MemoryBudget::new(1 << 19).is_err());
        // for_tile inverts tile_capacity (to rounding).
        let cap = m.tile_capacity();
        let need = MemoryBudget::for_tile(cap);
        assert!(need <= m.bytes() && m.bytes() - need < 4096, "{need}");
        assert_eq!(m.histogram_bytes(), 64 << 20);
        assert!(MemoryBudget::quarter_of_ram().bytes() >= 256 << 20);
    }
}
