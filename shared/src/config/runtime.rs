//! `[runtime]`: limits of the multi-process runtime (`platoon run`, `platoon soak`).
//!
//! The simulator ignores these; they are part of the scenario file (and validated with
//! it) so that a real-time run is as reproducible from its config as a simulated one.

use serde::{Deserialize, Serialize};

/// Timeouts and restart policy of the launcher and the clock agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RuntimeConfig {
    /// A vehicle process silent for this long (s) counts as hung and is restarted.
    pub hang_timeout: f64,
    /// Longest wait (s) for all processes of a run to come up before the run fails.
    pub start_timeout: f64,
    /// Most restarts of one vehicle process within `restart_window`; 0 disables
    /// restarts. (A crash loop is stopped; occasional failures are always restarted.)
    pub max_restarts: u32,
    /// The sliding window (s) `max_restarts` counts restarts in.
    pub restart_window: f64,
    /// Pause (s) before a dead or hung vehicle process is restarted.
    pub restart_backoff: f64,
}

impl Default for RuntimeConfig {
    /// Hang after 10 s, start within 30 s, at most 5 restarts a minute, 0.2 s apart.
    fn default() -> Self {
        RuntimeConfig {
            hang_timeout: 10.0,
            start_timeout: 30.0,
            max_restarts: 5,
            restart_window: 60.0,
            restart_backoff: 0.2,
        }
    }
}
