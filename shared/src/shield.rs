//! The safety shield: the largest input a follower may apply so that, whatever its
//! predecessor does within its braking bound, braking at u_min from the next tick on
//! keeps the gap at least `margin` until both stand still.
//!
//! Why this shape: a stochastic MPC that chooses its own disturbance level is not a
//! safety guarantee, so the guarantee is a small layer under it (the pattern of RSS and
//! control-barrier-function filters), using only what the vehicle measures on board: its
//! own state, the radar's gap and predecessor speed, and the predecessor's braking bound.
//! No packet is needed, so it holds at 100 % loss.
//!
//! **The condition.** For a candidate u at tick k: simulate the follower with its own
//! model exactly as the plant integrates it (forward Euler, drive line
//! a+ = (1 - ts f) a + ts f u, input and acceleration saturated at its limits, speed
//! clamped at 0, no backward acceleration at standstill) applying u now and u_min from the next tick on,
//! against the predecessor braking at its bound a_p from now on (its current acceleration
//! assumed to be a_p already, its speed starting from the measured one); u is safe when
//! the gap stays >= margin at every tick until both stand still.
//!
//! **Why it is an invariant.** If u is safe at k, then at k + 1 the continuation u_min is
//! safe: the follower's path under it is the tail of the path checked at k, and the
//! predecessor, whose acceleration is never below a_p, is at least as far ahead as the
//! tail of its worst case. So a vehicle that starts safe always has a safe input, and
//! applying one every tick never lets the gap fall below the margin (with the model
//! exact, 0 < ts f <= 1, the plant saturating inputs, the radar within the assumed noise
//! and the predecessor's bound true).
//!
//! **The applied input** is the largest safe u in [u_min, u_commanded] (the safe set is
//! an interval: the follower's travel grows with u for 0 < ts f <= 1), found by
//! bisection and returned at its verified-safe end; u_min when none is safe. "Safe" keeps
//! a worst-case margin of [`SLACK`] (1e-9 m), so that floating-point rounding of the next
//! tick's check cannot turn the invariant's continuation unsafe.

use serde::{Deserialize, Serialize};

use crate::config::fleet::SATURATION_TOLERANCE;
use crate::config::{PlantModel, ScenarioConfig};
use crate::vehicle::SensorReading;

/// The follower's own model and limits, as the shield simulates it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShieldModel {
    /// Sampling time (s).
    pub ts: f64,
    /// The follower's model: drive line (0 < ts f <= 1), saturation limits; its lowest
    /// input (< 0) is the emergency brake the continuation uses.
    pub plant: PlantModel,
    /// The gap the shield keeps (m).
    pub margin: f64,
}

impl ShieldModel {
    /// The lowest input.
    pub fn u_min(&self) -> f64 {
        self.plant.input[0]
    }
}

/// What the follower knows at the start of a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShieldState {
    /// Own speed (m/s).
    pub v: f64,
    /// Own acceleration (m/s^2).
    pub a: f64,
    /// Gap to the predecessor (m), already made pessimistic for radar noise.
    pub gap: f64,
    /// Predecessor speed (m/s), already made pessimistic for radar noise.
    pub v_pred: f64,
    /// The predecessor's braking bound (m/s^2, <= 0).
    pub a_pred_min: f64,
}

/// The shield's decision for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShieldDecision {
    /// The input to apply.
    pub u: f64,
    /// Whether the shield lowered the commanded input.
    pub acted: bool,
    /// The smallest worst-case gap minus the margin of the applied input (m); negative
    /// when not even u_min is safe (the start was not safe).
    pub worst_margin: f64,
}

/// Most ticks a check simulates (both vehicles stop long before at any valid speed).
const MAX_STEPS: usize = 1_000_000;
/// Bisection stops when the interval is this narrow (m/s^2).
const RESOLUTION: f64 = 1e-9;
/// The worst-case margin an applied input must keep (m): rounding in the next tick's
/// recomputation (from the new state, in other operations) can take a margin of exactly
/// 0 to about -1e-15, which would make its braking continuation look unsafe.
pub const SLACK: f64 = 1e-9;

/// The smallest gap minus margin over the braking continuation of `u` (until both stand
/// still): u is safe when it is >= 0.
pub fn worst_margin(model: &ShieldModel, state: &ShieldState, u: f64) -> f64 {
    let ts = model.ts;
    let (mut v, mut a, mut gap) = (state.v, state.a, state.gap);
    let mut vp = state.v_pred.max(0.0);
    let mut input = u;
    let mut worst = f64::INFINITY;
    for _ in 0..MAX_STEPS {
        // One plant tick of each, as world.rs integrates it.
        gap += ts * (vp - v);
        (v, a) = plant_step(model, v, a, input);
        vp = (vp + ts * state.a_pred_min).max(0.0);
        input = model.u_min();
        worst = worst.min(gap - model.margin);
        // Both stopped and the follower no longer accelerating: the gap is final.
        if v == 0.0 && vp == 0.0 && a <= 0.0 {
            break;
        }
    }
    worst
}

