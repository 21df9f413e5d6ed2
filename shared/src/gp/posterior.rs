//! The exact GP posterior with zero prior mean, through a Cholesky factor.
//!
//! With `C = K + sigma_n^2 I = L L^T`, `alpha = C^-1 y` (two triangular solves), the
//! posterior at `t` has mean `k(t)^T alpha` and latent variance
//! `sigma_f^2 - |L^-1 k(t)|^2`, and the log marginal likelihood is
//! `-y^T alpha / 2 - sum ln L_ii - n ln(2 pi) / 2`. The data are **not** centred: the prior
//! mean is zero (formulation, section 4), which is what makes a braking-onset window
//! extrapolate the deceleration.
//!
//! Inside the spec's box the plain factorisation succeeds (`sigma_n^2 >= 1e-6` keeps `C`
//! well enough conditioned for five samples). Only if it fails is a jitter added to the
//! diagonal, escalating through [`JITTER_FACTORS`] times the mean diagonal of `C`; the
//! amount actually used is reported by [`GpPosterior::jitter`] and enters every number the
//! posterior gives (mean, standard deviation and likelihood alike).

use nalgebra::{DMatrix, DVector};

use super::evaluation::Evaluation;
use super::kernel::GpHyper;
use super::GpError;

/// Jitter factors tried in order when the plain Cholesky factorisation fails; the jitter
/// added to the diagonal is the factor times the mean diagonal of `K + sigma_n^2 I`.
pub const JITTER_FACTORS: [f64; 5] = [1e-12, 1e-10, 1e-8, 1e-6, 1e-4];

/// Exact posterior (zero prior mean, data not centred) built by Cholesky of
/// `K + sigma_n^2 I` (plus a reported jitter only where the plain factorisation fails).
#[derive(Clone, Debug, PartialEq)]
pub struct GpPosterior {
    times: Vec<f64>,
    speeds: Vec<f64>,
    hyper: GpHyper,
    /// Lower Cholesky factor of `K + (sigma_n^2 + jitter) I`.
    chol: DMatrix<f64>,
    /// `(K + (sigma_n^2 + jitter) I)^-1 y`.
    alpha: DVector<f64>,
    jitter: f64,
    log_marginal_likelihood: f64,
}

impl GpPosterior {
    /// Builds the posterior of the samples `(times[i], speeds[i])` under `hyper`.
    ///
    /// Errors: [`GpError::EmptyData`], [`GpError::LengthMismatch`], [`GpError::NonFinite`]
    /// for a NaN/infinite sample or hyper-parameter (or a likelihood that overflows),
    /// [`GpError::NotPositive`] for a non-positive hyper-parameter, and
    /// [`GpError::NotPositiveDefinite`] if even the largest jitter does not help.
    pub fn new(times: &[f64], speeds: &[f64], hyper: GpHyper) -> Result<Self, GpError> {
        let mut evaluation = Evaluation::default();
        evaluation.evaluate(times, speeds, hyper)?;
        // The factor and alpha move in.
        Ok(GpPosterior {
            times: times.to_vec(),
            speeds: speeds.to_vec(),
            hyper,
            chol: evaluation.chol,
            alpha: evaluation.alpha,
            jitter: evaluation.jitter,
            log_marginal_likelihood: evaluation.log_marginal_likelihood,
        })
    }

    /// Predictive mean and **latent** standard deviation (noise excluded) at time `t`
    /// (seconds, on the same axis as the training times).
    ///
    /// The variance is clamped at zero before the square root (round-off can make it
    /// slightly negative at a training point). A non-finite `t` gives non-finite output,
    /// never a panic.
    pub fn predict(&self, t: f64) -> (f64, f64) {
        let kstar = DVector::from_iterator(
            self.times.len(),
            self.times
                .iter()
                .map(|&s| self.hyper.latent_covariance(t, s)),
        );
        let mean = kstar.dot(&self.alpha);
        let mut v = kstar;
        solve_lower_in_place(&self.chol, &mut v);
        let var = self.hyper.signal_var - v.dot(&v);
        (mean, var.max(0.0).sqrt())
    }

    /// The log marginal likelihood of the speeds under these hyper-parameters (natural
    /// log, constants included, of `N(y; 0, K + (sigma_n^2 + jitter) I)`).
    pub fn log_marginal_likelihood(&self) -> f64 {
        self.log_marginal_likelihood
    }

    /// The jitter added to the diagonal: 0 unless the plain Cholesky factorisation failed,
    /// then the first of [`JITTER_FACTORS`] times the mean diagonal that succeeded.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// The hyper-parameters the posterior was built with.
    pub fn hyper(&self) -> GpHyper {
        self.hyper
    }

    /// The training times (what a packet carries, with the speeds and the hyper-parameters).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// The training speeds.
    pub fn speeds(&self) -> &[f64] {
        &self.speeds
    }
}

