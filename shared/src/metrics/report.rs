//! The numbers `platoon report` prints: safety, comfort, string stability, channel and
//! solver load, computed from the tick records of a run log.
//!
//! Conventions (the record of tick t holds the state *after* the update of tick t, at
//! time (t + 1) ts; `formulation.md` sections 5 and 6):
//!
//! - Every statistic runs over the records present (for a cut-off log, its complete
//!   ticks); `ticks` is their number and `duration_s = ticks · ts` the simulated time they
//!   cover. `ts` is the header's (the run's), the config's if the header's is unusable.
//! - A statistic without samples (no ticks, a zero denominator) is `None`, which is
//!   `null` in JSON and `-` in the table; nothing is reported as NaN.
//! - **Collisions** are derived from the gaps, as `interfaces.md` defines them: one episode
//!   per stretch of consecutive records with gap < 0, reported at its first record with
//!   `rel_speed` = follower speed − predecessor speed at that record. (The log's own
//!   `Event::Collision` entries are counted separately as `collision_events`, so a
//!   disagreement is visible.)
//! - **Spacing error, string gains, time to collision, jerk, hard braking**: the run
//!   metrics of the summary, by the same code ([`FollowerTracker`], whose docs define
//!   them): e_i(t) = d_i(t) − (tau · v_i(t) + d_s), ‖e_i‖₂ = sqrt(ts · Σ_t e_i(t)²)
//!   (m·s^½, the rectangle rule for the L2 norm of the signal), ‖e_i‖∞ = max_t |e_i(t)|
//!   (m); **string gains** for followers i ≥ 2: ‖e_i‖ / ‖e_{i−1}‖ in either norm (a gain
//!   ≤ 1 means the disturbance does not grow from follower i−1 to follower i); the
//!   string's maximum gain is the largest defined one.
//! - **RMS acceleration** of a vehicle: sqrt(mean_t a(t)²) over the records' (post-update)
//!   accelerations; its **RMS jerk** is the tracker's `jerk_rms`.
//! - **Channel**: `packets_scheduled` = the records' delivery decisions (one per scheduled
//!   sender → receiver pair), `packets_delivered` those that arrived, `loss_rate` =
//!   1 − delivered / scheduled, `packets_per_s` = delivered / duration_s, and
//!   `bytes_per_s` = packets_per_s · [`mbc_packet_bytes`] (the wire size of one MBC
//!   packet).
//! - **Solve time**: nearest-rank percentiles (the ⌈q·n⌉-th smallest) of `solve_time_us`
//!   over every vehicle-tick whose status is not `Watchdog` (those had no solve).

use serde::Serialize;

use super::episodes::{collisions_of, Collision};
use super::follower::{FollowerStats, FollowerTracker};
use super::percentiles::Percentiles;
use super::summary::RunParams;
use crate::config::ScenarioConfig;
use crate::runlog::{Event, RunLog, SolveStatus};

/// Wire size (bytes) of one model-based-communication packet for horizon `horizon` and
/// GP window `window`: sender (u32, 4) + send tick (u64, 8) + the N planned accelerations
/// (f64 each, 8 N) + the 3 GP hyper-parameters (f64, 24) + the W (time, speed) samples
/// (two f64 each, 16 W) + the sender's two acceleration bounds (f64, 16) + a format
/// version (u32, 4), i.e. 56 + 8 N + 16 W; 192 bytes for N = 7, W = 5. This is the payload of a fixed binary layout, not counting any transport
/// framing.
pub fn mbc_packet_bytes(horizon: usize, window: usize) -> u64 {
    let (n, w) = (horizon as u64, window as u64);
    4 + 8 + 8 * n + 3 * 8 + 16 * w + 16 + 4
}

