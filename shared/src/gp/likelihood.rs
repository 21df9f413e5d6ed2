//! Log marginal likelihood and its analytic gradient in log space.
//!
//! With `C = K + sigma_n^2 I` and `alpha = C^-1 y`,
//! `d ln p(y) / d theta_j = tr((alpha alpha^T - C^-1) dC/dtheta_j) / 2`.
//! The gradient is taken in `theta = (ln ell, ln sigma_f^2, ln sigma_n^2)` because that is
//! where the optimiser works: the box is a plain rectangle there and the parameters stay
//! positive. If a jitter was needed (see [`super::posterior`]) it is held constant in the
//! derivative: it only appears where the factorisation is on the edge of failing, and the
//! likelihood reported is the one actually evaluated.

use super::evaluation::Evaluation;
use super::kernel::GpHyper;
use super::GpError;

/// Log marginal likelihood (natural log, constants included) and its gradient with
/// respect to `theta = (ln ell, ln sigma_f^2, ln sigma_n^2)`.
///
/// Errors as [`super::GpPosterior::new`], plus [`GpError::NonFinite`] for a non-finite `theta`
/// or a gradient that overflows.
pub fn log_marginal_likelihood_and_gradient(
    times: &[f64],
    speeds: &[f64],
    theta: [f64; 3],
) -> Result<(f64, [f64; 3]), GpError> {
    if theta.iter().any(|t| !t.is_finite()) {
        return Err(GpError::NonFinite { what: "theta" });
    }
    value_and_gradient(times, speeds, GpHyper::from_theta(theta))
}

/// Log marginal likelihood and its `theta`-gradient at hyper-parameters given in natural
/// units (the fit uses this to evaluate bounds exactly, without a log/exp round trip).
pub(crate) fn value_and_gradient(
    times: &[f64],
    speeds: &[f64],
    hyper: GpHyper,
) -> Result<(f64, [f64; 3]), GpError> {
    value_and_gradient_in(&mut Evaluation::default(), times, speeds, hyper)
}

/// As [`value_and_gradient`], in the buffers of `evaluation` (a fit keeps one for all
/// its evaluations).
pub(crate) fn value_and_gradient_in(
    evaluation: &mut Evaluation,
    times: &[f64],
    speeds: &[f64],
    hyper: GpHyper,
) -> Result<(f64, [f64; 3]), GpError> {
    evaluation.evaluate(times, speeds, hyper)?;
    let gradient = evaluation.gradient(times, hyper);
    if gradient.iter().any(|g| !g.is_finite()) {
        return Err(GpError::NonFinite {
            what: "likelihood gradient",
        });
    }
    Ok((evaluation.log_marginal_likelihood, gradient))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::GpPosterior;

    const TIMES: [f64; 5] = [-0.4, -0.3, -0.2, -0.1, 0.0];

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn gp_gradient_matches_central_differences() {
        let windows = [
            [27.0, 27.0, 26.96, 26.88, 26.76],
            [20.0, 20.0, 20.0, 19.6, 19.2],
            [27.0, 27.0, 27.0, 26.8, 26.4],
            [1.0, -0.5, 0.3, 0.2, -1.0],
        ];
        let thetas = [
            [0.0, 100f64.ln(), 1e-2f64.ln()],
            [0.1f64.ln(), 0.0, 1e-3f64.ln()],
            [2f64.ln(), 1e-2f64.ln(), 1e-6f64.ln()],
            [3.5f64.ln(), 306f64.ln(), 1e-4f64.ln()],
            [-0.7, 3.0, -1.0],
            [1.4, 7.0, -5.0],
        ];
        // Fourth-order central stencil with a moderate step: where sigma_n^2 / sigma_f^2
        // is tiny the likelihood carries a relative round-off of ~1e-12 .. 1e-10, which a
        // small-step difference would amplify; the tolerance allows for it (an error in
        // the analytic formula would be of the order of the gradient itself).
        let h = 1e-2;
        let lml = |speeds: &[f64; 5], theta: [f64; 3], j: usize, step: f64| {
            let mut t = theta;
            t[j] += step;
            log_marginal_likelihood_and_gradient(&TIMES, speeds, t)
                .unwrap()
                .0
        };
        let mut worst: f64 = 0.0;
        for speeds in &windows {
            for &theta in &thetas {
                let (l, g) = log_marginal_likelihood_and_gradient(&TIMES, speeds, theta).unwrap();
                assert!(l.is_finite());
                for j in 0..3 {
                    let fd = (8.0 * (lml(speeds, theta, j, h) - lml(speeds, theta, j, -h))
                        - (lml(speeds, theta, j, 2.0 * h) - lml(speeds, theta, j, -2.0 * h)))
                        / (12.0 * h);
                    let tol = 1e-5 * (1.0 + g[j].abs()) + 1e-9 * (1.0 + l.abs()) / h;
                    let err = (fd - g[j]).abs();
                    worst = worst.max(err / tol);
                    assert!(
                        err <= tol,
                        "speeds {speeds:?} theta {theta:?} j {j}: analytic {} fd {fd}",
                        g[j]
                    );
                }
            }
        }
        eprintln!("worst gradient error / tolerance: {worst:e}");
    }

    #[test]
    fn gp_likelihood_agrees_with_posterior() {
        let speeds = [20.0, 20.0, 20.0, 19.6, 19.2];
        let hyper = GpHyper {
            lengthscale: 1.4,
            signal_var: 170.0,
            noise_var: 4e-3,
        };
        let (l, _) =
            log_marginal_likelihood_and_gradient(&TIMES, &speeds, hyper.to_theta()).unwrap();
        let post = GpPosterior::new(&TIMES, &speeds, hyper).unwrap();
        assert!((l - post.log_marginal_likelihood()).abs() < 1e-9);
    }

    #[test]
    fn gp_likelihood_errors_instead_of_panics() {
        assert!(matches!(
            log_marginal_likelihood_and_gradient(&TIMES, &[1.0; 5], [f64::NAN, 0.0, 0.0]),
            Err(GpError::NonFinite { .. })
        ));
        assert!(matches!(
            log_marginal_likelihood_and_gradient(&TIMES, &[1.0; 5], [0.0, f64::INFINITY, 0.0]),
            Err(GpError::NonFinite { .. })
        ));
        assert_eq!(
            log_marginal_likelihood_and_gradient(&[], &[], [0.0; 3]).unwrap_err(),
            GpError::EmptyData
        );
        assert!(matches!(
            log_marginal_likelihood_and_gradient(&TIMES, &[1.0; 4], [0.0; 3]),
            Err(GpError::LengthMismatch {
                times: 5,
                speeds: 4
            })
        ));
        // exp(-800) underflows to a zero hyper-parameter: an error, not a panic.
        assert!(
            log_marginal_likelihood_and_gradient(&TIMES, &[1.0; 5], [-800.0, 0.0, 0.0]).is_err()
        );
    }
}
