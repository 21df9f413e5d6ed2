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
    /// The vehicles that run on other hosts (joined through a link); empty for a run
    /// on this host alone.
    pub remote: Vec<u32>,
}

impl RunPlan {
    /// What the clock agent expects of other hosts, for a run some of whose vehicles
    /// run there.
    pub fn remote_plan(&self) -> Option<crate::clock::RemotePlan> {
        if self.remote.is_empty() {
            return None;
        }
        let c = &self.loaded.config;
        Some(crate::clock::RemotePlan {
            run_id: self.run_id.clone(),
            vehicles: self.remote.clone(),
            platoon: c.vehicles,
            run_hash: run_hash(c),
            timeout: std::time::Duration::try_from_secs_f64(c.link.timeout)
                .unwrap_or(std::time::Duration::MAX),
            ticks: self.ticks,
        })
    }
}

/// What two hosts of one run must agree on, hashed: the program version (its build
/// commit included) and the resolved config (every default filled in, `--set`
/// applied), in the canonical form of sweep run ids.
pub fn run_hash(config: &platoon_shared::config::ScenarioConfig) -> [u8; 32] {
    use sha2::{Digest, Sha256};
    let mut hash = Sha256::new();
    hash.update(crate::version().as_bytes());
    hash.update([0]);
    hash.update(crate::sweep::run_id::canonical_form(config).as_bytes());
    hash.finalize().into()
}

/// A set of vehicles on the command line: `A..B` (A to B, both included) or `A`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VehicleRange {
    /// The first vehicle.
    pub first: u32,
    /// The last vehicle (included).
    pub last: u32,
}

impl VehicleRange {
    /// The vehicles, in order.
    pub fn ids(self) -> Vec<u32> {
        (self.first..=self.last).collect()
    }

    /// Checks the range against a platoon of `vehicles`.
    pub fn check(self, vehicles: usize) -> Result<(), String> {
        if self.last as usize >= vehicles {
            return Err(format!(
                "{self}: the platoon has vehicles 0..{}",
                vehicles.saturating_sub(1)
            ));
        }
        Ok(())
    }
}

impl std::fmt::Display for VehicleRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}..{}", self.first, self.last)
    }
}

impl std::str::FromStr for VehicleRange {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let number = |n: &str| {
            n.trim()
                .parse::<u32>()
                .map_err(|_| format!("{s:?}: expected A..B (vehicles A to B) or A"))
        };
        let (first, last) = match s.split_once("..") {
            Some((a, b)) => (number(a)?, number(b)?),
            None => (number(s)?, number(s)?),
        };
        if first > last {
            return Err(format!("{s:?}: the first vehicle is after the last"));
        }
        Ok(Self { first, last })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vehicle_ranges_include_both_ends() {
        let r: VehicleRange = "5..9".parse().unwrap();
        assert_eq!(r.ids(), vec![5, 6, 7, 8, 9]);
        assert_eq!("7".parse::<VehicleRange>().unwrap().ids(), vec![7]);
        assert!("9..5".parse::<VehicleRange>().is_err());
        assert!("a..b".parse::<VehicleRange>().is_err());
        assert!("5..".parse::<VehicleRange>().is_err());
        assert_eq!(r.check(10), Ok(()));
        assert!(r.check(9).is_err());
    }
}
