//! The bake as one process, and nothing else: plan, every tile, merge
//! ([`crate::tiled`]) into a sink ([`crate::output`]), to a file ([`bake_files`]) or
//! to memory ([`bake_cloud`]), with the work directory's life and the stage timings.

use crate::io::PointCloud;
use crate::output::{merge_file, merge_memory};
use crate::progress::{Progress, Scope, Stages, peak_rss};
use crate::stage::{Baked, with_pool};
use crate::summary::BakeSummary;
use crate::tiled::{self, Source, TileOutcome};
use crate::{BakeError, BakeOptions, Orient};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A private work directory for an in-memory bake: a new directory under a random
/// name in the temporary directory (created here, so nothing planted there is used).
fn temp_work() -> Result<PathBuf, BakeError> {
    tempfile::Builder::new()
        .prefix("octabake-")
        .suffix(".work")
        .tempdir()
        .map(tempfile::TempDir::keep)
        .map_err(|source| {
            tiled::TiledError::Io {
                path: std::env::temp_dir(),
                source,
            }
            .into()
        })
}

/// The default work directory of a bake to `output`: `.NAME.work` beside it, so the
/// same command finds it again after a crash and resumes.
pub fn default_work(output: &Path) -> PathBuf {
    let name = output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out.osplat".into());
    output.with_file_name(format!(".{}.work", tiled::fs::short_name(&name, 6)))
}

/// Plan (or resume the plan) in `work` and bake every tile that is not finished.
fn plan_and_tiles(
    source: Source<'_>,
    work: &Path,
    own_work: bool,
    opts: &BakeOptions,
    stages: &mut Stages,
    progress: &Progress,
) -> Result<tiled::Manifest, BakeError> {
    progress.check_cancel()?;
    stages.begin("plan");
    let plan_progress = |d: u64, t: u64| progress.plan(d, t);
    let (m, reused) = match tiled::plan(source, work, opts, &plan_progress) {
        // Our own work directory left by a crash of another command: nothing in it
        // can be resumed, so start afresh.
        Err(BakeError::Tiled(tiled::TiledError::Manifest { .. })) if own_work => {
            tiled::clear(work)?;
            tiled::plan(source, work, opts, &plan_progress)?
        }
        r => r?,
    };
    stages.end(m.points);
    let needed = crate::knn::H_NEIGHBOUR + 2;
    if m.points < needed as u64 {
        return Err(BakeError::TooFewPoints {
            sources: m.sources.join(", "),
            found: m.points as usize,
            needed,
        });
    }
    if m.options.orient == Orient::Viewpoint && m.options.viewpoint.is_none() && m.no_viewpoint > 0
    {
        return Err(BakeError::NoViewpoint {
            sources: m.sources.join(", "),
            missing: m.no_viewpoint as usize,
        });
    }
    if reused {
        progress.note(&format!(
            "octabake: resuming the bake in {} ({} tiles)",
            work.display(),
            m.tiles.len()
        ));
    }
    if let Some(note) = m.over_capacity_note() {
        progress.note(&note);
    }
    progress.planned(m.tiles.len(), m.points);
    stages.begin("tiles");
    let n = m.tiles.len();
    let (mut skipped, mut halo, mut own) = (0usize, 0u64, 0u64);
    for (i, tile) in m.tiles.iter().enumerate() {
        progress.check_cancel()?;
        progress.tile_begin(i, tile.points);
        match tiled::bake_tile(work, i, &opts.run, &|d| progress.tile_fitted(d))? {
            TileOutcome::Skipped => {
                skipped += 1;
                progress.tile_end(true);
            }
            TileOutcome::Baked {
                points, halo: h, ..
            } => {
                own += points;
                halo += h;
                progress.tile_end(false);
            }
        }
    }
    stages.end(m.points);
    if n > 1 {
        progress.note(&format!(
            "octabake: {n} tiles ({skipped} already baked), halo {:.1} % of the points baked now",
            if own > 0 {
                100.0 * halo as f64 / own as f64
            } else {
                0.0
            }
        ));
    }
    Ok(m)
}

/// Bake a cloud in memory (no file): the splats of every level, their colours,
/// the hierarchy and the statistics (the same as [`bake_cloud_to_file`] writes).
/// It runs the tiled bake in a private temporary work directory.
pub fn bake_cloud(cloud: &PointCloud, opts: &BakeOptions) -> Result<Baked, BakeError> {
    opts.validate()?;
    let t0 = Instant::now();
    in_memory_work(opts, None, |work, own| {
        let mut stages = Stages::new();
        let progress = Progress::new(Scope::Bake, &opts.run);
        plan_and_tiles(
            Source::Memory(cloud),
            work,
            own,
            opts,
            &mut stages,
            &progress,
        )?;
        let t = Instant::now();
        progress.merge_begin();
        let mut baked = merge_memory(work, &progress)?;
        progress.finish();
        stages.record("merge", t.elapsed().as_secs_f64(), 0, peak_rss(), false);
        let inner = std::mem::take(&mut baked.summary.stages);
        baked.summary.stages = stages.stats;
        baked.summary.stages.extend(inner);
        baked.summary.total_seconds = t0.elapsed().as_secs_f64();
        baked.summary.peak_bytes = overall_peak(&baked.summary.stages);
        Ok(baked)
    })
}

