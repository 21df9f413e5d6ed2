//! Plain text: one line per tick when stdout is not a terminal and `--json` is not given.
//!
//! A pipe or a log file cannot show a redrawn table, so the human-readable view becomes
//! a line per tick with the same quantities as the table's columns, in the same units,
//! leaving out what a vehicle does not have (the leader's gap and packet age).

use std::fmt::Write as _;
use std::io::Write;

use super::snapshot::{Snapshot, VehicleRow};
use super::{MonitorError, View};

fn vehicle(row: &VehicleRow) -> String {
    let mut s = format!("#{}", row.id);
    if let Some(gap) = row.gap {
        let _ = write!(s, " gap {gap:.2}m");
    }
    let _ = write!(
        s,
        " v {:.2} a {:.2} u {:.2} mode {}",
        row.v, row.a, row.u, row.mode
    );
    if let Some(age) = row.packet_age {
        let _ = write!(s, " age {age}");
    }
    if row.id != 0 {
        let _ = write!(s, " lost {}", row.packets_lost);
    }
    let _ = write!(s, " solve {:.0}us", row.solve_time_us);
    if row.watchdog {
        s.push_str(" WATCHDOG");
    }
    if row.shield == Some(true) {
        s.push_str(" SHIELD");
    }
    s
}

/// The text line of one tick of run `run_id`, without a newline.
pub(crate) fn text_line(run_id: &str, snap: &Snapshot) -> String {
    let vehicles: Vec<String> = snap.vehicles.iter().map(vehicle).collect();
    format!("run {run_id} tick {}: {}", snap.tick, vehicles.join(" | "))
}

/// Writes [`text_line`]s to `out`, one flushed line per tick.
pub(crate) struct TextView<'a> {
    run_id: String,
    out: &'a mut dyn Write,
}

impl<'a> TextView<'a> {
    /// A view of run `run_id` writing to `out`.
    pub fn new(run_id: &str, out: &'a mut dyn Write) -> Self {
        Self {
            run_id: run_id.to_string(),
            out,
        }
    }
}

impl View for TextView<'_> {
    fn tick(&mut self, snap: &Snapshot) -> Result<(), MonitorError> {
        writeln!(self.out, "{}", text_line(&self.run_id, snap))?;
        self.out.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::snapshot::tests::msg;

    #[test]
    fn a_line_names_run_and_tick_and_leaves_out_the_leaders_gap() {
        let snap = Snapshot::from_msg("r", &msg(9, 2)).unwrap();
        let line = text_line("r", &snap);
        assert!(line.starts_with("run r tick 9: #0 v 20.00"), "{line}");
        let (leader, follower) = line.split_once(" | ").unwrap();
        assert!(!leader.contains("gap") && !leader.contains("age"), "{line}");
        assert!(follower.starts_with("#1 gap 11.00m v 21.00"), "{line}");
        assert!(follower.contains("age 1 lost 1 solve 210us"), "{line}");
    }
}
