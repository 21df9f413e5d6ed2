//! One evaluation of the log marginal likelihood and its gradient, in reusable buffers.
//!
//! Why: a fit runs the optimiser from 33 starts, and that means a few thousand
//! evaluations of the likelihood on a five-point window. Each evaluation used to
//! allocate about twenty small matrices and vectors. It also evaluated the kernel's
//! exponential 75 times: once for the Gram matrix, then again for each of its two
//! derivatives. Allocation and `exp` were half the cost of a fit, and the fit was the
//! largest part of a DHSMPC tick. Here the buffers live as long as the fit. The latent
//! kernel is evaluated once per pair (15 exponentials for five points), and the
//! derivatives reuse it. Every number is the one the allocating code computed, in the
//! same order, so a fit's result is unchanged bit for bit.

use nalgebra::{DMatrix, DVector};

use super::kernel::{fill_latent, fill_theta_derivatives, GpHyper};
use super::posterior::{
    cholesky_with_jitter_into, solve_lower_in_place, solve_lower_in_place_from,
    solve_upper_transposed_in_place, validate_data,
};
use super::GpError;

/// The buffers and results of one likelihood evaluation (see the module docs).
#[derive(Clone, Debug)]
pub(crate) struct Evaluation {
    /// Latent covariance `K`.
    latent: DMatrix<f64>,
    /// `K + sigma_n^2 I`.
    gram: DMatrix<f64>,
    /// Lower Cholesky factor of `K + (sigma_n^2 + jitter) I`.
    pub(crate) chol: DMatrix<f64>,
    /// `L^-1 y`.
    z: DVector<f64>,
    /// `(K + (sigma_n^2 + jitter) I)^-1 y`.
    pub(crate) alpha: DVector<f64>,
    /// One column of the inverse, while it is computed.
    column: DVector<f64>,
    /// `(K + (sigma_n^2 + jitter) I)^-1`.
    inverse: DMatrix<f64>,
    /// The derivatives of the Gram matrix in `ln ell` and `ln sigma_f^2` (the one in
    /// `ln sigma_n^2`, `sigma_n^2 I`, needs no matrix).
    derivatives: [DMatrix<f64>; 2],
    /// The jitter the factorisation needed (0 for none).
    pub(crate) jitter: f64,
    /// The log marginal likelihood of the last evaluation.
    pub(crate) log_marginal_likelihood: f64,
}

impl Default for Evaluation {
    fn default() -> Self {
        let empty = || DMatrix::zeros(0, 0);
        Self {
            latent: empty(),
            gram: empty(),
            chol: empty(),
            z: DVector::zeros(0),
            alpha: DVector::zeros(0),
            column: DVector::zeros(0),
            inverse: empty(),
            derivatives: [empty(), empty()],
            jitter: 0.0,
            log_marginal_likelihood: f64::NAN,
        }
    }
}

