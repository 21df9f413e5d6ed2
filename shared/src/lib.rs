//! # platoon-shared: the deterministic model of a CACC platoon
//!
//! Everything that decides what happens in a run lives here, as pure functions of their
//! inputs: no clock is read, no thread is spawned, no file is opened, and the same inputs
//! give the same bits in one process or in many. The formats of the run's files are
//! defined here on text and bytes ([`config::parse`], [`runlog::read_bytes`],
//! [`runlog::RunLogWriter`] over any writer); opening the files is `platoon-files`'s job.
//! This crate may not depend on any other crate of the workspace.
//!
//! The layers, bottom up:
//!
//! - [`params`]: the numbers of the formulation (no literal in the solver is a parameter).
//! - [`qp`]: the dense dual active-set QP solver (Goldfarb-Idnani) on condensed problems.
//! - [`step`]: one follower's (or the leader's) step problem at one tick, in mixed logical
//!   dynamical form: presolve by interval reachability, big-M rows, and an independent
//!   feasibility checker.
//! - [`miqp`]: the exact branch and bound over the step problem's binaries, whose node
//!   relaxations are solved by a [`miqp::NodeQp`] (clarabel is the reference engine).
//! - [`fallback`]: what a vehicle applies when the step problem has no solution.
//! - [`gp`]: the Gaussian-process speed model each vehicle fits and broadcasts.
//! - [`predictor`]: what a follower predicts of its predecessor from the packets it got.
//! - [`vehicle`]: one vehicle's controller, tick by tick, as a state machine.
//! - [`world`], [`channel`], [`watchdog`]: the plant and radar, the radio channel, and
//!   the actuator watchdog that drives a vehicle without a valid command.
//! - [`tick`]: one tick of the whole platoon, the step every run loop calls.
//! - [`metrics`]: the run summary and the report's metrics, from the tick records.
//! - [`config`]: scenario configs, parsed from their text and validated against the
//!   physical ranges of [`limits`].
//! - [`runlog`]: the run log's records, framing and digest.
//! - [`corpus`]: seeded step problems for tests and benchmarks.

#![deny(missing_docs)]

pub mod channel;
pub mod config;
pub mod corpus;
pub mod fallback;
pub mod gp;
pub mod limits;
pub mod metrics;
pub mod miqp;
pub mod params;
pub mod predictor;
pub use platoon_qp as qp;
pub mod runlog;
pub mod sensor;
pub mod shield;
pub mod step;
pub mod tick;
pub mod vehicle;
pub mod watchdog;
pub mod world;
