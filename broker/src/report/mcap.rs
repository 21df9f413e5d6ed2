//! A run log as an MCAP file (`platoon export LOG --mcap FILE`), for Foxglove and the
//! other tools of the robotics world, which read MCAP (ROS 2 bags are MCAP too).
//!
//! JSON messages with JSON Schema schema records, the encoding Foxglove reads without a
//! plugin: one channel per vehicle, `/vehicle/N`, whose message is the CSV row of that
//! vehicle and tick (docs/interfaces.md, "CSV": state, input, mode, gap, spacing error,
//! TTC, link and packets, solver, shield), and one channel `/platoon` with the platoon's
//! smallest gap, collisions so far and the tick's deliveries. Log and publish times are
//! the simulated time of the state in nanoseconds, (tick + 1) ts; a metadata record
//! `platoon.run` holds the run id, program version, seed and the resolved config.

use std::collections::BTreeMap;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use serde::Serialize;
use serde_json::{json, Value};

use platoon_shared::config::ScenarioConfig;
use platoon_shared::metrics::EpisodeTracker;
use platoon_shared::runlog::{RunLog, TickRecord};

use super::csv::{visit_rows, CSV_COLUMNS};
use super::ReportError;

/// The topic of vehicle `i`'s channel.
pub fn vehicle_topic(i: usize) -> String {
    format!("/vehicle/{i}")
}

/// The topic of the platoon-level channel.
pub const PLATOON_TOPIC: &str = "/platoon";

/// The message of `/platoon` at one tick.
#[derive(Serialize)]
struct PlatoonMessage {
    tick: u64,
    time_s: f64,
    /// Smallest follower gap of the tick (m) and its follower.
    min_gap: Option<f64>,
    min_gap_follower: Option<usize>,
    /// Collision episodes so far, and those that began at this tick.
    collisions: u64,
    new_collisions: Vec<usize>,
    /// Packets of this tick's deliveries that arrived and that were lost.
    packets_delivered: u64,
    packets_lost: u64,
}

/// The JSON Schema of a vehicle message: every CSV column, with its unit.
fn vehicle_schema() -> Value {
    let number = |unit: &str| json!({"type": ["number", "null"], "description": unit});
    let integer = |what: &str| json!({"type": ["integer", "null"], "description": what});
    let text = |what: &str| json!({"type": ["string", "null"], "description": what});
    let properties: serde_json::Map<String, Value> = CSV_COLUMNS
        .iter()
        .map(|&c| {
            let p = match c {
                "time_s" => number("s"),
                "position" | "gap" | "spacing_error" | "shield_margin" => number("m"),
                "speed" => number("m/s"),
                "accel" | "input" | "shield_lowered_by" => number("m/s^2"),
                "ttc" => number("s, time to collision"),
                "solve_time_us" => number("us"),
                "link" => text("idle, delivered or lost"),
                "status" => text("optimal, budget_exhausted, fallback or watchdog"),
                "mode" => integer("0 normal, 1 emergency"),
                "shield" => integer("1 when the shield lowered the input"),
                "packet_age" => integer("ticks"),
                other => integer(other),
            };
            (c.to_string(), p)
        })
        .collect();
    json!({
        "title": "platoon.Vehicle",
        "type": "object",
        "properties": properties,
        "required": CSV_COLUMNS,
    })
}

/// The JSON Schema of a `/platoon` message.
fn platoon_schema() -> Value {
    json!({
        "title": "platoon.Platoon",
        "type": "object",
        "properties": {
            "tick": {"type": "integer"},
            "time_s": {"type": "number", "description": "s"},
            "min_gap": {"type": ["number", "null"], "description": "m, smallest follower gap"},
            "min_gap_follower": {"type": ["integer", "null"]},
            "collisions": {"type": "integer", "description": "collision episodes so far"},
            "new_collisions": {"type": "array", "items": {"type": "integer"},
                "description": "followers whose collision began at this tick"},
            "packets_delivered": {"type": "integer"},
            "packets_lost": {"type": "integer"},
        },
        "required": ["tick", "time_s", "collisions", "packets_delivered", "packets_lost"],
    })
}

/// Simulated seconds as MCAP nanoseconds.
fn nanos(time_s: f64) -> u64 {
    (time_s * 1e9).round() as u64
}

