//! The fit's search space with the signal variance profiled out.
//!
//! Why: write the covariance as `C = s (R(ell) + r I)` with `s = sigma_f^2` and the noise
//! ratio `r = sigma_n^2 / sigma_f^2`. For a fixed `(ell, r)` the log likelihood is
//! `-q / (2 s) - n ln(s) / 2 - ln|A| / 2 - n ln(2 pi) / 2` with `A = R + r I` and
//! `q = y^T A^-1 y`: unimodal in `s`, largest at `s* = q / n`. The box on `sigma_f^2` and
//! `sigma_n^2` turns into the interval `max(f_lo, n_lo / r) <= s <= min(f_hi, n_hi / r)`
//! (non-empty for `r` in `[n_lo / f_hi, n_hi / f_lo]`), and the best `s` in it is `s*`
//! clamped into it. So the three-dimensional box problem is exactly the two-dimensional
//! problem of maximising the profile `P(ln ell, ln r)`: one dimension fewer, which makes
//! a grid over the whole box cheap enough to see every basin.
//!
//! The trap is the coupled bound. Where `s` is clamped to `n_lo / r` or `n_hi / r`
//! (`sigma_n^2` on a bound, as in the first check value of the formulation), `P` keeps a
//! continuous gradient but its curvature jumps, often by orders of magnitude; optima sit
//! exactly there, on a ridge a quasi-Newton method in `(ln ell, ln r)` crawls along. So
//! the profile only finds the basins; each is polished in the original coordinates
//! ([`Profile::likelihood`]), where that ridge is a plain face of the box and the active
//! set holds it.
//!
//! Everything lives in fixed-size arrays ([`super::dense`]): an evaluation allocates
//! nothing.

use super::dense::{cholesky_with_jitter, inverse_from_cholesky, solve_lower, zero, Square};
use super::dense::{mul, mul_vec, solve_upper_transposed, Vector};
use super::fit::GpBounds;
use super::kernel::GpHyper;

/// Which bound, if any, the profiled signal variance `s` sits on: the face of the
/// three-dimensional box the point lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Face {
    /// `s = q / n`, inside every bound.
    Inside,
    /// `sigma_f^2` on its lower bound.
    SignalLow,
    /// `sigma_f^2` on its upper bound.
    SignalHigh,
    /// `sigma_n^2` on its lower bound (`s = n_lo / r`).
    NoiseLow,
    /// `sigma_n^2` on its upper bound (`s = n_hi / r`).
    NoiseHigh,
}

/// One evaluation of the profile: its value, face and hyper-parameters.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ProfilePoint {
    /// `P(ln ell, ln r)`, the log likelihood at the best `s`.
    pub(crate) value: f64,
    /// The face of the box the point lies on.
    pub(crate) face: Face,
    /// The hyper-parameters of the point, exactly on a bound where one is active.
    pub(crate) hyper: GpHyper,
}

/// The log likelihood at one point of the box, with the intermediate results its
/// derivatives reuse ([`Profile::likelihood_value`]).
pub(crate) struct LikelihoodPoint<const M: usize> {
    /// The log likelihood.
    pub(crate) value: f64,
    hyper: GpHyper,
    r_matrix: Square<M>,
    dr: Square<M>,
    c2: Square<M>,
    chol: Square<M>,
    z: Vector<M>,
}

/// A window prepared for profile evaluations, in arrays of `M` entries.
pub(crate) struct Profile<const M: usize> {
    n: usize,
    speeds: Vector<M>,
    /// Squared time differences `(t_i - t_j)^2`.
    squared_gaps: Square<M>,
    bounds: GpBounds,
    /// The box in `(ln ell, ln r)`.
    pub(crate) lower: [f64; 2],
    /// The box in `(ln ell, ln r)`.
    pub(crate) upper: [f64; 2],
}

impl<const M: usize> Profile<M> {
    /// The profile of the window `(times, speeds)` (validated, at most `M` samples) in
    /// the box `bounds` (validated).
    pub(crate) fn new(times: &[f64], speeds: &[f64], bounds: GpBounds) -> Self {
        let n = times.len();
        debug_assert!(n <= M && n == speeds.len());
        let mut profile = Profile {
            n,
            speeds: [0.0; M],
            squared_gaps: zero::<M>(),
            bounds,
            lower: [
                bounds.lengthscale.0.ln(),
                (bounds.noise_var.0 / bounds.signal_var.1).ln(),
            ],
            upper: [
                bounds.lengthscale.1.ln(),
                (bounds.noise_var.1 / bounds.signal_var.0).ln(),
            ],
        };
        profile.speeds[..n].copy_from_slice(speeds);
        for i in 0..n {
            for j in 0..n {
                let d = times[i] - times[j];
                profile.squared_gaps[i][j] = d * d;
            }
        }
        profile
    }

