//! The hyper-parameter fit: the spec's fixed multi-start, best kept.
//!
//! On five-point windows that bend, the log marginal likelihood has several local optima
//! (typically a long-lengthscale smooth explanation and a short-lengthscale one with more
//! noise). A local optimiser alone would make the answer depend on its start and its
//! path; the spec therefore fixes 33 starts and the tie rule (best likelihood, earliest
//! start within 1e-9), so that any two implementations that converge from each start land
//! on the same optimum.
//!
//! Each start is clamped into the box and optimised in log space by
//! [`super::optimizer::minimize_in_box`] on the negative likelihood. Points on a bound
//! are evaluated at the bound's exact value (not `exp(ln(bound))`), so a fit reports
//! `sigma_n^2 = 1e-6` exactly when it sits on that bound.

use serde::{Deserialize, Serialize};

use super::evaluation::Evaluation;
use super::kernel::GpHyper;
use super::likelihood::value_and_gradient_in;
use super::optimizer::{minimize_in_box, QuasiNewtonOptions};
use super::posterior::{validate_data, GpPosterior};
use super::search::fit_profiled;
use super::GpError;

/// Box of the hyper-parameter search, in natural units, as `(lower, upper)` pairs
/// (defaults = spec: ell in [0.1, 10] s, sigma_f^2 in [1e-2, 2e3] (m/s)^2, sigma_n^2 in
/// [1e-6, 1] (m/s)^2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpBounds {
    /// Bounds on the length scale `ell` (s).
    pub lengthscale: (f64, f64),
    /// Bounds on the signal variance `sigma_f^2` ((m/s)^2).
    pub signal_var: (f64, f64),
    /// Bounds on the noise variance `sigma_n^2` ((m/s)^2).
    pub noise_var: (f64, f64),
}

impl Default for GpBounds {
    /// The spec's box (formulation, section 4).
    fn default() -> Self {
        GpBounds {
            lengthscale: (0.1, 10.0),
            signal_var: (1e-2, 2e3),
            noise_var: (1e-6, 1.0),
        }
    }
}

impl GpBounds {
    /// Checks that every bound is finite and strictly positive, with lower <= upper.
    pub fn validate(&self) -> Result<(), GpError> {
        for ((lo, hi), what) in self.pairs() {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return Err(GpError::InvalidBounds { what });
            }
        }
        Ok(())
    }

    /// `hyper` with each component clamped into its bounds (never panics: a NaN
    /// component becomes its lower bound; with invalid bounds the result is unspecified,
    /// so check [`GpBounds::validate`] first).
    pub fn clamp(&self, hyper: GpHyper) -> GpHyper {
        let clamp = |v: f64, (lo, hi): (f64, f64)| v.max(lo).min(hi);
        GpHyper {
            lengthscale: clamp(hyper.lengthscale, self.lengthscale),
            signal_var: clamp(hyper.signal_var, self.signal_var),
            noise_var: clamp(hyper.noise_var, self.noise_var),
        }
    }

    fn pairs(&self) -> [((f64, f64), &'static str); 3] {
        [
            (self.lengthscale, "lengthscale"),
            (self.signal_var, "signal_var"),
            (self.noise_var, "noise_var"),
        ]
    }

    /// The box in `theta = ln(...)` coordinates.
    pub(crate) fn log_box(&self) -> ([f64; 3], [f64; 3]) {
        let [l, s, n] = self.pairs().map(|(pair, _)| pair);
        (
            [l.0.ln(), s.0.ln(), n.0.ln()],
            [l.1.ln(), s.1.ln(), n.1.ln()],
        )
    }

    /// The hyper-parameters at `theta`, with components on a bound mapped to the bound's
    /// exact natural value.
    pub(crate) fn hyper_at(&self, theta: &[f64; 3]) -> GpHyper {
        let (lo, hi) = self.log_box();
        let pairs = self.pairs().map(|(pair, _)| pair);
        let component = |i: usize| {
            if theta[i] <= lo[i] {
                pairs[i].0
            } else if theta[i] >= hi[i] {
                pairs[i].1
            } else {
                theta[i].exp()
            }
        };
        GpHyper {
            lengthscale: component(0),
            signal_var: component(1),
            noise_var: component(2),
        }
    }
}

