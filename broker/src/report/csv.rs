//! Every vehicle at every tick as one CSV table, for spreadsheets and plotting scripts,
//! written by the `csv` crate from one row type (`Row`), so the header and the fields
//! cannot drift apart. The schema, with units, is in docs/interfaces.md ("CSV").
//!
//! The first rows (one per vehicle, `tick` empty, `time_s` = 0) are the initial state
//! the resolved config gives; then one row per record and vehicle, leader first, where
//! `time_s` = (tick + 1) · ts is the time of the state after the tick's update (the
//! record's `input`, `mode`, `link` and `status` belong to the tick itself, the
//! interval [tick · ts, (tick + 1) · ts)). Floats are shortest round-trip decimals
//! (`NaN`, `inf`), a missing value is an empty field.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use platoon_shared::config::ScenarioConfig;
use platoon_shared::metrics::follower::{spacing_error, time_to_collision};
use platoon_shared::metrics::sampling_time;
use platoon_shared::runlog::{LinkEvent, RunLog, SolveStatus, VehicleTick};
use platoon_shared::world::{Body, World, WorldSetup};

use super::ReportError;

/// The column names, in order (the header line).
pub const CSV_COLUMNS: [&str; 20] = [
    "tick",
    "time_s",
    "vehicle",
    "position",
    "speed",
    "accel",
    "input",
    "mode",
    "gap",
    "spacing_error",
    "ttc",
    "link",
    "packet_age",
    "packets_lost",
    "status",
    "nodes",
    "solve_time_us",
    "shield",
    "shield_lowered_by",
    "shield_margin",
];

/// One row of the table (field names are the column names); also the message of a
/// vehicle's MCAP channel.
#[derive(Serialize)]
pub(super) struct Row {
    pub(super) tick: Option<u64>,
    pub(super) time_s: f64,
    pub(super) vehicle: usize,
    position: f64,
    pub(super) speed: f64,
    pub(super) accel: f64,
    pub(super) input: Option<f64>,
    mode: Option<u8>,
    pub(super) gap: Option<f64>,
    pub(super) spacing_error: Option<f64>,
    pub(super) ttc: Option<f64>,
    link: Option<&'static str>,
    packet_age: Option<u64>,
    packets_lost: Option<u64>,
    status: Option<&'static str>,
    nodes: Option<u64>,
    solve_time_us: Option<f64>,
    shield: Option<u8>,
    shield_lowered_by: Option<f64>,
    shield_margin: Option<f64>,
}

/// The config spelling of a link event.
pub fn link_name(link: LinkEvent) -> &'static str {
    match link {
        LinkEvent::Idle => "idle",
        LinkEvent::Delivered => "delivered",
        LinkEvent::Lost => "lost",
    }
}

/// The spelling of a solve status (as in `platoon solve`).
pub fn status_name(status: SolveStatus) -> &'static str {
    match status {
        SolveStatus::Optimal => "optimal",
        SolveStatus::BudgetExhausted => "budget_exhausted",
        SolveStatus::Fallback => "fallback",
        SolveStatus::Watchdog => "watchdog",
    }
}

/// What a follower's gap says: its spacing error and time to collision.
struct Spacing {
    tau: f64,
    d_standstill: Vec<f64>,
}

impl Spacing {
    fn of(cfg: &ScenarioConfig) -> Self {
        Spacing {
            tau: cfg.tau,
            d_standstill: (0..cfg.vehicles)
                .map(|i| cfg.vehicle_model(i).d_standstill)
                .collect(),
        }
    }

    /// (spacing error, TTC) of vehicle `i` with `gap` at `speed` behind `pred_speed`.
    fn at(
        &self,
        i: usize,
        gap: Option<f64>,
        speed: f64,
        pred_speed: Option<f64>,
    ) -> [Option<f64>; 2] {
        let (Some(gap), Some(pred_speed), Some(&d_s)) = (gap, pred_speed, self.d_standstill.get(i))
        else {
            return [None, None];
        };
        [
            Some(spacing_error(gap, speed, self.tau, d_s)),
            time_to_collision(gap, speed, pred_speed),
        ]
    }
}