impl Evaluation {
    /// Sizes every buffer for windows of `n` samples: all of them change size together,
    /// here only, and anew (zeroed) when they do. The factor's upper triangle is never
    /// written, so it stays zero.
    fn size_for(&mut self, n: usize) {
        if self.latent.shape() == (n, n) {
            return;
        }
        let square = || DMatrix::zeros(n, n);
        (self.latent, self.gram, self.chol, self.inverse) =
            (square(), square(), square(), square());
        self.derivatives = [square(), square()];
        (self.z, self.alpha, self.column) =
            (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n));
    }

    /// Factorises `K + sigma_n^2 I` of the samples under `hyper` and computes `alpha`
    /// and the log marginal likelihood. Errors as [`super::GpPosterior::new`].
    pub(crate) fn evaluate(
        &mut self,
        times: &[f64],
        speeds: &[f64],
        hyper: GpHyper,
    ) -> Result<(), GpError> {
        validate_data(times, speeds)?;
        hyper.validate()?;
        let n = times.len();
        self.size_for(n);
        fill_latent(times, hyper, &mut self.latent);
        self.gram.copy_from(&self.latent);
        for i in 0..n {
            self.gram[(i, i)] += hyper.noise_var;
        }
        self.jitter = cholesky_with_jitter_into(&self.gram, &mut self.chol)?;
        // z = L^-1 y; y^T C^-1 y = |z|^2 is a sum of squares, free of the cancellation
        // that y . alpha suffers when C is ill-conditioned.
        self.z.copy_from_slice(speeds);
        solve_lower_in_place(&self.chol, &mut self.z);
        self.alpha.copy_from(&self.z);
        solve_upper_transposed_in_place(&self.chol, &mut self.alpha);
        let log_det_half: f64 = (0..n).map(|i| self.chol[(i, i)].ln()).sum();
        let lml = -0.5 * self.z.dot(&self.z)
            - log_det_half
            - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        if !lml.is_finite() || self.alpha.iter().any(|a| !a.is_finite()) {
            return Err(GpError::NonFinite {
                what: "log marginal likelihood",
            });
        }
        self.log_marginal_likelihood = lml;
        Ok(())
    }

    /// The gradient in `theta` of the last evaluation's log marginal likelihood,
    /// `tr((alpha alpha^T - C^-1) dC/dtheta_j) / 2` (see [`super::likelihood`]). Only
    /// meaningful after an [`Evaluation::evaluate`] of the same samples that succeeded.
    pub(crate) fn gradient(&mut self, times: &[f64], hyper: GpHyper) -> [f64; 3] {
        let n = times.len();
        for j in 0..n {
            self.column.fill(0.0);
            self.column[j] = 1.0;
            solve_lower_in_place_from(&self.chol, &mut self.column, j);
            solve_upper_transposed_in_place(&self.chol, &mut self.column);
            self.inverse.set_column(j, &self.column);
        }
        fill_theta_derivatives(times, hyper, &self.latent, &mut self.derivatives);
        // On the column-major slices: entry (r, c) is at c n + r.
        let (alpha, inverse) = (self.alpha.as_slice(), self.inverse.as_slice());
        let mut gradient = [0.0; 3];
        for (g, d) in gradient.iter_mut().zip(&self.derivatives) {
            let d = d.as_slice();
            let mut s = 0.0;
            for i in 0..n {
                for k in 0..n {
                    s += (alpha[i] * alpha[k] - inverse[k * n + i]) * d[i * n + k];
                }
            }
            *g = 0.5 * s;
        }
        // The noise derivative is sigma_n^2 I. Its off-diagonal terms are +-0.0 and leave
        // the sum unchanged (it starts at +0.0 and no sum of these terms is -0.0), so only
        // the diagonal counts. Were some alpha_i alpha_k - inv(i, k) not finite, the full
        // sum would be NaN where this one is not; but the same term makes the signal
        // component non-finite, and the evaluation fails either way.
        let mut s = 0.0;
        for i in 0..n {
            s += (alpha[i] * alpha[i] - inverse[i * n + i]) * hyper.noise_var;
        }
        gradient[2] = 0.5 * s;
        gradient
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::corpus::Rng;
    use crate::gp::likelihood::value_and_gradient_in;

    /// Seeded windows of 1 to 7 samples and hyper-parameters; every other case nearly
    /// singular (long length scale, almost no noise), where the plain factorisation fails
    /// and a jitter is added.
    fn cases(count: usize) -> Vec<(Vec<f64>, Vec<f64>, GpHyper)> {
        let mut rng = Rng(3);
        (0..count)
            .map(|case| {
                let n = 1 + rng.below(7) as usize;
                let times: Vec<f64> = (0..n).map(|i| i as f64 * 0.1 - 0.4).collect();
                let speeds: Vec<f64> = (0..n).map(|_| rng.uniform(0.0, 30.0)).collect();
                let singular = case % 2 == 0;
                let hyper = GpHyper {
                    lengthscale: rng.uniform(if singular { 5.0 } else { 0.05 }, 50.0),
                    signal_var: rng.uniform(1e-3, 400.0),
                    noise_var: 10f64.powf(if singular {
                        rng.uniform(-24.0, -14.0)
                    } else {
                        rng.uniform(-6.0, 0.0)
                    }),
                };
                (times, speeds, hyper)
            })
            .collect()
    }

    /// One set of buffers reused across windows of every size, across hyper-parameters
    /// that need a jitter and ones that fail, gives the bits of fresh buffers each time.
    #[test]
    fn reused_buffers_give_the_bits_of_fresh_ones() {
        let mut shared = Evaluation::default();
        let mut jittered = 0;
        for (case, (times, speeds, hyper)) in cases(400).into_iter().enumerate() {
            let mut fresh = Evaluation::default();
            let expected = value_and_gradient_in(&mut fresh, &times, &speeds, hyper);
            let got = value_and_gradient_in(&mut shared, &times, &speeds, hyper);
            match (expected, got) {
                (Ok((l0, g0)), Ok((l1, g1))) => {
                    assert_eq!(l0.to_bits(), l1.to_bits(), "case {case}");
                    assert_eq!(g0.map(f64::to_bits), g1.map(f64::to_bits), "case {case}");
                    assert_eq!(fresh.chol, shared.chol, "case {case}");
                    assert_eq!(fresh.jitter.to_bits(), shared.jitter.to_bits());
                    jittered += usize::from(fresh.jitter > 0.0);
                }
                (Err(e0), Err(e1)) => assert_eq!(e0, e1, "case {case}"),
                (e0, e1) => panic!("case {case}: fresh {e0:?}, reused {e1:?}"),
            }
        }
        assert!(jittered > 10, "only {jittered} cases took the jitter path");
    }

    /// The allocating code this module replaced (session 6), kept as the reference the
    /// buffers must reproduce bit for bit: every matrix filled in full with `exp` per
    /// entry, fresh vectors for every solve, the inverse from full forward substitutions
    /// and the gradient summed over every entry of every derivative.
    mod allocating {
        use nalgebra::{DMatrix, DVector};

        use crate::gp::kernel::GpHyper;
        use crate::gp::posterior::JITTER_FACTORS;

        fn cholesky(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
            let n = a.nrows();
            let mut l = DMatrix::zeros(n, n);
            for j in 0..n {
                let mut d = a[(j, j)];
                for k in 0..j {
                    d -= l[(j, k)] * l[(j, k)];
                }
                if !(d.is_finite() && d > 0.0) {
                    return None;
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
            Some(l)
        }

        fn lower(l: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
            let mut x = b.clone();
            for i in 0..x.len() {
                let mut s = x[i];
                for k in 0..i {
                    s -= l[(i, k)] * x[k];
                }
                x[i] = s / l[(i, i)];
            }
            x
        }

        fn upper_t(l: &DMatrix<f64>, b: &DVector<f64>) -> DVector<f64> {
            let mut x = b.clone();
            let n = x.len();
            for i in (0..n).rev() {
                let mut s = x[i];
                for k in (i + 1)..n {
                    s -= l[(k, i)] * x[k];
                }
                x[i] = s / l[(i, i)];
            }
            x
        }

        /// Log marginal likelihood, gradient and jitter; `None` where the old code
        /// returned an error.
        pub(super) fn value_and_gradient(
            times: &[f64],
            speeds: &[f64],
            h: GpHyper,
        ) -> Option<(f64, [f64; 3], f64)> {
            let n = times.len();
            let k = |i: usize, j: usize| h.latent_covariance(times[i], times[j]);
            let gram = DMatrix::from_fn(n, n, |i, j| {
                if i == j {
                    k(i, j) + h.noise_var
                } else {
                    k(i, j)
                }
            });
            let (chol, jitter) = match cholesky(&gram) {
                Some(l) => (l, 0.0),
                None => {
                    let mean_diag = gram.diagonal().sum() / n as f64;
                    if !mean_diag.is_finite() || mean_diag <= 0.0 {
                        return None;
                    }
                    JITTER_FACTORS.iter().find_map(|f| {
                        let mut b = gram.clone();
                        for i in 0..n {
                            b[(i, i)] += f * mean_diag;
                        }
                        cholesky(&b).map(|l| (l, f * mean_diag))
                    })?
                }
            };
            let z = lower(&chol, &DVector::from_column_slice(speeds));
            let alpha = upper_t(&chol, &z);
            let log_det_half: f64 = chol.diagonal().iter().map(|d| d.ln()).sum();
            let lml = -0.5 * z.dot(&z)
                - log_det_half
                - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
            if !lml.is_finite() || alpha.iter().any(|a| !a.is_finite()) {
                return None;
            }
            let mut inv = DMatrix::zeros(n, n);
            for j in 0..n {
                let mut e = DVector::zeros(n);
                e[j] = 1.0;
                inv.set_column(j, &upper_t(&chol, &lower(&chol, &e)));
            }
            let inv_ell2 = 1.0 / (h.lengthscale * h.lengthscale);
            let d_ell = DMatrix::from_fn(n, n, |i, j| {
                let d = times[i] - times[j];
                k(i, j) * d * d * inv_ell2
            });
            let d_signal = DMatrix::from_fn(n, n, k);
            let d_noise = DMatrix::from_diagonal_element(n, n, h.noise_var);
            let mut gradient = [0.0; 3];
            for (g, d) in gradient.iter_mut().zip([d_ell, d_signal, d_noise].iter()) {
                let mut s = 0.0;
                for i in 0..n {
                    for k in 0..n {
                        s += (alpha[i] * alpha[k] - inv[(i, k)]) * d[(k, i)];
                    }
                }
                *g = 0.5 * s;
            }
            gradient
                .iter()
                .all(|g| g.is_finite())
                .then_some((lml, gradient, jitter))
        }
    }

    /// The buffers give exactly what the allocating code gave: same likelihood, gradient
    /// and jitter to the last bit, and errors where it failed.
    #[test]
    fn buffers_reproduce_the_allocating_code_bit_for_bit() {
        let mut shared = Evaluation::default();
        for (case, (times, speeds, hyper)) in cases(400).into_iter().enumerate() {
            let got = value_and_gradient_in(&mut shared, &times, &speeds, hyper)
                .ok()
                .map(|(l, g)| (l.to_bits(), g.map(f64::to_bits), shared.jitter.to_bits()));
            let expected = allocating::value_and_gradient(&times, &speeds, hyper)
                .map(|(l, g, j)| (l.to_bits(), g.map(f64::to_bits), j.to_bits()));
            assert_eq!(got, expected, "case {case}: {times:?} {speeds:?} {hyper:?}");
        }
    }
}
