//! A bounded quasi-Newton minimiser: projected BFGS with an active set.
//!
//! The GP fit has three variables in a box, so the limited-memory part of L-BFGS-B buys
//! nothing; what matters is its treatment of the bounds, reproduced here:
//!
//! - **Active set.** A variable sitting on a bound whose gradient points out of the box is
//!   held; the others are free.
//! - **Step.** A BFGS approximation `B` of the Hessian (full, `N x N`) gives the
//!   quasi-Newton step in the free subspace, `B_ff d_f = -g_f`, `d_held = 0`.
//! - **Line search.** Projected backtracking: `x(a) = P(x + a d)` for `a = 1, 1/2, ...`,
//!   accepted on the Armijo condition `f(x(a)) <= f(x) + c1 g . (x(a) - x)`. A trial point
//!   where the objective cannot be evaluated counts as a failed trial.
//! - **Fallback.** If the quasi-Newton step yields no acceptable point, `B` is reset and
//!   the (scaled) projected steepest descent is tried; if that fails too, no progress is
//!   possible and the current point is returned.
//! - **Stop** when the projected gradient `P(x - g) - x` has inf-norm at most the
//!   tolerance, when no progress is possible (no acceptable step, or a step that changes
//!   the value by no more than round-off), or at the iteration cap.
//!
//! The method is monotone: the returned value is never above the value at the
//! (projected) start, which is what lets the fit promise a likelihood at least that of
//! every start. It is deterministic: no randomness, fixed iteration order.

// Index loops are the clearest way to write the small dense linear algebra below.
#![allow(clippy::needless_range_loop)]

/// Why the minimiser stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The projected gradient's inf-norm reached the tolerance.
    GradientTolerance,
    /// No step decreased the objective beyond round-off.
    NoProgress,
    /// The iteration cap was reached.
    IterationLimit,
}

/// Settings of [`minimize_in_box`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuasiNewtonOptions {
    /// Stop when the projected gradient's inf-norm is at most this.
    pub gradient_tolerance: f64,
    /// Maximum number of accepted steps.
    pub max_iterations: usize,
}

/// The result of [`minimize_in_box`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxMinimum<const N: usize> {
    /// The final point (inside the box).
    pub x: [f64; N],
    /// The objective at `x`.
    pub value: f64,
    /// The gradient at `x`.
    pub gradient: [f64; N],
    /// Accepted steps taken.
    pub iterations: usize,
    /// Objective evaluations made (including the start).
    pub evaluations: usize,
    /// Why the minimiser stopped.
    pub termination: Termination,
}

/// Armijo constant of the line search.
const ARMIJO_C1: f64 = 1e-4;
/// Halvings of the step before a line search gives up.
pub(super) const MAX_HALVINGS: usize = 60;
/// A step whose relative decrease is below this is round-off: no progress.
pub(super) const RELATIVE_DECREASE_FLOOR: f64 = 4.0 * f64::EPSILON;