    /// The length scale at `ln ell = a`: a bound's exact value on a bound.
    fn lengthscale(&self, a: f64) -> f64 {
        Self::in_box(a, self.lower[0], self.upper[0], self.bounds.lengthscale)
    }

    /// The noise ratio at `ln r = b`: a bound's exact value on a bound.
    fn ratio(&self, b: f64) -> f64 {
        let lo = self.bounds.noise_var.0 / self.bounds.signal_var.1;
        let hi = self.bounds.noise_var.1 / self.bounds.signal_var.0;
        Self::in_box(b, self.lower[1], self.upper[1], (lo, hi))
    }

    /// `exp(t)` for `t` in the log box `[ln_lo, ln_hi]` of the natural box `(lo, hi)`:
    /// the bound's exact value at or beyond a bound, clamped into the box inside it.
    fn in_box(t: f64, ln_lo: f64, ln_hi: f64, (lo, hi): (f64, f64)) -> f64 {
        if t <= ln_lo {
            lo
        } else if t >= ln_hi {
            hi
        } else {
            t.exp().clamp(lo, hi)
        }
    }

    /// The normalised latent kernel `R(ell)` and its derivative in `ln ell`.
    fn kernel(&self, lengthscale: f64) -> (Square<M>, Square<M>) {
        let n = self.n;
        let inv_ell2 = 1.0 / (lengthscale * lengthscale);
        let mut r = zero::<M>();
        let mut dr = zero::<M>();
        for i in 0..n {
            r[i][i] = 1.0;
            for j in 0..i {
                let u = self.squared_gaps[i][j] * inv_ell2;
                let k = (-0.5 * u).exp();
                r[i][j] = k;
                r[j][i] = k;
                dr[i][j] = k * u;
                dr[j][i] = k * u;
            }
        }
        (r, dr)
    }

    /// `P` at `(a, b) = (ln ell, ln r)`; `None` where it cannot be evaluated (a
    /// factorisation that fails even with jitter, a non-finite number).
    #[cfg(test)]
    pub(crate) fn evaluate(&self, a: f64, b: f64) -> Option<ProfilePoint> {
        let lengthscale = self.lengthscale(a);
        let (r_matrix, _) = self.kernel(lengthscale);
        self.evaluate_with(&r_matrix, lengthscale, b)
    }

    /// As [`Profile::evaluate`], with the kernel of the point's length scale given (a grid
    /// row shares it).
    fn evaluate_with(
        &self,
        r_matrix: &Square<M>,
        lengthscale: f64,
        b: f64,
    ) -> Option<ProfilePoint> {
        let n = self.n;
        let ratio = self.ratio(b);
        let mut a_matrix = *r_matrix;
        for i in 0..n {
            a_matrix[i][i] += ratio;
        }
        let mut chol = zero::<M>();
        cholesky_with_jitter(&a_matrix, n, &mut chol)?;
        let mut z = self.speeds;
        solve_lower(&chol, n, &mut z);
        self.point(&chol, &z, ratio, lengthscale)
    }

    /// The profile point from the factor `L` of `A` and `z = L^-1 y`.
    fn point(
        &self,
        chol: &Square<M>,
        z: &Vector<M>,
        ratio: f64,
        lengthscale: f64,
    ) -> Option<ProfilePoint> {
        let n = self.n;
        let nf = n as f64;
        // q = |L^-1 y|^2, a sum of squares (as the reference computes it).
        let q: f64 = (0..n).map(|i| z[i] * z[i]).sum();
        let log_det: f64 = 2.0 * (0..n).map(|i| chol[i][i].ln()).sum::<f64>();
        let (s, face, hyper) = self.best_signal(q / nf, ratio, lengthscale);
        let value = -q / (2.0 * s)
            - 0.5 * nf * s.ln()
            - 0.5 * log_det
            - 0.5 * nf * (2.0 * std::f64::consts::PI).ln();
        value
            .is_finite()
            .then_some(ProfilePoint { value, face, hyper })
    }