/// One tick of the follower's own model, as the plant integrates it.
fn plant_step(model: &ShieldModel, v: f64, a: f64, input: f64) -> (f64, f64) {
    model.plant.step(model.ts, v, a, input)
}

/// The largest safe input in [u_min, commanded] (see the module docs).
pub fn shield(model: &ShieldModel, state: &ShieldState, commanded: f64) -> ShieldDecision {
    let u_min = model.u_min();
    let commanded = commanded.max(u_min);
    let at_command = worst_margin(model, state, commanded);
    if at_command >= SLACK {
        return ShieldDecision {
            u: commanded,
            acted: false,
            worst_margin: at_command,
        };
    }
    let at_floor = worst_margin(model, state, u_min);
    if at_floor < SLACK {
        return ShieldDecision {
            u: u_min,
            acted: commanded > u_min,
            worst_margin: at_floor,
        };
    }
    // safe(lo) and !safe(hi): keep it so while halving.
    let (mut lo, mut hi, mut lo_margin) = (u_min, commanded, at_floor);
    while hi - lo > RESOLUTION {
        let mid = 0.5 * (lo + hi);
        let m = worst_margin(model, state, mid);
        if m >= SLACK {
            (lo, lo_margin) = (mid, m);
        } else {
            hi = mid;
        }
    }
    ShieldDecision {
        u: lo,
        acted: true,
        worst_margin: lo_margin,
    }
}

/// One follower's shield as configured: its own model, what it assumes of its
/// predecessor, and the radar allowances.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShieldSetup {
    /// Its own model and margin.
    pub model: ShieldModel,
    /// The predecessor's braking bound from the config (its plant's acceleration limit,
    /// less the plant's rounding tolerance; m/s^2).
    pub pred_accel_min: f64,
    /// Subtracted from the measured gap: `noise_sigmas` standard deviations (m).
    pub gap_allowance: f64,
    /// Subtracted from the measured predecessor speed (m/s).
    pub speed_allowance: f64,
}

impl ShieldSetup {
    /// The shield of vehicle `id` in `config`; `None` when `[shield]` is off and for the
    /// leader (it has no predecessor).
    pub fn from_config(config: &ScenarioConfig, id: usize) -> Option<Self> {
        if !config.shield.enabled || id == 0 {
            return None;
        }
        let k = config.shield.noise_sigmas;
        Some(ShieldSetup {
            model: ShieldModel {
                ts: config.ts,
                plant: PlantModel::of(&config.vehicle_model(id)),
                margin: config.shield.margin,
            },
            pred_accel_min: config.plant_model(id - 1).accel[0] - SATURATION_TOLERANCE,
            gap_allowance: k * config.sensor.gap_std,
            speed_allowance: k * config.sensor.speed_std,
        })
    }

    /// What the shield assumes from `reading` (the radar's, not the true values) and,
    /// when a packet from the predecessor is held, the braking bound it states: that can
    /// only tighten the config's (a packet claiming it cannot brake at all, or one that is
    /// not a number, changes nothing). `None` without a radar target.
    pub fn state(
        &self,
        reading: &SensorReading,
        packet_accel_min: Option<f64>,
    ) -> Option<ShieldState> {
        let gap = reading.gap?;
        let stated = packet_accel_min
            .filter(|a| a.is_finite())
            .map_or(f64::NEG_INFINITY, |a| a.min(0.0) - SATURATION_TOLERANCE);
        Some(ShieldState {
            v: reading.v,
            a: reading.a,
            gap: gap - self.gap_allowance,
            v_pred: (reading.v + reading.dv - self.speed_allowance).max(0.0),
            a_pred_min: self.pred_accel_min.max(stated),
        })
    }

    /// The input to apply instead of `commanded`, given the reading and the packet's
    /// bound; `None` without a radar target (the leader).
    pub fn decide(
        &self,
        reading: &SensorReading,
        packet_accel_min: Option<f64>,
        commanded: f64,
    ) -> Option<ShieldDecision> {
        let state = self.state(reading, packet_accel_min)?;
        Some(shield(&self.model, &state, commanded))
    }

    /// The accelerations a(1..=n) of the shielded continuation: `u` now, u_min after,
    /// from acceleration `a` and speed `v`, integrated as the plant does (what the
    /// vehicle broadcasts and remembers as its plan when the shield acted).
    pub fn continuation(&self, v: f64, a: f64, u: f64, n: usize) -> Vec<f64> {
        let (mut v, mut a, mut input) = (v, a, u);
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            (v, a) = plant_step(&self.model, v, a, input);
            input = self.model.u_min();
            out.push(a);
        }
        out
    }
}
