//! A bounded Newton minimiser: the active set and line search of
//! [`super::optimizer`], with the exact Hessian in place of the BFGS approximation.
//!
//! Why: the GP likelihood in `theta` is badly scaled (the joint scale of `sigma_f^2` and
//! `sigma_n^2` is steep, the length scale often flat), so BFGS needs some forty
//! evaluations to build its curvature from a nearby start. With the analytic Hessian,
//! Newton's method converges quadratically from a grid point in a handful. Where the free
//! block of the Hessian is not positive definite (away from a maximum) it is shifted
//! until it is (Levenberg); where even that yields no acceptable step, the projected
//! steepest descent is tried, as in the quasi-Newton method. Monotone and deterministic.

use std::cell::Cell;

use super::optimizer::{
    free_subspace_step, project_into, projected_gradient, staged_line_search, start_in_box,
    steepest_descent, BoxMinimum, QuasiNewtonOptions, Termination, MAX_HALVINGS,
    RELATIVE_DECREASE_FLOOR,
};

/// An objective for [`newton_in_box`], evaluated in two stages: the value at a point,
/// then, only at points the line search accepts, the gradient and the Hessian (which
/// cost more than the value, and most trial points are rejected).
pub(crate) trait StagedObjective<const N: usize> {
    /// What the second stage needs of the first.
    type Point;
    /// The value at `x` (`None` where it cannot be evaluated).
    fn value(&self, x: &[f64; N]) -> Option<(f64, Self::Point)>;
    /// The gradient and the Hessian at `point` (`None` where they cannot be evaluated).
    fn derivatives(&self, point: Self::Point) -> Option<([f64; N], [[f64; N]; N])>;
}

/// An objective that gives value, gradient and Hessian at once, as a staged one.
#[cfg(test)]
pub(crate) struct AllAtOnce<F>(pub(crate) F);

#[cfg(test)]
impl<const N: usize, F> StagedObjective<N> for AllAtOnce<F>
where
    F: Fn(&[f64; N]) -> Option<(f64, [f64; N], [[f64; N]; N])>,
{
    type Point = ([f64; N], [[f64; N]; N]);
    fn value(&self, x: &[f64; N]) -> Option<(f64, Self::Point)> {
        (self.0)(x).map(|(v, g, h)| (v, (g, h)))
    }
    fn derivatives(&self, point: Self::Point) -> Option<([f64; N], [[f64; N]; N])> {
        Some(point)
    }
}

/// Halvings of a Newton step before the line search gives up (a step the quadratic
/// model gets right needs none; one that 2^-8 of it does not make acceptable is off).
const NEWTON_HALVINGS: usize = 8;

/// Projected-gradient norm below which a failed plain Newton step is taken for round-off.
const ROUND_OFF_GRADIENT: f64 = 1e-4;

/// Shifts tried, in order, on the Hessian's free block when it is not positive definite,
/// relative to its largest diagonal entry.
const SHIFTS: [f64; 6] = [0.0, 1e-8, 1e-6, 1e-4, 1e-2, 1.0];

/// Minimises `f` over the box `[lower, upper]` from `x0` (projected into the box first),
/// with `f` giving the value, then the gradient and the Hessian (`None` where it cannot
/// be evaluated: such a point counts as infinitely bad). Returns `None` only if `f` fails at the
/// projected start, the start is not finite or the box is empty. Stops as [`super::optimizer::minimize_in_box`].
pub(crate) fn newton_in_box<const N: usize, F>(
    f: &F,
    x0: [f64; N],
    lower: [f64; N],
    upper: [f64; N],
    options: &QuasiNewtonOptions,
) -> Option<BoxMinimum<N>>
where
    F: StagedObjective<N>,
{
    let project = |x: [f64; N]| project_into(x, &lower, &upper);
    let mut x = start_in_box(x0, &lower, &upper)?;
    // The line search takes the gradient of the point it accepts; its Hessian, from the
    // same stage, is kept aside. A point whose value, gradient or Hessian is not finite
    // counts as infinitely bad.
    let hessian = Cell::new([[0.0; N]; N]);
    let mut value = |x: &[f64; N]| f.value(x).filter(|(v, _)| v.is_finite());
    let mut accept = |point: F::Point| {
        let (g, h) = f.derivatives(point)?;
        let finite = g.iter().all(|e| e.is_finite()) && h.iter().flatten().all(|e| e.is_finite());
        finite.then(|| {
            hessian.set(h);
            g
        })
    };
    let (mut fx, point) = value(&x)?;
    let mut g = accept(point)?;
    let mut h = hessian.get();
    let mut evaluations = 1;
    let mut iterations = 0;
    let finish = |x, value, gradient, iterations, evaluations, termination| {
        Some(BoxMinimum {
            x,
            value,
            gradient,
            iterations,
            evaluations,
            termination,
        })
    };
    loop {
        let (pg_norm, free) = projected_gradient(&x, &g, &lower, &upper);
        let termination = if pg_norm <= options.gradient_tolerance {
            Some(Termination::GradientTolerance)
        } else if iterations >= options.max_iterations {
            Some(Termination::IterationLimit)
        } else {
            None
        };
        if let Some(termination) = termination {
            return finish(x, fx, g, iterations, evaluations, termination);
        }
        let newton = newton_step(&h, &g, &free);
        let mut accepted = newton.and_then(|(d, _)| {
            let from = (&x, fx, &g);
            staged_line_search(
                (&mut value, &mut accept),
                from,
                &d,
                &project,
                NEWTON_HALVINGS,
                &mut evaluations,
            )
        });
        // Close to a minimum, a Newton step of the plain (positive definite) Hessian that
        // no halving makes acceptable means the point is one up to round-off: no
        // fallback then (it would spend its halvings on noise).
        let at_round_off =
            pg_norm <= ROUND_OFF_GRADIENT && matches!(newton, Some((_, shifted)) if !shifted);
        if accepted.is_none() && !at_round_off {
            let d = steepest_descent(&g, &free);
            let from = (&x, fx, &g);
            accepted = staged_line_search(
                (&mut value, &mut accept),
                from,
                &d,
                &project,
                MAX_HALVINGS,
                &mut evaluations,
            );
        }
        let Some((xt, ft, gt)) = accepted else {
            return finish(x, fx, g, iterations, evaluations, Termination::NoProgress);
        };
        iterations += 1;
        let decrease = fx - ft;
        let scale = fx.abs().max(ft.abs()).max(1.0);
        (x, fx, g, h) = (xt, ft, gt, hessian.get());
        if decrease <= RELATIVE_DECREASE_FLOOR * scale {
            return finish(x, fx, g, iterations, evaluations, Termination::NoProgress);
        }
    }
}