/// Writes `log` (whose header's config is `cfg`) as MCAP to the file `path`.
pub fn write_mcap(log: &RunLog, cfg: &ScenarioConfig, path: &Path) -> Result<(), ReportError> {
    let fail = |e: &dyn std::fmt::Display| ReportError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    };
    let file = std::fs::File::create(path).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    let mut out = BufWriter::new(file);
    write_mcap_to(log, cfg, &mut out).map_err(|e| fail(&e))?;
    out.flush().map_err(|e| fail(&e))
}

/// Writes `log` as MCAP to `out` (which must be seekable, for the summary section).
pub fn write_mcap_to<W: Write + Seek>(
    log: &RunLog,
    cfg: &ScenarioConfig,
    out: W,
) -> Result<(), mcap::McapError> {
    let mut w = mcap::WriteOptions::new()
        .profile("")
        .library(concat!("platoon ", env!("CARGO_PKG_VERSION")))
        .create(out)?;
    let h = &log.header;
    let metadata = BTreeMap::from([
        ("run_id".to_string(), h.run_id.clone()),
        ("program_version".to_string(), h.program_version.clone()),
        ("seed".to_string(), h.seed.to_string()),
        ("ts".to_string(), h.ts.to_string()),
        ("config".to_string(), h.config_text.clone()),
    ]);
    w.write_metadata(&Metadata {
        name: "platoon.run".into(),
        metadata,
    })?;
    let schema = |v: Value| serde_json::to_vec(&v).unwrap_or_default();
    let vehicle = w.add_schema("platoon.Vehicle", "jsonschema", &schema(vehicle_schema()))?;
    let platoon = w.add_schema("platoon.Platoon", "jsonschema", &schema(platoon_schema()))?;
    let none = BTreeMap::new();
    let channels = (0..cfg.vehicles)
        .map(|i| w.add_channel(vehicle, &vehicle_topic(i), "json", &none))
        .collect::<Result<Vec<u16>, _>>()?;
    let platoon_channel = w.add_channel(platoon, PLATOON_TOPIC, "json", &none)?;

    let mut sequence = 0u32;
    let mut message = |w: &mut mcap::Writer<W>, channel_id: u16, time_s: f64, data: &[u8]| {
        sequence = sequence.wrapping_add(1);
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: nanos(time_s),
            publish_time: nanos(time_s),
        };
        w.write_to_known_channel(&header, data)
    };
    let mut episodes = EpisodeTracker::new(cfg.vehicles);
    let mut collisions = 0u64;
    let mut records = log.ticks.iter().peekable();
    // Rows come record by record, leader first: after a record's last vehicle, its
    // platoon message follows at the same time.
    visit_rows(log, cfg, false, |row| -> Result<(), mcap::McapError> {
        let data = serde_json::to_vec(&row).map_err(|e| mcap::McapError::Io(e.into()))?;
        if let Some(&channel) = channels.get(row.vehicle) {
            message(&mut w, channel, row.time_s, &data)?;
        }
        if let Some(record) = records.next_if(|r| row.vehicle + 1 == r.vehicles.len()) {
            let p = platoon_message(record, row.time_s, &mut episodes, &mut collisions);
            let data = serde_json::to_vec(&p).map_err(|e| mcap::McapError::Io(e.into()))?;
            message(&mut w, platoon_channel, row.time_s, &data)?;
        }
        Ok(())
    })?;
    w.finish()?;
    Ok(())
}

/// The `/platoon` message of `record`, counting collision episodes in `episodes`.
fn platoon_message(
    record: &TickRecord,
    time_s: f64,
    episodes: &mut EpisodeTracker,
    collisions: &mut u64,
) -> PlatoonMessage {
    let new: Vec<usize> = episodes
        .observe_record(record)
        .iter()
        .map(|c| c.follower as usize)
        .collect();
    *collisions += new.len() as u64;
    let smallest = record.smallest_gap();
    let delivered = record.packets_delivered();
    PlatoonMessage {
        tick: record.tick,
        time_s,
        min_gap: smallest.map(|s| s.1),
        min_gap_follower: smallest.map(|s| s.0),
        collisions: *collisions,
        new_collisions: new,
        packets_delivered: delivered,
        packets_lost: record.deliveries.len() as u64 - delivered,
    }
}
