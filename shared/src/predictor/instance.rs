//! Assembling a step problem from what a vehicle measures and predicts.
//!
//! The step instance (formulation §2) is written in error coordinates: the state is
//! x = [Dd, Dv, a] with Dd = d - (tau v + d_s), the gap's deviation from the
//! constant-time-gap spacing. These helpers are the single place where measurements are
//! turned into those coordinates, for a follower and for the leader, so that the vehicle
//! agent, the simulator and the tests cannot disagree on the conversion.

use serde::{Deserialize, Serialize};

use super::prediction::Prediction;
use crate::params::StepParams;
use crate::step::StepInstance;

/// What a follower measures at a tick (radar and own sensors).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Gap d to the predecessor (m).
    pub gap: f64,
    /// Predecessor speed minus own speed (m/s).
    pub dv: f64,
    /// Own speed v (m/s).
    pub v: f64,
    /// Own acceleration a (m/s^2).
    pub a: f64,
}

impl Measurement {
    /// The spacing error Dd = d - (tau v + d_s) under `params`.
    pub fn spacing_error(&self, params: &StepParams) -> f64 {
        self.gap - (params.tau * self.v + params.d_standstill)
    }
}

/// A follower's step instance: x0 = [d - (tau v + d_s), dv, a], v0 = v, the given
/// previous input and mode, the prediction's accelerations, levels and probabilities, and
/// the emergency logic and gap constraint enabled.
///
/// The prediction is copied as it is; it should come from
/// [`predict`](super::predict()) with the same `params` (otherwise its length differs
/// from the horizon and [`StepInstance::validate`] says so). Nothing is clamped: odd
/// measurements (a negative speed, a NaN) reach the instance and are reported by its
/// validation.
pub fn follower_instance(
    params: &StepParams,
    m: &Measurement,
    u_prev: f64,
    xi_e_prev: u8,
    pred: &Prediction,
) -> StepInstance {
    StepInstance {
        params: params.clone(),
        emergency_enabled: true,
        gap_enabled: true,
        x0: [m.spacing_error(params), m.dv, m.a],
        v0: m.v,
        u_prev,
        xi_e_prev,
        pred_accel: pred.pred_accel.clone(),
        levels: pred.levels.clone(),
        probs: pred.probs.clone(),
    }
}

/// The leader's step instance (formulation §2, "The leader"): x0 = [0, v_ref - v, a]
/// (the virtual predecessor is placed at the desired gap anew on every tick, driving at
/// the reference speed), v0 = v, `ahat = 0` and deterministic steps, the emergency logic
/// and the gap constraint off, xi_E_prev = 0.
///
/// `params` are used as given: the caller passes the leader's parameters (its Q, which
/// does not weigh Dd).
pub fn leader_instance(
    params: &StepParams,
    v_ref: f64,
    v: f64,
    a: f64,
    u_prev: f64,
) -> StepInstance {
    let n = params.horizon;
    StepInstance {
        params: params.clone(),
        emergency_enabled: false,
        gap_enabled: false,
        x0: [0.0, v_ref - v, a],
        v0: v,
        u_prev,
        xi_e_prev: 0,
        pred_accel: vec![0.0; n],
        levels: vec![vec![0.0]; n],
        probs: vec![vec![1.0]; n],
    }
}
