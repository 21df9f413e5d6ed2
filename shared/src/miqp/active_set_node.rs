//! The fast node engine: a warm-started dual active-set QP on the condensed problem.
//!
//! A node differs from its parent by the bound of one binary (plus the one-hot
//! siblings), so the parent's optimal active set is dual feasible for the child and a
//! few Goldfarb–Idnani iterations finish the job. The child starts from the parent's
//! final factorisation itself ([`crate::qp::WarmState`], shared by both children), not
//! from a refactorisation of its active set. Every iterate of the dual method is
//! dual feasible, so its objective is a lower bound: the solve stops as soon as that
//! bound reaches the search's cutoff. When the active-set solver reports numerical
//! trouble (iteration cap, singular update) the node is solved again by clarabel, the
//! reference engine, and counted.
//!
//! The condensed QP regularises the binaries (see [`super::condense`]), which loosens a
//! node's bound by up to `delta / 4` per binary: enough to keep alive nodes whose true
//! bound has reached the incumbent. When that can matter — the node's own relaxed point,
//! feasible for the unregularised relaxation, is not below the cutoff — the node is
//! solved once more from its own active set with the regularisation centred on that
//! point; the bound of that solve is the relaxation's optimum to rounding. The second
//! solve changes only the solver's linear term, so it reuses every factorisation.

use super::clarabel_node::ClarabelNode;
use super::condense::{condense, Condensed};
use super::node::{NodeOutcome, NodeQp};
use super::MiqpProblem;
use std::rc::Rc;

use crate::qp::{ActiveSetSolver, QpOptions, QpProblem, QpStatus, WarmState};

/// Active-set [`NodeQp`] with clarabel as its fallback.
///
/// It borrows its problem (the reference engine is built from it only if a node ever
/// needs it), so making one costs the condensation and the Hessian's factorisation only.
pub struct ActiveSetNode<'p> {
    condensed: Option<Condensed>,
    solver: Option<ActiveSetSolver>,
    problem: &'p MiqpProblem,
    reference: Option<ClarabelNode>,
    fallbacks: u64,
    /// Whether the solver's linear term is the re-centred one of a bound tightening.
    recentred: bool,
}

impl<'p> ActiveSetNode<'p> {
    /// Condenses `problem` and factorises its Hessian. If either fails, every node goes
    /// to the reference engine.
    pub fn new(problem: &'p MiqpProblem) -> Self {
        let mut condensed = condense(problem);
        // The solver keeps its own copies of H and the rows; the condensed form needs
        // them no more, so they are moved, not copied (g is kept: a bound tightening
        // changes the solver's linear term and restores it).
        let solver = condensed.as_mut().and_then(|c| {
            ActiveSetSolver::new(QpProblem {
                n: c.nz,
                h: std::mem::take(&mut c.h),
                g: c.g.clone(),
                a: std::mem::take(&mut c.rows),
                m: c.m(),
                n_eq: c.n_eq,
            })
            .ok()
        });
        Self {
            condensed,
            solver,
            problem,
            reference: None,
            fallbacks: 0,
            recentred: false,
        }
    }

    fn reference(&mut self, lower: &[f64], upper: &[f64]) -> NodeOutcome {
        self.fallbacks += 1;
        let problem = self.problem;
        self.reference
            .get_or_insert_with(|| ClarabelNode::new(problem))
            .relax(lower, upper)
    }
}

impl NodeQp for ActiveSetNode<'_> {
    /// The node's final active set (rows of the condensed problem) with its
    /// factorisation, shared by both children.
    type Warm = Rc<WarmState>;

    fn solve(
        &mut self,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&Rc<WarmState>>,
        cutoff: f64,
    ) -> (NodeOutcome, Option<Rc<WarmState>>) {
        self.relax(lower, upper, warm, cutoff, true)
    }

    /// The relaxation with both bounds at `values`, without keeping its final state:
    /// the search starts no node from a fixed one.
    fn solve_fixed(&mut self, values: &[f64], warm: Option<&Rc<WarmState>>) -> NodeOutcome {
        self.relax(values, values, warm, f64::INFINITY, false).0
    }

    fn fallbacks(&self) -> u64 {
        self.fallbacks
    }
}

impl ActiveSetNode<'_> {
    /// [`NodeQp::solve`]; the warm state for the children is made only if `keep_state`
    /// (a copy of the final factorisation).
    fn relax(
        &mut self,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&Rc<WarmState>>,
        cutoff: f64,
        keep_state: bool,
    ) -> (NodeOutcome, Option<Rc<WarmState>>) {
        let (Some(condensed), Some(solver)) = (self.condensed.as_mut(), self.solver.as_mut())
        else {
            return (self.reference(lower, upper), None);
        };
        condensed.set_bounds(lower, upper);
        let options = QpOptions {
            cutoff: cutoff - condensed.constant,
            ..QpOptions::default()
        };
        if self.recentred {
            // The last solve was a re-centred one: back to the regularisation around 1/2.
            if solver.set_linear(&condensed.g).is_err() {
                return (self.reference(lower, upper), None);
            }
            self.recentred = false;
        }
        let sol = match warm {
            Some(state) => solver.solve_from(&condensed.rhs, state, &options),
            None => solver.solve(&condensed.rhs, None, &options),
        };
        match sol.status {
            QpStatus::Optimal => {
                // Taken before a re-centred solve moves the solver on.
                let state = if keep_state {
                    solver.warm_state().map(Rc::new)
                } else {
                    None
                };
                let x = condensed.expand(&sol.z);
                let value = sol.objective + condensed.constant;
                let mut bound = condensed.lower_bound(&sol.z, value, lower, upper, None);
                // The regularisation's slack decides this node only if the relaxation's
                // own value may reach the cutoff: z is feasible for it, so its
                // unregularised value is an upper bound on that value.
                if bound < cutoff && condensed.unregularised_value(&sol.z, value, None) >= cutoff {
                    let centres = condensed.centres_at(&sol.z, lower, upper);
                    self.recentred = true;
                    if solver
                        .set_linear(&condensed.linear_term(Some(&centres)))
                        .is_ok()
                    {
                        // No cutoff: the re-centred QP's value is no lower bound itself.
                        let options = QpOptions::default();
                        let again = match &state {
                            Some(state) => solver.solve_from(&condensed.rhs, state, &options),
                            None => solver.solve(&condensed.rhs, Some(&sol.active), &options),
                        };
                        if again.status == QpStatus::Optimal {
                            let value = again.objective + condensed.constant;
                            let tighter = condensed.lower_bound(
                                &again.z,
                                value,
                                lower,
                                upper,
                                Some(&centres),
                            );
                            bound = bound.max(tighter);
                        }
                    }
                }
                (NodeOutcome::Solved { x, bound }, state)
            }
            QpStatus::Infeasible => (NodeOutcome::Infeasible, None),
            QpStatus::Cutoff => (NodeOutcome::CutOff, None),
            QpStatus::IterationLimit | QpStatus::Numerical => (self.reference(lower, upper), None),
        }
    }
}
