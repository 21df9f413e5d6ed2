//! The seam between the branch and bound and the QP engine that solves its relaxations.
//!
//! A node differs from its parent only in the bounds of the binaries, so the engine is
//! built once per problem and then asked for one relaxation per node with new bounds.
//! Engines: [`super::ClarabelNode`] (interior point, the reference); a faster
//! warm-started active-set engine can implement the same trait.

/// Result of one relaxation.
#[derive(Clone, Debug, PartialEq)]
pub enum NodeOutcome {
    /// Solved: a minimiser and a valid lower bound on the relaxation's optimum
    /// (objective constant included).
    Solved {
        /// The minimiser, one value per problem variable.
        x: Vec<f64>,
        /// A lower bound on the relaxation's optimal value.
        bound: f64,
    },
    /// The relaxation has no feasible point.
    Infeasible,
    /// The engine could not decide (iteration cap, numerical failure).
    Trouble,
}

/// A QP engine for the relaxations of one [`super::MiqpProblem`].
pub trait NodeQp {
    /// Solves the relaxation with every binary `problem.binaries[i]` bounded to
    /// `[lower[i], upper[i]]` (continuous in between).
    fn solve(&mut self, lower: &[f64], upper: &[f64]) -> NodeOutcome;
}
