//! `[watchdog]`: what the clock agent applies when a vehicle's command is missing
//! (formulation section 6, "Actuator watchdog").
//!
//! The rule is the same for every cause (deadline missed, process hung or dead): hold
//! the last input for `hold_ticks` ticks, then brake toward `brake_decel` at the comfort
//! jerk (never releasing a harder brake already applied), and `u_min` whenever the
//! measured emergency condition holds.

use serde::{Deserialize, Serialize};

/// Parameters of the actuator watchdog.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WatchdogConfig {
    /// Ticks for which the last applied input is held before braking.
    pub hold_ticks: u64,
    /// Deceleration braked toward after the hold (m/s^2, <= 0).
    pub brake_decel: f64,
}

impl Default for WatchdogConfig {
    /// formulation.md section 6: hold 2 ticks, then brake toward -2 m/s^2.
    fn default() -> Self {
        WatchdogConfig {
            hold_ticks: 2,
            brake_decel: -2.0,
        }
    }
}
