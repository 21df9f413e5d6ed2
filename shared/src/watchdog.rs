//! The actuator watchdog (formulation section 6): what drives a vehicle whose command
//! for a tick is missing — deadline missed, process hung or dead.
//!
//! Hold the last applied input for `hold_ticks` ticks; then brake toward `brake_decel`
//! at the comfort jerk, never releasing a harder brake already applied; and brake at
//! u_min whenever the measured emergency condition holds. The same rule for every cause.

use crate::params::StepParams;
use crate::vehicle::Mode;

/// What the watchdog needs to know about the vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WatchdogInput {
    /// Consecutive ticks without a command, this one included (>= 1).
    pub missing_ticks: u64,
    /// The input applied on the previous tick.
    pub u_last: f64,
    /// Measured spacing error Dd (None for the leader).
    pub spacing_error: Option<f64>,
    /// Measured speed.
    pub v: f64,
}

/// The watchdog's input and mode for one tick.
pub fn watchdog(
    p: &StepParams,
    hold_ticks: u64,
    brake_decel: f64,
    w: WatchdogInput,
) -> (f64, Mode) {
    let emergency = w.spacing_error.is_some_and(|dd| dd + p.d_min <= 0.0) && w.v > p.v_low;
    if emergency {
        return (p.u_min, Mode::Emergency);
    }
    if w.missing_ticks <= hold_ticks {
        return (w.u_last, Mode::Follow);
    }
    let u = (w.u_last + p.ts * p.jerk_min()).max(w.u_last.min(brake_decel));
    (u.max(p.u_min), Mode::Follow)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(missing_ticks: u64, u_last: f64) -> WatchdogInput {
        WatchdogInput {
            missing_ticks,
            u_last,
            spacing_error: Some(3.0),
            v: 20.0,
        }
    }

    #[test]
    fn holds_then_ramps_to_the_comfortable_brake() {
        let p = StepParams::paper_defaults(0.7);
        let mut u = 1.0;
        let mut seen = Vec::new();
        for m in 1..=12 {
            let (next, mode) = watchdog(&p, 2, -2.0, input(m, u));
            assert_eq!(mode, Mode::Follow);
            seen.push(next);
            u = next;
        }
        assert_eq!(&seen[..2], &[1.0, 1.0], "held for two ticks");
        // Then down by ts * jerk_min = 0.4 per tick to -2 and stays there.
        assert!((seen[2] - 0.6).abs() < 1e-12);
        assert!(seen.windows(2).all(|w| w[1] <= w[0] + 1e-12));
        assert!((seen[11] + 2.0).abs() < 1e-12, "{seen:?}");
    }

    #[test]
    fn never_releases_a_harder_brake() {
        let p = StepParams::paper_defaults(0.7);
        let (u, _) = watchdog(&p, 2, -2.0, input(5, -4.0));
        assert_eq!(u, -4.0);
        let (u, _) = watchdog(&p, 2, -2.0, input(5, -3.0));
        assert_eq!(u, -3.0);
    }

    #[test]
    fn brakes_at_u_min_on_the_measured_emergency_condition() {
        let p = StepParams::paper_defaults(0.7);
        let w = WatchdogInput {
            spacing_error: Some(-1.5),
            ..input(1, 1.0)
        };
        assert_eq!(watchdog(&p, 2, -2.0, w), (-4.0, Mode::Emergency));
        // Not below v_low: the condition needs v > v_low.
        let slow = WatchdogInput { v: 0.5, ..w };
        assert_eq!(watchdog(&p, 2, -2.0, slow), (1.0, Mode::Follow));
    }
}
