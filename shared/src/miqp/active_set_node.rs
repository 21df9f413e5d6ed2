//! The fast node engine: a warm-started dual active-set QP on the condensed problem.
//!
//! A node differs from its parent by the bound of one binary (plus the one-hot
//! siblings), so the parent's optimal active set is dual feasible for the child and a
//! few Goldfarb–Idnani iterations finish the job. Every iterate of the dual method is
//! dual feasible, so its objective is a lower bound: the solve stops as soon as that
//! bound reaches the search's cutoff. When the active-set solver reports numerical
//! trouble (iteration cap, singular update) the node is solved again by clarabel, the
//! reference engine, and counted.

use super::clarabel_node::ClarabelNode;
use super::condense::{condense, Condensed};
use super::node::{NodeOutcome, NodeQp};
use super::MiqpProblem;
use crate::qp::{ActiveSetSolver, QpOptions, QpProblem, QpStatus};

/// Active-set [`NodeQp`] with clarabel as its fallback.
pub struct ActiveSetNode {
    condensed: Option<Condensed>,
    solver: Option<ActiveSetSolver>,
    problem: MiqpProblem,
    reference: Option<ClarabelNode>,
    fallbacks: u64,
}

impl ActiveSetNode {
    /// Condenses `problem` and factorises its Hessian. If either fails, every node goes
    /// to the reference engine.
    pub fn new(problem: &MiqpProblem) -> Self {
        let condensed = condense(problem);
        let solver = condensed.as_ref().and_then(|c| {
            ActiveSetSolver::new(QpProblem {
                n: c.nz,
                h: c.h.clone(),
                g: c.g.clone(),
                a: c.rows.clone(),
                m: c.m(),
                n_eq: c.n_eq,
            })
            .ok()
        });
        Self {
            condensed,
            solver,
            problem: problem.clone(),
            reference: None,
            fallbacks: 0,
        }
    }

    fn reference(&mut self, lower: &[f64], upper: &[f64]) -> NodeOutcome {
        self.fallbacks += 1;
        let problem = &self.problem;
        self.reference
            .get_or_insert_with(|| ClarabelNode::new(problem))
            .relax(lower, upper)
    }
}

impl NodeQp for ActiveSetNode {
    /// The active set of the node's optimum (rows of the condensed problem).
    type Warm = Vec<usize>;

    fn solve(
        &mut self,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&Vec<usize>>,
        cutoff: f64,
    ) -> (NodeOutcome, Option<Vec<usize>>) {
        let (Some(condensed), Some(solver)) = (self.condensed.as_mut(), self.solver.as_mut())
        else {
            return (self.reference(lower, upper), None);
        };
        condensed.set_bounds(lower, upper);
        let options = QpOptions {
            cutoff: cutoff - condensed.constant,
            ..QpOptions::default()
        };
        let sol = solver.solve(&condensed.rhs, warm.map(Vec::as_slice), &options);
        match sol.status {
            QpStatus::Optimal => {
                let x = condensed.expand(&sol.z);
                let value = sol.objective + condensed.constant;
                let bound = condensed.lower_bound(&sol.z, value, lower, upper);
                (NodeOutcome::Solved { x, bound }, Some(sol.active))
            }
            QpStatus::Infeasible => (NodeOutcome::Infeasible, None),
            QpStatus::Cutoff => (NodeOutcome::CutOff, None),
            QpStatus::IterationLimit | QpStatus::Numerical => (self.reference(lower, upper), None),
        }
    }

    fn fallbacks(&self) -> u64 {
        self.fallbacks
    }
}