    /// The log likelihood, its gradient and its Hessian in `theta = (ln ell,
    /// ln sigma_f^2, ln sigma_n^2)`: [`Profile::likelihood_value`], then
    /// [`Profile::likelihood_derivatives`]; `None` where either cannot be evaluated.
    #[cfg(test)]
    pub(crate) fn likelihood(&self, theta: &[f64; 3]) -> Option<(f64, [f64; 3], [[f64; 3]; 3])> {
        let point = self.likelihood_value(theta)?;
        let value = point.value;
        let (gradient, hessian) = self.likelihood_derivatives(&point)?;
        Some((value, gradient, hessian))
    }

    /// The log likelihood at `theta = (ln ell, ln sigma_f^2, ln sigma_n^2)` (a component
    /// on a bound of the box at the bound's exact value), with what its derivatives need;
    /// `None` where it cannot be evaluated or is not finite.
    ///
    /// Why two stages: a line search rejects most of the points it tries, and for those
    /// the value is all it needs; the derivatives cost about twice the value.
    pub(crate) fn likelihood_value(&self, theta: &[f64; 3]) -> Option<LikelihoodPoint<M>> {
        let n = self.n;
        let hyper = self.bounds.hyper_at(theta);
        let (sf2, sn2) = (hyper.signal_var, hyper.noise_var);
        let (r_matrix, dr) = self.kernel(hyper.lengthscale);
        // C_2 = sf2 R is the latent part of C.
        let mut c2 = zero::<M>();
        for i in 0..n {
            for j in 0..n {
                c2[i][j] = sf2 * r_matrix[i][j];
            }
        }
        let mut c = c2;
        for (i, row) in c.iter_mut().enumerate().take(n) {
            row[i] += sn2;
        }
        let mut chol = zero::<M>();
        cholesky_with_jitter(&c, n, &mut chol)?;
        let mut z = self.speeds;
        solve_lower(&chol, n, &mut z);
        let log_det_half: f64 = (0..n).map(|i| chol[i][i].ln()).sum();
        let value = -0.5 * (0..n).map(|i| z[i] * z[i]).sum::<f64>()
            - log_det_half
            - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln();
        value.is_finite().then_some(LikelihoodPoint {
            value,
            hyper,
            r_matrix,
            dr,
            c2,
            chol,
            z,
        })
    }

    /// The gradient and the Hessian of the log likelihood at `point`, in `theta`; `None`
    /// where one is not finite.
    ///
    /// With `C_j = dC / d theta_j`, `alpha = C^-1 y` and `W = alpha alpha^T - C^-1`:
    /// `g_j = tr(W C_j) / 2` (the reference's formula, [`super::likelihood`]) and
    /// `H_jk = tr(W C_jk) / 2 - (C_j alpha)^T C^-1 (C_k alpha) + tr(C^-1 C_j C^-1 C_k) / 2`.
    /// Here `C_1 = sigma_f^2 R u` (`u = (t_i - t_j)^2 / ell^2`), `C_2 = sigma_f^2 R`,
    /// `C_3 = sigma_n^2 I`, and of the second derivatives `C_11 = sigma_f^2 R (u^2 - 2u)`,
    /// `C_12 = C_1`, `C_22 = C_2`, `C_33 = C_3`, the others zero.
    pub(crate) fn likelihood_derivatives(
        &self,
        point: &LikelihoodPoint<M>,
    ) -> Option<([f64; 3], [[f64; 3]; 3])> {
        let n = self.n;
        let LikelihoodPoint {
            hyper,
            r_matrix,
            dr,
            c2,
            chol,
            z,
            ..
        } = point;
        let (sf2, sn2) = (hyper.signal_var, hyper.noise_var);
        let mut alpha = *z;
        solve_upper_transposed(chol, n, &mut alpha);
        let mut inverse = zero::<M>();
        inverse_from_cholesky(chol, n, &mut inverse);
        // C_1 and C_11 (C_12 = C_1).
        let inv_ell2 = 1.0 / (hyper.lengthscale * hyper.lengthscale);
        let mut c1 = zero::<M>();
        let mut c11 = zero::<M>();
        for i in 0..n {
            for j in 0..n {
                let u = self.squared_gaps[i][j] * inv_ell2;
                c1[i][j] = sf2 * dr[i][j];
                c11[i][j] = sf2 * r_matrix[i][j] * (u * u - 2.0 * u);
            }
        }
        let half_trace_w = |m: &Square<M>| {
            let mut s = 0.0;
            for i in 0..n {
                for j in 0..n {
                    s += (alpha[i] * alpha[j] - inverse[i][j]) * m[j][i];
                }
            }
            0.5 * s
        };
        let w_trace_identity: f64 = (0..n).map(|i| alpha[i] * alpha[i] - inverse[i][i]).sum();
        let gradient = [
            half_trace_w(&c1),
            half_trace_w(c2),
            0.5 * sn2 * w_trace_identity,
        ];

        // P_j = C^-1 C_j and v_j = C_j alpha (P_3 = sn2 C^-1, v_3 = sn2 alpha).
        // C_2 = C - sn2 I, so P_2 = I - P_3 and v_2 = y - v_3.
        let mut p1 = zero::<M>();
        mul(&inverse, &c1, n, &mut p1);
        let v1 = mul_vec(&c1, &alpha, n);
        let mut p3 = inverse;
        let mut v3 = alpha;
        for i in 0..n {
            v3[i] *= sn2;
            for j in 0..n {
                p3[i][j] *= sn2;
            }
        }
        let mut p2 = zero::<M>();
        let mut v2 = self.speeds;
        for i in 0..n {
            v2[i] -= v3[i];
            for j in 0..n {
                p2[i][j] = if i == j { 1.0 } else { 0.0 } - p3[i][j];
            }
        }
        let ps = [&p1, &p2, &p3];
        let vs = [&v1, &v2, &v3];
        let mut hessian = [[0.0; 3]; 3];
        for j in 0..3 {
            for k in 0..=j {
                let mut cross = 0.0;
                let mut trace_pp = 0.0;
                for a in 0..n {
                    for b in 0..n {
                        cross += vs[j][a] * inverse[a][b] * vs[k][b];
                        trace_pp += ps[j][a][b] * ps[k][b][a];
                    }
                }
                let second = match (j, k) {
                    (0, 0) => half_trace_w(&c11),
                    (1, 0) => gradient[0],
                    (1, 1) => gradient[1],
                    (2, 2) => gradient[2],
                    _ => 0.0,
                };
                hessian[j][k] = second - cross + 0.5 * trace_pp;
                hessian[k][j] = hessian[j][k];
            }
        }
        let finite = gradient.iter().all(|g| g.is_finite())
            && hessian.iter().flatten().all(|h| h.is_finite());
        finite.then_some((gradient, hessian))
    }

