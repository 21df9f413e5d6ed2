//! clarabel, the interior-point reference the active-set solver is compared with.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use platoon_shared::qp::QpProblem;

/// What clarabel says of a problem.
pub enum Reference {
    /// Solved: the minimiser and the objective.
    Solved {
        /// The minimiser.
        z: Vec<f64>,
        /// The objective at `z`.
        objective: f64,
    },
    /// Primal infeasible.
    Infeasible,
    /// Anything else (no verdict to compare with).
    Unclear(SolverStatus),
}

/// The upper triangle of the symmetric part of `H`, as clarabel wants it.
fn upper_hessian(p: &QpProblem) -> CscMatrix<f64> {
    let n = p.n;
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for j in i..n {
            let v = 0.5 * (p.h[i * n + j] + p.h[j * n + i]);
            if v != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(v);
            }
        }
    }
    CscMatrix::new_from_triplets(n, n, pi, pj, pv)
}

/// The rows in clarabel's `A z + s = b, s in K` form: equalities as they are (zero
/// cone), `a'z >= b` negated (non-negative cone).
fn cone_rows(p: &QpProblem, b: &[f64]) -> (CscMatrix<f64>, Vec<f64>, Vec<SupportedConeT<f64>>) {
    let n = p.n;
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut rhs = Vec::with_capacity(p.m);
    for i in 0..p.m {
        let sign = if i < p.n_eq { 1.0 } else { -1.0 };
        for j in 0..n {
            let v = p.a[i * n + j];
            if v != 0.0 {
                ai.push(i);
                aj.push(j);
                av.push(sign * v);
            }
        }
        rhs.push(sign * b[i]);
    }
    let am = CscMatrix::new_from_triplets(p.m, n, ai, aj, av);
    let mut cones = Vec::new();
    if p.n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(p.n_eq));
    }
    if p.m > p.n_eq {
        cones.push(SupportedConeT::NonnegativeConeT(p.m - p.n_eq));
    }
    (am, rhs, cones)
}

/// Tight tolerances: the comparisons are to 1e-8 in the objective.
fn reference_settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(500)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .tol_infeas_abs(1e-10)
        .tol_infeas_rel(1e-10)
        .tol_ktratio(1e-8)
        .build()
        .unwrap()
}

/// Solves `p` with right-hand side `b` by clarabel.
pub fn clarabel_solve(p: &QpProblem, b: &[f64]) -> Reference {
    let pm = upper_hessian(p);
    let (am, rhs, cones) = cone_rows(p, b);
    let settings = reference_settings();
    let Ok(mut solver) = DefaultSolver::new(&pm, &p.g, &am, &rhs, &cones, settings) else {
        return Reference::Unclear(SolverStatus::Unsolved);
    };
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved => Reference::Solved {
            z: sol.x.clone(),
            objective: sol.obj_val,
        },
        SolverStatus::PrimalInfeasible => Reference::Infeasible,
        other => Reference::Unclear(other),
    }
}
