//! An independent check of a step solution against the formulation.
//!
//! Written from formulation section 2 directly, sharing no code with the MLD builder or
//! the solver: it re-simulates the trajectory, then tests every constraint (dynamics,
//! bounds, gap, emergency input bound, relaxed rate, the iff logic outside the epsilon
//! band, the conjunction, one-hot, chance) and recomputes the objective. Tests and the
//! fallback path use it to make sure nothing the solver returns breaks the model.

use super::{StepInstance, StepSolution};

/// The default tolerance: a constraint violated by at most this much counts as satisfied.
pub const FEASIBILITY_TOLERANCE: f64 = 1e-9;

/// A constraint the solution breaks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{constraint} violated at step {step} by {amount:e}")]
pub struct Violation {
    /// Which constraint.
    pub constraint: &'static str,
    /// At which step k.
    pub step: usize,
    /// By how much (in the constraint's units).
    pub amount: f64,
}

fn at_most(
    constraint: &'static str,
    step: usize,
    lhs: f64,
    rhs: f64,
    tol: f64,
) -> Result<(), Violation> {
    // The tolerance scales with the magnitude of the numbers compared, so a speed of
    // 30 m/s is held to the same relative precision as a gap error of 0.1 m.
    let scale = 1.0f64.max(lhs.abs()).max(rhs.abs());
    if lhs <= rhs + tol * scale {
        Ok(())
    } else {
        Err(Violation {
            constraint,
            step,
            amount: lhs - rhs,
        })
    }
}

/// Checks `sol` against every constraint of `inst` with tolerance `tol`, and that its
/// objective is the formulation's objective of its trajectory. Returns the recomputed
/// objective.
pub fn verify(inst: &StepInstance, sol: &StepSolution, tol: f64) -> Result<f64, Violation> {
    let p = &inst.params;
    if !shape_ok(inst, sol) {
        return Err(Violation {
            constraint: "shape",
            step: 0,
            amount: f64::NAN,
        });
    }
    let (objective, ln_pi) = check_dynamics(inst, sol, tol)?;
    check_state_bounds(inst, sol, tol)?;
    for k in 0..p.horizon {
        check_modes(inst, sol, k, tol)?;
        check_input(inst, sol, k, tol)?;
    }
    at_most("chance", 0, p.ln_p_hat, ln_pi, tol)?;
    at_most("objective", 0, (objective - sol.objective).abs(), 0.0, tol)?;
    Ok(objective)
}

/// Whether every trajectory of `sol` has the horizon's length and every level exists.
fn shape_ok(inst: &StepInstance, sol: &StepSolution) -> bool {
    let n = inst.params.horizon;
    sol.u.len() == n
        && [&sol.a, &sol.v, &sol.dd, &sol.dv]
            .iter()
            .all(|s| s.len() == n + 1)
        && [&sol.xi_e, &sol.xi_v, &sol.xi_big_e]
            .iter()
            .all(|s| s.len() == n)
        && sol.level.len() == n
        && sol
            .level
            .iter()
            .zip(&inst.levels)
            .all(|(&j, l)| j < l.len())
}

/// Dynamics: re-simulates from the measurement and compares step by step. Returns the
/// objective of the re-simulated trajectory and the log-probability of the levels.
fn check_dynamics(
    inst: &StepInstance,
    sol: &StepSolution,
    tol: f64,
) -> Result<(f64, f64), Violation> {
    let p = &inst.params;
    let (mut dd, mut dv, mut a, mut v) = (inst.x0[0], inst.x0[1], inst.x0[2], inst.v0);
    let mut objective = 0.0;
    let mut ln_pi = 0.0;
    for k in 0..p.horizon {
        let noise = inst.levels[k][sol.level[k]];
        let next_dd = dd + p.ts * dv - p.tau * p.ts * a;
        let next_dv = dv - p.ts * a + p.ts * inst.pred_accel[k] + noise;
        let next_a = (1.0 - p.ts * p.f) * a + p.ts * p.f * sol.u[k];
        let next_v = v + p.ts * a;
        for (name, mine, theirs) in [
            ("dynamics dd", next_dd, sol.dd[k + 1]),
            ("dynamics dv", next_dv, sol.dv[k + 1]),
            ("dynamics a", next_a, sol.a[k + 1]),
            ("dynamics v", next_v, sol.v[k + 1]),
        ] {
            at_most(name, k + 1, (mine - theirs).abs(), 0.0, tol)?;
        }
        (dd, dv, a, v) = (next_dd, next_dv, next_a, next_v);
        objective += p.q_diag[0] * dd * dd + p.q_diag[1] * dv * dv + p.q_diag[2] * a * a;
        let pj = inst.probs[k][sol.level[k]];
        objective -= p.q_prob * pj.ln();
        ln_pi += pj.ln();
    }
    Ok((objective, ln_pi))
}

