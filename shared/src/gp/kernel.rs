//! The covariance function: squared exponential plus white noise.
//!
//! `k(s, s') = sigma_f^2 exp(-(s - s')^2 / (2 ell^2)) + sigma_n^2 delta(s, s')`.
//!
//! The optimiser works in `theta = (ln ell, ln sigma_f^2, ln sigma_n^2)`, where all three
//! parameters are positive by construction and the likelihood is far better scaled; the
//! derivatives of the kernel are therefore given with respect to `theta`, in which form
//! they are also the simplest (no division by the parameter itself).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::GpError;

/// Hyper-parameters of the squared-exponential kernel plus white noise.
///
/// `lengthscale` is `ell` in seconds, `signal_var` is `sigma_f^2` in (m/s)^2 and
/// `noise_var` is `sigma_n^2` in (m/s)^2. All three must be finite and strictly positive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpHyper {
    /// Length scale `ell` (s).
    pub lengthscale: f64,
    /// Signal variance `sigma_f^2` ((m/s)^2).
    pub signal_var: f64,
    /// Noise variance `sigma_n^2` ((m/s)^2).
    pub noise_var: f64,
}

impl GpHyper {
    /// The log-space coordinates `theta = (ln ell, ln sigma_f^2, ln sigma_n^2)`.
    pub fn to_theta(self) -> [f64; 3] {
        [
            self.lengthscale.ln(),
            self.signal_var.ln(),
            self.noise_var.ln(),
        ]
    }

    /// The hyper-parameters at log-space coordinates `theta` (the inverse of
    /// [`GpHyper::to_theta`]).
    pub fn from_theta(theta: [f64; 3]) -> Self {
        GpHyper {
            lengthscale: theta[0].exp(),
            signal_var: theta[1].exp(),
            noise_var: theta[2].exp(),
        }
    }

    /// Checks that every hyper-parameter is finite and strictly positive.
    pub fn validate(self) -> Result<(), GpError> {
        for (value, what) in [
            (self.lengthscale, "lengthscale"),
            (self.signal_var, "signal_var"),
            (self.noise_var, "noise_var"),
        ] {
            if !value.is_finite() {
                return Err(GpError::NonFinite { what });
            }
            if value <= 0.0 {
                return Err(GpError::NotPositive { what });
            }
        }
        Ok(())
    }

    /// The noise-free (latent) covariance `sigma_f^2 exp(-(a - b)^2 / (2 ell^2))`.
    pub fn latent_covariance(self, a: f64, b: f64) -> f64 {
        let r = (a - b) / self.lengthscale;
        self.signal_var * (-0.5 * r * r).exp()
    }
}

/// The latent covariance `K` of the samples into `out` (`n x n`, `n` samples).
///
/// Each pair is evaluated once: the kernel is symmetric to the last bit, since
/// `a - b = -(b - a)` exactly and the sign goes in the square, so the upper triangle is a
/// copy of the lower one.
pub(crate) fn fill_latent(times: &[f64], hyper: GpHyper, out: &mut DMatrix<f64>) {
    let n = times.len();
    debug_assert_eq!(out.shape(), (n, n), "a buffer for {n} samples");
    for j in 0..n {
        for i in j..n {
            let k = hyper.latent_covariance(times[i], times[j]);
            out[(i, j)] = k;
            out[(j, i)] = k;
        }
    }
}

/// The covariance matrix of the noisy observations, `K + sigma_n^2 I` (tests; the
/// likelihood fills its own buffers).
#[cfg(test)]
pub(crate) fn noisy_gram(times: &[f64], hyper: GpHyper) -> DMatrix<f64> {
    let mut gram = DMatrix::zeros(times.len(), times.len());
    fill_latent(times, hyper, &mut gram);
    for i in 0..times.len() {
        gram[(i, i)] += hyper.noise_var;
    }
    gram
}

