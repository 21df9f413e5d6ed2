//! A solution of the step problem in the units of the formulation.

use serde::{Deserialize, Serialize};

use super::StepInstance;

/// A complete plan: inputs, the trajectory they produce, modes and chosen scenarios.
///
/// The states are always *simulated* from the inputs and the chosen levels with the
/// model's dynamics, never copied from a solver's iterate, so the dynamics hold exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepSolution {
    /// Inputs u(0..N-1).
    pub u: Vec<f64>,
    /// Own acceleration a(0..N).
    pub a: Vec<f64>,
    /// Own speed v(0..N).
    pub v: Vec<f64>,
    /// Spacing error Dd(0..N).
    pub dd: Vec<f64>,
    /// Relative speed Dv(0..N).
    pub dv: Vec<f64>,
    /// Gap flag xi_e(0..N-1).
    pub xi_e: Vec<u8>,
    /// Speed flag xi_v(0..N-1).
    pub xi_v: Vec<u8>,
    /// Emergency mode xi_E(0..N-1).
    pub xi_big_e: Vec<u8>,
    /// Index of the chosen level per step.
    pub level: Vec<usize>,
    /// Objective value, constants included.
    pub objective: f64,
}

impl StepSolution {
    /// Simulates `u` with the chosen levels and evaluates the objective; the flags are
    /// taken as given (they are decisions of the problem, checked by
    /// [`super::check::verify`]).
    pub fn simulate(
        inst: &StepInstance,
        u: Vec<f64>,
        xi_e: Vec<u8>,
        xi_v: Vec<u8>,
        level: Vec<usize>,
    ) -> Self {
        let p = &inst.params;
        let n = p.horizon;
        let start = |x: f64| super::trajectory(x, n);
        let (mut dd, mut dv) = (start(inst.x0[0]), start(inst.x0[1]));
        let (mut a, mut v) = (start(inst.x0[2]), start(inst.v0));
        let mut objective = 0.0;
        for k in 0..n {
            let noise = inst.levels[k][level[k]];
            dd.push(dd[k] + p.ts * dv[k] - p.tau * p.ts * a[k]);
            dv.push(dv[k] - p.ts * a[k] + p.ts * inst.pred_accel[k] + noise);
            a.push((1.0 - p.ts * p.f) * a[k] + p.ts * p.f * u[k]);
            v.push(v[k] + p.ts * a[k]);
            let [qd, qv, qa] = p.q_diag;
            objective +=
                qd * dd[k + 1] * dd[k + 1] + qv * dv[k + 1] * dv[k + 1] + qa * a[k + 1] * a[k + 1];
            objective -= p.q_prob * inst.probs[k][level[k]].ln();
        }
        let xi_big_e = xi_e.iter().zip(&xi_v).map(|(e, s)| e & s).collect();
        Self {
            u,
            a,
            v,
            dd,
            dv,
            xi_e,
            xi_v,
            xi_big_e,
            level,
            objective,
        }
    }

    /// The one-hot matrix w_j(k) of the chosen levels, shaped like `inst.levels`.
    pub fn w(&self, inst: &StepInstance) -> Vec<Vec<u8>> {
        inst.levels
            .iter()
            .zip(&self.level)
            .map(|(l, &j)| (0..l.len()).map(|i| u8::from(i == j)).collect())
            .collect()
    }
}
