//! What a vehicle agent sends the clock: readiness, and each tick's command.

use iceoryx2::prelude::ZeroCopySend;

use crate::packet::WirePacket;
use crate::state::WireState;

/// Kind of a [`CommandMsg`].
pub mod kind {
    /// The agent has attached and waits for ticks (or for its hand-over).
    pub const READY: u8 = 1;
    /// The command for `tick`.
    pub const COMMAND: u8 = 2;
}

/// Solve status codes of a command (mirror of the run log's).
pub mod status {
    /// Solved to optimality.
    pub const OPTIMAL: u8 = 0;
    /// Node budget exhausted, incumbent applied.
    pub const BUDGET_EXHAUSTED: u8 = 1;
    /// Fallback applied.
    pub const FALLBACK: u8 = 2;
}

/// A vehicle's message to the clock.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::CommandMsg")]
pub struct CommandMsg {
    /// [`crate::FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// The sender.
    pub vehicle: u32,
    /// The tick this command is for.
    pub tick: u64,
    /// Incarnation of the sending process (0 = first start).
    pub incarnation: u64,
    /// Input (m/s^2).
    pub u: f64,
    /// Relaxations solved.
    pub nodes: u64,
    /// Wall time of the controller step (us); never part of the trajectory.
    pub solve_time_us: f64,
    /// [`kind`].
    pub kind: u8,
    /// Mode.
    pub mode: u8,
    /// [`status`].
    pub status: u8,
    /// 1 if `packet` is to be transmitted.
    pub has_packet: u8,
    /// Packets the vehicle rejected on receipt this tick (malformed).
    pub packets_rejected: u32,
    /// The outgoing MBC packet.
    pub packet: WirePacket,
    /// The controller's state after this tick.
    pub state: WireState,
}
