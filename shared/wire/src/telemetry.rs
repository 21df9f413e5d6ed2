//! The clock agent's per-tick picture of the run, for monitors.

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_container::vector::StaticVec;

use crate::MAX_VEHICLES;

/// One vehicle at one tick.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::TelemetryEntry")]
pub struct TelemetryEntry {
    /// Gap to the predecessor (m), when `has_gap`.
    pub gap: f64,
    /// Speed (m/s).
    pub v: f64,
    /// Acceleration (m/s^2).
    pub a: f64,
    /// Applied input (m/s^2).
    pub u: f64,
    /// Age of the newest packet held (ticks), when `has_packet_age`.
    pub packet_age: u64,
    /// Scheduled packets lost so far.
    pub packets_lost: u64,
    /// Controller step time (us).
    pub solve_time_us: f64,
    /// The vehicle.
    pub vehicle: u32,
    /// Mode.
    pub mode: u8,
    /// 1 for followers.
    pub has_gap: u8,
    /// 1 once a packet has arrived.
    pub has_packet_age: u8,
    /// 1 if the actuator watchdog drove the vehicle this tick.
    pub watchdog: u8,
    /// The safety shield this tick ([`crate::agent_to_broker::shield`]: off, passed,
    /// acted).
    pub shield: u8,
}

/// Telemetry of one tick.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::TelemetryMsg")]
pub struct TelemetryMsg {
    /// [`crate::FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// 1 when the run is over.
    pub finished: u32,
    /// The tick.
    pub tick: u64,
    /// Sampling time (s): the state of tick k is at (k + 1) ts.
    pub ts: f64,
    /// Packets whose delivery was decided so far (delivered or lost), all vehicles.
    pub packets_scheduled: u64,
    /// Of those, the packets that arrived.
    pub packets_delivered: u64,
    /// Every vehicle, leader first.
    pub entries: StaticVec<TelemetryEntry, MAX_VEHICLES>,
}