/// Options of the fit: the bounds, the optimiser's gradient tolerance and iteration cap
/// (per start). The start list is the spec's fixed one ([`default_starts`]) for [`fit`];
/// [`fit_with_starts`] takes another.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GpFitOptions {
    /// The hyper-parameter box.
    pub bounds: GpBounds,
    /// Stop a start when the projected gradient of the log likelihood in `theta` has
    /// inf-norm at most this.
    pub gradient_tolerance: f64,
    /// Maximum accepted quasi-Newton steps per start.
    pub max_iterations: usize,
}

impl Default for GpFitOptions {
    /// Spec bounds, gradient tolerance 1e-9, at most 500 steps per start (convergence
    /// takes tens).
    fn default() -> Self {
        GpFitOptions {
            bounds: GpBounds::default(),
            gradient_tolerance: 1e-9,
            max_iterations: 500,
        }
    }
}

/// The spec's fixed list of starts, in order: (1, 100, 1e-2) then every combination of
/// ell in {0.1, 0.5, 2, 10}, sigma_f^2 in {1e-2, 1, 1e2, 2e3}, sigma_n^2 in {1e-6, 1e-3}
/// (ell slowest, sigma_n^2 fastest): 33 starts.
pub fn default_starts() -> Vec<GpHyper> {
    let mut starts = vec![GpHyper {
        lengthscale: 1.0,
        signal_var: 100.0,
        noise_var: 1e-2,
    }];
    for lengthscale in [0.1, 0.5, 2.0, 10.0] {
        for signal_var in [1e-2, 1.0, 1e2, 2e3] {
            for noise_var in [1e-6, 1e-3] {
                starts.push(GpHyper {
                    lengthscale,
                    signal_var,
                    noise_var,
                });
            }
        }
    }
    starts
}

/// The result of a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct GpFit {
    /// The fitted hyper-parameters.
    pub hyper: GpHyper,
    /// The log marginal likelihood at `hyper` (natural log, constants included).
    pub log_marginal_likelihood: f64,
    /// The posterior at `hyper`.
    pub posterior: GpPosterior,
    /// Index (in the start list) of the start that gave the kept optimum; `None` for the
    /// profiled search of [`fit`], which has no start list.
    pub start_index: Option<usize>,
}

/// Fits the hyper-parameters by maximum marginal likelihood: a grid over the box with
/// the signal variance profiled out, its best local maxima polished by a bounded Newton
/// method (the formulation's section 4 in `docs/formulation.md` gives the details).
///
/// The result reaches at least the likelihood of [`fit_reference`] (the spec's 33
/// starts) within `1e-6 max(1, |L|)`, hence at least the likelihood at every start; it is
/// a pure function of the window and the options. Windows of more than sixteen samples
/// take [`fit_reference`]. Errors as [`fit_reference`].
pub fn fit(times: &[f64], speeds: &[f64], options: &GpFitOptions) -> Result<GpFit, GpError> {
    validate_fit_input(times, speeds, options)?;
    let Some(hyper) = fit_profiled(times, speeds, options) else {
        return fit_reference(times, speeds, options);
    };
    match GpPosterior::new(times, speeds, hyper) {
        Ok(posterior) => Ok(GpFit {
            hyper,
            log_marginal_likelihood: posterior.log_marginal_likelihood(),
            posterior,
            start_index: None,
        }),
        Err(_) => fit_reference(times, speeds, options),
    }
}

/// The spec's fit, kept as the reference the fast [`fit`] is checked against: the
/// bounded quasi-Newton method from every start of [`default_starts`], the best kept,
/// the earliest on a tie within 1e-9.
///
/// The returned likelihood is at least the likelihood at every start (clamped into the
/// box). Errors: those of [`GpPosterior::new`] on the data, [`GpError::InvalidBounds`],
/// [`GpError::InvalidOptions`], and [`GpError::NoValidStart`] if no start can be evaluated.
pub fn fit_reference(
    times: &[f64],
    speeds: &[f64],
    options: &GpFitOptions,
) -> Result<GpFit, GpError> {
    fit_with_starts(times, speeds, options, &default_starts())
}

/// Checks the window and the options of a fit.
fn validate_fit_input(
    times: &[f64],
    speeds: &[f64],
    options: &GpFitOptions,
) -> Result<(), GpError> {
    validate_data(times, speeds)?;
    options.bounds.validate()?;
    if options.gradient_tolerance.is_nan() || options.gradient_tolerance < 0.0 {
        return Err(GpError::InvalidOptions {
            what: "gradient_tolerance",
        });
    }
    Ok(())
}