impl Row {
    /// The time-0 row of vehicle `i` in state `b`: no input, mode, link or solver yet.
    fn at_start(i: usize, b: Body, gap: Option<f64>, spacing: [Option<f64>; 2]) -> Self {
        Row {
            tick: None,
            time_s: 0.0,
            vehicle: i,
            position: b.position,
            speed: b.speed,
            accel: b.accel,
            input: None,
            mode: None,
            gap,
            spacing_error: spacing[0],
            ttc: spacing[1],
            link: None,
            packet_age: None,
            packets_lost: None,
            status: None,
            nodes: None,
            solve_time_us: None,
            shield: None,
            shield_lowered_by: None,
            shield_margin: None,
        }
    }
}

/// The rows of time 0: the config's initial state.
fn initial_rows(cfg: &ScenarioConfig, spacing: &Spacing) -> Vec<Row> {
    let world = World::new(WorldSetup::from_config(cfg));
    let bodies = world.bodies();
    (0..bodies.len())
        .map(|i| {
            let (b, gap) = (bodies[i], world.gap(i));
            let pred = i.checked_sub(1).map(|p| bodies[p].speed);
            Row::at_start(i, b, gap, spacing.at(i, gap, b.speed, pred))
        })
        .collect()
}

/// The row of vehicle `i` in the record of `tick`.
fn row(tick: u64, time_s: f64, i: usize, v: &VehicleTick, spacing: [Option<f64>; 2]) -> Row {
    Row {
        tick: Some(tick),
        time_s,
        vehicle: i,
        position: v.position,
        speed: v.speed,
        accel: v.accel,
        input: Some(v.input),
        mode: Some(u8::from(v.mode)),
        gap: v.gap,
        spacing_error: spacing[0],
        ttc: spacing[1],
        link: Some(link_name(v.link)),
        packet_age: v.packet_age,
        packets_lost: Some(v.packets_lost),
        status: Some(status_name(v.status)),
        nodes: Some(v.nodes),
        solve_time_us: Some(v.solve_time_us),
        shield: v.shield.map(|s| u8::from(s.acted)),
        shield_lowered_by: v.shield.map(|s| s.lowered_by),
        shield_margin: v.shield.map(|s| s.worst_margin),
    }
}

/// Calls `f` with every row of `log` (whose header's config is `cfg`) in table order:
/// the initial state if `initial`, then each record's vehicles, leader first.
pub(super) fn visit_rows<E>(
    log: &RunLog,
    cfg: &ScenarioConfig,
    initial: bool,
    mut f: impl FnMut(Row) -> Result<(), E>,
) -> Result<(), E> {
    let ts = sampling_time(log, cfg);
    let spacing = Spacing::of(cfg);
    if initial {
        for r in initial_rows(cfg, &spacing) {
            f(r)?;
        }
    }
    for r in &log.ticks {
        let time = (r.tick as f64 + 1.0) * ts;
        for (i, v) in r.vehicles.iter().enumerate() {
            let pred = i
                .checked_sub(1)
                .and_then(|p| r.vehicles.get(p))
                .map(|p| p.speed);
            let s = spacing.at(i, v.gap, v.speed, pred);
            f(row(r.tick, time, i, v, s))?;
        }
    }
    Ok(())
}

/// Writes the table of `log`, whose header's config is `cfg`, to `out`.
pub fn write_csv_to<W: Write>(log: &RunLog, cfg: &ScenarioConfig, out: W) -> std::io::Result<()> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(out);
    w.write_record(CSV_COLUMNS)?;
    visit_rows(log, cfg, true, |r| w.serialize(r))?;
    w.flush()
}

/// Writes the table of `log` (whose header's config is `cfg`) to the file `path`.
pub fn write_csv(log: &RunLog, cfg: &ScenarioConfig, path: &Path) -> Result<(), ReportError> {
    let write = || -> std::io::Result<()> {
        let file = std::fs::File::create(path)?;
        write_csv_to(log, cfg, std::io::BufWriter::new(file))
    };
    write().map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The header the file starts with is the row type's own field list.
    #[test]
    fn the_columns_are_the_row_fields() {
        let spacing = Spacing {
            tau: 0.7,
            d_standstill: vec![2.0],
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        let body = Body {
            position: 0.0,
            speed: 0.0,
            accel: 0.0,
        };
        let row = Row::at_start(0, body, None, spacing.at(0, None, 0.0, None));
        w.serialize(row).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(text.lines().next().unwrap(), CSV_COLUMNS.join(","));
    }
}
