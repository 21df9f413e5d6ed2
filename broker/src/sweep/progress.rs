//! A sweep's progress: an indicatif bar with ETA on a terminal, a plain line every few
//! seconds otherwise (a batch job's log), nothing with `--quiet`-like callers.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How often a plain progress line is printed off a terminal.
const LINE_PERIOD: Duration = Duration::from_secs(10);

/// Progress of the runs of one sweep process.
pub struct Progress {
    bar: Option<indicatif::ProgressBar>,
    plain: bool,
    total: usize,
    done: AtomicUsize,
    failed: AtomicUsize,
    started: Instant,
    last_line: Mutex<Instant>,
}

impl Progress {
    /// Progress over `total` runs (`skipped` already recorded); silent unless `enabled`.
    pub fn new(enabled: bool, total: usize, skipped: usize) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (enabled && terminal).then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            let style = indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} runs  {per_sec}  {elapsed} (eta {eta})  {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        });
        if enabled && skipped > 0 {
            tracing::info!("{skipped} runs already recorded, skipped");
        }
        Self {
            bar,
            plain: enabled && !terminal,
            total,
            done: AtomicUsize::new(0),
            failed: AtomicUsize::new(0),
            started: Instant::now(),
            last_line: Mutex::new(Instant::now()),
        }
    }

    /// One run finished (`failed`: with an error).
    pub fn tick(&self, failed: bool) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        let failures = self
            .failed
            .fetch_add(usize::from(failed), Ordering::Relaxed)
            + usize::from(failed);
        if let Some(bar) = &self.bar {
            bar.inc(1);
            if failures > 0 {
                bar.set_message(format!("{failures} failed"));
            }
            return;
        }
        if !self.plain {
            return;
        }
        let mut last = self
            .last_line
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if last.elapsed() < LINE_PERIOD && done < self.total {
            return;
        }
        *last = Instant::now();
        let elapsed = self.started.elapsed().as_secs_f64();
        let left = (self.total - done) as f64 * elapsed / done as f64;
        tracing::info!(
            "{done}/{} runs, {failures} failed, {elapsed:.0} s, eta {left:.0} s",
            self.total
        );
    }

    /// The bar's end.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