/// What one follower did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FollowerMetrics {
    /// The follower (1-based; vehicle index).
    pub follower: u32,
    /// Smallest gap over the records (m).
    pub min_gap: Option<f64>,
    /// Tick of the record with the smallest gap (the first one on a tie).
    pub min_gap_tick: Option<u64>,
    /// Collision episodes behind this follower's predecessor.
    pub collisions: u64,
    /// Records whose applied mode was 1 (emergency braking).
    pub emergency_ticks: u64,
    /// `emergency_ticks / ticks`.
    pub emergency_fraction: Option<f64>,
    /// ‖e_i‖₂ = sqrt(ts Σ e_i(t)²) of the spacing error (m·s^½).
    pub spacing_error_l2: Option<f64>,
    /// ‖e_i‖∞ = max |e_i(t)| of the spacing error (m).
    pub spacing_error_linf: Option<f64>,
    /// ‖e_i‖₂ / ‖e_{i−1}‖₂ (followers ≥ 2; `None` for the first or a zero denominator).
    pub string_gain_l2: Option<f64>,
    /// ‖e_i‖∞ / ‖e_{i−1}‖∞ (followers ≥ 2; `None` for the first or a zero denominator).
    pub string_gain_linf: Option<f64>,
    /// Smallest time to collision while closing in (s).
    pub min_ttc: Option<f64>,
    /// RMS jerk (m/s³).
    pub jerk_rms: Option<f64>,
    /// Records at the plant's lowest input.
    pub hard_brake_ticks: u64,
    /// Records in which the safety shield lowered the input.
    pub shield_ticks: u64,
    /// The smallest worst-case margin of an input the shield let through (m); `None`
    /// without a shield.
    pub shield_min_margin: Option<f64>,
}

/// Comfort of one vehicle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VehicleMetrics {
    /// The vehicle (0 = leader).
    pub vehicle: u32,
    /// sqrt(mean a²) (m/s²).
    pub rms_accel: Option<f64>,
    /// RMS jerk, the tracker's `jerk_rms` (m/s³).
    pub jerk_rms: Option<f64>,
}

/// The string's worst amplification of the spacing error.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StringStability {
    /// Largest defined `string_gain_l2` over the followers.
    pub max_string_gain_l2: Option<f64>,
    /// Largest defined `string_gain_linf` over the followers.
    pub max_string_gain_linf: Option<f64>,
}

/// The channel's load and losses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChannelMetrics {
    /// Delivery decisions (scheduled sender → receiver pairs).
    pub packets_scheduled: u64,
    /// Scheduled packets that arrived.
    pub packets_delivered: u64,
    /// `1 − delivered / scheduled`.
    pub loss_rate: Option<f64>,
    /// Delivered packets per simulated second.
    pub packets_per_s: Option<f64>,
    /// Wire size of one MBC packet ([`mbc_packet_bytes`]).
    pub packet_bytes: u64,
    /// `packets_per_s · packet_bytes`.
    pub bytes_per_s: Option<f64>,
}

/// Everything `platoon report` computes about a run (serialised by `--json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Run id (header).
    pub run_id: String,
    /// `sim` or `run` (header).
    pub source: String,
    /// The followers' controller (config).
    pub controller: String,
    /// Vehicles, leader included (header).
    pub vehicles: u32,
    /// Seed of the run (header: a `--seed` override is recorded there).
    pub seed: u64,
    /// Time gap tau (s, config).
    pub tau: f64,
    /// Sampling time (s).
    pub ts: f64,
    /// Communication period t_c (s, config).
    pub comm_period: f64,
    /// P = round(t_c / ts) (ticks).
    pub comm_period_ticks: u64,
    /// Loss probability of a scheduled delivery (config).
    pub loss: f64,
    /// Records read (complete ticks).
    pub ticks: u64,
    /// Ticks the run was asked for (header).
    pub ticks_planned: u64,
    /// `ticks · ts` (s).
    pub duration_s: f64,
    /// The log has no footer: the run was cut off.
    pub truncated: bool,
    /// The footer's trajectory digest (checked by the reader), if the log was closed.
    pub trajectory_digest: Option<String>,
    /// One entry per follower (vehicles 1..).
    pub followers: Vec<FollowerMetrics>,
    /// Every collision episode, in tick order.
    pub collisions: Vec<Collision>,
    /// One entry per vehicle (leader first).
    pub per_vehicle: Vec<VehicleMetrics>,
    /// Maximum string gains.
    pub string_stability: StringStability,
    /// Channel load.
    pub channel: ChannelMetrics,
    /// Solve times of the vehicle-ticks that solved.
    pub solve_time_us: Percentiles,
    /// Vehicle-ticks decided by the fallback.
    pub fallbacks: u64,
    /// Vehicle-ticks that applied a budget-exhausted incumbent.
    pub budget_exhausted: u64,
    /// Vehicle-ticks driven by the actuator watchdog.
    pub watchdog_ticks: u64,
    /// `DeadlineMiss` events.
    pub deadline_misses: u64,
    /// `PacketRejected` events.
    pub packets_rejected: u64,
    /// `AgentRestart` events.
    pub agent_restarts: u64,
    /// `CommandRejected` events.
    pub commands_rejected: u64,
    /// `Stall` events (a real-time clock agent re-anchored after a stall).
    pub stalls: u64,
    /// `Collision` events as logged (compare with `collisions`).
    pub collision_events: u64,
    /// The resolved scenario (the header's seed and planned ticks).
    pub params: RunParams,
    /// Version of the program that wrote the log (header).
    pub version: String,
}