    /// The best signal variance for `s* = q / n` at ratio `r`: `s*` clamped into the
    /// interval the box allows, the face it lies on, and the point's hyper-parameters (a
    /// variance on its bound gets the bound's exact value).
    fn best_signal(&self, s_star: f64, ratio: f64, lengthscale: f64) -> (f64, Face, GpHyper) {
        let (f_lo, f_hi) = self.bounds.signal_var;
        let (n_lo, n_hi) = self.bounds.noise_var;
        let (noise_floor, noise_ceiling) = (n_lo / ratio, n_hi / ratio);
        let s = s_star
            .max(f_lo.max(noise_floor))
            .min(f_hi.min(noise_ceiling));
        let noise_var = if s == noise_floor {
            n_lo
        } else if s == noise_ceiling {
            n_hi
        } else {
            (s * ratio).clamp(n_lo, n_hi)
        };
        let hyper = GpHyper {
            lengthscale,
            signal_var: s.clamp(f_lo, f_hi),
            noise_var,
        };
        let face = if s == s_star {
            Face::Inside
        } else if s == noise_floor {
            Face::NoiseLow
        } else if s == noise_ceiling {
            Face::NoiseHigh
        } else if s == f_lo {
            Face::SignalLow
        } else {
            Face::SignalHigh
        };
        (s, face, hyper)
    }

    /// `P` on a grid of `rows x cols` points spanning the box (both ends included), row
    /// `i` at `ln ell = lower + i step`, column `j` at `ln r = lower + j step`; `None`
    /// where a point cannot be evaluated.
    pub(crate) fn grid<const ROWS: usize, const COLS: usize>(
        &self,
    ) -> [[Option<ProfilePoint>; COLS]; ROWS] {
        let mut values = [[None; COLS]; ROWS];
        for (i, row) in values.iter_mut().enumerate() {
            let a = self.grid_coordinate(0, i, ROWS);
            let lengthscale = self.lengthscale(a);
            let (r_matrix, _) = self.kernel(lengthscale);
            for (j, value) in row.iter_mut().enumerate() {
                let b = self.grid_coordinate(1, j, COLS);
                *value = self.evaluate_with(&r_matrix, lengthscale, b);
            }
        }
        values
    }

