//! One vehicle's step problem at one tick (formulation section 2).
//!
//! [`StepInstance`] is everything the problem depends on: parameters, the measured state,
//! the previous input and mode, and the predecessor prediction (accelerations and
//! uncertainty levels). It is the unit of exchange for `platoon solve` and for the
//! instances dumped by the simulator, so it validates itself field by field.
//!
//! The sub-modules turn it into a solver-neutral mixed-integer QP:
//! [`reach`] bounds every state over the horizon (presolve and big-M),
//! [`mld`] writes the mixed logical dynamical rows, and [`check`] re-verifies a
//! candidate solution from first principles, independently of both. [`lp_format`]
//! writes the built problem for solvers outside this project.

pub mod check;
pub mod lp_format;
pub mod mld;
pub mod reach;
mod row_list;
mod solution;

use serde::{Deserialize, Serialize};

use crate::limits::{show, MAX_ACCELERATION, MAX_SPACING_ERROR, MAX_SPEED};
pub use crate::params::StepParams;
pub use solution::StepSolution;

/// A trajectory over a horizon of `n` steps holding its first element, with room for all
/// `n + 1`: grown from one element, it would reallocate three times.
fn trajectory<T>(first: T, n: usize) -> Vec<T> {
    let mut values = Vec::with_capacity(n + 1);
    values.push(first);
    values
}

/// A named field of an input and what is wrong with it; renders as one line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct FieldError {
    /// Path of the field, e.g. `params.horizon` or `levels[3]`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl FieldError {
    /// A new error for `field`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// How far a probability row may be from summing to 1.
pub const PROBABILITY_SUM_TOLERANCE: f64 = 1e-9;

/// One step problem, exactly the JSON instance of `interfaces.md`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepInstance {
    /// Model, bound and weight parameters.
    pub params: StepParams,
    /// Whether the emergency-braking logic is part of the problem (false for the leader).
    #[serde(default = "yes")]
    pub emergency_enabled: bool,
    /// Whether the gap constraint d(k) >= 0 is part of the problem (false for the leader).
    #[serde(default = "yes")]
    pub gap_enabled: bool,
    /// Measured [Dd, Dv, a] at k = 0.
    pub x0: [f64; 3],
    /// Measured own speed at k = 0 (m/s).
    pub v0: f64,
    /// Input applied on the previous tick.
    pub u_prev: f64,
    /// Emergency flag of the previous tick (0 or 1).
    #[serde(rename = "xi_E_prev")]
    pub xi_e_prev: u8,
    /// Predicted predecessor acceleration ahat(k), k = 0..N-1.
    pub pred_accel: Vec<f64>,
    /// Uncertainty levels n_j(k) of each step (m/s).
    pub levels: Vec<Vec<f64>>,
    /// Probabilities p_j(k) of the levels.
    pub probs: Vec<Vec<f64>>,
}

fn yes() -> bool {
    true
}

/// `Ok` if `x` is finite, else the error for the field `name()` names (built only then:
/// a valid instance of N steps has a few dozen numbers to check).
fn finite(x: f64, name: impl FnOnce() -> String) -> Result<(), FieldError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(FieldError::new(name(), "must be a finite number"))
    }
}

/// `Ok` if `x` is finite and in `[lo, hi]`, else the error for the field `name()` names.
fn bounded(x: f64, [lo, hi]: [f64; 2], name: impl Fn() -> String) -> Result<(), FieldError> {
    finite(x, &name)?;
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        Err(FieldError::new(
            name(),
            format!("must be in [{}, {}]", show(lo), show(hi)),
        ))
    }
}

