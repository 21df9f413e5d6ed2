//! # platoon-agents: the processes of a run besides the clock agent
//!
//! [`vehicle`]: one process per vehicle, running the shared vehicle controller.
//! [`monitor`]: read-only observers of a live run.
//! [`liveness`]: how an agent notices that its run is gone (orphaned, clock agent dead).
//! Agents talk to the clock agent only through `platoon-wire`; they never link the
//! broker's code, and the broker never links theirs.

#![deny(missing_docs)]

pub mod liveness;
pub mod monitor;
pub mod vehicle;