/// Absolute likelihood difference within which two optima tie (the earlier start wins).
const TIE_TOLERANCE: f64 = 1e-9;

/// As [`fit_reference`], from the given starts (each clamped into the box) instead of the
/// spec's.
pub fn fit_with_starts(
    times: &[f64],
    speeds: &[f64],
    options: &GpFitOptions,
    starts: &[GpHyper],
) -> Result<GpFit, GpError> {
    validate_fit_input(times, speeds, options)?;
    if starts.is_empty() {
        return Err(GpError::InvalidOptions { what: "starts" });
    }
    for start in starts {
        start.validate()?;
    }
    let bounds = options.bounds;
    let (lower, upper) = bounds.log_box();
    let qn = QuasiNewtonOptions {
        gradient_tolerance: options.gradient_tolerance,
        max_iterations: options.max_iterations,
    };
    // The optimiser minimises the negative log likelihood. One set of buffers serves
    // every evaluation of every start.
    let mut evaluation = Evaluation::default();
    let mut objective = |theta: &[f64; 3]| {
        value_and_gradient_in(&mut evaluation, times, speeds, bounds.hyper_at(theta))
            .ok()
            .map(|(l, g)| (-l, [-g[0], -g[1], -g[2]]))
    };

    let mut best: Option<(usize, GpHyper, f64)> = None;
    for (index, start) in starts.iter().enumerate() {
        let theta0 = bounds.clamp(*start).to_theta();
        let Some(result) = minimize_in_box(&mut objective, theta0, lower, upper, &qn) else {
            continue;
        };
        let lml = -result.value;
        let better = match best {
            None => true,
            Some((_, _, best_lml)) => lml > best_lml + TIE_TOLERANCE,
        };
        if better {
            best = Some((index, bounds.hyper_at(&result.x), lml));
        }
    }
    let (start_index, hyper, _) = best.ok_or(GpError::NoValidStart)?;
    let posterior = GpPosterior::new(times, speeds, hyper)?;
    Ok(GpFit {
        hyper,
        log_marginal_likelihood: posterior.log_marginal_likelihood(),
        posterior,
        start_index: Some(start_index),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::likelihood::value_and_gradient;

    const TIMES: [f64; 5] = [-0.4, -0.3, -0.2, -0.1, 0.0];

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn gp_fit_default_starts_are_the_spec_list() {
        let s = default_starts();
        assert_eq!(s.len(), 33);
        assert_eq!(
            s[0],
            GpHyper {
                lengthscale: 1.0,
                signal_var: 100.0,
                noise_var: 1e-2
            }
        );
        assert_eq!(
            s[1],
            GpHyper {
                lengthscale: 0.1,
                signal_var: 1e-2,
                noise_var: 1e-6
            }
        );
        assert_eq!(
            s[2],
            GpHyper {
                lengthscale: 0.1,
                signal_var: 1e-2,
                noise_var: 1e-3
            }
        );
        assert_eq!(
            s[3],
            GpHyper {
                lengthscale: 0.1,
                signal_var: 1.0,
                noise_var: 1e-6
            }
        );
        assert_eq!(
            s[9],
            GpHyper {
                lengthscale: 0.5,
                signal_var: 1e-2,
                noise_var: 1e-6
            }
        );
        assert_eq!(
            s[32],
            GpHyper {
                lengthscale: 10.0,
                signal_var: 2e3,
                noise_var: 1e-3
            }
        );
        let b = GpBounds::default();
        assert!(
            s.iter().all(|h| b.clamp(*h) == *h),
            "every start lies in the spec box"
        );
    }

    /// `got` agrees with a check value printed as `want` with last digit `unit`: within
    /// 1e-5 relative, or within half a unit of the printed last digit, whichever is looser.
    fn assert_check(name: &str, got: f64, want: f64, unit: f64) {
        let tol = (1e-5 * want.abs()).max(0.5 * unit);
        assert!(
            (got - want).abs() <= tol,
            "{name}: got {got}, check value {want} (tolerance {tol:e})"
        );
    }

    fn check_fit(speeds: [f64; 5], hyper: [f64; 3], lml: f64, mean: [f64; 2], std: [f64; 2]) {
        let f = fit(&TIMES, &speeds, &GpFitOptions::default()).unwrap();
        let (m05, s05) = f.posterior.predict(0.5);
        let (m10, s10) = f.posterior.predict(1.0);
        eprintln!(
            "{speeds:?}: {:?} lml {:.9} start {:?} mean {m05:.7} / {m10:.7} std {s05:.7} / {s10:.7}",
            f.hyper, f.log_marginal_likelihood, f.start_index
        );
        let h = [f.hyper.lengthscale, f.hyper.signal_var, f.hyper.noise_var];
        for (name, (got, want)) in ["ell", "sigma_f^2", "sigma_n^2"]
            .iter()
            .zip(h.iter().zip(hyper))
        {
            assert!(
                rel(*got, want) < 1e-3,
                "{name}: got {got}, check value {want}"
            );
        }
        assert!(
            (f.log_marginal_likelihood - lml).abs() <= 1e-6,
            "lml {}",
            f.log_marginal_likelihood
        );
        assert_check("mean +0.5 s", m05, mean[0], 1e-4);
        assert_check("mean +1.0 s", m10, mean[1], 1e-4);
        assert_check("std +0.5 s", s05, std[0], 1e-5);
        assert_check("std +1.0 s", s10, std[1], 1e-5);
        assert_eq!(f.posterior.jitter(), 0.0);
    }

    #[test]
    fn gp_fit_check_value_gentle_deceleration() {
        check_fit(
            [27.0, 27.0, 26.96, 26.88, 26.76],
            [3.5395, 306.01, 1e-6],
            6.612171,
            [25.5785, 23.5042],
            [0.04508, 0.22615],
        );
        // The noise sits exactly on its lower bound.
        let f = fit(
            &TIMES,
            &[27.0, 27.0, 26.96, 26.88, 26.76],
            &GpFitOptions::default(),
        )
        .unwrap();
        assert_eq!(f.hyper.noise_var, 1e-6);
    }

    #[test]
    fn gp_fit_check_value_braking_bend() {
        check_fit(
            [20.0, 20.0, 20.0, 19.6, 19.2],
            [1.4431, 174.39, 0.0044475],
            -4.402967,
            [15.0079, 8.9947],
            [0.88019, 2.87964],
        );
    }

    #[test]
    fn gp_fit_beats_every_start() {
        let windows = [
            [27.0, 27.0, 26.96, 26.88, 26.76],
            [20.0, 20.0, 20.0, 19.6, 19.2],
            [27.0, 27.0, 27.0, 26.8, 26.4],
            [27.0; 5],
            [10.0, 10.3, 10.5, 10.6, 10.6],
            [0.5, 0.2, 0.0, 0.0, 0.0],
        ];
        for speeds in &windows {
            let f = fit(&TIMES, speeds, &GpFitOptions::default()).unwrap();
            for (k, start) in default_starts().iter().enumerate() {
                let l = GpPosterior::new(&TIMES, speeds, *start)
                    .unwrap()
                    .log_marginal_likelihood();
                assert!(
                    f.log_marginal_likelihood >= l - 1e-9 * l.abs().max(1.0),
                    "{speeds:?}: fit {} < start {k} {l}",
                    f.log_marginal_likelihood
                );
            }
            // The optimum is a stationary point of the box problem.
            let (_, g) = log_marginal_likelihood_and_gradient_at(&TIMES, speeds, f.hyper);
            let b = GpBounds::default();
            for (i, ((lo, hi), _)) in b.pairs().iter().enumerate() {
                let v = [f.hyper.lengthscale, f.hyper.signal_var, f.hyper.noise_var][i];
                let at_lo = v <= *lo && g[i] < 0.0;
                let at_hi = v >= *hi && g[i] > 0.0;
                assert!(
                    at_lo || at_hi || g[i].abs() < 1e-4,
                    "{speeds:?}: gradient {g:?} at {:?}",
                    f.hyper
                );
            }
        }
    }

    fn log_marginal_likelihood_and_gradient_at(
        t: &[f64],
        v: &[f64],
        h: GpHyper,
    ) -> (f64, [f64; 3]) {
        value_and_gradient(t, v, h).unwrap()
    }

    #[test]
    fn gp_fit_constant_window() {
        let f = fit(&TIMES, &[27.0; 5], &GpFitOptions::default()).unwrap();
        assert!(f.log_marginal_likelihood.is_finite());
        let (m, s) = f.posterior.predict(1.0);
        assert!(m.is_finite() && s.is_finite());
        assert!((m - 27.0).abs() < 0.05, "mean {m} at +1 s");
    }

    #[test]
    fn gp_fit_braking_onset_extrapolates_deceleration() {
        let speeds = [27.0, 27.0, 27.0, 26.8, 26.4];
        let f = fit(&TIMES, &speeds, &GpFitOptions::default()).unwrap();
        let (m05, _) = f.posterior.predict(0.5);
        assert!(
            m05 < 26.4,
            "mean at +0.5 s {m05} must be below the last sample"
        );
        let (m0, _) = f.posterior.predict(0.0);
        assert!(m05 < m0);
    }

    #[test]
    fn gp_fit_errors_instead_of_panics() {
        let o = GpFitOptions::default();
        assert_eq!(fit(&[], &[], &o).unwrap_err(), GpError::EmptyData);
        assert_eq!(
            fit(&TIMES, &[1.0; 3], &o).unwrap_err(),
            GpError::LengthMismatch {
                times: 5,
                speeds: 3
            }
        );
        assert!(matches!(
            fit(&TIMES, &[1.0, 2.0, f64::NAN, 1.0, 1.0], &o),
            Err(GpError::NonFinite { .. })
        ));
        assert!(matches!(
            fit(&[f64::NAN; 5], &[1.0; 5], &o),
            Err(GpError::NonFinite { .. })
        ));
        let mut bad = o;
        bad.bounds.noise_var = (1.0, 1e-6);
        assert!(matches!(
            fit(&TIMES, &[1.0; 5], &bad),
            Err(GpError::InvalidBounds { .. })
        ));
        bad.bounds.noise_var = (0.0, 1.0);
        assert!(matches!(
            fit(&TIMES, &[1.0; 5], &bad),
            Err(GpError::InvalidBounds { .. })
        ));
        let mut bad = o;
        bad.gradient_tolerance = f64::NAN;
        assert!(matches!(
            fit(&TIMES, &[1.0; 5], &bad),
            Err(GpError::InvalidOptions { .. })
        ));
        assert!(matches!(
            fit_with_starts(&TIMES, &[1.0; 5], &o, &[]),
            Err(GpError::InvalidOptions { .. })
        ));
        // Huge speeds overflow the likelihood everywhere: an error, not a panic.
        assert!(fit(&TIMES, &[1e300; 5], &o).is_err());
        // A single sample and duplicated times still fit.
        assert!(fit(&[0.0], &[5.0], &o).is_ok());
        assert!(fit(&[0.0, 0.0, 0.0], &[5.0, 5.1, 4.9], &o).is_ok());
    }

    #[test]
    fn gp_fit_is_deterministic() {
        let speeds = [20.0, 20.0, 20.0, 19.6, 19.2];
        let a = fit(&TIMES, &speeds, &GpFitOptions::default()).unwrap();
        let b = fit(&TIMES, &speeds, &GpFitOptions::default()).unwrap();
        assert_eq!(a.hyper.lengthscale.to_bits(), b.hyper.lengthscale.to_bits());
        assert_eq!(a.hyper.signal_var.to_bits(), b.hyper.signal_var.to_bits());
        assert_eq!(a.hyper.noise_var.to_bits(), b.hyper.noise_var.to_bits());
        assert_eq!(
            a.log_marginal_likelihood.to_bits(),
            b.log_marginal_likelihood.to_bits()
        );
        assert_eq!(a.start_index, b.start_index);
        for t in [0.5, 1.0] {
            let (ma, sa) = a.posterior.predict(t);
            let (mb, sb) = b.posterior.predict(t);
            assert_eq!((ma.to_bits(), sa.to_bits()), (mb.to_bits(), sb.to_bits()));
        }
        // The receiver rebuilds the same posterior from the hyper-parameters and samples.
        let rebuilt = GpPosterior::new(a.posterior.times(), a.posterior.speeds(), a.hyper).unwrap();
        assert_eq!(rebuilt, a.posterior);
    }

    #[test]
    fn gp_fit_timing_report() {
        // Not a timed assertion: prints a rough figure (run with --nocapture).
        let speeds = [20.0, 20.0, 20.0, 19.6, 19.2];
        let n = 20;
        let start = std::time::Instant::now();
        let mut acc = 0.0;
        for _ in 0..n {
            acc += fit(&TIMES, &speeds, &GpFitOptions::default())
                .unwrap()
                .log_marginal_likelihood;
        }
        let per_fit = start.elapsed() / n;
        assert!(acc.is_finite());
        eprintln!("one fit: {per_fit:?}");
    }
}