/// The Newton direction on the free block, the Hessian shifted by the first of
/// [`SHIFTS`] that makes it positive definite and the direction one of descent, and
/// whether it had to be shifted.
fn newton_step<const N: usize>(
    h: &[[f64; N]; N],
    g: &[f64; N],
    free: &[bool; N],
) -> Option<([f64; N], bool)> {
    let largest = (0..N)
        .filter(|&i| free[i])
        .map(|i| h[i][i].abs())
        .fold(0.0f64, f64::max)
        .max(f64::MIN_POSITIVE);
    SHIFTS.iter().find_map(|shift| {
        let mut shifted = *h;
        for (i, row) in shifted.iter_mut().enumerate() {
            row[i] += shift * largest;
        }
        free_subspace_step(&shifted, g, free)
            .filter(|d| d.iter().zip(g).map(|(di, gi)| di * gi).sum::<f64>() < 0.0)
            .map(|d| (d, *shift != 0.0))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> QuasiNewtonOptions {
        QuasiNewtonOptions {
            gradient_tolerance: 1e-10,
            max_iterations: 200,
        }
    }

    /// Rosenbrock's function with its exact Hessian.
    fn rosenbrock(x: &[f64; 2]) -> Option<(f64, [f64; 2], [[f64; 2]; 2])> {
        let [a, b] = *x;
        let v = (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2);
        let g = [
            -2.0 * (1.0 - a) - 400.0 * a * (b - a * a),
            200.0 * (b - a * a),
        ];
        let h = [
            [2.0 - 400.0 * (b - a * a) + 800.0 * a * a, -400.0 * a],
            [-400.0 * a, 200.0],
        ];
        Some((v, g, h))
    }

    #[test]
    fn newton_finds_the_rosenbrock_minimum_in_few_steps() {
        let r = newton_in_box(
            &AllAtOnce(rosenbrock),
            [-1.2, 1.0],
            [-5.0; 2],
            [5.0; 2],
            &options(),
        )
        .unwrap();
        assert!(
            (r.x[0] - 1.0).abs() < 1e-8 && (r.x[1] - 1.0).abs() < 1e-8,
            "{r:?}"
        );
        assert!(r.iterations < 40, "{r:?}");
    }

    #[test]
    fn newton_holds_an_active_bound() {
        // The unconstrained minimum (1, 1) lies outside the box a <= 0.5.
        let r = newton_in_box(
            &AllAtOnce(rosenbrock),
            [-1.2, 1.0],
            [-5.0; 2],
            [0.5, 5.0],
            &options(),
        )
        .unwrap();
        assert_eq!(r.x[0], 0.5);
        assert!((r.x[1] - 0.25).abs() < 1e-8, "{r:?}");
        assert_eq!(r.termination, Termination::GradientTolerance);
    }

    #[test]
    fn newton_is_monotone_from_a_saddle_region() {
        // f = a^4 - a^2 + b^2 has a maximum in a (a = 0): the Hessian there is indefinite.
        let f = |x: &[f64; 2]| {
            let [a, b] = *x;
            Some((
                a.powi(4) - a * a + b * b,
                [4.0 * a.powi(3) - 2.0 * a, 2.0 * b],
                [[12.0 * a * a - 2.0, 0.0], [0.0, 2.0]],
            ))
        };
        let start = [0.01, 1.0];
        let r = newton_in_box(&AllAtOnce(f), start, [-3.0; 2], [3.0; 2], &options()).unwrap();
        assert!(r.value <= f(&start).unwrap().0);
        assert!((r.x[0].abs() - 0.5f64.sqrt()).abs() < 1e-8, "{r:?}");
    }
}
