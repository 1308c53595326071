//! Progress of a bake on stderr, and per-stage time and peak memory.
//!
//! One [`Progress`] covers a whole `octabake bake` (plan → tiles → merge) or one of
//! the split commands (`plan`, `tile`, `merge`). It shows the stage, tiles done and
//! total (and how many were already baked by an earlier run), points per second and
//! an ETA for everything that is left: a bar when stderr is a terminal, otherwise a
//! plain line every [`DEFAULT_LINE_SECONDS`] (`OCTABAKE_PROGRESS_SECS` overrides it),
//! nothing with `--quiet`. The ETA arithmetic is `Eta`, a pure (unit-tested) snapshot.

use crate::RunOptions;
use crate::summary::StageStat;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Peak resident memory (VmHWM) of this process in bytes, when the OS tells.
pub(crate) fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Reset the peak to the current resident size (Linux `clear_refs` 5). False when not permitted.
pub(crate) fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The stages of one bake: their statistics (time, items, peak memory).
pub(crate) struct Stages {
    /// Finished stages.
    pub stats: Vec<StageStat>,
    current: Option<(String, Instant, bool)>,
}

impl Stages {
    /// No stage yet.
    pub fn new() -> Self {
        Self {
            stats: Vec::new(),
            current: None,
        }
    }

    /// Start timing a stage (resets the peak memory mark).
    pub fn begin(&mut self, name: &str) {
        let reset = reset_peak();
        self.current = Some((name.to_string(), Instant::now(), reset));
    }

    /// Finish the current stage.
    pub fn end(&mut self, items: u64) {
        if let Some((name, t, reset)) = self.current.take() {
            let seconds = t.elapsed().as_secs_f64();
            self.record(&name, seconds, items, peak_rss(), reset);
        }
    }

    /// Record a stage measured elsewhere (the interleaved fit and write).
    pub fn record(&mut self, name: &str, seconds: f64, items: u64, peak: Option<u64>, reset: bool) {
        self.stats.push(StageStat::new(
            name.to_string(),
            seconds,
            items,
            peak,
            reset,
        ));
    }
}

// A-priori rates: what the ETA assumes until this bake has measured its own. All from
// BENCHMARKS.md, measured on its 2-core machine.

/// The plan's input rate, bytes per second: "Tiled bake at scale" streams the 100 M-point
/// PLY (1.2 GB) in a 32.6 s plan, and "Against Open3D" the 1 M-point one (12 MB) in
/// 0.32 s: about 37 MB/s either way.
pub(crate) const PLAN_BYTES_PER_SECOND: f64 = 36e6;

/// A tile's points per second per core: "a tile bakes about 70 k points/s per core"
/// ("Cluster bake"; the 100 M tiles took 751.4 s on 2 cores, 67 k/core; the 1 M ones
/// 4.60 s, 109 k/core).
pub(crate) const TILE_POINTS_PER_SECOND_PER_CORE: f64 = 70e3;

/// Tile seconds (on 2 cores) per plan second, for the ETA while the plan runs (the point
/// count is not known yet): 751.4 / 32.6 = 23 at 100 M points, 4.60 / 0.32 = 14 at 1 M.
pub(crate) const TILE_SECONDS_PER_PLAN_SECOND_2_CORES: f64 = 20.0;

/// Merge seconds per tile second (the merge re-reads every tile's splats, so it scales
/// with the tile time per point): 155.7 / 751.4 = 0.21 at 100 M points, 1.64 / 4.60 =
/// 0.36 at 1 M, 5.8 / 20.5 = 0.28 on the 4 M cluster run (2 tasks; the merge was 22 % of
/// that run).
pub(crate) const MERGE_PER_TILE_SECOND: f64 = 0.25;

/// Seconds between two plain progress lines when stderr is not a terminal (a log file).
pub const DEFAULT_LINE_SECONDS: f64 = 15.0;

/// The part of a bake a [`Progress`] covers: its ETA counts only these stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scope {
    /// `octabake bake`: plan, every tile, merge.
    #[default]
    Bake,
    /// `octabake plan`.
    Plan,
    /// `octabake tile`: one tile.
    Tile,
    /// `octabake merge`.
    Merge,
}

