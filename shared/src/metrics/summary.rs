//! The run summary of `interfaces.md`, computed from the tick records.
//!
//! `platoon sim` and `platoon run` feed the same records to the same builder, so their
//! summaries can only differ where the runs did.

use serde::Serialize;

use super::episodes::{Collision, EpisodeTracker};
use super::follower::FollowerTracker;
use super::percentiles::Percentiles;
use crate::config::{ChannelConfig, ScenarioConfig, SensorConfig};
use crate::runlog::{Event, SolveStatus, TickRecord};

/// The channel as the run saw it: its configuration and what it did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelSummary {
    /// `"bernoulli"` or `"gilbert-elliott"`.
    pub model: String,
    /// Deliveries the channel dropped / due deliveries whose sender transmitted (a
    /// silent sender is not the channel's loss); `null` without any.
    pub loss_rate: Option<f64>,
    /// Mean length of a burst (a maximal run of consecutive channel drops to one
    /// receiver; one cut by the end of the run counts as it is); `null` without drops.
    pub burst_mean: Option<f64>,
    /// The longest burst (0 without drops).
    pub burst_max: u64,
    /// The configured delay (ticks).
    pub delay_ticks: u64,
    /// The configured jitter (ticks).
    pub delay_jitter_ticks: u64,
}

/// Bursts of channel drops, per receiver.
#[derive(Clone, Debug, Default)]
struct BurstTracker {
    /// The current run of drops of each receiver.
    current: Vec<u64>,
    transmitted: u64,
    dropped: u64,
    bursts: u64,
    longest: u64,
}

impl BurstTracker {
    fn observe(&mut self, record: &TickRecord) {
        for d in record.deliveries.iter().filter(|d| !d.silent) {
            let r = d.receiver as usize;
            if self.current.len() <= r {
                self.current.resize(r + 1, 0);
            }
            self.transmitted += 1;
            if d.delivered {
                self.close(r);
            } else {
                self.dropped += 1;
                self.current[r] += 1;
            }
        }
    }

    fn close(&mut self, r: usize) {
        let run = std::mem::take(&mut self.current[r]);
        if run > 0 {
            self.bursts += 1;
            self.longest = self.longest.max(run);
        }
    }

    fn finish(mut self, channel: &ChannelConfig) -> ChannelSummary {
        for r in 0..self.current.len() {
            self.close(r);
        }
        ChannelSummary {
            model: channel.model.name().to_string(),
            loss_rate: (self.transmitted > 0)
                .then(|| self.dropped as f64 / self.transmitted as f64),
            burst_mean: (self.bursts > 0).then(|| self.dropped as f64 / self.bursts as f64),
            burst_max: self.longest,
            delay_ticks: channel.delay_ticks,
            delay_jitter_ticks: channel.delay_jitter_ticks,
        }
    }
}

/// The resolved scenario of a run, in a summary so that a line of results describes
/// itself (scenarios.md section 7).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunParams {
    /// The followers' controller (`controller`; overrides may change some vehicles').
    pub controller: String,
    /// Vehicles, the leader included.
    pub vehicles: u32,
    /// Time gap (s).
    pub tau: f64,
    /// Sampling time (s).
    pub ts: f64,
    /// Communication period (s).
    pub comm_period: f64,
    /// Top-level i.i.d. loss probability.
    pub loss: f64,
    /// The `[channel]` table.
    pub channel: ChannelConfig,
    /// The `[sensor]` table.
    pub sensor: SensorConfig,
    /// Seed of the run.
    pub seed: u64,
    /// Planned simulated time (s): the planned ticks times ts.
    pub duration: f64,
    /// `[[vehicle_override]]` and `[[plant_override]]` entries.
    pub overrides: usize,
    /// Whether the safety shield was on.
    pub shield: bool,
    /// `mpc.prediction`: `"paper"` or `"consistent"`.
    pub prediction: String,
}

