//! The reference node engine: clarabel's interior-point method.
//!
//! Clarabel cannot warm start (by its maintainers' design), but it can keep its problem
//! structure and symbolic factorisation while the right-hand side changes
//! (`update_b`, which needs its presolve off). Binary bounds are written as rows, so a
//! node is one `update_b` and one solve.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::node::{NodeOutcome, NodeQp};
use super::MiqpProblem;

/// Interior-point tolerances of the node solves: two orders tighter than clarabel's
/// defaults, so that the optimality gap of 1e-9 is not lost in the relaxations.
fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .max_iter(400)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .tol_infeas_abs(1e-10)
        .tol_infeas_rel(1e-10)
        .tol_ktratio(1e-8)
        .build()
        .expect("constant settings are valid")
}

/// Clarabel-backed [`NodeQp`] for one problem.
pub struct ClarabelNode {
    solver: Option<DefaultSolver<f64>>,
    b: Vec<f64>,
    bound_rows: usize,
    n_binaries: usize,
    constant: f64,
}

impl ClarabelNode {
    /// Builds the engine (matrices, cones, symbolic factorisation) for `problem`.
    pub fn new(problem: &MiqpProblem) -> Self {
        let n = problem.n_vars;
        let nb = problem.binaries.len();
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        let mut r = 0;
        for row in problem.eq.iter().chain(&problem.ineq) {
            for &(j, c) in row.terms {
                rows.push(r);
                cols.push(j);
                vals.push(c);
            }
            b.push(row.rhs);
            r += 1;
        }
        let bound_rows = r;
        // x_b <= upper, then -x_b <= -lower.
        for (i, &j) in problem.binaries.iter().enumerate() {
            rows.extend([bound_rows + i, bound_rows + nb + i]);
            cols.extend([j, j]);
            vals.extend([1.0, -1.0]);
        }
        b.extend(std::iter::repeat_n(1.0, nb));
        b.extend(std::iter::repeat_n(0.0, nb));
        let m = b.len();
        let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
        let diag: Vec<usize> = (0..n).filter(|&j| problem.quad[j] != 0.0).collect();
        let p = CscMatrix::new_from_triplets(
            n,
            n,
            diag.clone(),
            diag.clone(),
            diag.iter().map(|&j| 2.0 * problem.quad[j]).collect(),
        );
        let cones = [
            SupportedConeT::ZeroConeT(problem.eq.len()),
            SupportedConeT::NonnegativeConeT(problem.ineq.len() + 2 * nb),
        ];
        let solver = DefaultSolver::new(&p, &problem.lin, &a, &b, &cones, settings()).ok();
        Self {
            solver,
            b,
            bound_rows,
            n_binaries: nb,
            constant: problem.constant,
        }
    }
}

impl NodeQp for ClarabelNode {
    /// Interior-point methods do not warm start.
    type Warm = ();

    fn solve(
        &mut self,
        lower: &[f64],
        upper: &[f64],
        _warm: Option<&()>,
        _cutoff: f64,
    ) -> (NodeOutcome, Option<()>) {
        (self.relax(lower, upper), None)
    }
}

impl ClarabelNode {
    /// One relaxation with binary bounds `lower`/`upper`.
    pub fn relax(&mut self, lower: &[f64], upper: &[f64]) -> NodeOutcome {
        let Some(solver) = self.solver.as_mut() else {
            return NodeOutcome::Trouble;
        };
        let nb = self.n_binaries;
        self.b[self.bound_rows..self.bound_rows + nb].copy_from_slice(upper);
        for (slot, lo) in self.b[self.bound_rows + nb..].iter_mut().zip(lower) {
            *slot = -lo;
        }
        if solver.update_b(&self.b).is_err() {
            return NodeOutcome::Trouble;
        }
        solver.solve();
        let sol = &solver.solution;
        match sol.status {
            SolverStatus::Solved => NodeOutcome::Solved {
                x: sol.x.clone(),
                bound: sol.obj_val.min(sol.obj_val_dual) + self.constant,
            },
            // Reduced accuracy: the dual value is only good to clarabel's reduced gap
            // tolerance, so the bound is lowered by that much to stay a lower bound.
            SolverStatus::AlmostSolved => NodeOutcome::Solved {
                x: sol.x.clone(),
                bound: sol.obj_val.min(sol.obj_val_dual) + self.constant
                    - 1e-4 * (1.0 + sol.obj_val.abs()),
            },
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                NodeOutcome::Infeasible
            }
            _ => NodeOutcome::Trouble,
        }
    }
}
