//! `platoon verify LOG`: re-runs what a run log records and compares, tick by tick.
//!
//! A log holds the resolved config (file plus `--set`, a drive cycle by content) and the
//! seed, so it alone determines its run: this is how a reader checks a published result.
//! The rerun is the `sim` path; a lockstep `run` of the same config gives the same
//! records, so logs of both verify. The comparison is the trajectory digest's content,
//! record by record, so a difference is named by its first tick.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use serde::Serialize;

use platoon_shared::config;
use platoon_shared::runlog::{TickRecord, TrajectoryDigest};

use crate::input::InputError;
use crate::sim::{self, SimError};

/// What `verify` found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// The log.
    pub log: String,
    /// Whether every record the log holds equals the rerun's.
    pub equal: bool,
    /// Records compared.
    pub ticks: usize,
    /// The first tick whose record differs.
    pub first_difference: Option<u64>,
    /// The digest of the log's records.
    pub digest_log: String,
    /// The digest of the rerun's records.
    pub digest_rerun: String,
}

/// Why a log could not be verified.
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    /// The log, or the config it records, is unusable (exit 2).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The rerun failed (exit 1).
    #[error("the rerun failed: {0}")]
    Rerun(#[from] SimError),
}

/// The digest content of one record, as hex.
fn record_digest(record: &TickRecord) -> String {
    let mut d = TrajectoryDigest::new();
    d.update(record);
    d.hex()
}

/// Reruns the log at `path` and compares.
pub fn verify(path: &Path) -> Result<Verdict, VerifyError> {
    let log =
        platoon_files::read_log(path).map_err(|e| InputError::new(path, "", e.to_string()))?;
    let header = &log.header;
    let loaded_config = config::parse(Path::new(&header.config_path), &header.config_text)
        .map_err(|e| InputError::new(path, "header.config_text", e.to_string()))?;
    let loaded = config::LoadedConfig {
        config: loaded_config,
        text: header.config_text.clone(),
        path: header.config_path.clone().into(),
    };
    let ticks = log.ticks.len() as u64;
    let never = AtomicBool::new(false);
    let rerun = sim::records(&loaded, header.seed, ticks, &never)?;
    let (mut ours, mut theirs) = (TrajectoryDigest::new(), TrajectoryDigest::new());
    let mut first_difference = None;
    for (logged, redone) in log.ticks.iter().zip(&rerun) {
        theirs.update(logged);
        ours.update(redone);
        if first_difference.is_none()
            && (logged.tick != redone.tick || record_digest(logged) != record_digest(redone))
        {
            first_difference = Some(logged.tick);
        }
    }
    if first_difference.is_none() && rerun.len() != log.ticks.len() {
        first_difference = Some(rerun.len().min(log.ticks.len()) as u64);
    }
    Ok(Verdict {
        log: path.display().to_string(),
        equal: first_difference.is_none(),
        ticks: log.ticks.len(),
        first_difference,
        digest_log: theirs.hex(),
        digest_rerun: ours.hex(),
    })
}
