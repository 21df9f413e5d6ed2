//! Every vehicle at every tick as one CSV table, for spreadsheets and plotting scripts.
//!
//! Columns: `tick,time_s,vehicle,position,speed,accel,input,mode,gap,link,packet_age,
//! packets_lost,status,nodes,solve_time_us,shield,shield_lowered_by,shield_margin`;
//! one row per record and vehicle, leader
//! first. `time_s` = (tick + 1) · ts, the time of the state after the tick's update (the
//! record's `input`, `mode`, `link` and `status` belong to the tick itself, i.e. the
//! interval [tick · ts, (tick + 1) · ts)). Floats are written in Rust's shortest
//! round-trip form (`inf`, `NaN` as Rust prints them), `None` as an empty field; `link`
//! is `idle`/`delivered`/`lost`, `status` is `optimal`/`budget_exhausted`/`fallback`/
//! `watchdog`. The three shield columns are empty when the shield was off (and for the
//! leader): `shield` is 1 when it lowered the input, else 0; `shield_lowered_by`
//! (m/s^2) how much; `shield_margin` (m) the worst-case margin of the applied input. No
//! field needs quoting.

use std::io::Write;
use std::path::Path;

use platoon_shared::config::ScenarioConfig;
use platoon_shared::runlog::{LinkEvent, RunLog, SolveStatus};

use super::ReportError;
use platoon_shared::metrics::sampling_time;

/// The header line (without newline).
pub const CSV_HEADER: &str = "tick,time_s,vehicle,position,speed,accel,input,mode,gap,link,packet_age,packets_lost,status,nodes,solve_time_us,shield,shield_lowered_by,shield_margin";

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

/// Writes the table of `log` to `out`, with sampling time `ts`.
pub fn write_csv_to<W: Write>(log: &RunLog, ts: f64, mut out: W) -> std::io::Result<()> {
    fn opt<T: std::fmt::Display>(x: Option<T>) -> String {
        x.map_or_else(String::new, |x| x.to_string())
    }
    writeln!(out, "{CSV_HEADER}")?;
    for r in &log.ticks {
        let time = (r.tick as f64 + 1.0) * ts;
        for (i, v) in r.vehicles.iter().enumerate() {
            writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.tick,
                time,
                i,
                v.position,
                v.speed,
                v.accel,
                v.input,
                u8::from(v.mode),
                opt(v.gap),
                link_name(v.link),
                opt(v.packet_age),
                v.packets_lost,
                status_name(v.status),
                v.nodes,
                v.solve_time_us,
                opt(v.shield.map(|s| u8::from(s.acted))),
                opt(v.shield.map(|s| s.lowered_by)),
                opt(v.shield.map(|s| s.worst_margin)),
            )?;
        }
    }
    out.flush()
}

/// Writes the table of `log` (whose header's config is `cfg`) to the file `path`.
pub fn write_csv(log: &RunLog, cfg: &ScenarioConfig, path: &Path) -> Result<(), ReportError> {
    let write = || -> std::io::Result<()> {
        let file = std::fs::File::create(path)?;
        write_csv_to(log, sampling_time(log, cfg), std::io::BufWriter::new(file))
    };
    write().map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}