impl RunParams {
    /// The parameters of a run of `config` with `seed` for `ticks` ticks.
    pub fn of(config: &ScenarioConfig, seed: u64, ticks: u64) -> Self {
        Self {
            controller: config.controller.name().to_string(),
            vehicles: config.vehicles as u32,
            tau: config.tau,
            ts: config.ts,
            comm_period: config.comm_period,
            loss: config.loss,
            channel: config.channel.clone(),
            sensor: config.sensor.clone(),
            seed,
            duration: ticks as f64 * config.ts,
            overrides: config.vehicle_override.len() + config.plant_override.len(),
            shield: config.shield.enabled,
            prediction: config.mpc.prediction.name().to_string(),
        }
    }
}

/// The run summary (the last stdout line with `--json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Unique id of the run.
    pub run_id: String,
    /// Vehicles, leader included.
    pub vehicles: u32,
    /// Control ticks executed.
    pub ticks: u64,
    /// Whether every planned tick ran (false after a signal or a failure).
    pub complete: bool,
    /// Collision episodes.
    pub collisions: Vec<Collision>,
    /// Smallest gap per follower over the recorded ticks (m).
    pub min_gap: Vec<f64>,
    /// Ticks in emergency mode per follower.
    pub emergency_ticks: Vec<u64>,
    /// sqrt(ts sum e^2) of each follower's spacing error (m s^1/2; [`FollowerTracker`]).
    pub spacing_error_l2: Vec<Option<f64>>,
    /// max |e| of each follower's spacing error (m).
    pub spacing_error_linf: Vec<Option<f64>>,
    /// Each follower's `spacing_error_l2` over its predecessor's (null for follower 1).
    pub string_gain_l2: Vec<Option<f64>>,
    /// Each follower's `spacing_error_linf` over its predecessor's (null for follower 1).
    pub string_gain_linf: Vec<Option<f64>>,
    /// Each follower's smallest time to collision while closing in (s; null if never).
    pub min_ttc: Vec<Option<f64>>,
    /// Each follower's RMS jerk (m/s^3).
    pub jerk_rms: Vec<Option<f64>>,
    /// Each follower's ticks at its plant's lowest input.
    pub hard_brake_ticks: Vec<u64>,
    /// Each follower's ticks in which the safety shield lowered its input.
    pub shield_ticks: Vec<u64>,
    /// The smallest worst-case gap minus margin the shield computed for an applied
    /// input over the run and every follower (m); null when the shield was off.
    pub shield_min_margin: Option<f64>,
    /// Ticks decided by the fallback (all vehicles).
    pub fallbacks: u64,
    /// Commands that missed their deadline.
    pub deadline_misses: u64,
    /// Vehicle agents restarted.
    pub agent_restarts: u64,
    /// Deliveries scheduled by the channel.
    pub packets_scheduled: u64,
    /// Deliveries that arrived.
    pub packets_delivered: u64,
    /// Packets rejected by their receiver.
    pub packets_rejected: u64,
    /// Packets that arrived after a newer one from the same sender and were discarded
    /// (a delayed channel with jitter).
    pub packets_stale: u64,
    /// The channel: its model and delay, its loss rate and bursts.
    pub channel: ChannelSummary,
    /// Commands not applied because they failed the tick's check.
    pub commands_rejected: u64,
    /// Times a real-time clock agent was stalled by more than a tick and re-anchored.
    pub stalls: u64,
    /// Solve-time percentiles over every vehicle and tick (microseconds).
    pub solve_time_us: Percentiles,
    /// SHA-256 of the deterministic content.
    pub trajectory_digest: String,
    /// Seed of the run.
    pub seed: u64,
    /// Controller of the followers.
    pub controller: String,
    /// Where the run log is.
    pub log: String,
    /// Wall time of the run (s).
    pub wall_time_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    /// Whether the run is reproducible bit for bit (no timing-dependent intervention).
    pub deterministic: bool,
    /// The resolved scenario.
    pub params: RunParams,
    /// The program: its version and build commit (`0.1.0 (1f8caca2b3d4)`).
    pub version: String,
}

