//! # The Gaussian-process speed model (formulation, section 4)
//!
//! Every vehicle fits a GP to its own last five speed samples and broadcasts the
//! hyper-parameters together with the samples; the receiver rebuilds the posterior
//! bit for bit and reads the predecessor's predicted speed (mean and latent standard
//! deviation) off it. Two implementations of the spec must agree on those numbers, so
//! everything here is pinned down:
//!
//! - **Prior mean zero, data not centred.** On a window where braking has just begun a
//!   zero-mean fit extrapolates the deceleration; a window-mean prior would predict that
//!   the predecessor speeds up again, which is exactly the dangerous mistake.
//! - **Kernel** ([`kernel`]): squared exponential plus white noise,
//!   `sigma_f^2 exp(-(s - s')^2 / (2 ell^2)) + sigma_n^2 delta(s, s')`.
//! - **Posterior** ([`posterior`]): exact, through a Cholesky factor of `K + sigma_n^2 I`.
//!   A jitter is added to the diagonal only when the plain factorisation fails, and the
//!   amount is reported, so the receiver can tell when the numbers are not the textbook
//!   ones.
//! - **Likelihood** ([`likelihood`]): natural-log marginal likelihood with all constants,
//!   and its analytic gradient in `theta = (ln ell, ln sigma_f^2, ln sigma_n^2)`; log space
//!   because the box spans five orders of magnitude in `sigma_f^2` and six in `sigma_n^2`.
//! - **Optimiser** ([`optimizer`]): a projected BFGS with an active set (an L-BFGS-B
//!   equivalent for three variables), deterministic, monotone from its start.
//! - **Fit** ([`mod@fit`]): the spec's fixed list of 33 starts, best kept, earliest on a tie,
//!   is the reference ([`fit_reference`]). The likelihood of a five-point window that
//!   bends has several local optima; the fixed list is what makes two implementations
//!   land on the same one. The fit the controllers use ([`fit()`]) profiles the signal
//!   variance out and searches the remaining two dimensions globally (a grid, its best
//!   local maxima polished): some forty times faster, and never a lower likelihood than
//!   the reference's.
//!
//! Everything is pure: no I/O, no clock, no randomness. Bad numbers (empty windows,
//! mismatched lengths, NaN, non-positive hyper-parameters) come back as [`GpError`],
//! never as a panic.

mod dense;
mod evaluation;
pub mod fit;
pub mod kernel;
pub mod likelihood;
mod newton;
pub mod optimizer;
pub mod posterior;
mod profile;
mod search;

pub use fit::{default_starts, fit, fit_reference, fit_with_starts, GpBounds, GpFit, GpFitOptions};
pub use kernel::GpHyper;
pub use likelihood::log_marginal_likelihood_and_gradient;
pub use posterior::GpPosterior;

/// Why a GP could not be built, evaluated or fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpError {
    /// The training window holds no sample.
    #[error("GP training data is empty")]
    EmptyData,
    /// `times` and `speeds` differ in length.
    #[error("GP training data lengths differ: {times} times, {speeds} speeds")]
    LengthMismatch {
        /// Number of times given.
        times: usize,
        /// Number of speeds given.
        speeds: usize,
    },
    /// An input (or a quantity computed from it) is NaN or infinite.
    #[error("GP input is not finite: {what}")]
    NonFinite {
        /// Which input or quantity was not finite.
        what: &'static str,
    },
    /// A hyper-parameter is not strictly positive.
    #[error("GP hyper-parameter must be positive: {what}")]
    NotPositive {
        /// Which hyper-parameter.
        what: &'static str,
    },
    /// A bound of the hyper-parameter box is not finite and positive, or lower > upper.
    #[error("GP hyper-parameter bounds are invalid: {what}")]
    InvalidBounds {
        /// Which pair of bounds.
        what: &'static str,
    },
    /// A fit option is out of range (a NaN or negative tolerance, an empty start list).
    #[error("GP fit option is invalid: {what}")]
    InvalidOptions {
        /// Which option.
        what: &'static str,
    },
    /// The covariance matrix could not be factorised even with the largest jitter.
    #[error("GP covariance matrix is not positive definite, even with jitter")]
    NotPositiveDefinite,
    /// No start of the fit gave a finite likelihood.
    #[error("GP fit failed: no start gave a finite likelihood")]
    NoValidStart,
}
