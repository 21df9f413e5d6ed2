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
    /// The relaxation's value is at least the cutoff it was given: the node can be
    /// pruned without knowing the minimiser.
    CutOff,
    /// The engine could not decide (iteration cap, numerical failure).
    Trouble,
}

/// A QP engine for the relaxations of one [`super::MiqpProblem`].
pub trait NodeQp {
    /// What a solved node hands to its children to start from (an active set, say).
    type Warm: Clone;

    /// Solves the relaxation with every binary `problem.binaries[i]` bounded to
    /// `[lower[i], upper[i]]` (continuous in between), starting from `warm` if given.
    /// An engine may stop early with [`NodeOutcome::CutOff`] once it has proved that the
    /// relaxation's value is at least `cutoff`. Returns the outcome and the warm start
    /// for the node's children.
    fn solve(
        &mut self,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&Self::Warm>,
        cutoff: f64,
    ) -> (NodeOutcome, Option<Self::Warm>);

    /// Solves the problem with every binary fixed, `problem.binaries[i]` to `values[i]`
    /// (a candidate for the incumbent; the search starts no node from it), starting
    /// from `warm` if given. By default the relaxation with both bounds at `values` and
    /// no cutoff; an engine may skip what only children would need.
    fn solve_fixed(&mut self, values: &[f64], warm: Option<&Self::Warm>) -> NodeOutcome {
        self.solve(values, values, warm, f64::INFINITY).0
    }

    /// Relaxations this engine handed to a fallback engine (numerical trouble).
    fn fallbacks(&self) -> u64 {
        0
    }
}
