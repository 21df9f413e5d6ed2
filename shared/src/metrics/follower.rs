//! The run metrics of each vehicle (scenarios.md section 7), accumulated tick by tick.
//!
//! The summary of `sim` and `run` and `platoon report` both feed the records to this one
//! tracker, so a number in a summary and the same number in a report cannot disagree.
//! Definitions (T records; the record of tick t holds the state after its update):
//!
//! - spacing error e_i(t) = gap - (tau v_i + d_s) over the records, d_s the vehicle's
//!   own model's; `spacing_error_l2` = sqrt(ts sum e^2) (m s^1/2), `spacing_error_linf`
//!   = max |e| (m); `string_gain_*` = follower i's value over follower i-1's (`None` for
//!   follower 1, a zero denominator, or a missing value).
//! - `min_ttc` (s): min over records with gap > 0 and v_i > v_(i-1) of gap / (v_i -
//!   v_(i-1)); `None` if never closing.
//! - `jerk_rms` (m/s^3): sqrt of the mean of the T squared differences
//!   ((a(t) - a(t-1)) / ts)^2, with a(0) = 0, the acceleration every vehicle starts with.
//! - `hard_brake_ticks`: records whose applied input is <= u_min + 1e-9, u_min the
//!   plant's (the hardest the vehicle can brake; the emergency brake or not).
//! - `shield_ticks`: records in which the safety shield lowered the input;
//!   `shield_min_margin` (m): the smallest worst-case gap minus margin the shield
//!   computed for an applied input (`None` when the shield was off).

use serde::Serialize;

use crate::config::ScenarioConfig;
use crate::runlog::TickRecord;

/// How close to u_min an input counts as a hard brake (m/s^2).
pub const HARD_BRAKE_TOLERANCE: f64 = 1e-9;

/// Spacing error e = gap - (tau v + d_s) (m) of a follower at speed `speed` with time
/// gap `tau` and standstill distance `d_standstill`.
pub fn spacing_error(gap: f64, speed: f64, tau: f64, d_standstill: f64) -> f64 {
    gap - (tau * speed + d_standstill)
}

/// Time to collision gap / (v - v_pred) (s) while closing in on a positive gap; `None`
/// otherwise.
pub fn time_to_collision(gap: f64, speed: f64, pred_speed: f64) -> Option<f64> {
    let closing = speed - pred_speed;
    (gap > 0.0 && closing > 0.0).then(|| gap / closing)
}

/// The metrics of one follower.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FollowerStats {
    /// The follower (1-based; vehicle index).
    pub follower: u32,
    /// sqrt(ts sum e^2) of the spacing error (m s^1/2).
    pub spacing_error_l2: Option<f64>,
    /// max |e| of the spacing error (m).
    pub spacing_error_linf: Option<f64>,
    /// `spacing_error_l2` over the previous follower's.
    pub string_gain_l2: Option<f64>,
    /// `spacing_error_linf` over the previous follower's.
    pub string_gain_linf: Option<f64>,
    /// Smallest time to collision while closing in (s).
    pub min_ttc: Option<f64>,
    /// RMS jerk (m/s^3).
    pub jerk_rms: Option<f64>,
    /// Records at the plant's lowest input.
    pub hard_brake_ticks: u64,
    /// Records in which the safety shield lowered the input.
    pub shield_ticks: u64,
    /// The smallest worst-case margin of an input the shield let through (m); `None`
    /// without a shield.
    pub shield_min_margin: Option<f64>,
}

/// What the tracker needs of each vehicle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Reference {
    d_standstill: f64,
    u_min: f64,
}

/// Accumulates the metrics of every vehicle.
#[derive(Clone, Debug, Default)]
pub struct FollowerTracker {
    ts: f64,
    tau: f64,
    vehicles: Vec<Reference>,
    ticks: u64,
    sum_sq: Vec<f64>,
    linf: Vec<Option<f64>>,
    ttc: Vec<Option<f64>>,
    jerk_sq: Vec<f64>,
    accel: Vec<f64>,
    hard: Vec<u64>,
    shield_ticks: Vec<u64>,
    shield_margin: Vec<Option<f64>>,
}

