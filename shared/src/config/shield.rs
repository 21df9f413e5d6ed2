//! `[shield]`: the safety shield under every controller (`docs/safety.md`).
//!
//! Off by default, so the paper's runs are the paper's. When on, every follower's input
//! passes [`crate::shield::shield`] after its MPC, fallback or actuator watchdog. The
//! section is left out of a serialised config while it holds its defaults, so the
//! canonical form (and the run id) of every config written before the shield existed is
//! unchanged.

use serde::{Deserialize, Serialize};

/// The safety shield's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShieldConfig {
    /// Whether the shield filters every follower's input.
    pub enabled: bool,
    /// The gap it keeps in the worst case (m).
    pub margin: f64,
    /// Standard deviations of radar noise (`[sensor]`) by which the measured gap and
    /// predecessor speed are made pessimistic before the check.
    pub noise_sigmas: f64,
}

impl Default for ShieldConfig {
    /// Off; 0.5 m margin; 3 standard deviations.
    fn default() -> Self {
        ShieldConfig {
            enabled: false,
            margin: 0.5,
            noise_sigmas: 3.0,
        }
    }
}

impl ShieldConfig {
    /// Whether every setting is its default (the section is then not serialised).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}
