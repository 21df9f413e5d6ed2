//! What every solve is checked against: the KKT conditions, closeness to another
//! solution, and bit-identity.

use platoon_shared::qp::{ActiveSetSolver, QpOptions, QpProblem, QpSolution, QpStatus};

use super::generate::{dotv, norm};

/// The solver's own options for `p`'s size.
pub fn options(p: &QpProblem) -> QpOptions {
    QpOptions::for_size(p.n, p.m)
}

/// A new solver of `p` (which must be valid).
pub fn solver(p: &QpProblem) -> ActiveSetSolver {
    ActiveSetSolver::new(p.clone()).expect("valid problem")
}

/// `|v|_inf`.
pub fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |s, x| s.max(x.abs()))
}

/// `0.5 z'Hz + g'z`, summed independently of the solver.
pub fn objective(p: &QpProblem, z: &[f64]) -> f64 {
    let n = p.n;
    let mut s = 0.0;
    for i in 0..n {
        s += p.g[i] * z[i];
        for j in 0..n {
            s += 0.5 * z[i] * p.h[i * n + j] * z[j];
        }
    }
    s
}

/// Row `i` of `p`.
fn row(p: &QpProblem, i: usize) -> &[f64] {
    &p.a[i * p.n..(i + 1) * p.n]
}

/// Asserts the KKT conditions of an `Optimal` solution.
pub fn check_kkt(p: &QpProblem, b: &[f64], sol: &QpSolution, what: &str) {
    assert_eq!(sol.status, QpStatus::Optimal, "{what}");
    assert_eq!(sol.z.len(), p.n);
    assert_eq!(sol.active.len(), sol.multipliers.len(), "{what}");
    check_primal_feasibility(p, b, sol, what);
    check_active_list(p, sol, what);
    check_dual_feasibility_and_complementarity(p, b, sol, what);
    check_stationarity(p, sol, what);
    // The reported objective is the objective at z.
    let f = objective(p, &sol.z);
    assert!(
        (f - sol.objective).abs() <= 1e-9 * f.abs().max(1.0),
        "{what}"
    );
}

/// Primal feasibility, relative to the row's scale.
fn check_primal_feasibility(p: &QpProblem, b: &[f64], sol: &QpSolution, what: &str) {
    for i in 0..p.m {
        let r = dotv(row(p, i), &sol.z) - b[i];
        let scale = norm(row(p, i)).max(b[i].abs()).max(1e-300);
        if i < p.n_eq {
            assert!(
                r.abs() <= 1e-8 * scale.max(1.0),
                "{what}: equality {i} residual {r}"
            );
        } else {
            assert!(
                r >= -1e-8 * scale.max(1.0),
                "{what}: row {i} violated by {r}"
            );
        }
    }
}

/// Active list: distinct, equalities first.
fn check_active_list(p: &QpProblem, sol: &QpSolution, what: &str) {
    let mut seen = vec![false; p.m];
    let mut past_eq = false;
    for &i in &sol.active {
        assert!(
            i < p.m && !seen[i],
            "{what}: bad active list {:?}",
            sol.active
        );
        seen[i] = true;
        if i >= p.n_eq {
            past_eq = true;
        } else {
            assert!(
                !past_eq,
                "{what}: equality after inequality in {:?}",
                sol.active
            );
        }
    }
}

/// Dual feasibility and complementarity.
fn check_dual_feasibility_and_complementarity(
    p: &QpProblem,
    b: &[f64],
    sol: &QpSolution,
    what: &str,
) {
    for (&i, &u) in sol.active.iter().zip(&sol.multipliers) {
        assert!(u.is_finite(), "{what}");
        if i >= p.n_eq {
            assert!(u >= -1e-10, "{what}: multiplier of row {i} is {u}");
        }
        let r = dotv(row(p, i), &sol.z) - b[i];
        let scale = 1.0_f64.max(u.abs() * norm(row(p, i)).max(b[i].abs()));
        assert!(
            (u * r).abs() <= 1e-8 * scale,
            "{what}: complementarity {i}: {u} * {r}"
        );
    }
}

/// Stationarity: H z + g = A_W' u.
fn check_stationarity(p: &QpProblem, sol: &QpSolution, what: &str) {
    let n = p.n;
    let mut resid: Vec<f64> = (0..n)
        .map(|i| dotv(&p.h[i * n..(i + 1) * n], &sol.z) + p.g[i])
        .collect();
    let scale = 1.0_f64.max(inf_norm(&resid)).max(inf_norm(&p.g));
    for (&i, &u) in sol.active.iter().zip(&sol.multipliers) {
        for (r, a) in resid.iter_mut().zip(row(p, i)) {
            *r -= u * a;
        }
    }
    let worst = inf_norm(&resid);
    assert!(
        worst <= 1e-8 * scale,
        "{what}: stationarity residual {worst} (scale {scale})"
    );
}

/// Asserts `|a - b|_inf <= tol max(|b|_inf, 1)`.
pub fn assert_close_z(a: &[f64], b: &[f64], tol: f64, what: &str) {
    let scale = inf_norm(b).max(1.0);
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |s, (x, y)| s.max((x - y).abs()));
    assert!(
        diff <= tol * scale,
        "{what}: |dz| = {diff:e} (scale {scale})"
    );
}

/// Every field of a solution, floats as bits.
pub type Bits = (QpStatus, Vec<u64>, u64, Vec<usize>, Vec<u64>, usize, bool);

/// The [`Bits`] of `s`.
pub fn bits_of(s: &QpSolution) -> Bits {
    (
        s.status,
        s.z.iter().map(|v| v.to_bits()).collect(),
        s.objective.to_bits(),
        s.active.clone(),
        s.multipliers.iter().map(|v| v.to_bits()).collect(),
        s.iterations,
        s.warm_start_used,
    )
}
