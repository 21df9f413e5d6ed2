//! `[leader]`: the leader's speed reference (formulation section 6).
//!
//! The paper's scenario brakes the leader to a stop and restarts it; other scenarios
//! need other profiles, so the profile is data: a list of `{ from, speed }` entries,
//! piecewise constant, evaluated on ticks (v_ref(t) at t = tick ts).

use serde::{Deserialize, Serialize};

use crate::predictor::{SpeedProfile, SpeedSegment};

/// The leader's reference speed profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeaderConfig {
    /// The pieces of the profile, in non-decreasing `from` (s); each entry needs both
    /// `from` and `speed` (m/s).
    pub profile: Vec<SpeedSegment>,
}

impl Default for LeaderConfig {
    /// The paper's profile (the predictor's default): 27 m/s from 0 s, 0 from 15 s,
    /// 25 m/s from 30 s.
    fn default() -> Self {
        LeaderConfig {
            profile: SpeedProfile::default().segments,
        }
    }
}

impl LeaderConfig {
    /// The profile as the predictor's [`SpeedProfile`].
    pub fn speed_profile(&self) -> SpeedProfile {
        SpeedProfile {
            segments: self.profile.clone(),
        }
    }
}
