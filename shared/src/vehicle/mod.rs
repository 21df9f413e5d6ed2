//! The vehicle controller: one vehicle's whole decision process as a pure state machine.
//!
//! `(sensor reading, delivered packet) -> (command, outgoing packet)`. Everything the
//! vehicle remembers between ticks — its speed window, the newest packet from its
//! predecessor and whether a scheduled one has been lost since, the input and mode it
//! applied, its last feasible plan — is in [`ControllerState`], a plain value. That is
//! what makes the same code run unchanged inside `platoon sim` (all vehicles in one
//! process) and inside a vehicle process of `platoon run`, and what a restarted process
//! is handed to resume from. The controller never reads a clock: solve times are
//! measured by whoever calls it.

mod controller;
mod mode;
mod setup;

pub use controller::{Command, ControllerState, StepOutput, VehicleController};
pub use mode::{InvalidMode, Mode};
pub use setup::{Arrival, SensorReading, VehicleSetup};