/// The stage running.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub(crate) enum Stage {
    #[default]
    Plan,
    Tiles,
    Merge,
}

/// A snapshot of a bake's progress, with the seconds spent so far: the ETA model.
///
/// Remaining time = the plan's remaining bytes at its measured rate, plus the tiles'
/// remaining points at the rate measured over the tiles baked by this run (resumed
/// tiles take no time and count neither way), plus the merge as
/// [`MERGE_PER_TILE_SECOND`] of the tile time per point over all points. Before anything
/// is measured the a-priori rates above stand in.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Eta {
    pub scope: Scope,
    pub stage: Stage,
    /// Worker threads (for the a-priori rates).
    pub threads: usize,
    /// Input bytes the plan has read, of `plan_total` (0: unknown, e.g. an in-memory cloud).
    pub plan_done: u64,
    pub plan_total: u64,
    /// Seconds in the plan so far (its whole time once it is over).
    pub plan_secs: f64,
    /// Tiles in the plan, baked by this run, and found already baked (resumed).
    pub tiles: usize,
    pub tiles_baked: usize,
    pub tiles_skipped: usize,
    /// Points in all tiles, in the tiles this run baked, in the resumed ones.
    pub points: u64,
    pub points_baked: u64,
    pub points_skipped: u64,
    /// Seconds over the tiles this run baked.
    pub baked_secs: f64,
    /// The tile being baked (its index in the plan): points fitted so far, of
    /// `current_total`, and its seconds.
    pub current_index: usize,
    pub current_points: u64,
    pub current_total: u64,
    pub current_secs: f64,
    /// Tile splats the merge has handed to the writer, of `merge_total`, and its seconds.
    pub merge_done: u64,
    pub merge_total: u64,
    pub merge_secs: f64,
}

impl Eta {
    fn threads(&self) -> f64 {
        self.threads.max(1) as f64
    }

    /// The plan's rate, input bytes per second: measured once it has run a second and
    /// read something, else [`PLAN_BYTES_PER_SECOND`].
    pub fn plan_rate(&self) -> f64 {
        if self.plan_secs >= 1.0 && self.plan_done > 0 {
            self.plan_done as f64 / self.plan_secs
        } else {
            PLAN_BYTES_PER_SECOND
        }
    }

    /// Seconds left in the plan (`None`: its input size is unknown).
    fn plan_remaining(&self) -> Option<f64> {
        if self.stage != Stage::Plan {
            return Some(0.0);
        }
        if self.plan_total == 0 {
            return None;
        }
        Some(self.plan_total.saturating_sub(self.plan_done) as f64 / self.plan_rate())
    }

    /// The measured tile rate, points per second over the tiles this run baked.
    pub fn tile_rate(&self) -> Option<f64> {
        (self.tiles_baked > 0 && self.points_baked > 0 && self.baked_secs > 0.0)
            .then(|| self.points_baked as f64 / self.baked_secs)
    }

    /// Tile seconds per point: measured, else [`TILE_POINTS_PER_SECOND_PER_CORE`] on every thread.
    fn tile_secs_per_point(&self) -> f64 {
        match self.tile_rate() {
            Some(r) => 1.0 / r,
            None => 1.0 / (TILE_POINTS_PER_SECOND_PER_CORE * self.threads()),
        }
    }

    /// The a-priori tile time while the plan runs (no point count yet): the plan's
    /// expected total time times [`TILE_SECONDS_PER_PLAN_SECOND_2_CORES`], scaled to the threads.
    fn tiles_from_plan(&self) -> Option<f64> {
        let plan = self.plan_secs + self.plan_remaining()?;
        Some(plan * TILE_SECONDS_PER_PLAN_SECOND_2_CORES * 2.0 / self.threads())
    }