/// Accumulates a summary tick by tick.
#[derive(Clone, Debug, Default)]
pub struct SummaryBuilder {
    ticks: u64,
    episodes: EpisodeTracker,
    collisions: Vec<Collision>,
    min_gap: Vec<f64>,
    emergency_ticks: Vec<u64>,
    fallbacks: u64,
    deadline_misses: u64,
    agent_restarts: u64,
    packets_scheduled: u64,
    packets_delivered: u64,
    packets_rejected: u64,
    packets_stale: u64,
    commands_rejected: u64,
    stalls: u64,
    bursts: BurstTracker,
    solve_times: Vec<f64>,
    followers: FollowerTracker,
}

impl SummaryBuilder {
    /// A builder for a run of `config`.
    pub fn new(config: &ScenarioConfig) -> Self {
        let vehicles = config.vehicles;
        let followers = vehicles.saturating_sub(1);
        Self {
            episodes: EpisodeTracker::new(vehicles),
            min_gap: vec![f64::INFINITY; followers],
            emergency_ticks: vec![0; followers],
            followers: FollowerTracker::new(config, config.ts),
            ..Self::default()
        }
    }

    /// Adds one tick.
    pub fn add(&mut self, record: &TickRecord) {
        self.ticks += 1;
        for (i, v) in record.vehicles.iter().enumerate() {
            if v.status == SolveStatus::Optimal
                || v.status == SolveStatus::BudgetExhausted
                || v.status == SolveStatus::Fallback
            {
                self.solve_times.push(v.solve_time_us);
            }
            self.fallbacks += u64::from(v.status == SolveStatus::Fallback);
            if i == 0 {
                continue;
            }
            if let Some(g) = v.gap {
                self.min_gap[i - 1] = self.min_gap[i - 1].min(g);
            }
            self.emergency_ticks[i - 1] += u64::from(v.mode.is_emergency());
        }
        for d in &record.deliveries {
            self.packets_scheduled += 1;
            self.packets_delivered += u64::from(d.delivered);
        }
        self.bursts.observe(record);
        self.followers.observe(record);
        self.collisions.extend(self.episodes.observe_record(record));
        for e in &record.events {
            match e {
                Event::DeadlineMiss { .. } => self.deadline_misses += 1,
                Event::PacketRejected { .. } => self.packets_rejected += 1,
                Event::AgentRestart { .. } => self.agent_restarts += 1,
                Event::CommandRejected { .. } => self.commands_rejected += 1,
                Event::Stall { .. } => self.stalls += 1,
                Event::PacketStale { .. } => self.packets_stale += 1,
                Event::Collision { .. } | Event::Note { .. } => {}
            }
        }
    }

    /// The summary; the caller supplies what the records do not hold.
    pub fn finish(self, identity: RunIdentity) -> Summary {
        let params = identity.params;
        let simulated = self.ticks as f64 * params.ts;
        let followers = self.followers.followers();
        let each = |f: fn(&super::FollowerStats) -> Option<f64>| -> Vec<Option<f64>> {
            followers.iter().map(f).collect()
        };
        Summary {
            run_id: identity.run_id,
            vehicles: params.vehicles,
            ticks: self.ticks,
            complete: self.ticks == identity.ticks_planned,
            collisions: self.collisions,
            min_gap: self.min_gap,
            emergency_ticks: self.emergency_ticks,
            spacing_error_l2: each(|f| f.spacing_error_l2),
            spacing_error_linf: each(|f| f.spacing_error_linf),
            string_gain_l2: each(|f| f.string_gain_l2),
            string_gain_linf: each(|f| f.string_gain_linf),
            min_ttc: each(|f| f.min_ttc),
            jerk_rms: each(|f| f.jerk_rms),
            hard_brake_ticks: followers.iter().map(|f| f.hard_brake_ticks).collect(),
            shield_ticks: followers.iter().map(|f| f.shield_ticks).collect(),
            shield_min_margin: followers
                .iter()
                .filter_map(|f| f.shield_min_margin)
                .reduce(f64::min),
            fallbacks: self.fallbacks,
            deadline_misses: self.deadline_misses,
            agent_restarts: self.agent_restarts,
            packets_scheduled: self.packets_scheduled,
            packets_delivered: self.packets_delivered,
            packets_rejected: self.packets_rejected,
            packets_stale: self.packets_stale,
            channel: self.bursts.finish(&params.channel),
            commands_rejected: self.commands_rejected,
            stalls: self.stalls,
            solve_time_us: Percentiles::nearest_rank(&self.solve_times),
            trajectory_digest: identity.digest,
            seed: params.seed,
            controller: params.controller.clone(),
            log: identity.log,
            wall_time_s: identity.wall_time_s,
            real_time_factor: if identity.wall_time_s > 0.0 {
                simulated / identity.wall_time_s
            } else {
                0.0
            },
            deterministic: identity.deterministic,
            params,
            version: identity.version,
        }
    }
}

