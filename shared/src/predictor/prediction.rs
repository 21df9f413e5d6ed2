//! The predictor's output: what the step problem needs about the predecessor, per step.
//!
//! The three vectors are exactly the step instance's `pred_accel`, `levels` and `probs`
//! (formulation §2); `source` records which rule of §3 produced each step, so that logs
//! and tests can see the DH-DHSMPC switch from horizon to GP, or an ACC step, without
//! re-deriving it from the numbers.

use serde::{Deserialize, Serialize};

/// Which rule produced a step's prediction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StepSource {
    /// ACC mode: `ahat = 0`, deterministic (no packet yet, DHMPC after a loss, or the
    /// packet's data for this step unusable).
    Acc,
    /// The packet's horizon at index h = g + k - 1, deterministic.
    Horizon,
    /// DHMPC's linear extrapolation past the horizon's end, clamped, deterministic.
    Extrapolated,
    /// The packet's GP: mean slope (clamped) and latent-std increments times z.
    Gp,
}

/// The predecessor prediction for steps k = 0..N-1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prediction {
    /// Predicted predecessor acceleration ahat(k) (m/s^2).
    pub pred_accel: Vec<f64>,
    /// Uncertainty levels n_j(k) of each step (m/s); `[0.0]` on a deterministic step.
    pub levels: Vec<Vec<f64>>,
    /// Probabilities p_j(k) of the levels; `[1.0]` on a deterministic step.
    pub probs: Vec<Vec<f64>>,
    /// The rule that produced each step.
    pub source: Vec<StepSource>,
}

impl Prediction {
    /// ACC mode on all `n` steps: `ahat = 0`, one level 0 with probability 1.
    pub fn acc(n: usize) -> Self {
        Prediction {
            pred_accel: vec![0.0; n],
            levels: vec![vec![0.0]; n],
            probs: vec![vec![1.0]; n],
            source: vec![StepSource::Acc; n],
        }
    }

    /// Number of steps.
    pub fn len(&self) -> usize {
        self.pred_accel.len()
    }

    /// Whether there are no steps.
    pub fn is_empty(&self) -> bool {
        self.pred_accel.is_empty()
    }

    /// Whether every step has a single level (no binaries for the uncertainty).
    pub fn is_deterministic(&self) -> bool {
        self.levels.iter().all(|l| l.len() == 1)
    }

    /// Sets step `k` to a deterministic prediction `ahat` from `source` (no-op past the end).
    pub(crate) fn set_deterministic(&mut self, k: usize, ahat: f64, source: StepSource) {
        if k < self.len() {
            self.pred_accel[k] = ahat;
            self.levels[k] = vec![0.0];
            self.probs[k] = vec![1.0];
            self.source[k] = source;
        }
    }

    /// Sets step `k` to a GP prediction (no-op past the end).
    pub(crate) fn set_gp(&mut self, k: usize, ahat: f64, levels: Vec<f64>, probs: Vec<f64>) {
        if k < self.len() {
            self.pred_accel[k] = ahat;
            self.levels[k] = levels;
            self.probs[k] = probs;
            self.source[k] = StepSource::Gp;
        }
    }
}
