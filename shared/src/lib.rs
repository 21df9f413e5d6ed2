//! # platoon-shared: the pure control core of a CACC platoon
//!
//! Everything a vehicle needs to decide its next input lives here, and nothing in here
//! performs I/O or reads a clock: the same inputs give the same bits, in one process or
//! in many. The layers, bottom up:
//!
//! - [`params`]: the numbers of the formulation (no literal in the solver is a parameter).
//! - [`step`]: one follower's (or the leader's) step problem at one tick, in mixed logical
//!   dynamical form: presolve by interval reachability, big-M rows, and an independent
//!   feasibility checker.
//! - [`miqp`]: the exact branch and bound whose node relaxations are solved by a
//!   [`miqp::NodeQp`] (clarabel is the reference engine).
//! - [`fallback`]: what a vehicle applies when the step problem has no solution.
//! - [`gp`]: the Gaussian-process speed model each vehicle fits and broadcasts.

pub mod config;
pub mod corpus;
pub mod fallback;
pub mod gp;
pub mod miqp;
pub mod params;
pub mod predictor;
pub mod qp;
pub mod runlog;
pub mod step;
pub mod vehicle;
