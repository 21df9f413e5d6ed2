//! The exact mixed-integer QP solver of the step problem.
//!
//! No crate on crates.io solves a mixed-integer QP in pure Rust, so the search is ours:
//! [`branch_and_bound`] is a depth-first branch and bound over a [`NodeQp`] engine,
//! [`solve_step`] ties it to the step problem (candidates are checked by
//! [`crate::step::check`] before they count), and [`ClarabelNode`] is the reference
//! engine.

mod active_set_node;
mod bnb;
mod clarabel_node;
pub mod condense;
mod node;
mod step_solver;

pub use crate::step::mld::MiqpProblem;
pub use active_set_node::ActiveSetNode;
pub use bnb::{
    branch_and_bound, Candidates, SearchOptions, SearchOutcome, SearchStatus, DEFAULT_NODE_BUDGET,
    INTEGRALITY_TOLERANCE,
};
pub use clarabel_node::ClarabelNode;
pub use node::{NodeOutcome, NodeQp};
pub use step_solver::{
    solve_step, solve_step_reference, solve_step_with, SolveOptions, StepOutcome,
};
