//! What a vehicle answers for a tick, and the check every answer passes before the
//! plant sees it.
//!
//! A vehicle process is not trusted: its input is applied only if it is a finite number
//! within the vehicle's input bounds (its mode is a [`Mode`] already: a byte that is
//! neither 0 nor 1 is caught where the message is read and arrives as
//! [`Reply::Unreadable`]). Anything else is treated as
//! a missing command (the actuator watchdog drives the vehicle) and logged, so one
//! broken process can neither inject NaN into the world nor command a physically
//! impossible input.

use crate::params::StepParams;
use crate::predictor::MbcPacket;
use crate::runlog::{ShieldTick, SolveStatus};
use crate::vehicle::{ControllerState, Mode, StepOutput};

/// How far outside [u_min, u_max] an input may lie and still be applied as it is (the
/// solver's own feasibility tolerance is far tighter; this only absorbs rounding).
pub const INPUT_TOLERANCE: f64 = 1e-6;

/// A vehicle's command for one tick, as the tick applies it.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleCommand {
    /// Input (m/s^2).
    pub u: f64,
    /// Mode.
    pub mode: Mode,
    /// How the command came about.
    pub status: SolveStatus,
    /// Relaxations solved.
    pub nodes: u64,
    /// Wall time of the controller step (us); never part of the trajectory.
    pub solve_time_us: f64,
    /// The packet to transmit, on transmit ticks.
    pub packet: Option<MbcPacket>,
    /// The vehicle's controller state after this tick (kept for a restart hand-over).
    pub state: ControllerState,
    /// What the vehicle's safety shield did to its input (`u` is what it let through).
    pub shield: Option<ShieldTick>,
}

impl VehicleCommand {
    /// The command of a controller step `out` of the controller now in `state`, which
    /// took `solve_time_us` (how every in-process loop turns a step into a reply).
    pub fn from_step(out: StepOutput, state: ControllerState, solve_time_us: f64) -> Self {
        Self {
            u: out.command.u,
            mode: out.command.mode,
            status: out.command.status,
            nodes: out.command.nodes,
            solve_time_us,
            packet: out.packet,
            state,
            shield: out.command.shield,
        }
    }
}

/// What arrived from one vehicle for a tick.
#[derive(Clone, Debug, PartialEq)]
pub enum Reply {
    /// A command, still to be checked.
    Command(Box<VehicleCommand>),
    /// A message arrived but could not be read as a command (the reason is logged).
    Unreadable(String),
    /// Nothing arrived in time, or the vehicle's process is down.
    Missing,
}

impl Reply {
    /// A reply carrying `command`.
    pub fn command(command: VehicleCommand) -> Self {
        Reply::Command(Box::new(command))
    }
}

/// Why a command was not applied.
pub(crate) fn rejection(command: &VehicleCommand, params: &StepParams) -> Option<String> {
    let u = command.u;
    if !u.is_finite() {
        return Some(format!("input {u} is not a finite number"));
    }
    if u < params.u_min - INPUT_TOLERANCE || u > params.u_max + INPUT_TOLERANCE {
        return Some(format!(
            "input {u} m/s^2 outside [{}, {}]",
            params.u_min, params.u_max
        ));
    }
    if command.status == SolveStatus::Watchdog {
        return Some("a vehicle cannot report the watchdog's status".into());
    }
    None
}