impl StepInstance {
    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.params.horizon
    }

    /// Checks every field against `interfaces.md` (lengths, finiteness, probabilities)
    /// and the physical ranges of [`limits`](crate::limits).
    pub fn validate(&self) -> Result<(), FieldError> {
        self.params.validate("params.")?;
        let n = self.horizon();
        let (acceleration, speed) = (
            [-MAX_ACCELERATION, MAX_ACCELERATION],
            [-MAX_SPEED, MAX_SPEED],
        );
        let x0_ranges = [[-MAX_SPACING_ERROR, MAX_SPACING_ERROR], speed, acceleration];
        for (j, (x, range)) in self.x0.iter().zip(x0_ranges).enumerate() {
            bounded(*x, range, || format!("x0[{j}]"))?;
        }
        bounded(self.v0, [0.0, MAX_SPEED], || "v0".into())?;
        bounded(self.u_prev, acceleration, || "u_prev".into())?;
        if self.xi_e_prev > 1 {
            return Err(FieldError::new("xi_E_prev", "must be 0 or 1"));
        }
        let length = |name: &str, len: usize| {
            if len == n {
                Ok(())
            } else {
                Err(FieldError::new(
                    name,
                    format!("has {len} entries, the horizon is {n}"),
                ))
            }
        };
        length("pred_accel", self.pred_accel.len())?;
        length("levels", self.levels.len())?;
        length("probs", self.probs.len())?;
        for (k, a) in self.pred_accel.iter().enumerate() {
            bounded(*a, acceleration, || format!("pred_accel[{k}]"))?;
        }
        for k in 0..n {
            let (levels, probs) = (&self.levels[k], &self.probs[k]);
            if levels.is_empty() {
                return Err(FieldError::new(
                    format!("levels[{k}]"),
                    "needs at least one level",
                ));
            }
            if probs.len() != levels.len() {
                return Err(FieldError::new(
                    format!("probs[{k}]"),
                    format!(
                        "has {} entries, levels[{k}] has {}",
                        probs.len(),
                        levels.len()
                    ),
                ));
            }
            for (j, x) in levels.iter().enumerate() {
                bounded(*x, speed, || format!("levels[{k}][{j}]"))?;
            }
            for (j, p) in probs.iter().enumerate() {
                finite(*p, || format!("probs[{k}][{j}]"))?;
                if *p <= 0.0 || *p > 1.0 {
                    return Err(FieldError::new(
                        format!("probs[{k}][{j}]"),
                        "must be in (0, 1]",
                    ));
                }
            }
            let sum: f64 = probs.iter().sum();
            if (sum - 1.0).abs() > PROBABILITY_SUM_TOLERANCE {
                return Err(FieldError::new(
                    format!("probs[{k}]"),
                    format!("sums to {sum}, not 1"),
                ));
            }
        }
        Ok(())
    }

    /// The step-0 modes, fixed from the measurement: (xi_e(0), xi_v(0), xi_E(0)).
    pub fn measured_modes(&self) -> (bool, bool, bool) {
        if !self.emergency_enabled {
            return (false, false, false);
        }
        let p = &self.params;
        let e = self.x0[0] + p.d_min <= 0.0;
        let v = self.v0 > p.v_low;
        (e, v, e && v)
    }
}

#[cfg(test)]
mod tests {
    /// Spoils one number of an instance.
    type Spoil = fn(&mut super::StepInstance);

    /// A non-finite number (which JSON cannot carry, but a program can) is refused with
    /// the field that holds it; every other number of the instance passes.
    #[test]
    fn a_non_finite_number_is_named_by_its_field() {
        let inst = crate::corpus::corpus(1, 1, 7, 3).remove(0);
        assert_eq!(inst.validate(), Ok(()));
        let cases: [(&str, Spoil); 6] = [
            ("x0[1]", |i| i.x0[1] = f64::NAN),
            ("v0", |i| i.v0 = f64::INFINITY),
            ("u_prev", |i| i.u_prev = f64::NEG_INFINITY),
            ("pred_accel[6]", |i| i.pred_accel[6] = f64::NAN),
            ("levels[2][1]", |i| i.levels[2][1] = f64::INFINITY),
            ("probs[4][0]", |i| i.probs[4][0] = f64::NAN),
        ];
        for (field, spoil) in cases {
            let mut bad = inst.clone();
            spoil(&mut bad);
            let err = bad.validate().unwrap_err();
            assert_eq!(err.field, field);
            assert_eq!(err.message, "must be a finite number");
        }
    }
}