/// What a summary needs beyond the records.
#[derive(Clone, Debug)]
pub struct RunIdentity {
    /// Run id.
    pub run_id: String,
    /// Trajectory digest.
    pub digest: String,
    /// Log path.
    pub log: String,
    /// Wall time (s).
    pub wall_time_s: f64,
    /// Reproducible bit for bit.
    pub deterministic: bool,
    /// Ticks the run was asked for.
    pub ticks_planned: u64,
    /// The resolved scenario.
    pub params: RunParams,
    /// The program's version and build commit.
    pub version: String,
}

impl Summary {
    /// The human-readable table printed at the end of a run.
    pub fn table(&self) -> String {
        let mut out = String::new();
        out.push_str(&format!(
            "run {}  {} vehicles  {} ticks  controller {}  seed {}\n",
            self.run_id, self.vehicles, self.ticks, self.controller, self.seed
        ));
        // The shield's column only when it was on (the paper's tables stay as they are).
        let shield = self.params.shield;
        let mut header = vec!["follower", "min gap [m]", "emergency ticks", "collisions"];
        if shield {
            header.push("shield ticks");
        }
        let rows = self
            .min_gap
            .iter()
            .zip(&self.emergency_ticks)
            .enumerate()
            .map(|(i, (g, e))| {
                let c = self
                    .collisions
                    .iter()
                    .filter(|c| c.follower as usize == i + 1)
                    .count();
                let mut row = vec![
                    (i + 1).to_string(),
                    format!("{g:.3}"),
                    e.to_string(),
                    c.to_string(),
                ];
                if shield {
                    row.push(self.shield_ticks.get(i).map_or("-".into(), u64::to_string));
                }
                row
            });
        out.push_str(&super::text_table::text_table(header, rows));
        if let (true, Some(m)) = (shield, self.shield_min_margin) {
            out.push_str(&format!("shield: smallest worst-case margin {m:.3} m\n"));
        }
        out.push_str(&format!(
            "packets: {} scheduled, {} delivered, {} rejected\n",
            self.packets_scheduled, self.packets_delivered, self.packets_rejected
        ));
        let us = |x: Option<f64>| x.map_or_else(|| "-".to_string(), |x| format!("{x:.0}"));
        out.push_str(&format!(
            "solve time [us]: p50 {}  p99 {}  max {}   fallbacks {}  deadline misses {}  restarts {}  rejected commands {}\n",
            us(self.solve_time_us.p50), us(self.solve_time_us.p99), us(self.solve_time_us.max),
            self.fallbacks, self.deadline_misses, self.agent_restarts, self.commands_rejected
        ));
        out.push_str(&format!(
            "wall {:.1} s  real-time factor {:.2}  digest {}\n",
            self.wall_time_s, self.real_time_factor, self.trajectory_digest
        ));
        out.push_str(&format!("log {}\n", self.log));
        out
    }
}
