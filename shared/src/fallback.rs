//! What a vehicle applies when its step problem has no solution (formulation section 2).
//!
//! The rules, in order: a measured emergency brakes at u_min; otherwise the rest of the
//! last feasible plan is followed while it lasts; otherwise brake at u_min (or hold 0 at
//! standstill). The chosen input is then checked against the step-0 constraints (input
//! bounds, the emergency bound and the rate bound relative to the previous input); an
//! input outside them is moved to the nearest admissible value and the decision says so.

use serde::{Deserialize, Serialize};

use crate::step::StepInstance;

/// The last plan that was solved to feasibility, kept by the vehicle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LastPlan {
    /// Tick at which it was solved.
    pub tick: u64,
    /// Its inputs u(0..N-1).
    pub u: Vec<f64>,
    /// Its modes xi_E(0..N-1).
    pub xi_big_e: Vec<u8>,
    /// Its planned accelerations a(1..N).
    pub accel: Vec<f64>,
}

/// Which fallback rule applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FallbackRule {
    /// The measured mode is emergency: u_min.
    MeasuredEmergency,
    /// The rest of the last feasible plan.
    LastPlan,
    /// No plan left, moving: u_min.
    Brake,
    /// No plan left, at standstill: u = 0.
    Standstill,
}

/// A fallback decision.
#[derive(Clone, Debug, PartialEq)]
pub struct FallbackDecision {
    /// Input to apply.
    pub u: f64,
    /// Mode to apply (and report).
    pub mode: u8,
    /// Accelerations to broadcast: the rest of the plan, padded with a_min to N values.
    pub broadcast: Vec<f64>,
    /// The rule that chose it.
    pub rule: FallbackRule,
    /// Whether the rule's input had to be moved into the step-0 constraints.
    pub adjusted: bool,
}

/// The fallback of `inst` at `tick`, given the last feasible plan.
pub fn fallback(inst: &StepInstance, tick: u64, plan: Option<&LastPlan>) -> FallbackDecision {
    let p = &inst.params;
    let n = p.horizon;
    let (_, _, measured) = inst.measured_modes();
    let offset = plan.and_then(|pl| {
        let g = tick.checked_sub(pl.tick)? as usize;
        (g < n.min(pl.u.len())).then_some((pl, g))
    });
    let (u, mode, rule) = if measured {
        (p.u_min, 1, FallbackRule::MeasuredEmergency)
    } else if let Some((pl, g)) = offset {
        (
            pl.u[g],
            pl.xi_big_e.get(g).copied().unwrap_or(0),
            FallbackRule::LastPlan,
        )
    } else if inst.v0 > 0.0 {
        (p.u_min, 1, FallbackRule::Brake)
    } else {
        (0.0, 0, FallbackRule::Standstill)
    };
    let mode = if inst.emergency_enabled { mode } else { 0 };
    let mut broadcast: Vec<f64> = match offset {
        Some((pl, g)) => pl.accel.iter().skip(g).copied().take(n).collect(),
        None => Vec::new(),
    };
    broadcast.resize(n, p.a_min);
    // Step-0 constraints: bounds, emergency bound, rate bound relaxed by either mode.
    let relax = p.u_span() * f64::from(mode + inst.xi_e_prev);
    let cap = if mode == 1 { p.u_min } else { p.u_max };
    let lo = p.u_min.max(inst.u_prev + p.ts * p.jerk_min() - relax);
    let hi = cap.min(inst.u_prev + p.ts * p.jerk_max() + relax);
    let admissible = if lo <= hi {
        u.clamp(lo, hi)
    } else {
        p.u_min.max(u.min(cap))
    };
    FallbackDecision {
        u: admissible,
        mode,
        broadcast,
        rule,
        adjusted: admissible != u,
    }
}
