//! # platoon-broker: the `platoon` command line and the clock agent's side of a run
//!
//! The control core (`platoon-shared`) is pure; everything that touches files, clocks
//! and processes lives here. [`cli`] is the front end of every subcommand.

pub mod channel;
pub mod cli;
pub mod input;
pub mod report;
pub mod sim;
pub mod summary;
pub mod world;