/// State bounds and the gap, k = 1..N.
fn check_state_bounds(inst: &StepInstance, sol: &StepSolution, tol: f64) -> Result<(), Violation> {
    let p = &inst.params;
    for k in 1..=p.horizon {
        at_most("a <= a_max", k, sol.a[k], p.a_max, tol)?;
        at_most("a >= a_min", k, p.a_min, sol.a[k], tol)?;
        at_most("v <= v_max", k, sol.v[k], p.v_max, tol)?;
        at_most("v >= 0", k, 0.0, sol.v[k], tol)?;
        if inst.gap_enabled {
            let gap = sol.dd[k] + p.tau * sol.v[k] + p.d_standstill;
            at_most("gap >= 0", k, 0.0, gap, tol)?;
        }
    }
    Ok(())
}

/// The modes of step `k`: the conjunction, the emergency logic off when disabled, the
/// step-0 modes from the measurement, and the iff logic outside the epsilon band.
fn check_modes(
    inst: &StepInstance,
    sol: &StepSolution,
    k: usize,
    tol: f64,
) -> Result<(), Violation> {
    let p = &inst.params;
    let (xe, xv, xbig) = (sol.xi_e[k], sol.xi_v[k], sol.xi_big_e[k]);
    let logic = |constraint: &'static str, step: usize| Violation {
        constraint,
        step,
        amount: f64::NAN,
    };
    if xe > 1 || xv > 1 || xbig != (xe & xv) {
        return Err(logic("xi_E = xi_e AND xi_v", k));
    }
    if !inst.emergency_enabled && (xe | xv) != 0 {
        return Err(logic("emergency logic disabled", k));
    }
    if !inst.emergency_enabled {
        return Ok(());
    }
    if k == 0 {
        let (e0, v0, _) = inst.measured_modes();
        if (xe == 1) != e0 || (xv == 1) != v0 {
            return Err(logic("step-0 modes from the measurement", 0));
        }
        return Ok(());
    }
    let margin = sol.dd[k] + p.d_min;
    if xe == 1 {
        at_most("xi_e = 1 => Dd + d_min <= 0", k, margin, 0.0, tol)?;
    } else {
        at_most("xi_e = 0 => Dd + d_min >= eps", k, p.eps, margin, tol)?;
    }
    let speed = sol.v[k] - p.v_low;
    if xv == 1 {
        at_most("xi_v = 1 => v - v_low >= eps", k, p.eps, speed, tol)?;
    } else {
        at_most("xi_v = 0 => v <= v_low", k, speed, 0.0, tol)?;
    }
    Ok(())
}

/// The input of step `k`: its bounds, the emergency bound and the relaxed rate.
fn check_input(
    inst: &StepInstance,
    sol: &StepSolution,
    k: usize,
    tol: f64,
) -> Result<(), Violation> {
    let p = &inst.params;
    let xbig = sol.xi_big_e[k];
    let u = sol.u[k];
    at_most("u >= u_min", k, p.u_min, u, tol)?;
    let u_cap = if xbig == 1 { p.u_min } else { p.u_max };
    at_most("u <= xi_E u_min + (1 - xi_E) u_max", k, u, u_cap, tol)?;
    let (u_before, xi_before) = if k == 0 {
        (inst.u_prev, inst.xi_e_prev)
    } else {
        (sol.u[k - 1], sol.xi_big_e[k - 1])
    };
    let relax = p.u_span() * f64::from(xbig + xi_before);
    at_most(
        "rate upper",
        k,
        u - u_before,
        p.ts * p.jerk_max() + relax,
        tol,
    )?;
    at_most(
        "rate lower",
        k,
        p.ts * p.jerk_min() - relax,
        u - u_before,
        tol,
    )?;
    Ok(())
}