/// Minimises `f` over the box `[lower, upper]` from `x0` (projected into the box first).
///
/// `f` returns the value and gradient, or `None` where it cannot be evaluated (such a
/// point is treated as infinitely bad). Returns `None` only if `f` fails at the projected
/// start or the box is empty. Deterministic and monotone.
pub fn minimize_in_box<const N: usize, F>(
    mut f: F,
    x0: [f64; N],
    lower: [f64; N],
    upper: [f64; N],
    options: &QuasiNewtonOptions,
) -> Option<BoxMinimum<N>>
where
    F: FnMut(&[f64; N]) -> Option<(f64, [f64; N])>,
{
    let project = |x: [f64; N]| project_into(x, &lower, &upper);
    let mut x = start_in_box(x0, &lower, &upper)?;
    let (mut fx, mut g) = evaluate(&mut f, &x)?;
    let mut evaluations = 1;
    let mut b = identity::<N>();
    let mut b_is_identity = true;
    let mut iterations = 0;

    let finish = |x, value, gradient, iterations, evaluations, termination| BoxMinimum {
        x,
        value,
        gradient,
        iterations,
        evaluations,
        termination,
    };

    loop {
        let (pg_norm, free) = projected_gradient(&x, &g, &lower, &upper);
        if pg_norm <= options.gradient_tolerance {
            return Some(finish(
                x,
                fx,
                g,
                iterations,
                evaluations,
                Termination::GradientTolerance,
            ));
        }
        if iterations >= options.max_iterations {
            return Some(finish(
                x,
                fx,
                g,
                iterations,
                evaluations,
                Termination::IterationLimit,
            ));
        }

        // Quasi-Newton direction in the free subspace; steepest descent if B is reset.
        let mut accepted = None;
        if !b_is_identity {
            if let Some(d) = free_subspace_step(&b, &g, &free).filter(|d| dot(&g, d) < 0.0) {
                accepted = line_search(
                    &mut f,
                    (&x, fx, &g),
                    &d,
                    &project,
                    MAX_HALVINGS,
                    &mut evaluations,
                );
            }
            if accepted.is_none() {
                b = identity::<N>();
                b_is_identity = true;
            }
        }
        if accepted.is_none() {
            let d = steepest_descent(&g, &free);
            accepted = line_search(
                &mut f,
                (&x, fx, &g),
                &d,
                &project,
                MAX_HALVINGS,
                &mut evaluations,
            );
        }
        let Some((xt, ft, gt)) = accepted else {
            return Some(finish(
                x,
                fx,
                g,
                iterations,
                evaluations,
                Termination::NoProgress,
            ));
        };
        iterations += 1;
        let decrease = fx - ft;
        let scale = fx.abs().max(ft.abs()).max(1.0);

        // BFGS update of the Hessian approximation (skipped without positive curvature).
        let s = sub(&xt, &x);
        let y = sub(&gt, &g);
        let sy = dot(&s, &y);
        if sy > 1e-12 * norm(&s) * norm(&y) && sy > 0.0 {
            if b_is_identity {
                // Shanno-Phua scaling of the initial approximation.
                let gamma = dot(&y, &y) / sy;
                b = scaled_identity::<N>(gamma);
            }
            let bs = mat_vec(&b, &s);
            let sbs = dot(&s, &bs);
            if sbs > 0.0 {
                for i in 0..N {
                    for j in 0..N {
                        b[i][j] += y[i] * y[j] / sy - bs[i] * bs[j] / sbs;
                    }
                }
                b_is_identity = false;
            }
        } else if !b_is_identity && sy <= 0.0 {
            // Curvature information is inconsistent: restart from steepest descent.
            b = identity::<N>();
            b_is_identity = true;
        }

        x = xt;
        fx = ft;
        g = gt;
        if decrease <= RELATIVE_DECREASE_FLOOR * scale {
            return Some(finish(
                x,
                fx,
                g,
                iterations,
                evaluations,
                Termination::NoProgress,
            ));
        }
    }
}

/// `x` clamped into the box `[lower, upper]`.
pub(super) fn project_into<const N: usize>(
    x: [f64; N],
    lower: &[f64; N],
    upper: &[f64; N],
) -> [f64; N] {
    let mut p = x;
    for i in 0..N {
        p[i] = p[i].clamp(lower[i], upper[i]);
    }
    p
}