    /// Seconds left in the tiles: the tiles after the current one at the tile rate, and
    /// the current one's expected time less what it has run, or, once it has run past
    /// that, its own rate over the points it has still to fit.
    fn tiles_remaining(&self) -> Option<f64> {
        match self.stage {
            Stage::Plan => self.tiles_from_plan(),
            Stage::Tiles => {
                let s = self.tile_secs_per_point();
                let left = self
                    .points
                    .saturating_sub(self.points_baked + self.points_skipped);
                let others = left.saturating_sub(self.current_total) as f64 * s;
                let expected = self.current_total as f64 * s - self.current_secs;
                let by_rate = if self.current_points > 0 {
                    self.current_secs
                        * self.current_total.saturating_sub(self.current_points) as f64
                        / self.current_points as f64
                } else {
                    0.0
                };
                Some(others + expected.max(by_rate).max(0.0))
            }
            Stage::Merge => Some(0.0),
        }
    }

    /// The merge's expected total seconds.
    fn merge_estimate(&self) -> Option<f64> {
        if self.stage == Stage::Plan {
            return Some(MERGE_PER_TILE_SECOND * self.tiles_from_plan()?);
        }
        Some(MERGE_PER_TILE_SECOND * self.tile_secs_per_point() * self.points as f64)
    }

    /// Seconds left in the merge: the estimate less its time so far, or, once it has
    /// run past the estimate, its own rate over the tile splats still to hand on.
    fn merge_remaining(&self) -> Option<f64> {
        let est = self.merge_estimate()?;
        if self.stage != Stage::Merge {
            return Some(est);
        }
        let by_rate = if self.merge_done > 0 {
            self.merge_secs * self.merge_total.saturating_sub(self.merge_done) as f64
                / self.merge_done as f64
        } else {
            0.0
        };
        Some((est - self.merge_secs).max(by_rate).max(0.0))
    }

    /// Seconds left in the whole [`Scope`] (`None`: nothing to base it on yet).
    pub fn remaining(&self) -> Option<f64> {
        match self.scope {
            Scope::Bake => {
                Some(self.plan_remaining()? + self.tiles_remaining()? + self.merge_remaining()?)
            }
            Scope::Plan => self.plan_remaining(),
            Scope::Tile => self.tiles_remaining(),
            // A separate merge does not know the tiles' time: its own rate alone.
            Scope::Merge => (self.merge_done > 0).then(|| {
                self.merge_secs * self.merge_total.saturating_sub(self.merge_done) as f64
                    / self.merge_done as f64
            }),
        }
    }

    /// Points per second for the display: over the tiles baked by this run, else the
    /// current tile's fitted points.
    pub fn points_per_second(&self) -> Option<f64> {
        self.tile_rate().or_else(|| {
            (self.current_points > 0 && self.current_secs > 0.0)
                .then(|| self.current_points as f64 / self.current_secs)
        })
    }