/// Checks a training window: non-empty, equal lengths, all finite.
pub(crate) fn validate_data(times: &[f64], speeds: &[f64]) -> Result<(), GpError> {
    if times.len() != speeds.len() {
        return Err(GpError::LengthMismatch {
            times: times.len(),
            speeds: speeds.len(),
        });
    }
    if times.is_empty() {
        return Err(GpError::EmptyData);
    }
    if times.iter().any(|t| !t.is_finite()) {
        return Err(GpError::NonFinite { what: "times" });
    }
    if speeds.iter().any(|v| !v.is_finite()) {
        return Err(GpError::NonFinite { what: "speeds" });
    }
    Ok(())
}

/// Plain Cholesky of `a` into `l` (`n x n`, its upper triangle zero and left so) first;
/// on failure the escalating jitter of [`JITTER_FACTORS`]. Returns the jitter used.
pub(super) fn cholesky_with_jitter_into(
    a: &DMatrix<f64>,
    l: &mut DMatrix<f64>,
) -> Result<f64, GpError> {
    if cholesky_lower_into(a, l) {
        return Ok(0.0);
    }
    let n = a.nrows();
    let mean_diag = a.diagonal().sum() / n as f64;
    if !mean_diag.is_finite() || mean_diag <= 0.0 {
        return Err(GpError::NotPositiveDefinite);
    }
    for factor in JITTER_FACTORS {
        let jitter = factor * mean_diag;
        let mut b = a.clone();
        for i in 0..n {
            b[(i, i)] += jitter;
        }
        if cholesky_lower_into(&b, l) {
            return Ok(jitter);
        }
    }
    Err(GpError::NotPositiveDefinite)
}

/// Lower Cholesky factor of a symmetric matrix into the lower triangle of `l`; `false`
/// unless every pivot is finite and strictly positive.
fn cholesky_lower_into(a: &DMatrix<f64>, l: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d.is_finite() && d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    true
}

/// Solves `L x = b` for lower-triangular `L` (forward substitution), `x` holding `b`.
/// (On the column-major slices: the same operations as with matrix indexing, without
/// the index arithmetic and checks of each access.)
pub(super) fn solve_lower_in_place(l: &DMatrix<f64>, x: &mut DVector<f64>) {
    solve_lower_in_place_from(l, x, 0);
}