/// The start `x0` projected into the box, or `None` if the box is empty (or has a NaN
/// bound) or the projected start is not finite.
pub(super) fn start_in_box<const N: usize>(
    x0: [f64; N],
    lower: &[f64; N],
    upper: &[f64; N],
) -> Option<[f64; N]> {
    if (0..N).any(|i| lower[i].is_nan() || upper[i].is_nan() || lower[i] > upper[i]) {
        return None;
    }
    let x = project_into(x0, lower, upper);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The inf-norm of the projected gradient `P(x - g) - x` and the free set (a variable on
/// a bound whose gradient points out of the box is held).
pub(super) fn projected_gradient<const N: usize>(
    x: &[f64; N],
    g: &[f64; N],
    lower: &[f64; N],
    upper: &[f64; N],
) -> (f64, [bool; N]) {
    let mut norm: f64 = 0.0;
    let mut free = [false; N];
    for i in 0..N {
        norm = norm.max(((x[i] - g[i]).clamp(lower[i], upper[i]) - x[i]).abs());
        free[i] = !((x[i] <= lower[i] && g[i] > 0.0) || (x[i] >= upper[i] && g[i] < 0.0));
    }
    (norm, free)
}

/// Evaluates `f`, rejecting non-finite values or gradients.
pub(super) fn evaluate<const N: usize, F>(f: &mut F, x: &[f64; N]) -> Option<(f64, [f64; N])>
where
    F: FnMut(&[f64; N]) -> Option<(f64, [f64; N])>,
{
    let (v, g) = f(x)?;
    if v.is_finite() && g.iter().all(|gi| gi.is_finite()) {
        Some((v, g))
    } else {
        None
    }
}

/// Projected backtracking line search along `d` from `x` on `f` (value and gradient).
pub(super) fn line_search<const N: usize, F, P>(
    f: &mut F,
    from: (&[f64; N], f64, &[f64; N]),
    d: &[f64; N],
    project: &P,
    max_halvings: usize,
    evaluations: &mut usize,
) -> Option<([f64; N], f64, [f64; N])>
where
    F: FnMut(&[f64; N]) -> Option<(f64, [f64; N])>,
    P: Fn([f64; N]) -> [f64; N],
{
    let mut value = |x: &[f64; N]| f(x);
    let mut accept = |g: [f64; N]| g.iter().all(|gi| gi.is_finite()).then_some(g);
    staged_line_search(
        (&mut value, &mut accept),
        from,
        d,
        project,
        max_halvings,
        evaluations,
    )
}

/// Projected backtracking line search along `d` from `x`, on an objective evaluated in
/// two stages: `value` gives the value and what the second stage needs, `accept` the
/// gradient (`None`: not finite) at a point the Armijo test accepted. A trial whose value
/// is not finite, or whose gradient is not, is rejected like one that does not decrease
/// enough: the same decisions as one evaluation of both, with the second stage spent
/// only where it is used.
pub(super) fn staged_line_search<const N: usize, T, V, A, P>(
    (value, accept): (&mut V, &mut A),
    (x, fx, g): (&[f64; N], f64, &[f64; N]),
    d: &[f64; N],
    project: &P,
    max_halvings: usize,
    evaluations: &mut usize,
) -> Option<([f64; N], f64, [f64; N])>
where
    V: FnMut(&[f64; N]) -> Option<(f64, T)>,
    A: FnMut(T) -> Option<[f64; N]>,
    P: Fn([f64; N]) -> [f64; N],
{
    let mut a = 1.0;
    for _ in 0..max_halvings {
        let mut trial = *x;
        for i in 0..N {
            trial[i] += a * d[i];
        }
        let trial = project(trial);
        if trial == *x {
            return None;
        }
        let step = sub(&trial, x);
        let slope = dot(g, &step);
        if slope < 0.0 {
            *evaluations += 1;
            if let Some((ft, stage)) = value(&trial) {
                if ft.is_finite() && ft <= fx + ARMIJO_C1 * slope {
                    if let Some(gt) = accept(stage) {
                        return Some((trial, ft, gt));
                    }
                }
            }
        }
        a *= 0.5;
    }
    None
}

/// Solves `B_ff d_f = -g_f` by Cholesky on the free block; held components are zero.
/// `None` if the free block is not positive definite.
pub(super) fn free_subspace_step<const N: usize>(
    b: &[[f64; N]; N],
    g: &[f64; N],
    free: &[bool; N],
) -> Option<[f64; N]> {
    // The free components, in order (arrays of N: no allocation per iteration).
    let mut idx = [0usize; N];
    let mut m = 0;
    for (i, _) in free.iter().enumerate().filter(|(_, &f)| f) {
        idx[m] = i;
        m += 1;
    }
    if m == 0 {
        return None;
    }
    // Cholesky of the free block.
    let mut l = [[0.0; N]; N];
    for j in 0..m {
        let mut dj = b[idx[j]][idx[j]];
        for k in 0..j {
            dj -= l[j][k] * l[j][k];
        }
        if !(dj.is_finite() && dj > 0.0) {
            return None;
        }
        let dj = dj.sqrt();
        l[j][j] = dj;
        for i in (j + 1)..m {
            let mut s = b[idx[i]][idx[j]];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / dj;
        }
    }
    let mut z = [0.0; N];
    for i in 0..m {
        let mut s = -g[idx[i]];
        for k in 0..i {
            s -= l[i][k] * z[k];
        }
        z[i] = s / l[i][i];
    }
    for i in (0..m).rev() {
        let mut s = z[i];
        for k in (i + 1)..m {
            s -= l[k][i] * z[k];
        }
        z[i] = s / l[i][i];
    }
    let mut d = [0.0; N];
    for (k, &i) in idx[..m].iter().enumerate() {
        d[i] = z[k];
    }
    if d.iter().all(|v| v.is_finite()) {
        Some(d)
    } else {
        None
    }
}

/// Steepest descent on the free variables, scaled so that its largest component is at
/// most 1 (a unit step in log space is already a factor e in the parameter).
pub(super) fn steepest_descent<const N: usize>(g: &[f64; N], free: &[bool; N]) -> [f64; N] {
    let gmax = (0..N)
        .filter(|&i| free[i])
        .map(|i| g[i].abs())
        .fold(0.0, f64::max);
    let scale = 1.0 / gmax.max(1.0);
    let mut d = [0.0; N];
    for i in 0..N {
        if free[i] {
            d[i] = -g[i] * scale;
        }
    }
    d
}

fn identity<const N: usize>() -> [[f64; N]; N] {
    scaled_identity(1.0)
}

fn scaled_identity<const N: usize>(gamma: f64) -> [[f64; N]; N] {
    let mut m = [[0.0; N]; N];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = gamma;
    }
    m
}

fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm<const N: usize>(a: &[f64; N]) -> f64 {
    dot(a, a).sqrt()
}

fn sub<const N: usize>(a: &[f64; N], b: &[f64; N]) -> [f64; N] {
    let mut r = [0.0; N];
    for i in 0..N {
        r[i] = a[i] - b[i];
    }
    r
}

fn mat_vec<const N: usize>(m: &[[f64; N]; N], v: &[f64; N]) -> [f64; N] {
    let mut r = [0.0; N];
    for i in 0..N {
        r[i] = dot(&m[i], v);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    const OPTS: QuasiNewtonOptions = QuasiNewtonOptions {
        gradient_tolerance: 1e-10,
        max_iterations: 500,
    };

    #[test]
    fn gp_optimizer_rosenbrock_interior() {
        let f = |x: &[f64; 2]| {
            let (a, b) = (x[0], x[1]);
            let v = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
            let g = [
                -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
                200.0 * (b - a * a),
            ];
            Some((v, g))
        };
        let r = minimize_in_box(f, [-1.2, 1.0], [-5.0, -5.0], [5.0, 5.0], &OPTS).unwrap();
        assert!(
            (r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6,
            "{r:?}"
        );
    }

    #[test]
    fn gp_optimizer_holds_active_bound() {
        // Unconstrained minimum at (2, -3); the box cuts x1 at -1 and x0 at 1.5.
        let f = |x: &[f64; 2]| {
            let v = (x[0] - 2.0).powi(2) + 3.0 * (x[1] + 3.0).powi(2) + x[0] * x[1];
            Some((v, [2.0 * (x[0] - 2.0) + x[1], 6.0 * (x[1] + 3.0) + x[0]]))
        };
        let r = minimize_in_box(f, [0.0, 0.0], [-10.0, -1.0], [1.5, 10.0], &OPTS).unwrap();
        // With x1 held at -1: d/dx0 = 2(x0 - 2) - 1 = 0 -> x0 = 2.5 > 1.5, so both bind.
        assert_eq!(r.x, [1.5, -1.0]);
        assert_eq!(r.termination, Termination::GradientTolerance);
        // Only x1 bound: from a box that frees x0.
        let r = minimize_in_box(f, [0.0, 0.0], [-10.0, -1.0], [10.0, 10.0], &OPTS).unwrap();
        assert!((r.x[0] - 2.5).abs() < 1e-9 && r.x[1] == -1.0, "{r:?}");
    }

    #[test]
    fn gp_optimizer_is_monotone_and_survives_failed_evaluations() {
        // Undefined for x0 > 1 (as a failed Cholesky would be): treated as a failed trial.
        let f = |x: &[f64; 1]| {
            if x[0] > 1.0 {
                None
            } else {
                Some(((x[0] - 3.0).powi(2), [2.0 * (x[0] - 3.0)]))
            }
        };
        let r = minimize_in_box(f, [0.0], [-10.0], [10.0], &OPTS).unwrap();
        assert!(r.value <= 9.0);
        assert!(r.x[0] <= 1.0 && r.x[0] > 0.99, "{r:?}");
        // A start where f fails: None, no panic.
        assert!(minimize_in_box(f, [5.0], [-10.0], [10.0], &OPTS).is_none());
        // An empty box: None.
        assert!(minimize_in_box(f, [0.0], [1.0], [-1.0], &OPTS).is_none());
    }
}