    /// The progress line, most important first (a narrow terminal cuts the end): the
    /// stage's progress (tiles done of all, and how many were resumed), points (bytes,
    /// splats) per second, the ETA, the elapsed time, the current tile.
    pub fn line(&self, elapsed: f64) -> String {
        let done = self.tiles_baked + self.tiles_skipped;
        let pct = |a: u64, b: u64| 100.0 * a as f64 / b.max(1) as f64;
        let mut tiles = format!("tiles {done}/{}", self.tiles);
        if self.tiles_skipped > 0 {
            tiles += &format!(" ({} resumed)", self.tiles_skipped);
        }
        let points_rate = match self.points_per_second() {
            Some(r) => format!("{} points/s", count(r)),
            None => "- points/s".into(),
        };
        let mut merge = format!("merge {}", count(self.merge_done as f64));
        if self.merge_total > 0 {
            merge += &format!(" of {}", count(self.merge_total as f64));
        }
        merge += " tile splats written";
        let merge_rate = (self.merge_done > 0 && self.merge_secs > 0.0).then(|| {
            format!(
                "{} splats/s",
                count(self.merge_done as f64 / self.merge_secs)
            )
        });
        let mut parts: Vec<String> = match (self.stage, self.scope) {
            (Stage::Plan, _) if self.plan_total > 0 => vec![
                format!(
                    "plan {:.0} % of {}",
                    pct(self.plan_done, self.plan_total),
                    bytes(self.plan_total)
                ),
                format!("{}/s", bytes(self.plan_rate() as u64)),
            ],
            (Stage::Plan, _) => vec!["plan".into()],
            (Stage::Tiles, Scope::Tile) => vec![
                format!(
                    "tile {}: {} of {} points fitted ({:.0} %)",
                    self.current_index,
                    count(self.current_points as f64),
                    count(self.current_total as f64),
                    pct(self.current_points, self.current_total)
                ),
                points_rate,
            ],
            (Stage::Tiles, _) => vec![tiles, points_rate],
            (Stage::Merge, Scope::Merge) => {
                [Some(merge), merge_rate].into_iter().flatten().collect()
            }
            (Stage::Merge, _) => [Some(format!("{tiles}, {merge}")), merge_rate]
                .into_iter()
                .flatten()
                .collect(),
        };
        let eta = self.remaining().map_or_else(|| "?".into(), clock);
        parts.push(match self.scope {
            Scope::Bake => format!("ETA {eta} (whole bake)"),
            _ => format!("ETA {eta}"),
        });
        parts.push(format!("elapsed {}", clock(elapsed)));
        if self.stage == Stage::Tiles
            && self.scope != Scope::Tile
            && self.current_total > 0
            && done < self.tiles
        {
            parts.push(format!(
                "tile {} {:.0} % fitted",
                self.current_index,
                pct(self.current_points, self.current_total)
            ));
        }
        parts.join(", ")
    }
}

/// `h:mm:ss` or `m:ss`.
fn clock(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    let (h, m, s) = (s / 3600, s / 60 % 60, s % 60);
    if h > 0 {
        format!("{h}:{m:02}:{s:02}")
    } else {
        format!("{m}:{s:02}")
    }
}

/// A count with k / M / G.
fn count(x: f64) -> String {
    if x >= 1e9 {
        format!("{:.2} G", x / 1e9)
    } else if x >= 1e6 {
        format!("{:.2} M", x / 1e6)
    } else if x >= 1e4 {
        format!("{:.0} k", x / 1e3)
    } else {
        format!("{x:.0}")
    }
}

/// Bytes in KiB / MiB / GiB.
fn bytes(n: u64) -> String {
    let x = n as f64;
    if x >= (1u64 << 30) as f64 {
        format!("{:.2} GiB", x / (1u64 << 30) as f64)
    } else if x >= (1u64 << 20) as f64 {
        format!("{:.1} MiB", x / (1u64 << 20) as f64)
    } else {
        format!("{:.0} KiB", x / 1024.0)
    }
}

/// The progress state behind the lock: counts and the instants the seconds come from.
struct State {
    eta: Eta,
    plan_start: Instant,
    tile_start: Option<Instant>,
    merge_start: Option<Instant>,
    last_line: Instant,
}

impl State {
    /// The snapshot at `now`.
    fn at(&self, now: Instant) -> Eta {
        let mut e = self.eta.clone();
        let since = |t: Instant| now.saturating_duration_since(t).as_secs_f64();
        if e.stage == Stage::Plan {
            e.plan_secs = since(self.plan_start);
        }
        if let Some(t) = self.tile_start {
            e.current_secs = since(t);
        }
        if let Some(t) = self.merge_start {
            e.merge_secs = since(t);
        }
        e
    }
}

/// Where the progress goes.
enum Out {
    Hidden,
    Bar(ProgressBar),
    /// Plain lines, at most one per interval.
    Lines(Duration),
}

