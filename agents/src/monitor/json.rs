//! `--json`: one JSON object per line per tick, the contract of interfaces.md ("Monitor").
//!
//! The line is serialised by serde_json from [`TickLine`], whose fields are in the order
//! of the contract; a small formatter adds its `": "` and `", "` spacing, so what a
//! script greps for looks like the documented example. serde_json formats every number
//! and string (escapes, shortest round-tripping floats, `null` for a non-finite value).
//! Each line is flushed at once: the reader is usually a pipe, and a block-buffered
//! monitor would look stalled.

use std::io::{self, Write};

use serde::Serialize;
use serde_json::ser::Formatter;

use super::snapshot::{Snapshot, VehicleRow};
use super::{MonitorError, View};

/// One line of `--json`.
#[derive(Serialize)]
struct TickLine<'a> {
    run_id: &'a str,
    tick: u64,
    vehicles: Vec<VehicleLine>,
    time_s: f64,
}

/// One vehicle of a line.
#[derive(Serialize)]
struct VehicleLine {
    id: u32,
    gap: Option<f64>,
    v: f64,
    a: f64,
    u: f64,
    mode: u8,
    packet_age: Option<u64>,
    packets_lost: u64,
    solve_time_us: f64,
    watchdog: bool,
    shield: Option<bool>,
}

impl From<&VehicleRow> for VehicleLine {
    fn from(row: &VehicleRow) -> Self {
        VehicleLine {
            id: row.id,
            gap: row.gap,
            v: row.v,
            a: row.a,
            u: row.u,
            mode: row.mode,
            packet_age: row.packet_age,
            packets_lost: row.packets_lost,
            solve_time_us: row.solve_time_us,
            watchdog: row.watchdog,
            shield: row.shield,
        }
    }
}

/// Compact JSON on one line, with a space after every `:` and `,`.
struct Spaced;

impl Formatter for Spaced {
    fn begin_array_value<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        separate(w, first)
    }

    fn begin_object_key<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        separate(w, first)
    }

    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
    }
}

/// `, ` before every element but the first.
fn separate<W: ?Sized + io::Write>(w: &mut W, first: bool) -> io::Result<()> {
    if first {
        Ok(())
    } else {
        w.write_all(b", ")
    }
}

/// The JSON object of one tick of run `run_id`, without a newline.
pub(crate) fn json_line(run_id: &str, snap: &Snapshot) -> String {
    let line = TickLine {
        run_id,
        tick: snap.tick,
        time_s: snap.time_s,
        vehicles: snap.vehicles.iter().map(VehicleLine::from).collect(),
    };
    let mut out = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut out, Spaced);
    // Serialising plain numbers, strings and options into memory cannot fail.
    let _ = line.serialize(&mut ser);
    String::from_utf8(out).unwrap_or_default()
}

/// Writes [`json_line`]s to `out`, one flushed line per tick.
pub(crate) struct JsonView<'a> {
    run_id: String,
    out: &'a mut dyn Write,
}

impl<'a> JsonView<'a> {
    /// A view of run `run_id` writing to `out`.
    pub fn new(run_id: &str, out: &'a mut dyn Write) -> Self {
        Self {
            run_id: run_id.to_string(),
            out,
        }
    }
}

impl View for JsonView<'_> {
    fn tick(&mut self, snap: &Snapshot) -> Result<(), MonitorError> {
        writeln!(self.out, "{}", json_line(&self.run_id, snap))?;
        self.out.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::snapshot::tests::msg;

    fn parsed(tick: u64, n: u32) -> serde_json::Value {
        let snap = Snapshot::from_msg("c3-1a2b", &msg(tick, n)).unwrap();
        let line = json_line("c3-1a2b", &snap);
        assert!(!line.contains('\n'));
        serde_json::from_str(&line).expect("valid JSON")
    }

    #[test]
    fn the_line_has_the_contract_fields_and_nulls_for_the_leader() {
        let v = parsed(42, 3);
        assert_eq!(v["run_id"], "c3-1a2b");
        assert_eq!(v["tick"], 42);
        let vehicles = v["vehicles"].as_array().unwrap();
        assert_eq!(vehicles.len(), 3);
        let leader = vehicles[0].as_object().unwrap();
        for field in [
            "id",
            "gap",
            "v",
            "a",
            "u",
            "mode",
            "packet_age",
            "packets_lost",
            "solve_time_us",
        ] {
            assert!(leader.contains_key(field), "missing {field}");
        }
        assert_eq!(leader["id"], 0);
        assert!(leader["gap"].is_null());
        assert!(leader["packet_age"].is_null());
        assert_eq!(leader["mode"], 0);
        assert_eq!(leader["v"], 20.0);
        let follower = &vehicles[2];
        assert_eq!(follower["id"], 2);
        assert_eq!(follower["gap"], 12.0);
        assert_eq!(follower["packet_age"], 1);
        assert_eq!(follower["packets_lost"], 2);
        assert_eq!(follower["u"], -0.25);
        assert_eq!(follower["solve_time_us"], 210.0);
    }

    #[test]
    fn the_line_reads_like_the_documented_example() {
        let snap = Snapshot::from_msg("r", &msg(7, 1)).unwrap();
        let line = json_line("r", &snap);
        assert!(
            line.starts_with(
                r#"{"run_id": "r", "tick": 7, "vehicles": [{"id": 0, "gap": null, "v": 20.0"#
            ),
            "{line}"
        );
        assert!(line.ends_with("}], \"time_s\": 0.8}"), "{line}");
    }

    #[test]
    fn non_finite_numbers_become_null_and_ids_are_escaped() {
        let mut snap = Snapshot::from_msg("r", &msg(1, 1)).unwrap();
        snap.vehicles[0].v = f64::NAN;
        let v: serde_json::Value = serde_json::from_str(&json_line("a\"b", &snap)).unwrap();
        assert!(v["vehicles"][0]["v"].is_null());
        assert_eq!(v["run_id"], "a\"b");
    }

    #[test]
    fn every_line_is_flushed_through_the_view() {
        let snap = Snapshot::from_msg("r", &msg(5, 2)).unwrap();
        let mut out = Vec::new();
        let mut view = JsonView::new("r", &mut out);
        view.tick(&snap).unwrap();
        view.tick(&snap).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(text.lines().count(), 2);
        assert!(text.ends_with('\n'));
    }
}