/// The sampling time to use: the header's if usable, else the config's.
pub fn sampling_time(log: &RunLog, cfg: &ScenarioConfig) -> f64 {
    if log.header.ts.is_finite() && log.header.ts > 0.0 {
        log.header.ts
    } else {
        cfg.ts
    }
}

fn max_defined(values: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    values
        .flatten()
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
}

/// `sqrt(mean x^2)`, `None` without samples.
fn rms(xs: &[f64]) -> Option<f64> {
    (!xs.is_empty()).then(|| (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt())
}

/// The run metrics of every vehicle, by the summary's code.
fn tracked(log: &RunLog, cfg: &ScenarioConfig, ts: f64) -> FollowerTracker {
    let mut tracker = FollowerTracker::new(cfg, ts);
    log.ticks.iter().for_each(|r| tracker.observe(r));
    tracker
}

/// Comfort of each of the `n` vehicles.
fn per_vehicle_metrics(log: &RunLog, n: usize, tracker: &FollowerTracker) -> Vec<VehicleMetrics> {
    (0..n)
        .map(|i| {
            let accel: Vec<f64> = log
                .ticks
                .iter()
                .filter_map(|r| r.vehicles.get(i).map(|v| v.accel))
                .collect();
            VehicleMetrics {
                vehicle: i as u32,
                rms_accel: rms(&accel),
                jerk_rms: tracker.jerk_rms(i),
            }
        })
        .collect::<Vec<_>>()
}

/// Safety of followers 1..n, with the tracker's run metrics.
fn follower_metrics(
    log: &RunLog,
    n: usize,
    tracker: &FollowerTracker,
    collisions: &[Collision],
) -> Vec<FollowerMetrics> {
    let ticks = log.ticks.len() as u64;
    let stats = tracker.followers();
    (1..n)
        .map(|i| {
            let mut min_gap: Option<(f64, u64)> = None;
            let mut emergency_ticks = 0u64;
            for r in &log.ticks {
                let Some(v) = r.vehicles.get(i) else {
                    continue;
                };
                emergency_ticks += u64::from(v.mode.is_emergency());
                if let Some(gap) = v.gap.filter(|&g| min_gap.is_none_or(|(m, _)| g < m)) {
                    min_gap = Some((gap, r.tick));
                }
            }
            let count = collisions
                .iter()
                .filter(|c| c.follower as usize == i)
                .count() as u64;
            let none = FollowerStats {
                follower: i as u32,
                spacing_error_l2: None,
                spacing_error_linf: None,
                string_gain_l2: None,
                string_gain_linf: None,
                min_ttc: None,
                jerk_rms: None,
                hard_brake_ticks: 0,
                shield_ticks: 0,
                shield_min_margin: None,
            };
            let s = stats.get(i - 1).cloned().unwrap_or(none);
            FollowerMetrics {
                follower: i as u32,
                min_gap: min_gap.map(|(g, _)| g),
                min_gap_tick: min_gap.map(|(_, t)| t),
                collisions: count,
                emergency_ticks,
                emergency_fraction: (ticks > 0).then(|| emergency_ticks as f64 / ticks as f64),
                spacing_error_l2: s.spacing_error_l2,
                spacing_error_linf: s.spacing_error_linf,
                string_gain_l2: s.string_gain_l2,
                string_gain_linf: s.string_gain_linf,
                min_ttc: s.min_ttc,
                jerk_rms: s.jerk_rms,
                hard_brake_ticks: s.hard_brake_ticks,
                shield_ticks: s.shield_ticks,
                shield_min_margin: s.shield_min_margin,
            }
        })
        .collect()
}

/// What the records count: deliveries, solves and their outcomes, events.
#[derive(Default)]
struct Counts {
    scheduled: u64,
    delivered: u64,
    solve_times: Vec<f64>,
    fallbacks: u64,
    budget_exhausted: u64,
    watchdog_ticks: u64,
    deadline_misses: u64,
    packets_rejected: u64,
    agent_restarts: u64,
    collision_events: u64,
    commands_rejected: u64,
    stalls: u64,
}

impl Counts {
    /// Counts over every record of `log`.
    fn of(log: &RunLog) -> Self {
        let mut c = Counts::default();
        for r in &log.ticks {
            c.scheduled += r.deliveries.len() as u64;
            c.delivered += r.packets_delivered();
            for v in &r.vehicles {
                match v.status {
                    SolveStatus::Watchdog => c.watchdog_ticks += 1,
                    status => {
                        c.solve_times.push(v.solve_time_us);
                        c.fallbacks += u64::from(status == SolveStatus::Fallback);
                        c.budget_exhausted += u64::from(status == SolveStatus::BudgetExhausted);
                    }
                }
            }
            for e in &r.events {
                match e {
                    Event::Collision { .. } => c.collision_events += 1,
                    Event::DeadlineMiss { .. } => c.deadline_misses += 1,
                    Event::PacketRejected { .. } => c.packets_rejected += 1,
                    Event::AgentRestart { .. } => c.agent_restarts += 1,
                    Event::CommandRejected { .. } => c.commands_rejected += 1,
                    Event::Stall { .. } => c.stalls += 1,
                    Event::Note { .. } | Event::PacketStale { .. } => {}
                }
            }
        }
        c
    }

    /// The channel's load over `duration_s` simulated seconds.
    fn channel(&self, cfg: &ScenarioConfig, duration_s: f64) -> ChannelMetrics {
        let (scheduled, delivered) = (self.scheduled, self.delivered);
        let packet_bytes = mbc_packet_bytes(cfg.horizon, cfg.gp.window);
        let packets_per_s = (duration_s > 0.0).then(|| delivered as f64 / duration_s);
        ChannelMetrics {
            packets_scheduled: scheduled,
            packets_delivered: delivered,
            loss_rate: (scheduled > 0).then(|| 1.0 - delivered as f64 / scheduled as f64),
            packets_per_s,
            packet_bytes,
            bytes_per_s: packets_per_s.map(|p| p * packet_bytes as f64),
        }
    }
}

/// `x` with `decimals` decimals, `-` for a value without samples.
fn opt(x: Option<f64>, decimals: usize) -> String {
    x.map_or_else(|| "-".to_string(), |x| format!("{x:.decimals$}"))
}

/// Appends `line` and a newline.
fn push(out: &mut String, line: &str) {
    out.push_str(line);
    out.push('\n');
}

impl Metrics {
    /// Computes the metrics of `log`, whose header's config text parsed to `cfg`.
    ///
    /// Never panics: a record with fewer vehicles than the header, or a follower without
    /// a gap, simply contributes no sample (`super::report` rejects such logs first).
    pub fn compute(log: &RunLog, cfg: &ScenarioConfig) -> Metrics {
        let header = &log.header;
        let n = header.vehicles as usize;
        let ts = sampling_time(log, cfg);
        let ticks = log.ticks.len() as u64;
        let duration_s = ticks as f64 * ts;

        let tracker = tracked(log, cfg, ts);
        let per_vehicle = per_vehicle_metrics(log, n, &tracker);
        let collisions = collisions_of(&log.ticks);
        let followers = follower_metrics(log, n, &tracker, &collisions);
        let string_stability = StringStability {
            max_string_gain_l2: max_defined(followers.iter().map(|f| f.string_gain_l2)),
            max_string_gain_linf: max_defined(followers.iter().map(|f| f.string_gain_linf)),
        };
        let counts = Counts::of(log);
        let channel = counts.channel(cfg, duration_s);

        Metrics {
            run_id: header.run_id.clone(),
            source: header.source.clone(),
            controller: cfg.controller.name().to_string(),
            vehicles: header.vehicles,
            seed: header.seed,
            tau: cfg.tau,
            ts,
            comm_period: cfg.comm_period,
            comm_period_ticks: ((cfg.comm_period / ts).round() as u64).max(1),
            loss: cfg.loss,
            ticks,
            ticks_planned: header.ticks_planned,
            duration_s,
            truncated: log.truncated,
            trajectory_digest: log.footer.as_ref().map(|f| f.digest.clone()),
            followers,
            collisions,
            per_vehicle,
            string_stability,
            channel,
            solve_time_us: Percentiles::nearest_rank(&counts.solve_times),
            fallbacks: counts.fallbacks,
            budget_exhausted: counts.budget_exhausted,
            watchdog_ticks: counts.watchdog_ticks,
            deadline_misses: counts.deadline_misses,
            packets_rejected: counts.packets_rejected,
            agent_restarts: counts.agent_restarts,
            commands_rejected: counts.commands_rejected,
            stalls: counts.stalls,
            collision_events: counts.collision_events,
            params: RunParams::of(cfg, header.seed, header.ticks_planned),
            version: header.program_version.clone(),
        }
    }

    /// The human-readable report: a scenario line, a per-vehicle table, then the string,
    /// channel and solver lines. `-` marks a value without samples.
    pub fn table(&self) -> String {
        let mut out = String::new();
        self.push_scenario(&mut out);
        self.push_vehicle_table(&mut out);
        push(
            &mut out,
            &format!(
                "string stability (spacing error e = d - (tau v + d_s), gain |e_i|/|e_i-1|, <= 1 attenuates): max gain L2 {}  Linf {}",
                opt(self.string_stability.max_string_gain_l2, 3),
                opt(self.string_stability.max_string_gain_linf, 3)
            ),
        );
        self.push_shield(&mut out);
        self.push_collisions(&mut out);
        self.push_load(&mut out);
        push(
            &mut out,
            &format!(
                "trajectory digest {}",
                self.trajectory_digest.as_deref().unwrap_or("- (no footer)")
            ),
        );
        out
    }

    /// The scenario line and the ticks line.
    fn push_scenario(&self, out: &mut String) {
        push(
            out,
            &format!(
                "run {} ({})  controller {}  {} vehicles  tau {} s  ts {} s  comm period {} s (P = {})  loss {}  seed {}",
                self.run_id,
                self.source,
                self.controller,
                self.vehicles,
                self.tau,
                self.ts,
                self.comm_period,
                self.comm_period_ticks,
                self.loss,
                self.seed
            ),
        );
        push(
            out,
            &format!(
                "{} ticks ({:.1} s simulated) of {} planned{}",
                self.ticks,
                self.duration_s,
                self.ticks_planned,
                if self.truncated {
                    "  [TRUNCATED: no footer, complete ticks only]"
                } else {
                    ""
                }
            ),
        );
    }

    /// The per-vehicle table: a header of names and units, then a row per vehicle.
    fn push_vehicle_table(&self, out: &mut String) {
        let header = [
            "vehicle",
            "min gap\n[m]",
            "collision\nepisodes",
            "emergency\nfraction",
            "rms a\n[m/s^2]",
            "rms jerk\n[m/s^3]",
            "|e|_2\n[m s^0.5]",
            "|e|_inf\n[m]",
            "gain L2",
            "gain Linf",
            "min TTC\n[s]",
            "hard brake\nticks",
        ];
        let rows = self.per_vehicle.iter().map(|v| self.vehicle_row(v));
        out.push_str(&super::text_table::text_table(header, rows));
    }

    /// The table row of vehicle `v` (`-` in the follower columns of the leader).
    fn vehicle_row(&self, v: &VehicleMetrics) -> [String; 12] {
        let f = (v.vehicle as usize)
            .checked_sub(1)
            .and_then(|k| self.followers.get(k));
        let name = if v.vehicle == 0 {
            "0 lead".to_string()
        } else {
            v.vehicle.to_string()
        };
        [
            name,
            f.map_or("-".into(), |f| opt(f.min_gap, 3)),
            f.map_or("-".into(), |f| f.collisions.to_string()),
            f.map_or("-".into(), |f| opt(f.emergency_fraction, 3)),
            opt(v.rms_accel, 3),
            opt(v.jerk_rms, 3),
            f.map_or("-".into(), |f| opt(f.spacing_error_l2, 3)),
            f.map_or("-".into(), |f| opt(f.spacing_error_linf, 3)),
            f.map_or("-".into(), |f| opt(f.string_gain_l2, 3)),
            f.map_or("-".into(), |f| opt(f.string_gain_linf, 3)),
            f.map_or("-".into(), |f| opt(f.min_ttc, 2)),
            f.map_or("-".into(), |f| f.hard_brake_ticks.to_string()),
        ]
    }

    /// The safety shield's line, when it was on: how often it acted, per follower, and
    /// the smallest worst-case margin it computed.
    fn push_shield(&self, out: &mut String) {
        if !self.params.shield {
            return;
        }
        let per: Vec<String> = self
            .followers
            .iter()
            .map(|f| f.shield_ticks.to_string())
            .collect();
        let total: u64 = self.followers.iter().map(|f| f.shield_ticks).sum();
        let margin = self
            .followers
            .iter()
            .filter_map(|f| f.shield_min_margin)
            .reduce(f64::min);
        push(
            out,
            &format!(
                "shield: lowered the input on {total} follower-ticks (per follower {}); smallest worst-case gap minus margin {} m",
                per.join(" "),
                opt(margin, 3)
            ),
        );
    }

    /// The collision episodes.
    fn push_collisions(&self, out: &mut String) {
        if self.collisions.is_empty() {
            push(out, "collisions: none");
        } else {
            let list: Vec<String> = self
                .collisions
                .iter()
                .map(|c| {
                    format!(
                        "tick {} follower {} rel speed {:.2} m/s",
                        c.tick, c.follower, c.rel_speed
                    )
                })
                .collect();
            push(
                out,
                &format!(
                    "collisions ({}): {}",
                    self.collisions.len(),
                    list.join("; ")
                ),
            );
        }
    }

    /// The channel, solve-time and event lines (and a note if the log's collision events
    /// disagree with the gaps).
    fn push_load(&self, out: &mut String) {
        let c = &self.channel;
        push(
            out,
            &format!(
                "channel: {} scheduled, {} delivered, loss rate {}, {} packets/s, {} B/s ({} B per packet)",
                c.packets_scheduled,
                c.packets_delivered,
                opt(c.loss_rate, 3),
                opt(c.packets_per_s, 2),
                opt(c.bytes_per_s, 1),
                c.packet_bytes
            ),
        );
        let s = &self.solve_time_us;
        push(
            out,
            &format!(
                "solve time [us] over {} solves: p50 {}  p99 {}  max {}",
                s.samples,
                opt(s.p50, 0),
                opt(s.p99, 0),
                opt(s.max, 0)
            ),
        );
        push(
            out,
            &format!(
                "fallbacks {}  budget exhausted {}  watchdog ticks {}  deadline misses {}  packets rejected {}  agent restarts {}",
                self.fallbacks,
                self.budget_exhausted,
                self.watchdog_ticks,
                self.deadline_misses,
                self.packets_rejected,
                self.agent_restarts
            ),
        );
        if self.collision_events != self.collisions.len() as u64 {
            push(
                out,
                &format!(
                    "note: the log records {} collision events, the gaps show {} episodes",
                    self.collision_events,
                    self.collisions.len()
                ),
            );
        }
    }
}