impl FollowerTracker {
    /// A tracker for the vehicles of `config` (sampling time `ts`).
    pub fn new(config: &ScenarioConfig, ts: f64) -> Self {
        let vehicles: Vec<Reference> = (0..config.vehicles)
            .map(|i| Reference {
                d_standstill: config.vehicle_model(i).d_standstill,
                u_min: config.plant_model(i).input[0],
            })
            .collect();
        let n = vehicles.len();
        Self {
            ts,
            tau: config.tau,
            vehicles,
            ticks: 0,
            sum_sq: vec![0.0; n],
            linf: vec![None; n],
            ttc: vec![None; n],
            jerk_sq: vec![0.0; n],
            accel: vec![0.0; n],
            hard: vec![0; n],
            shield_ticks: vec![0; n],
            shield_margin: vec![None; n],
        }
    }

    /// Adds one record (vehicles beyond the config's are ignored).
    pub fn observe(&mut self, record: &TickRecord) {
        self.ticks += 1;
        let n = self.vehicles.len().min(record.vehicles.len());
        for i in 0..n {
            let v = &record.vehicles[i];
            let reference = self.vehicles[i];
            let jerk = (v.accel - self.accel[i]) / self.ts;
            self.jerk_sq[i] += jerk * jerk;
            self.accel[i] = v.accel;
            self.hard[i] += u64::from(v.input <= reference.u_min + HARD_BRAKE_TOLERANCE);
            if let Some(shield) = v.shield {
                self.shield_ticks[i] += u64::from(shield.acted);
                let m = shield.worst_margin;
                self.shield_margin[i] = Some(self.shield_margin[i].map_or(m, |x| x.min(m)));
            }
            let Some(gap) = v.gap.filter(|_| i > 0) else {
                continue;
            };
            let e = spacing_error(gap, v.speed, self.tau, reference.d_standstill);
            self.sum_sq[i] += e * e;
            self.linf[i] = Some(self.linf[i].map_or(e.abs(), |m| m.max(e.abs())));
            if let Some(ttc) = time_to_collision(gap, v.speed, record.vehicles[i - 1].speed) {
                self.ttc[i] = Some(self.ttc[i].map_or(ttc, |m| m.min(ttc)));
            }
        }
    }

    /// RMS jerk of vehicle `i` (the leader included); `None` before any record.
    pub fn jerk_rms(&self, i: usize) -> Option<f64> {
        (self.ticks > 0 && i < self.jerk_sq.len())
            .then(|| (self.jerk_sq[i] / self.ticks as f64).sqrt())
    }

    /// The metrics of followers 1.., each gain against the follower before.
    pub fn followers(&self) -> Vec<FollowerStats> {
        let mut out: Vec<FollowerStats> = Vec::with_capacity(self.vehicles.len());
        for i in 1..self.vehicles.len() {
            let linf = self.linf[i];
            let l2 = linf.map(|_| (self.ts * self.sum_sq[i]).sqrt());
            let (string_gain_l2, string_gain_linf) = match out.last() {
                Some(prev) => (
                    gain(l2, prev.spacing_error_l2),
                    gain(linf, prev.spacing_error_linf),
                ),
                None => (None, None),
            };
            out.push(FollowerStats {
                follower: i as u32,
                spacing_error_l2: l2,
                spacing_error_linf: linf,
                string_gain_l2,
                string_gain_linf,
                min_ttc: self.ttc[i],
                jerk_rms: self.jerk_rms(i),
                hard_brake_ticks: self.hard[i],
                shield_ticks: self.shield_ticks[i],
                shield_min_margin: self.shield_margin[i],
            });
        }
        out
    }
}

/// `num / den`, `None` for a zero denominator, a missing value or a non-finite result.
fn gain(num: Option<f64>, den: Option<f64>) -> Option<f64> {
    match (num, den) {
        (Some(n), Some(d)) if d != 0.0 => Some(n / d).filter(|r| r.is_finite()),
        _ => None,
    }
}
