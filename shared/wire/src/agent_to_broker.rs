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

/// The safety shield's record of a command: one byte of state and two numbers on the
/// wire (the run log's [`ShieldTick`](platoon_shared::runlog::ShieldTick)).
pub mod shield {
    use platoon_shared::runlog::ShieldTick;

    /// The vehicle has no shield (off, or the leader).
    pub const OFF: u8 = 0;
    /// The shield let the input through.
    pub const PASSED: u8 = 1;
    /// The shield lowered the input.
    pub const ACTED: u8 = 2;

    /// The wire form of `record`: (state, lowered by, worst margin).
    pub fn encode(record: Option<ShieldTick>) -> (u8, f64, f64) {
        match record {
            None => (OFF, 0.0, 0.0),
            Some(r) => (
                if r.acted { ACTED } else { PASSED },
                r.lowered_by,
                r.worst_margin,
            ),
        }
    }

    /// The record of the wire form; a reason when it is not one a writer sends (an
    /// unknown state, a negative or non-finite amount, a margin that is not a number).
    pub fn decode(
        state: u8,
        lowered_by: f64,
        worst_margin: f64,
    ) -> Result<Option<ShieldTick>, String> {
        let acted = match state {
            OFF => return Ok(None),
            PASSED => false,
            ACTED => true,
            other => return Err(format!("unknown shield state {other}")),
        };
        if !(lowered_by.is_finite() && lowered_by >= 0.0) {
            return Err(format!("shield lowered the input by {lowered_by}"));
        }
        if worst_margin.is_nan() {
            return Err("shield margin is not a number".into());
        }
        Ok(Some(ShieldTick {
            acted,
            lowered_by,
            worst_margin,
        }))
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn shield_records_round_trip_and_forgeries_are_refused() {
            for r in [
                None,
                Some(ShieldTick {
                    acted: false,
                    lowered_by: 0.0,
                    worst_margin: 3.5,
                }),
                Some(ShieldTick {
                    acted: true,
                    lowered_by: 1.25,
                    worst_margin: 1e-9,
                }),
            ] {
                let (s, l, m) = encode(r);
                assert_eq!(decode(s, l, m), Ok(r));
            }
            assert!(decode(3, 0.0, 0.0).is_err());
            assert!(decode(ACTED, -1.0, 0.0).is_err());
            assert!(decode(ACTED, f64::NAN, 0.0).is_err());
            assert!(decode(PASSED, 0.0, f64::NAN).is_err());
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
    /// How much the safety shield lowered the input (m/s^2, see [`shield`]).
    pub shield_lowered_by: f64,
    /// The shield's worst-case margin of the input applied (m).
    pub shield_margin: f64,
    /// [`kind`].
    pub kind: u8,
    /// Mode.
    pub mode: u8,
    /// [`status`].
    pub status: u8,
    /// 1 if `packet` is to be transmitted.
    pub has_packet: u8,
    /// [`shield`] state.
    pub shield: u8,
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