/// As [`solve_lower_in_place`] for a `b` whose first `first` entries are `+0.0` and
/// none of whose other entries is `-0.0` (a unit vector, say), with a finite `L` (any
/// factor [`cholesky_with_jitter_into`] returns): the first entries stay `+0.0` and
/// contribute nothing, so they are skipped. Exact under those conditions: a running sum
/// that starts at a value other than `-0.0` and subtracts `+-0.0` is unchanged, and
/// `+0.0 / d = +0.0` for the positive pivots of a Cholesky factor.
pub(super) fn solve_lower_in_place_from(l: &DMatrix<f64>, x: &mut DVector<f64>, first: usize) {
    let n = x.len();
    let (l, x) = (&l.as_slice()[..n * n], x.as_mut_slice());
    for i in first..n {
        let mut s = x[i];
        for k in first..i {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
}

/// Solves `L^T x = b` for lower-triangular `L` (back substitution), `x` holding `b`.
pub(super) fn solve_upper_transposed_in_place(l: &DMatrix<f64>, x: &mut DVector<f64>) {
    let n = x.len();
    let (l, x) = (&l.as_slice()[..n * n], x.as_mut_slice());
    for i in (0..n).rev() {
        let column = &l[i * n..(i + 1) * n];
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= column[k] * x[k];
        }
        x[i] = s / column[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TIMES: [f64; 5] = [-0.4, -0.3, -0.2, -0.1, 0.0];

    /// Dense reference, written independently of the Cholesky path: explicit inverse.
    fn dense_reference(times: &[f64], speeds: &[f64], h: GpHyper, t: f64) -> (f64, f64, f64) {
        let n = times.len();
        let k = |a: f64, b: f64| {
            h.signal_var * (-(a - b).powi(2) / (2.0 * h.lengthscale.powi(2))).exp()
        };
        let c = DMatrix::from_fn(n, n, |i, j| {
            k(times[i], times[j]) + if i == j { h.noise_var } else { 0.0 }
        });
        let cinv = c.clone().try_inverse().expect("invertible");
        let y = DVector::from_column_slice(speeds);
        let ks = DVector::from_fn(n, |i, _| k(t, times[i]));
        let mean = (ks.transpose() * &cinv * &y)[(0, 0)];
        let var = h.signal_var - (ks.transpose() * &cinv * &ks)[(0, 0)];
        let lml = -0.5 * (y.transpose() * &cinv * &y)[(0, 0)]
            - 0.5 * c.determinant().ln()
            - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        (mean, var, lml)
    }

    #[test]
    fn gp_posterior_matches_dense_inverse() {
        let cases = [
            (
                [27.0, 27.0, 26.96, 26.88, 26.76],
                GpHyper {
                    lengthscale: 1.3,
                    signal_var: 400.0,
                    noise_var: 1e-3,
                },
            ),
            (
                [20.0, 20.0, 20.0, 19.6, 19.2],
                GpHyper {
                    lengthscale: 0.5,
                    signal_var: 100.0,
                    noise_var: 1e-2,
                },
            ),
            (
                [1.0, -2.0, 3.0, 0.5, 0.0],
                GpHyper {
                    lengthscale: 0.2,
                    signal_var: 2.0,
                    noise_var: 0.3,
                },
            ),
        ];
        for (speeds, h) in cases {
            let post = GpPosterior::new(&TIMES, &speeds, h).unwrap();
            assert_eq!(post.jitter(), 0.0);
            for t in [-0.35, -0.1, 0.0, 0.2, 0.5, 1.0, 3.0] {
                let (m, s) = post.predict(t);
                let (rm, rv, rl) = dense_reference(&TIMES, &speeds, h, t);
                assert!(
                    (m - rm).abs() <= 1e-7 * rm.abs().max(1.0),
                    "mean {m} vs {rm} at {t}"
                );
                assert!(
                    (s * s - rv).abs() <= 1e-7 * h.signal_var,
                    "var {} vs {rv} at {t}",
                    s * s
                );
                let l = post.log_marginal_likelihood();
                assert!(
                    (l - rl).abs() <= 1e-7 * rl.abs().max(1.0),
                    "lml {l} vs {rl}"
                );
            }
        }
    }

    #[test]
    fn gp_posterior_latent_std_excludes_noise() {
        // Far from the data the latent variance tends to sigma_f^2, not sigma_f^2 + sigma_n^2.
        let h = GpHyper {
            lengthscale: 0.1,
            signal_var: 4.0,
            noise_var: 0.5,
        };
        let post = GpPosterior::new(&TIMES, &[1.0; 5], h).unwrap();
        let (m, s) = post.predict(100.0);
        assert!(m.abs() < 1e-12);
        assert!((s - 2.0).abs() < 1e-12);
    }

    #[test]
    fn gp_posterior_jitter_only_where_needed() {
        // Duplicate inputs with a negligible noise: the plain factorisation fails.
        let h = GpHyper {
            lengthscale: 1.0,
            signal_var: 1.0,
            noise_var: 1e-300,
        };
        let post = GpPosterior::new(&[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0], h).unwrap();
        assert!(post.jitter() > 0.0);
        assert!(post.jitter() <= 1e-4 * 1.0 + 1e-300);
        assert!(post.log_marginal_likelihood().is_finite());
        let ok = GpPosterior::new(
            &[0.0, 0.1],
            &[1.0, 1.0],
            GpHyper {
                noise_var: 1e-6,
                ..h
            },
        )
        .unwrap();
        assert_eq!(ok.jitter(), 0.0);
    }

    #[test]
    fn gp_posterior_errors_instead_of_panics() {
        let h = GpHyper {
            lengthscale: 1.0,
            signal_var: 1.0,
            noise_var: 1e-2,
        };
        assert_eq!(
            GpPosterior::new(&[], &[], h).unwrap_err(),
            GpError::EmptyData
        );
        assert_eq!(
            GpPosterior::new(&[0.0, 1.0], &[1.0], h).unwrap_err(),
            GpError::LengthMismatch {
                times: 2,
                speeds: 1
            }
        );
        assert!(matches!(
            GpPosterior::new(&[0.0, f64::NAN], &[1.0, 1.0], h),
            Err(GpError::NonFinite { .. })
        ));
        assert!(matches!(
            GpPosterior::new(&[0.0, 1.0], &[1.0, f64::INFINITY], h),
            Err(GpError::NonFinite { .. })
        ));
        assert!(matches!(
            GpPosterior::new(
                &[0.0],
                &[1.0],
                GpHyper {
                    lengthscale: -1.0,
                    ..h
                }
            ),
            Err(GpError::NotPositive { .. })
        ));
        assert!(matches!(
            GpPosterior::new(
                &[0.0],
                &[1.0],
                GpHyper {
                    signal_var: f64::NAN,
                    ..h
                }
            ),
            Err(GpError::NonFinite { .. })
        ));
        // Overflowing data give an error, not a NaN posterior.
        assert!(GpPosterior::new(&[0.0, 0.1], &[1e300, -1e300], h).is_err());
        // A NaN query gives NaN, no panic.
        let post = GpPosterior::new(&[0.0], &[1.0], h).unwrap();
        assert!(post.predict(f64::NAN).0.is_nan());
    }
}
