//! `[link]`: a run whose vehicles are spread over hosts (`docs/multi-host.md`).
//!
//! Only what every host of the run must agree on lives here: it is part of the config
//! the hosts compare when one joins. What differs between hosts (endpoints,
//! certificates) is given on each host's command line. The section is left out of a
//! serialised config while it holds its defaults, so the canonical form (and the run
//! id) of every config written before it existed is unchanged.

use serde::{Deserialize, Serialize};

/// The settings of a run across hosts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinkConfig {
    /// A host whose heartbeat has not arrived for this long (s) is taken for gone: its
    /// vehicles go to the actuator watchdog; a clock agent silent for this long stops
    /// a joined host's vehicles.
    pub timeout: f64,
}

impl Default for LinkConfig {
    /// 1 s.
    fn default() -> Self {
        LinkConfig { timeout: 1.0 }
    }
}

impl LinkConfig {
    /// Whether every setting is its default (the section is then not serialised).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}