/// The derivatives of `K + sigma_n^2 I` with respect to `theta`, in order
/// `(ln ell, ln sigma_f^2, ln sigma_n^2)`:
///
/// - `d/d ln ell      = k_f(s, s') (s - s')^2 / ell^2`,
/// - `d/d ln sigma_f^2 = k_f(s, s')`,
/// - `d/d ln sigma_n^2 = sigma_n^2 I`,
///
/// where `k_f` is the latent (noise-free) part of the kernel (tests; the likelihood uses
/// [`fill_theta_derivatives`]).
#[cfg(test)]
pub(crate) fn gram_theta_derivatives(times: &[f64], hyper: GpHyper) -> [DMatrix<f64>; 3] {
    let n = times.len();
    let mut latent = DMatrix::zeros(n, n);
    fill_latent(times, hyper, &mut latent);
    let mut out = [DMatrix::zeros(n, n), DMatrix::zeros(n, n)];
    fill_theta_derivatives(times, hyper, &latent, &mut out);
    let [d_ell, d_signal] = out;
    let d_noise = DMatrix::from_diagonal_element(n, n, hyper.noise_var);
    [d_ell, d_signal, d_noise]
}

/// The first two derivatives of `K + sigma_n^2 I` in `theta` (in `ln ell` and in
/// `ln sigma_f^2`; the third is `sigma_n^2 I`) into `out` (both `n x n`, `n` samples),
/// from the latent covariance `latent` of the same samples (see [`fill_latent`]).
pub(crate) fn fill_theta_derivatives(
    times: &[f64],
    hyper: GpHyper,
    latent: &DMatrix<f64>,
    out: &mut [DMatrix<f64>; 2],
) {
    let n = times.len();
    debug_assert!(
        out.iter().all(|d| d.shape() == (n, n)),
        "buffers for {n} samples"
    );
    let [d_ell, d_signal] = out;
    let inv_ell2 = 1.0 / (hyper.lengthscale * hyper.lengthscale);
    for j in 0..n {
        for i in 0..n {
            let d = times[i] - times[j];
            d_ell[(i, j)] = latent[(i, j)] * d * d * inv_ell2;
        }
    }
    d_signal.copy_from(latent);
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: GpHyper = GpHyper {
        lengthscale: 0.7,
        signal_var: 3.0,
        noise_var: 0.01,
    };

    #[test]
    fn gp_kernel_theta_round_trip() {
        let back = GpHyper::from_theta(H.to_theta());
        assert!((back.lengthscale - H.lengthscale).abs() < 1e-15);
        assert!((back.signal_var - H.signal_var).abs() < 1e-14);
        assert!((back.noise_var - H.noise_var).abs() < 1e-17);
    }

    #[test]
    fn gp_kernel_values_and_noise_on_diagonal_only() {
        let t = [0.0, 0.7];
        let k = noisy_gram(&t, H);
        assert!((k[(0, 0)] - 3.01).abs() < 1e-15);
        assert!((k[(0, 1)] - 3.0 * (-0.5f64).exp()).abs() < 1e-15);
        assert_eq!(k[(0, 1)], k[(1, 0)]);
    }

    #[test]
    fn gp_kernel_latent_fill_is_every_pair_bit_for_bit() {
        let t = [-4.0, -0.37, -0.3, -0.1, 0.0, 0.013, 2.5];
        let mut k = DMatrix::zeros(t.len(), t.len());
        fill_latent(&t, H, &mut k);
        for (i, &a) in t.iter().enumerate() {
            for (j, &b) in t.iter().enumerate() {
                assert_eq!(k[(i, j)].to_bits(), H.latent_covariance(a, b).to_bits());
            }
        }
    }

    #[test]
    fn gp_kernel_derivatives_match_finite_differences() {
        let t = [-0.4, -0.3, -0.1, 0.0];
        let d = gram_theta_derivatives(&t, H);
        let theta = H.to_theta();
        let h = 1e-6;
        for (j, dj) in d.iter().enumerate() {
            let mut tp = theta;
            let mut tm = theta;
            tp[j] += h;
            tm[j] -= h;
            let fd = (noisy_gram(&t, GpHyper::from_theta(tp))
                - noisy_gram(&t, GpHyper::from_theta(tm)))
                / (2.0 * h);
            assert!((fd - dj).amax() < 1e-7, "theta[{j}]");
        }
    }

    #[test]
    fn gp_kernel_validate_rejects_bad_values() {
        let mut h = H;
        h.lengthscale = f64::NAN;
        assert!(matches!(h.validate(), Err(GpError::NonFinite { .. })));
        let mut h = H;
        h.noise_var = 0.0;
        assert!(matches!(h.validate(), Err(GpError::NotPositive { .. })));
        assert!(H.validate().is_ok());
    }
}
