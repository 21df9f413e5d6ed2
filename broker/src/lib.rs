//! # platoon-broker: the `platoon` command line and the clock agent's side of a run
//!
//! The control core (`platoon-shared`) is pure; everything that touches files, clocks
//! and processes lives here. [`cli`] is the front end of every subcommand.

pub mod cli;
pub mod clock;
pub mod input;
pub mod launcher;
pub mod leftovers;
pub mod plan;
pub mod report;
pub mod sim;
pub mod soak;
