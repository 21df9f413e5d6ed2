//! `[mpc]`: the step problem's emergency logic, weights, chance bound and search budget
//! (formulation sections 1 and 2).
//!
//! Kept apart from `[vehicle]` because these are choices of the controller, not
//! properties of the car: the leader and the followers share the car but not the weight
//! Q, hence the two weight fields.

use serde::{Deserialize, Serialize};

use crate::miqp::DEFAULT_NODE_BUDGET;
use crate::predictor::PredictionMode;

/// Controller parameters of the step problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcConfig {
    /// Emergency margin d_min (m): emergency when Dd + d_min <= 0.
    pub d_min: f64,
    /// Speed v_low (m/s) at or below which emergency braking is not enforced.
    pub v_low: f64,
    /// Diagonal of Q over (Dd, Dv, a) for the followers.
    #[serde(deserialize_with = "super::fixed_array::exactly")]
    pub q_follower: [f64; 3],
    /// Diagonal of Q over (Dd, Dv, a) for the leader.
    #[serde(deserialize_with = "super::fixed_array::exactly")]
    pub q_leader: [f64; 3],
    /// Weight q of the probability term of the objective.
    pub q_prob: f64,
    /// Chance bound per step: p_hat = p_hat_per_step^N, used as
    /// ln p_hat = N ln p_hat_per_step.
    pub p_hat_per_step: f64,
    /// Strictness epsilon of the iff constraints.
    pub eps: f64,
    /// Most branch-and-bound node relaxations per step problem; when it runs out the
    /// incumbent (or the fallback) is used.
    pub node_budget: u64,
    /// How a GP speed path becomes predicted accelerations: `"paper"` or
    /// `"consistent"` (left out of a serialised config at its default, so the run ids
    /// of earlier configs stay as they were).
    #[serde(skip_serializing_if = "PredictionMode::is_paper")]
    pub prediction: PredictionMode,
}

impl Default for MpcConfig {
    /// formulation.md section 1: d_min 1, v_low 1, Q diag(1, 4, 1) / diag(0, 4, 1),
    /// q 10, p_hat 0.01^N, epsilon 1e-5; interfaces.md: a budget of 10^6 nodes.
    fn default() -> Self {
        MpcConfig {
            d_min: 1.0,
            v_low: 1.0,
            q_follower: [1.0, 4.0, 1.0],
            q_leader: [0.0, 4.0, 1.0],
            q_prob: 10.0,
            p_hat_per_step: 0.01,
            eps: 1e-5,
            node_budget: DEFAULT_NODE_BUDGET,
            prediction: PredictionMode::Paper,
        }
    }
}
