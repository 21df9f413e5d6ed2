//! Plain text when stdout is not a terminal and `--json` is not given: a pipe or a log
//! file cannot show a redrawn table, and a line per tick of every vehicle is unreadable.
//!
//! So the text view prints a line naming the run, then at most one line per wall-clock
//! second, each at most 80 columns: the tick, the platoon's smallest gap and its
//! follower, how many followers are braking in emergency, were lowered by the shield or
//! driven by the watchdog at that tick, and the collision episodes and lost packets
//! seen since the monitor attached. The last tick received is printed when the run ends.

use std::io::Write;
use std::time::{Duration, Instant};

use super::snapshot::Snapshot;
use super::{MonitorError, View};

/// The widest line the text view prints.
pub(crate) const MAX_COLUMNS: usize = 80;
/// At most one line per this much wall time.
const PERIOD: Duration = Duration::from_secs(1);

/// What the lines count over the ticks seen.
#[derive(Debug, Default)]
pub(crate) struct Tally {
    /// Followers below a zero gap at the last tick seen.
    colliding: Vec<bool>,
    /// Collision episodes begun since attaching.
    pub collisions: u64,
}

impl Tally {
    /// Counts the collision episodes that begin at `snap`.
    pub fn observe(&mut self, snap: &Snapshot) {
        self.colliding.resize(snap.vehicles.len(), false);
        for (row, was) in snap.vehicles.iter().zip(self.colliding.iter_mut()) {
            let now = row.gap.is_some_and(|g| g < 0.0);
            self.collisions += u64::from(now && !*was);
            *was = now;
        }
    }
}

/// The text line of one tick, at most [`MAX_COLUMNS`] wide, without a newline.
pub(crate) fn text_line(snap: &Snapshot, tally: &Tally) -> String {
    let smallest = snap.smallest_gap();
    let count = |f: &dyn Fn(&super::snapshot::VehicleRow) -> bool| {
        snap.vehicles.iter().filter(|r| f(r)).count()
    };
    let gap = smallest.map_or("gap -".to_string(), |(g, id)| format!("gap {g:.2} m @{id}"));
    let lost: u64 = snap.vehicles.iter().map(|r| r.packets_lost).sum();
    let mut line = format!(
        "tick {} | {gap} | emerg {} | shield {} | wd {} | coll {} | lost {lost}",
        snap.tick,
        count(&|r| r.mode == 1),
        count(&|r| r.shield == Some(true)),
        count(&|r| r.watchdog),
        tally.collisions,
    );
    line.truncate(MAX_COLUMNS);
    line
}

/// Writes a header line and then [`text_line`]s to `out`, one per [`PERIOD`] at most.
pub(crate) struct TextView<'a> {
    run_id: String,
    out: &'a mut dyn Write,
    tally: Tally,
    printed: Option<Instant>,
    /// The newest tick not printed yet.
    pending: Option<Snapshot>,
}

impl<'a> TextView<'a> {
    /// A view of run `run_id` writing to `out`.
    pub fn new(run_id: &str, out: &'a mut dyn Write) -> Self {
        Self {
            run_id: run_id.to_string(),
            out,
            tally: Tally::default(),
            printed: None,
            pending: None,
        }
    }

    fn print(&mut self, snap: &Snapshot) -> Result<(), MonitorError> {
        if self.printed.is_none() {
            let mut head = format!("run {}: {} vehicles", self.run_id, snap.vehicles.len());
            head.truncate(MAX_COLUMNS);
            writeln!(self.out, "{head}")?;
        }
        writeln!(self.out, "{}", text_line(snap, &self.tally))?;
        self.out.flush()?;
        self.printed = Some(Instant::now());
        self.pending = None;
        Ok(())
    }
}

impl View for TextView<'_> {
    fn tick(&mut self, snap: &Snapshot) -> Result<(), MonitorError> {
        self.tally.observe(snap);
        if self.printed.is_none_or(|at| at.elapsed() >= PERIOD) {
            self.print(snap)
        } else {
            self.pending = Some(snap.clone());
            Ok(())
        }
    }

    fn idle(&mut self) -> Result<Option<i32>, MonitorError> {
        if self.printed.is_some_and(|at| at.elapsed() >= PERIOD) {
            if let Some(snap) = self.pending.take() {
                self.print(&snap)?;
            }
        }
        Ok(None)
    }

    fn finish(&mut self) -> Result<(), MonitorError> {
        match self.pending.take() {
            Some(snap) => self.print(&snap),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::snapshot::tests::msg;

    #[test]
    fn a_line_is_short_and_says_what_matters() {
        let snap = Snapshot::from_msg("r", &msg(9, 2)).unwrap();
        let mut tally = Tally::default();
        tally.observe(&snap);
        let line = text_line(&snap, &tally);
        assert!(
            line.starts_with("tick 9 | gap 11.00 m @1 | emerg "),
            "{line}"
        );
        assert!(line.ends_with("| coll 0 | lost 1"), "{line}");
        assert!(line.len() <= MAX_COLUMNS);
    }

    #[test]
    fn a_collision_is_counted_once_per_episode_and_lines_stay_80_wide() {
        let mut snap = Snapshot::from_msg("r", &msg(u64::MAX, 2)).unwrap();
        let mut tally = Tally::default();
        for gap in [1.0, -0.5, -0.2, 0.3, -0.1] {
            snap.vehicles[1].gap = Some(gap);
            tally.observe(&snap);
        }
        assert_eq!(tally.collisions, 2);
        snap.vehicles[1].gap = Some(-1e300);
        snap.vehicles[1].packets_lost = u64::MAX;
        assert!(text_line(&snap, &tally).len() <= MAX_COLUMNS);
    }
}
