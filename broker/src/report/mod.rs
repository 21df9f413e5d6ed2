//! # `platoon report`: what a run log says about the run
//!
//! A run log (`platoon_shared::runlog`) holds the scenario's config text in its header
//! and one record per tick. This module turns it into:
//!
//! - [`Metrics`] (`platoon_shared::metrics`): safety (minimum gaps, collision episodes, emergency
//!   braking), comfort (RMS acceleration and jerk), string stability (spacing-error norm
//!   ratios down the string), channel load (packets and bytes per second, loss) and
//!   solver load (solve-time percentiles, fallbacks, watchdog, restarts), with a
//!   human-readable [`Metrics::table`] and a JSON form (serde);
//! - the seed paper's figure ([`figure::write_svg`]): gap, speed, acceleration and
//!   emergency flag of every vehicle over time, four stacked panels;
//! - a flat CSV of every vehicle at every tick ([`csv::write_csv`]);
//! - an MCAP file for Foxglove ([`mcap::write_mcap`]);
//! - figures of chosen panels for one run or several side by side ([`compare`]).
//!
//! Logs of `sim` and `run` are read alike. A cut-off log (no footer) is reported from its
//! complete ticks with `truncated = true`; the command line warns about it
//! (`cli::report`). Anything the reader rejects, a header whose config text does not
//! parse, or records that disagree with the header are a [`ReportError`].

pub mod compare;
pub mod csv;
pub mod figure;
pub mod mcap;

use std::path::{Path, PathBuf};

use platoon_shared::config::{self, ConfigError, ScenarioConfig};
use platoon_shared::runlog::{RunLog, RunLogError};

pub use platoon_shared::metrics::{
    mbc_packet_bytes, ChannelMetrics, Collision, FollowerMetrics, Metrics, Percentiles,
    StringStability, VehicleMetrics,
};

/// Why a run log cannot be reported, or a report file cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The file cannot be read, is not a run log, or is damaged.
    #[error("{0}")]
    Log(#[from] RunLogError),
    /// The header's config text does not parse or validate.
    #[error("the scenario config recorded in the log header is unusable: {0}")]
    Config(ConfigError),
    /// The records disagree with the header (e.g. a tick with the wrong number of
    /// vehicles).
    #[error("inconsistent run log: {0}")]
    Inconsistent(String),
    /// An output file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The figure could not be drawn.
    #[error("cannot draw the figure: {0}")]
    Plot(String),
    /// The metrics could not be written as JSON.
    #[error("cannot write the metrics as JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// A run log, its scenario and its metrics.
#[derive(Clone, Debug)]
pub struct Report {
    /// The log as read (complete ticks only when truncated).
    pub log: RunLog,
    /// The scenario, parsed from the header's config text.
    pub config: ScenarioConfig,
    /// What the records say.
    pub metrics: Metrics,
}

impl Report {
    /// The warning for a cut-off log, naming the file and the number of complete ticks
    /// reported (`None` for a closed log). It contains the word `truncated`
    /// (interfaces.md).
    pub fn truncation_warning(&self, log_path: &Path) -> Option<String> {
        self.log.truncated.then(|| {
            format!(
                "{}: run log truncated (no footer): reporting its {} complete ticks of {} planned",
                log_path.display(),
                self.log.ticks.len(),
                self.log.header.ticks_planned
            )
        })
    }
}

/// Reads the run log at `log_path` and computes its report.
///
/// A cut-off log is `Ok` with `log.truncated` (and `metrics.truncated`) set.
pub fn report(log_path: &Path) -> Result<Report, ReportError> {
    from_log(platoon_files::read_log(log_path)?)
}

/// The report of a log already in memory (see [`report`]).
pub fn from_log(log: RunLog) -> Result<Report, ReportError> {
    let header = &log.header;
    let config = config::parse(Path::new(&header.config_path), &header.config_text)
        .map_err(ReportError::Config)?;
    let n = header.vehicles as usize;
    if n == 0 {
        return Err(ReportError::Inconsistent(
            "the header declares 0 vehicles".into(),
        ));
    }
    for r in &log.ticks {
        if r.vehicles.len() != n {
            return Err(ReportError::Inconsistent(format!(
                "tick {} records {} vehicles, the header declares {n}",
                r.tick,
                r.vehicles.len()
            )));
        }
        if let Some(v) = r.vehicles.iter().skip(1).position(|v| v.gap.is_none()) {
            return Err(ReportError::Inconsistent(format!(
                "tick {}: follower {} has no gap",
                r.tick,
                v + 1
            )));
        }
    }
    let metrics = Metrics::compute(&log, &config);
    Ok(Report {
        log,
        config,
        metrics,
    })
}