struct Shared {
    state: Mutex<State>,
    out: Out,
    /// The caller's reports ([`RunOptions::report`]).
    sink: Option<crate::ProgressSink>,
    /// The last fraction reported to the sink (it never moves back).
    sink_fraction: Mutex<f64>,
    start: Instant,
    stop: Mutex<bool>,
    wake: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Redraw the bar, or print a line if the interval has passed.
    fn show(&self, s: &mut State) {
        let now = Instant::now();
        if let Some(sink) = &self.sink {
            let e = s.at(now);
            let elapsed = now.duration_since(self.start).as_secs_f64();
            let fraction = e.remaining().map(|r| {
                let mut last = self.sink_fraction.lock().unwrap_or_else(|e| e.into_inner());
                *last = last.max((elapsed / (elapsed + r).max(1e-9)).min(1.0));
                *last
            });
            (sink.0)(&crate::ProgressReport {
                stage: stage_name(e.scope, e.stage),
                fraction,
                line: e.line(elapsed),
            });
        }
        match &self.out {
            Out::Hidden => {}
            Out::Bar(bar) => {
                let e = s.at(now);
                let elapsed = now.duration_since(self.start).as_secs_f64();
                // The bar is the share of the expected total time gone; it never moves
                // back when the estimate grows.
                if let Some(r) = e.remaining() {
                    let total = elapsed + r;
                    let pos = (1000.0 * elapsed / total.max(1e-9)).min(1000.0) as u64;
                    bar.set_position(pos.max(bar.position()));
                }
                bar.set_prefix(stage_name(e.scope, e.stage));
                bar.set_message(e.line(elapsed));
            }
            Out::Lines(every) => {
                if now.duration_since(s.last_line) >= *every {
                    s.last_line = now;
                    let elapsed = now.duration_since(self.start).as_secs_f64();
                    eprintln!("octabake: {}", s.at(now).line(elapsed));
                }
            }
        }
    }
}

/// The bar's prefix.
fn stage_name(scope: Scope, s: Stage) -> &'static str {
    match (scope, s) {
        (_, Stage::Plan) => "plan",
        (Scope::Tile, Stage::Tiles) => "tile",
        (_, Stage::Tiles) => "tiles",
        (_, Stage::Merge) => "merge",
    }
}

/// The interval of the plain lines: `OCTABAKE_PROGRESS_SECS` (seconds, 0 or more) or
/// [`DEFAULT_LINE_SECONDS`].
fn line_interval() -> Duration {
    std::env::var("OCTABAKE_PROGRESS_SECS")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s >= 0.0)
        .map_or(Duration::from_secs_f64(DEFAULT_LINE_SECONDS), |s| {
            Duration::from_secs_f64(s.min(1e6))
        })
}

/// The progress of a bake or of one split command (see the module's notes). All
/// methods take `&self` and may be called from any thread; a helper thread keeps the
/// display (and its ETA) moving between events. Dropping it clears the bar.
pub struct Progress {
    shared: Arc<Shared>,
    ticker: Option<JoinHandle<()>>,
    cancel: crate::Cancel,
}

