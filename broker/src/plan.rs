//! What a run is: the parameters the launcher and the clock agent agree on.
//!
//! The launcher hands them to the clock agent on its command line; both sides keep them
//! in this one type.

use std::path::PathBuf;

use platoon_shared::config::LoadedConfig;

/// One run of a scenario.
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// The run id.
    pub run_id: String,
    /// The scenario, `--set` applied.
    pub loaded: LoadedConfig,
    /// The `--set` arguments as given: every process of the run applies them to the
    /// config file, so all load the same resolved config.
    pub overrides: Vec<String>,
    /// Seed of the channel.
    pub seed: u64,
    /// Ticks to run.
    pub ticks: u64,
    /// Run log path.
    pub out: PathBuf,
    /// Pace ticks in wall time.
    pub realtime: bool,
    /// Speed-up of real time (2 = twice as fast).
    pub rate: f64,
}