    /// Coordinate `axis` of grid index `k` of `count` points spanning the box.
    pub(crate) fn grid_coordinate(&self, axis: usize, k: usize, count: usize) -> f64 {
        if count < 2 || k + 1 >= count {
            return if count < 2 {
                self.lower[axis]
            } else {
                self.upper[axis]
            };
        }
        let span = self.upper[axis] - self.lower[axis];
        self.lower[axis] + span * k as f64 / (count - 1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::likelihood::value_and_gradient;

    const TIMES: [f64; 5] = [-0.4, -0.3, -0.2, -0.1, 0.0];

    #[test]
    fn profile_value_is_the_likelihood_at_its_hyper_parameters() {
        let windows = [
            [27.0, 27.0, 26.96, 26.88, 26.76],
            [20.0, 20.0, 20.0, 19.6, 19.2],
            [0.5, 0.2, 0.0, 0.0, 0.0],
        ];
        let profile_of = |speeds: &[f64; 5]| Profile::<8>::new(&TIMES, speeds, GpBounds::default());
        for speeds in &windows {
            let profile = profile_of(speeds);
            for a in [-2.3, -0.5, 0.3, 1.2, 2.3] {
                for b in [-21.0, -15.0, -8.0, -3.0, 0.0, 4.0] {
                    let p = profile.evaluate(a, b).unwrap();
                    let (l, _) = value_and_gradient(&TIMES, speeds, p.hyper).unwrap();
                    // Where r is tiny, A = R + r I has a condition number near 1e9: the two
                    // formulations' round-off then differs by up to ~1e-7 relative.
                    assert!(
                        (p.value - l).abs() <= 1e-6 * l.abs().max(1.0),
                        "{speeds:?} at ({a}, {b}): profile {} likelihood {l}",
                        p.value
                    );
                    let b_box = GpBounds::default();
                    assert_eq!(b_box.clamp(p.hyper), p.hyper, "inside the box");
                    // No signal variance in the box does better at this (ell, r).
                    for f in [0.9, 0.99, 1.01, 1.1] {
                        let h = GpHyper {
                            lengthscale: p.hyper.lengthscale,
                            signal_var: p.hyper.signal_var * f,
                            noise_var: p.hyper.noise_var * f,
                        };
                        if b_box.clamp(h) == h {
                            let (lf, _) = value_and_gradient(&TIMES, speeds, h).unwrap();
                            assert!(lf <= p.value + 1e-9 * l.abs().max(1.0));
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn likelihood_matches_the_reference_and_its_hessian_the_gradient_differences() {
        let windows = [
            [27.0, 27.0, 26.96, 26.88, 26.76],
            [20.0, 20.0, 20.0, 19.6, 19.2],
            [1.0, -0.5, 0.3, 0.2, -1.0],
        ];
        let thetas = [
            [0.0, 100f64.ln(), 1e-2f64.ln()],
            [0.12f64.ln(), 0.0, 1e-3f64.ln()],
            [3.5f64.ln(), 306f64.ln(), 1e-4f64.ln()],
            [-0.7, 3.0, -1.0],
        ];
        let h = 1e-5;
        for speeds in &windows {
            let profile = Profile::<8>::new(&TIMES, speeds, GpBounds::default());
            for theta in thetas {
                let (l, g, hess) = profile.likelihood(&theta).unwrap();
                let (l_ref, g_ref) =
                    value_and_gradient(&TIMES, speeds, GpHyper::from_theta(theta)).unwrap();
                assert!((l - l_ref).abs() <= 1e-9 * l_ref.abs().max(1.0));
                for j in 0..3 {
                    assert!(
                        (g[j] - g_ref[j]).abs() <= 1e-7 * (1.0 + g_ref[j].abs()),
                        "gradient {j}"
                    );
                    let mut plus = theta;
                    let mut minus = theta;
                    plus[j] += h;
                    minus[j] -= h;
                    let gp = profile.likelihood(&plus).unwrap().1;
                    let gm = profile.likelihood(&minus).unwrap().1;
                    for k in 0..3 {
                        let fd = (gp[k] - gm[k]) / (2.0 * h);
                        // Where C is ill-conditioned (sigma_n^2 / sigma_f^2 ~ 1e-6) the differenced gradient
                        // carries ~1e-3 relative noise.
                        let tol = 5e-3 * (1.0 + hess[j][k].abs());
                        assert!(
                            (fd - hess[j][k]).abs() <= tol,
                            "{speeds:?} {theta:?} H[{j}][{k}] analytic {} fd {fd}",
                            hess[j][k]
                        );
                    }
                }
            }
        }
    }
}
