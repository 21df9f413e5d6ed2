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

/// Solve status codes of a command: the run log's [`SolveStatus`](platoon_shared::runlog::SolveStatus) of a vehicle's own
/// command, one byte on the wire (the watchdog's status is the clock's, never sent).
pub mod status {
    use platoon_shared::runlog::SolveStatus;

    /// Solved to optimality.
    pub const OPTIMAL: u8 = 0;
    /// Node budget exhausted, incumbent applied.
    pub const BUDGET_EXHAUSTED: u8 = 1;
    /// Fallback applied.
    pub const FALLBACK: u8 = 2;
    /// What a vehicle cannot claim: the clock's watchdog drove it.
    pub const WATCHDOG: u8 = 3;

    /// The code of `status`.
    pub fn encode(status: SolveStatus) -> u8 {
        match status {
            SolveStatus::Optimal => OPTIMAL,
            SolveStatus::BudgetExhausted => BUDGET_EXHAUSTED,
            SolveStatus::Fallback => FALLBACK,
            SolveStatus::Watchdog => WATCHDOG,
        }
    }

    /// The status of `code`; `None` for a code no writer of this format sends.
    pub fn decode(code: u8) -> Option<SolveStatus> {
        match code {
            OPTIMAL => Some(SolveStatus::Optimal),
            BUDGET_EXHAUSTED => Some(SolveStatus::BudgetExhausted),
            FALLBACK => Some(SolveStatus::Fallback),
            WATCHDOG => Some(SolveStatus::Watchdog),
            _ => None,
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn every_status_round_trips_and_other_codes_are_refused() {
            for s in [
                SolveStatus::Optimal,
                SolveStatus::BudgetExhausted,
                SolveStatus::Fallback,
                SolveStatus::Watchdog,
            ] {
                assert_eq!(decode(encode(s)), Some(s));
            }
            assert!((4..=u8::MAX).all(|c| decode(c).is_none()));
        }
    }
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
    /// The sender's process id (the clock agent watches and, when it hangs, kills that
    /// process, after checking that it is a process of the same launcher).
    pub pid: u32,
    /// The outgoing MBC packet.
    pub packet: WirePacket,
    /// The controller's state after this tick.
    pub state: WireState,
}
