//! What a run log holds: a header, one record per tick, a footer.
//!
//! The record of tick t holds the plant state *after* the update of tick t (time
//! (t + 1) ts), the input and mode applied during tick t, the delivery decisions taken
//! at the start of tick t, and what happened to each vehicle's link and solver. So the
//! records of a complete run cover states 1..=ticks, as `min_gap` in `interfaces.md`.

use serde::{Deserialize, Serialize};

use crate::vehicle::Mode;

/// First bytes of every run log.
pub const MAGIC: [u8; 8] = *b"PLATOON\0";
/// Version of the log format written by this build. Version 2 added
/// [`Delivery::silent`] and the radar's measurements ([`VehicleTick::measured_gap`],
/// [`VehicleTick::measured_dv`]); version 3 the safety shield ([`VehicleTick::shield`]).
/// Logs of versions 1 and 2 are still read ([`super::read_bytes`]).
pub const FORMAT_VERSION: u32 = 3;

/// What the run was: everything needed to rerun it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunHeader {
    /// Version of the program that wrote the log.
    pub program_version: String,
    /// The run id (`interfaces.md`).
    pub run_id: String,
    /// Which command produced it: `sim` or `run`.
    pub source: String,
    /// Path of the scenario config as given.
    pub config_path: String,
    /// Full text of the resolved scenario config (the file with `--set` values and a
    /// drive cycle's content edited in): it alone reruns the run.
    pub config_text: String,
    /// Seed of the run (channel loss).
    pub seed: u64,
    /// Number of vehicles, leader included.
    pub vehicles: u32,
    /// Sampling time (s).
    pub ts: f64,
    /// Ticks the run was asked for.
    pub ticks_planned: u64,
}

impl RunHeader {
    /// The header of a run of `loaded` with `seed` for `ticks_planned` ticks, written by
    /// `source` (`sim`, `run`, `run --realtime`).
    pub fn new(
        run_id: &str,
        source: &str,
        loaded: &crate::config::LoadedConfig,
        seed: u64,
        ticks_planned: u64,
    ) -> Self {
        Self {
            program_version: env!("CARGO_PKG_VERSION").to_string(),
            run_id: run_id.to_string(),
            source: source.to_string(),
            config_path: loaded.path.display().to_string(),
            config_text: loaded.text.clone(),
            seed,
            vehicles: loaded.config.vehicles as u32,
            ts: loaded.config.ts,
            ticks_planned,
        }
    }
}

/// How a vehicle's command for a tick came about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolveStatus {
    /// The step problem was solved to optimality.
    Optimal,
    /// The node budget ran out; the incumbent was applied.
    BudgetExhausted,
    /// No solution: the fallback of formulation section 2 was applied.
    Fallback,
    /// No command arrived: the clock agent's actuator watchdog drove the vehicle.
    Watchdog,
}

/// What the link from the predecessor did at the start of this tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LinkEvent {
    /// Nothing was scheduled for delivery (or this is the leader).
    Idle,
    /// A scheduled packet arrived.
    Delivered,
    /// A scheduled packet was dropped by the channel (or the sender was silent).
    Lost,
}

/// One vehicle at one tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleTick {
    /// Position of the rear bumper (m), after the plant update.
    pub position: f64,
    /// Speed (m/s), after the plant update.
    pub speed: f64,
    /// Acceleration (m/s^2), after the plant update.
    pub accel: f64,
    /// Input applied during the tick (m/s^2).
    pub input: f64,
    /// Mode applied during the tick (serialised as 0 or 1).
    pub mode: Mode,
    /// Gap to the predecessor after the update (m); `None` for the leader.
    pub gap: Option<f64>,
    /// What the link did at the start of the tick.
    pub link: LinkEvent,
    /// Age in ticks of the newest packet the vehicle holds; `None` before the first.
    pub packet_age: Option<u64>,
    /// Scheduled packets lost so far on this vehicle's link.
    pub packets_lost: u64,
    /// How the command came about.
    pub status: SolveStatus,
    /// Relaxations solved.
    pub nodes: u64,
    /// Solve time (microseconds, wall clock; not part of the digest).
    pub solve_time_us: f64,
    /// The gap the vehicle's radar measured at the start of the tick (m; the true gap
    /// plus the radar's noise, `[sensor]`); `None` for the leader and in logs of format 1.
    pub measured_gap: Option<f64>,
    /// The speed difference to the predecessor the radar measured at the start of the
    /// tick (m/s); `None` for the leader and in logs of format 1.
    pub measured_dv: Option<f64>,
    /// What the safety shield did to the input; `None` when `[shield]` is off, for the
    /// leader, and in logs of formats 1 and 2. Not part of the trajectory digest (the
    /// input it applied is).
    pub shield: Option<ShieldTick>,
}