impl Progress {
    /// Progress of `scope`, shown on stderr unless `opts.quiet`: a bar on a terminal,
    /// plain lines otherwise. Threads are `opts.threads` or rayon's current pool's.
    pub fn new(scope: Scope, opts: &RunOptions) -> Self {
        let stage = match scope {
            Scope::Bake | Scope::Plan => Stage::Plan,
            Scope::Tile => Stage::Tiles,
            Scope::Merge => Stage::Merge,
        };
        let out = if opts.quiet {
            Out::Hidden
        } else if std::io::stderr().is_terminal() {
            let style = ProgressStyle::with_template("{prefix:>5.bold} [{bar:20}] {wide_msg}")
                .expect("static template")
                .progress_chars("=> ");
            let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr())
                .with_style(style)
                .with_prefix(stage_name(scope, stage));
            Out::Bar(bar)
        } else {
            Out::Lines(line_interval())
        };
        let now = Instant::now();
        let state = State {
            eta: Eta {
                scope,
                stage,
                threads: opts.threads.unwrap_or_else(rayon::current_num_threads),
                tiles: usize::from(scope == Scope::Tile),
                ..Eta::default()
            },
            plan_start: now,
            tile_start: None,
            merge_start: (scope == Scope::Merge).then_some(now),
            last_line: now,
        };
        let shared = Arc::new(Shared {
            state: Mutex::new(state),
            out,
            sink: opts.report.clone(),
            sink_fraction: Mutex::new(0.0),
            start: now,
            stop: Mutex::new(false),
            wake: Condvar::new(),
        });
        let ticker = match shared.out {
            Out::Hidden if shared.sink.is_none() => None,
            _ => {
                let s = Arc::clone(&shared);
                let tick = match s.out {
                    Out::Bar(_) => Duration::from_millis(200),
                    _ => Duration::from_millis(500),
                };
                std::thread::Builder::new()
                    .name("octabake-progress".into())
                    .spawn(move || {
                        let mut stop = s.stop.lock().unwrap_or_else(|e| e.into_inner());
                        while !*stop {
                            stop = s
                                .wake
                                .wait_timeout(stop, tick)
                                .unwrap_or_else(|e| e.into_inner())
                                .0;
                            if !*stop {
                                s.show(&mut s.lock());
                            }
                        }
                    })
                    .ok()
            }
        };
        Self {
            shared,
            ticker,
            cancel: opts.cancel.clone(),
        }
    }

    /// [`crate::BakeError::Cancelled`] when the run was cancelled ([`RunOptions::cancel`]).
    pub fn check_cancel(&self) -> Result<(), crate::BakeError> {
        self.cancel.check()
    }

    fn update(&self, f: impl FnOnce(&mut State)) {
        if matches!(self.shared.out, Out::Hidden) && self.shared.sink.is_none() {
            return;
        }
        let mut s = self.shared.lock();
        f(&mut s);
        self.shared.show(&mut s);
    }

    /// The plan has read `done` of `total` input bytes.
    pub fn plan(&self, done: u64, total: u64) {
        self.update(|s| {
            s.eta.plan_done = done;
            s.eta.plan_total = total;
        });
    }

    /// The plan is there: `tiles` tiles holding `points` points; the tiles start.
    pub fn planned(&self, tiles: usize, points: u64) {
        self.update(|s| {
            s.eta.plan_secs = s.at(Instant::now()).plan_secs;
            s.eta.stage = Stage::Tiles;
            s.eta.tiles = tiles;
            s.eta.points = points;
        });
    }

    /// Tile `index` (of `points` points) starts.
    pub fn tile_begin(&self, index: usize, points: u64) {
        self.update(|s| {
            s.eta.stage = Stage::Tiles;
            s.eta.current_index = index;
            if s.eta.scope == Scope::Tile {
                s.eta.points = points;
            }
            s.eta.current_points = 0;
            s.eta.current_total = points;
            s.tile_start = Some(Instant::now());
        });
    }

    /// The current tile has fitted `points` more of its points.
    pub fn tile_fitted(&self, points: u64) {
        self.update(|s| s.eta.current_points += points);
    }

    /// The current tile is done: baked now, or `resumed` (a finished result was there).
    pub fn tile_end(&self, resumed: bool) {
        self.update(|s| {
            let now = Instant::now();
            let secs = s.at(now).current_secs;
            let n = s.eta.current_total;
            if resumed {
                s.eta.tiles_skipped += 1;
                s.eta.points_skipped += n;
            } else {
                s.eta.tiles_baked += 1;
                s.eta.points_baked += n;
                s.eta.baked_secs += secs;
            }
            s.eta.current_points = 0;
            s.eta.current_total = 0;
            s.eta.current_secs = 0.0;
            s.tile_start = None;
        });
    }

    /// The merge starts.
    pub fn merge_begin(&self) {
        self.update(|s| {
            s.eta.stage = Stage::Merge;
            s.merge_start = Some(Instant::now());
        });
    }

    /// The merge has handed `done` of the tiles' `total` splats to the writer.
    pub fn merge_progress(&self, done: u64, total: u64) {
        self.update(|s| {
            s.eta.merge_done = done;
            s.eta.merge_total = total;
        });
    }

    /// Print `line` on stderr (above the bar), unless quiet.
    pub fn note(&self, line: &str) {
        match &self.shared.out {
            Out::Hidden => {}
            Out::Bar(bar) => bar.suspend(|| eprintln!("{line}")),
            Out::Lines(_) => eprintln!("{line}"),
        }
    }

    /// Stop and clear the display.
    pub fn finish(self) {}
}

