//! `[sensor]`: noise of the radar (scenario models, section 4).
//!
//! The paper's radar is exact. A real one is not: the controller of each follower sees
//! the gap and its predecessor's speed with additive Gaussian noise, while the plant,
//! collisions and every metric keep the true values. Zero noise (the default) is the
//! paper's radar, bit for bit.

use serde::{Deserialize, Serialize};

/// Standard deviations of the radar's noise.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Additive Gaussian noise on the measured gap (m).
    pub gap_std: f64,
    /// Additive Gaussian noise on the measured predecessor speed (m/s).
    pub speed_std: f64,
}
