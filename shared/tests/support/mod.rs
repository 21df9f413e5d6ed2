//! Helpers shared by the QP solver's test files (`qp_*.rs`): deterministic generators of
//! test problems, clarabel as the reference, the KKT and closeness checks, and the
//! branch-and-bound dives several files run.
//!
//! Every test file compiles this module whole and uses a part of it.
#![allow(dead_code)]

pub mod checks;
pub mod dive;
pub mod generate;
pub mod hybrid;
pub mod reference;
pub mod rng;
