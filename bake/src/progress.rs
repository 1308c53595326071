//! Progress bars (stderr) and per-stage time and peak memory.

use crate::summary::StageStat;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

/// Peak resident memory (VmHWM) of this process in bytes, when the OS tells.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Reset the peak to the current resident size (Linux `clear_refs` 5). False when not permitted.
pub fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The stages of one bake: their bars and statistics.
pub struct Stages {
    multi: MultiProgress,
    visible: bool,
    /// Finished stages.
    pub stats: Vec<StageStat>,
    current: Option<(String, Instant, bool)>,
}

impl Stages {
    /// Bars are shown on stderr unless `quiet` or stderr is not a terminal.
    pub fn new(quiet: bool) -> Self {
        let visible = !quiet && std::io::stderr().is_terminal();
        let target = if visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        Self {
            multi: MultiProgress::with_draw_target(target),
            visible,
            stats: Vec::new(),
            current: None,
        }
    }

    /// A bar for `name` with `total` items (`unit` e.g. "points").
    pub fn bar(&self, name: &str, total: u64, unit: &str) -> ProgressBar {
        if !self.visible {
            return ProgressBar::hidden();
        }
        let template = if unit == "bytes" {
            "{prefix:>12.bold} [{bar:32}] {binary_bytes}/{binary_total_bytes} {binary_bytes_per_sec} ETA {eta}"
                .to_string()
        } else {
            format!(
                "{{prefix:>12.bold}} [{{bar:32}}] {{human_pos}}/{{human_len}} {unit} {{per_sec:0}} ETA {{eta}}"
            )
        };
        let style = ProgressStyle::with_template(&template)
            .expect("static template")
            .progress_chars("=> ");
        self.multi.add(
            ProgressBar::new(total)
                .with_style(style)
                .with_prefix(name.to_string()),
        )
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
            self.stats.push(StageStat {
                name,
                seconds,
                items,
                items_per_second: if seconds > 0.0 {
                    items as f64 / seconds
                } else {
                    0.0
                },
                peak_bytes: peak_rss(),
                peak_is_per_stage: reset,
            });
        }
    }

    /// Record a stage measured elsewhere (the interleaved fit and write).
    pub fn record(&mut self, name: &str, seconds: f64, items: u64, peak: Option<u64>, reset: bool) {
        self.stats.push(StageStat {
            name: name.to_string(),
            seconds,
            items,
            items_per_second: if seconds > 0.0 {
                items as f64 / seconds
            } else {
                0.0
            },
            peak_bytes: peak,
            peak_is_per_stage: reset,
        });
    }
}
