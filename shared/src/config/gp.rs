//! `[gp]`: the GP speed model each vehicle fits and broadcasts, and its discretisation
//! into uncertainty levels (formulation sections 3 and 4).
//!
//! The hyper-parameter box is part of what makes two implementations agree on a fit, so
//! it is configurable but defaults to the spec's; the bounds are written as `[lower,
//! upper]` pairs. The fixed list of optimiser starts is deliberately *not* configurable:
//! it is the agreement mechanism itself (see [`crate::gp::default_starts`]).

use serde::{Deserialize, Serialize};

use crate::predictor::UncertaintyLevels;

/// The GP model's window, hyper-parameter box, optimiser tolerances and levels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpConfig {
    /// Training window W: the sender's own last W speed samples (one per tick).
    pub window: usize,
    /// Bounds `[lower, upper]` on the length scale ell (s).
    #[serde(deserialize_with = "super::fixed_array::exactly")]
    pub lengthscale: [f64; 2],
    /// Bounds `[lower, upper]` on the signal variance sigma_f^2 ((m/s)^2).
    #[serde(deserialize_with = "super::fixed_array::exactly")]
    pub signal_var: [f64; 2],
    /// Bounds `[lower, upper]` on the noise variance sigma_n^2 ((m/s)^2).
    #[serde(deserialize_with = "super::fixed_array::exactly")]
    pub noise_var: [f64; 2],
    /// A start of the fit stops when the projected gradient of the log likelihood (in
    /// log hyper-parameters) has inf-norm at most this.
    pub gradient_tolerance: f64,
    /// Most quasi-Newton steps per start of the fit.
    pub max_iterations: usize,
    /// Standardised levels z_j and their probabilities p_j used on every GP step.
    pub levels: UncertaintyLevels,
}

impl Default for GpConfig {
    /// formulation.md section 4: W = 5, ell in [0.1, 10], sigma_f^2 in [1e-2, 2e3],
    /// sigma_n^2 in [1e-6, 1], gradient tolerance 1e-9 (500 steps per start); section 3:
    /// three-point Gauss-Hermite levels.
    fn default() -> Self {
        GpConfig {
            window: 5,
            lengthscale: [0.1, 10.0],
            signal_var: [1e-2, 2e3],
            noise_var: [1e-6, 1.0],
            gradient_tolerance: 1e-9,
            max_iterations: 500,
            levels: UncertaintyLevels::default(),
        }
    }
}
