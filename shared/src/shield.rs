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

use crate::config::PlantModel;

/// The follower's own model and limits, as the shield simulates it.
#[derive(Clone, Copy, Debug, PartialEq)]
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
    let (ts, f) = (model.ts, model.plant.f);
    let (mut v, mut a, mut gap) = (state.v, state.a, state.gap);
    let mut vp = state.v_pred.max(0.0);
    let mut input = u;
    let mut worst = f64::INFINITY;
    for _ in 0..MAX_STEPS {
        // One plant tick of each, as world.rs integrates it.
        gap += ts * (vp - v);
        let v_next = (v + ts * a).max(0.0);
        let u = model.plant.saturate(input);
        let mut a_next = model.plant.limit_accel((1.0 - ts * f) * a + ts * f * u);
        if v_next == 0.0 {
            a_next = a_next.max(0.0);
        }
        v = v_next;
        a = a_next;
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
