//! How the GP's speed uncertainty is discretised into the step problem's levels.
//!
//! The step problem is a mixed-integer QP: it cannot carry a continuous distribution of
//! the predecessor's speed, only a few levels per step, one of which the optimiser
//! chooses (one-hot binaries `w_j(k)`) at a cost `-q ln p_j`. The paper says only
//! "discretized to some levels"; the formulation (§3) pins three-point Gauss-Hermite
//! quadrature, z = (-sqrt 3, 0, +sqrt 3) standard deviations with weights
//! (1/6, 2/3, 1/6), which matches the first five moments of a standard normal with the
//! fewest points. The level of step k is `z_j (sigma(k+1) - sigma(k))`, the increment of
//! the j-th quantile path, so that choosing the same j on every step reproduces that
//! quantile path of the GP.

use serde::{Deserialize, Serialize};

use crate::step::{FieldError, PROBABILITY_SUM_TOLERANCE};

/// Standardised levels `z_j` and their probabilities `p_j`, used on every GP step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyLevels {
    /// Levels in standard deviations of the GP (dimensionless).
    pub z: Vec<f64>,
    /// Probability of each level: each in (0, 1], summing to 1.
    pub p: Vec<f64>,
}

impl Default for UncertaintyLevels {
    /// Three-point Gauss-Hermite: z = (-sqrt 3, 0, +sqrt 3), p = (1/6, 2/3, 1/6).
    fn default() -> Self {
        let s = 3.0f64.sqrt();
        UncertaintyLevels {
            z: vec![-s, 0.0, s],
            p: vec![1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
        }
    }
}

impl UncertaintyLevels {
    /// Checks the set as a config value: at least one level, as many probabilities as
    /// levels, finite levels, probabilities in (0, 1] summing to 1 (within
    /// [`PROBABILITY_SUM_TOLERANCE`]). `prefix` is prepended to field names (`levels.`).
    ///
    /// [`predict`](super::predict()) copies the set as given into every GP step; an
    /// invalid set therefore shows up as a step instance that fails
    /// [`StepInstance::validate`](crate::step::StepInstance::validate), never as a panic.
    pub fn validate(&self, prefix: &str) -> Result<(), FieldError> {
        let field = |name: String| format!("{prefix}{name}");
        if self.z.is_empty() {
            return Err(FieldError::new(
                field("z".into()),
                "needs at least one level",
            ));
        }
        if self.p.len() != self.z.len() {
            return Err(FieldError::new(
                field("p".into()),
                format!("has {} entries, z has {}", self.p.len(), self.z.len()),
            ));
        }
        for (j, z) in self.z.iter().enumerate() {
            if !z.is_finite() {
                return Err(FieldError::new(
                    field(format!("z[{j}]")),
                    "must be a finite number",
                ));
            }
        }
        for (j, p) in self.p.iter().enumerate() {
            if !(p.is_finite() && *p > 0.0 && *p <= 1.0) {
                return Err(FieldError::new(
                    field(format!("p[{j}]")),
                    "must be in (0, 1]",
                ));
            }
        }
        let sum: f64 = self.p.iter().sum();
        if (sum - 1.0).abs() > PROBABILITY_SUM_TOLERANCE {
            return Err(FieldError::new(
                field("p".into()),
                format!("sums to {sum}, not 1"),
            ));
        }
        Ok(())
    }
}
