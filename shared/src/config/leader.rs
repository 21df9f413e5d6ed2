//! `[leader]`: the leader's speed reference (formulation section 6, scenarios.md
//! section 5).
//!
//! The paper's scenario brakes the leader to a stop and restarts it; other scenarios
//! need other profiles, so the profile is data: either a list of `{ from, speed }`
//! entries, piecewise constant, or a drive cycle from a CSV file, linear between its
//! rows; either is evaluated on ticks (v_ref(t) at t = tick ts).
//!
//! A CSV profile is named by path in the file (`profile_csv`) and carried by content
//! everywhere else (`profile_csv_text`): the loader reads the file and puts its text into
//! the resolved config, so a run log holds the cycle itself and a rerun never depends on
//! the file.

use serde::{Deserialize, Serialize};

use super::profile_csv::{self, ProfileCsvError};
use crate::predictor::{ProfilePoint, SpeedProfile, SpeedSegment};

/// The leader's reference speed profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeaderConfig {
    /// The pieces of the profile, in non-decreasing `from` (s); each entry needs both
    /// `from` and `speed` (m/s). Unused with a CSV profile.
    pub profile: Vec<SpeedSegment>,
    /// A drive cycle's CSV file, relative to the config file (read by the loader,
    /// `platoon_files::load_config`, which replaces it by `profile_csv_text`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile_csv: Option<String>,
    /// A drive cycle's CSV text (`time_s,speed_mps`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile_csv_text: Option<String>,
    /// The points of `profile_csv_text`, filled by [`LeaderConfig::read_csv_text`].
    #[serde(skip)]
    pub points: Vec<ProfilePoint>,
}

impl Default for LeaderConfig {
    /// The paper's profile (the predictor's default): 27 m/s from 0 s, 0 from 15 s,
    /// 25 m/s from 30 s.
    fn default() -> Self {
        LeaderConfig {
            profile: SpeedProfile::default().segments,
            profile_csv: None,
            profile_csv_text: None,
            points: Vec::new(),
        }
    }
}

impl LeaderConfig {
    /// The profile as the predictor's [`SpeedProfile`]: the drive cycle when there is
    /// one, the `{ from, speed }` entries otherwise.
    pub fn speed_profile(&self) -> SpeedProfile {
        if self.points.is_empty() {
            SpeedProfile {
                segments: self.profile.clone(),
                points: Vec::new(),
            }
        } else {
            SpeedProfile {
                segments: Vec::new(),
                points: self.points.clone(),
            }
        }
    }

    /// Parses `profile_csv_text` into [`LeaderConfig::points`] (none without it).
    pub fn read_csv_text(&mut self) -> Result<(), ProfileCsvError> {
        self.points = match &self.profile_csv_text {
            Some(text) => profile_csv::parse(text)?,
            None => Vec::new(),
        };
        Ok(())
    }
}
