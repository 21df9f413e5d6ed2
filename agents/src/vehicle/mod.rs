//! The vehicle agent: one OS process per vehicle.
//!
//! It waits for its tick, runs the vehicle controller of `platoon-shared` (the same code
//! `platoon sim` runs), and returns its command, its outgoing MBC packet and its
//! controller state to the clock agent. It never reads the wall clock for control: the
//! only clock it reads times its own solve for the statistics. Ticks are tagged; a tick
//! is processed once, and only the newest one (a vehicle that fell behind skips ahead).

mod agent;
mod error;
mod ports;
mod receive;

pub use agent::{run, Fault, VehicleArgs};
pub use error::{AgentError, FaultError};
pub use receive::{accept_packet, PacketRejection};