/// Run `f(work, own)` for a bake of a cloud in memory, in `opts.run.work` or a
/// private temporary work directory (`own`, removed afterwards), held exclusively,
/// on the run's worker pool; `output` is refused when it lies in the work directory.
fn in_memory_work<T: Send>(
    opts: &BakeOptions,
    output: Option<&Path>,
    f: impl FnOnce(&Path, bool) -> Result<T, BakeError> + Send,
) -> Result<T, BakeError> {
    let own = opts.run.work.is_none();
    let work = match &opts.run.work {
        Some(w) => w.clone(),
        None => temp_work()?,
    };
    let r = output
        .map_or(Ok(()), |o| {
            tiled::refuse_output_in(o, &work).map_err(BakeError::from)
        })
        .and_then(|()| {
            with_pool(opts.run.threads, || {
                tiled::fs::ensure_dir(&work)?;
                let _lock = tiled::WorkDir::new(&work).lock(tiled::fs::LockMode::Exclusive)?;
                f(&work, own)
            })
        });
    if own {
        let _ = std::fs::remove_dir_all(&work);
    }
    r
}

/// Read `inputs` (merged into one cloud), bake, and stream the nodes to `output`
/// (written atomically: on any error no output file is left behind). An `output` that
/// is one of the `inputs` (same file through any path) or not a regular file is refused.
///
/// The work directory is `opts.run.work`, kept afterwards, or [`default_work`], removed
/// when the bake ends (a crash leaves it, and the same command resumes from it).
pub fn bake_files(
    inputs: &[PathBuf],
    output: &Path,
    opts: &BakeOptions,
) -> Result<BakeSummary, BakeError> {
    opts.validate()?;
    if inputs.is_empty() {
        return Err(BakeError::InvalidOption("no input files".into()));
    }
    let ins: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
    octasplat_format::atomic::refuse_overwrite(output, &ins).map_err(|source| {
        BakeError::Output {
            path: output.to_path_buf(),
            source,
        }
    })?;
    let t0 = Instant::now();
    let own = opts.run.work.is_none();
    let work = opts
        .run
        .work
        .clone()
        .unwrap_or_else(|| default_work(output));
    tiled::refuse_output_in(output, &work)?;
    tiled::fs::ensure_dir(&work)?;
    let lock = tiled::WorkDir::new(&work).lock(tiled::fs::LockMode::Exclusive)?;
    if own {
        tiled::remove_on_signal(&work, true);
    }
    let r = with_pool(opts.run.threads, || {
        to_file(
            Source::Files(inputs, opts.recipe.format),
            &work,
            own,
            output,
            opts,
            t0,
        )
    });
    if own {
        let _ = std::fs::remove_dir_all(&work);
        tiled::keep_on_signal(&work);
    }
    drop(lock);
    if !own && r.is_err() && !opts.run.quiet && work.join("manifest.json").exists() {
        eprintln!(
            "octabake: the work directory {} is kept: run the same command again to resume",
            work.display()
        );
    }
    r
}

/// Bake an in-memory cloud and stream the nodes to `output` (atomically, as [`bake_files`]).
pub fn bake_cloud_to_file(
    cloud: &PointCloud,
    output: &Path,
    opts: &BakeOptions,
) -> Result<BakeSummary, BakeError> {
    opts.validate()?;
    let t0 = Instant::now();
    in_memory_work(opts, Some(output), |work, own| {
        to_file(Source::Memory(cloud), work, own, output, opts, t0)
    })
}

/// Plan, bake the tiles and merge into `output`; the summary lists the tile stages
/// (summed over the tiles) after the `tiles` line.
fn to_file(
    source: Source<'_>,
    work: &Path,
    own: bool,
    output: &Path,
    opts: &BakeOptions,
    t0: Instant,
) -> Result<BakeSummary, BakeError> {
    let mut stages = Stages::new();
    let progress = Progress::new(Scope::Bake, &opts.run);
    plan_and_tiles(source, work, own, opts, &mut stages, &progress)?;
    stages.begin("merge");
    progress.merge_begin();
    let mut summary = merge_file(work, output, &progress)?;
    progress.finish();
    stages.end(summary.splats_written.unwrap_or(0));
    let inner = std::mem::take(&mut summary.stages);
    summary.stages = stages.stats;
    let at = summary
        .stages
        .iter()
        .position(|s| s.name == "tiles")
        .map_or(0, |i| i + 1);
    summary.stages.splice(at..at, inner);
    summary.total_seconds = t0.elapsed().as_secs_f64();
    summary.peak_bytes = overall_peak(&summary.stages);
    Ok(summary)
}

/// The process peak over the whole bake: the largest per-stage peak (each stage resets
/// the mark where the OS permits), or the current mark.
fn overall_peak(stages: &[crate::summary::StageStat]) -> Option<u64> {
    stages
        .iter()
        .filter_map(|s| s.peak_bytes)
        .chain(peak_rss())
        .max()
}