/// What the safety shield did to one vehicle's input in one tick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShieldTick {
    /// Whether it lowered the input it was given.
    pub acted: bool,
    /// The input it was given (the controller's, or the watchdog's) minus the input it
    /// let through (m/s^2; 0 when it did not act).
    pub lowered_by: f64,
    /// The smallest worst-case gap minus the margin of the input it let through (m):
    /// never below 0 from a safe start.
    pub worst_margin: f64,
}

impl ShieldTick {
    /// The record of a shield decision on the input `given`.
    pub fn of(decision: &crate::shield::ShieldDecision, given: f64) -> Self {
        ShieldTick {
            acted: decision.acted,
            lowered_by: (given - decision.u).max(0.0),
            worst_margin: decision.worst_margin,
        }
    }
}

/// One delivery decision of the channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Delivery {
    /// Sending vehicle.
    pub sender: u32,
    /// Receiving vehicle.
    pub receiver: u32,
    /// Tick the packet was sent.
    pub tick_sent: u64,
    /// Whether it arrived.
    pub delivered: bool,
    /// The sender transmitted nothing (the actuator watchdog drove it): a delivery that
    /// did not arrive, but not the channel's loss. Not part of the trajectory digest.
    pub silent: bool,
}

/// Something worth a line in the log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Event {
    /// The first tick of a stretch with gap < 0.
    Collision {
        /// The vehicle behind (1-based follower index).
        follower: u32,
        /// Follower speed minus predecessor speed (m/s).
        rel_speed: f64,
    },
    /// A vehicle's command missed its deadline; the watchdog drove it.
    DeadlineMiss {
        /// The vehicle.
        vehicle: u32,
    },
    /// A packet failed validation at its receiver and counted as lost.
    PacketRejected {
        /// The receiver.
        vehicle: u32,
        /// Why.
        reason: String,
    },
    /// A vehicle agent was restarted.
    AgentRestart {
        /// The vehicle.
        vehicle: u32,
    },
    /// Free text (supervision, warnings).
    Note {
        /// The text.
        text: String,
    },
    /// The clock agent was stalled (real time): the tick started `seconds` late, and the
    /// schedule restarted from it.
    Stall {
        /// How late the tick was (s).
        seconds: f64,
    },
    /// A vehicle's command was not applied (not a finite input within its bounds, or
    /// unreadable); the watchdog drove the vehicle instead.
    CommandRejected {
        /// The vehicle.
        vehicle: u32,
        /// Why.
        reason: String,
    },
    /// A packet arrived after a newer one from the same sender (a delayed channel with
    /// jitter): the receiver keeps the newer and discards this one. Not a loss.
    PacketStale {
        /// The receiving vehicle.
        receiver: u32,
        /// The discarded packet's send tick.
        tick_sent: u64,
    },
}

/// Everything recorded for one tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TickRecord {
    /// The tick.
    pub tick: u64,
    /// Every vehicle, leader first.
    pub vehicles: Vec<VehicleTick>,
    /// The deliveries due at the start of this tick (sent one tick before, or more with
    /// a delayed channel): delivered or not.
    pub deliveries: Vec<Delivery>,
    /// Events of this tick.
    pub events: Vec<Event>,
}

impl TickRecord {
    /// The smallest follower gap of the tick and its follower, `None` without followers.
    pub fn smallest_gap(&self) -> Option<(usize, f64)> {
        self.vehicles
            .iter()
            .enumerate()
            .skip(1)
            .filter_map(|(i, v)| v.gap.map(|g| (i, g)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The tick's deliveries that arrived (the others were lost).
    pub fn packets_delivered(&self) -> u64 {
        self.deliveries.iter().filter(|d| d.delivered).count() as u64
    }
}

/// Closes a complete log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFooter {
    /// Ticks recorded.
    pub ticks: u64,
    /// Trajectory digest (SHA-256, hex) over the deterministic content.
    pub digest: String,
}