impl Drop for Progress {
    fn drop(&mut self) {
        *self.shared.stop.lock().unwrap_or_else(|e| e.into_inner()) = true;
        self.shared.wake.notify_all();
        if let Some(t) = self.ticker.take() {
            let _ = t.join();
        }
        if let Out::Bar(bar) = &self.shared.out {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * b.abs().max(1.0)
    }

    /// 10 tiles of 100 000 points, 2 threads, the plan over.
    fn tiles() -> Eta {
        Eta {
            scope: Scope::Bake,
            stage: Stage::Tiles,
            threads: 2,
            plan_total: 12_000_000,
            plan_done: 12_000_000,
            plan_secs: 0.3,
            tiles: 10,
            points: 1_000_000,
            ..Eta::default()
        }
    }

    #[test]
    fn half_the_tile_points_at_rate_r_leave_the_other_half_and_the_merge() {
        let r = 50_000.0;
        let mut e = tiles();
        e.tiles_baked = 5;
        e.points_baked = 500_000;
        e.baked_secs = 500_000.0 / r;
        let want = 500_000.0 / r + MERGE_PER_TILE_SECOND * 1_000_000.0 / r;
        let got = e.remaining().unwrap();
        assert!(close(got, want), "{got} vs {want}");
        assert!(close(e.points_per_second().unwrap(), r));
        // The current tile's seconds come off its expected 2 s...
        e.current_total = 100_000;
        e.current_secs = 1.5;
        assert!(close(e.remaining().unwrap(), want - 1.5));
        // ...down to nothing while it has fitted nothing (the tiles after it stay)...
        e.current_secs = 100.0;
        let after = 400_000.0 / r + MERGE_PER_TILE_SECOND * 1_000_000.0 / r;
        assert!(close(e.remaining().unwrap(), after));
        // ...then its own rate: a quarter fitted in 100 s leaves 300 s.
        e.current_points = 25_000;
        assert!(close(e.remaining().unwrap(), after + 300.0));
    }

    #[test]
    fn resumed_tiles_count_neither_in_the_rate_nor_in_the_work_left() {
        let r = 40_000.0;
        let mut e = tiles();
        // 4 tiles found baked (no time), 2 baked now at rate r.
        e.tiles_skipped = 4;
        e.points_skipped = 400_000;
        e.tiles_baked = 2;
        e.points_baked = 200_000;
        e.baked_secs = 200_000.0 / r;
        assert!(close(e.tile_rate().unwrap(), r));
        assert!(close(e.points_per_second().unwrap(), r));
        let want = 400_000.0 / r + MERGE_PER_TILE_SECOND * 1_000_000.0 / r;
        assert!(close(e.remaining().unwrap(), want));
        let line = e.line(5.0);
        assert!(
            line.contains("tiles 6/10 (4 resumed)") && line.contains("40 k points/s"),
            "{line}"
        );
        assert!(line.contains("ETA 0:16 (whole bake)"), "{line}");
    }

    #[test]
    fn before_any_tile_the_a_priori_rate_per_core_stands_in() {
        let e = tiles();
        assert_eq!(e.tile_rate(), None);
        let r = TILE_POINTS_PER_SECOND_PER_CORE * 2.0;
        let want = 1_000_000.0 / r * (1.0 + MERGE_PER_TILE_SECOND);
        assert!(close(e.remaining().unwrap(), want));
        // All tiles resumed: only the merge is left, at the a-priori tile time per point.
        let mut e = tiles();
        e.tiles_skipped = 10;
        e.points_skipped = 1_000_000;
        let want = MERGE_PER_TILE_SECOND * 1_000_000.0 / r;
        assert!(close(e.remaining().unwrap(), want));
        assert!(e.line(1.0).contains("- points/s"), "{}", e.line(1.0));
    }

    #[test]
    fn during_the_plan_the_tiles_follow_from_the_plan_time() {
        let e = Eta {
            scope: Scope::Bake,
            stage: Stage::Plan,
            threads: 4,
            plan_total: 400_000_000,
            plan_done: 100_000_000,
            plan_secs: 10.0,
            ..Eta::default()
        };
        // 10 MB/s measured: 30 s left, 40 s in all.
        assert!(close(e.plan_rate(), 10e6));
        let tiles = 40.0 * TILE_SECONDS_PER_PLAN_SECOND_2_CORES * 2.0 / 4.0;
        let want = 30.0 + tiles + MERGE_PER_TILE_SECOND * tiles;
        assert!(close(e.remaining().unwrap(), want));
        let p = Eta {
            scope: Scope::Plan,
            ..e.clone()
        };
        assert!(close(p.remaining().unwrap(), 30.0));
        // Under a second, or nothing read yet: the a-priori rate.
        let early = Eta {
            plan_secs: 0.5,
            ..e.clone()
        };
        assert!(close(early.plan_rate(), PLAN_BYTES_PER_SECOND));
        // An unknown input size (an in-memory cloud) gives no ETA.
        let unknown = Eta {
            plan_total: 0,
            plan_done: 0,
            ..e
        };
        assert_eq!(unknown.remaining(), None);
        let line = unknown.line(3.0);
        assert!(line.contains("ETA ? (whole bake)"), "{line}");
    }

    #[test]
    fn the_merge_counts_down_its_estimate_then_follows_its_own_rate() {
        let r = 50_000.0;
        let mut e = tiles();
        e.stage = Stage::Merge;
        e.tiles_baked = 10;
        e.points_baked = 1_000_000;
        e.baked_secs = 1_000_000.0 / r;
        let est = MERGE_PER_TILE_SECOND * 1_000_000.0 / r;
        e.merge_secs = 1.0;
        assert!(close(e.remaining().unwrap(), est - 1.0));
        // Past the estimate with a quarter handed on: three times its time so far.
        e.merge_secs = 2.0 * est;
        e.merge_done = 250;
        e.merge_total = 1000;
        assert!(close(e.remaining().unwrap(), 3.0 * 2.0 * est));
        let line = e.line(30.0);
        assert!(
            line.contains("tiles 10/10, merge 250 of 1000 tile splats written"),
            "{line}"
        );
    }

    #[test]
    fn a_single_tile_and_a_separate_merge_count_only_themselves() {
        let e = Eta {
            scope: Scope::Tile,
            stage: Stage::Tiles,
            threads: 1,
            tiles: 1,
            current_index: 7,
            points: 70_000,
            current_total: 70_000,
            current_points: 35_000,
            current_secs: 0.25,
            ..Eta::default()
        };
        assert!(close(e.remaining().unwrap(), 1.0 - 0.25));
        let line = e.line(0.25);
        assert!(
            line.contains("tile 7: 35 k of 70 k points fitted (50 %), 140 k points/s")
                && line.contains("ETA 0:01")
                && !line.contains("whole bake"),
            "{line}"
        );
        let m = Eta {
            scope: Scope::Merge,
            stage: Stage::Merge,
            threads: 1,
            points: 0,
            merge_done: 100,
            merge_total: 400,
            merge_secs: 2.0,
            ..Eta::default()
        };
        assert!(close(m.remaining().unwrap(), 6.0));
        let line = m.line(2.0);
        assert!(
            line.starts_with("merge 100 of 400 tile splats written, 50 splats/s")
                && !line.contains("tiles"),
            "{line}"
        );
        // Nothing handed on yet: no basis for an ETA.
        let m0 = Eta { merge_done: 0, ..m };
        assert_eq!(m0.remaining(), None);
    }

    #[test]
    fn clock_and_counts_read_well() {
        assert_eq!(clock(5.4), "0:05");
        assert_eq!(clock(754.0), "12:34");
        assert_eq!(clock(3.0 * 3600.0 + 61.0), "3:01:01");
        assert_eq!(count(950.0), "950");
        assert_eq!(count(123_456.0), "123 k");
        assert_eq!(count(1_234_567.0), "1.23 M");
        assert_eq!(bytes(3 << 20), "3.0 MiB");
    }
}
