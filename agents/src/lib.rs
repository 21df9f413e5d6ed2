//! # platoon-agents: the processes of a run besides the clock agent
//!
//! [`vehicle`]: one process per vehicle, running the shared vehicle controller.
//! [`monitor`]: read-only observers of a live run.
//! Agents talk to the clock agent only through `platoon-wire`; they never link the
//! broker's code, and the broker never links theirs.

pub mod liveness;
pub mod monitor;
pub mod vehicle;
