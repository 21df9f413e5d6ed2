//! `platoon report RUN_LOG [--svg FILE] [--csv FILE] [--json]`: the metrics of a run log,
//! and optionally its figure and its per-tick table.
//!
//! Exit codes (interfaces.md): a file that is not a readable run log (missing, random
//! bytes, damaged, a header whose config does not parse) is bad input, exit 2 with one
//! line naming the file. A cut-off log (no footer) is reported from its complete ticks
//! after a warning on stderr containing `truncated`, exit 0. A figure or table that cannot
//! be written is a failure, exit 1, naming the file.

use std::path::Path;

use super::CliError;
use crate::input::InputError;
use crate::report::{self, csv, figure, ReportError};

/// Reports the run log at `log`: prints the metrics table on stdout (with `json`, one
/// JSON object line of the metrics instead), writes the SVG figure to `svg` and the CSV
/// table to `csv` if given.
pub fn run(log: &Path, svg: Option<&Path>, csv: Option<&Path>, json: bool) -> Result<(), CliError> {
    for (flag, path) in [("--svg", svg), ("--csv", csv)] {
        if path.is_some_and(|p| super::args::same_file(p, log)) {
            let why = format!("{}: is the run log being reported", log.display());
            return Err(InputError::flag(flag, why).into());
        }
    }
    let rep = report::report(log).map_err(|e| input_error(log, &e))?;
    if let Some(warning) = rep.truncation_warning(log) {
        tracing::warn!("{warning}");
    }
    if let Some(path) = svg {
        figure::write_svg(&rep.log, &rep.config, path)
            .map_err(|e| output_error(path, "figure", e))?;
    }
    if let Some(path) = csv {
        csv::write_csv(&rep.log, &rep.config, path).map_err(|e| output_error(path, "table", e))?;
    }
    if json {
        let line = serde_json::to_string(&rep.metrics).map_err(|e| CliError::Report {
            path: log.to_path_buf(),
            source: Box::new(ReportError::Json(e)),
        })?;
        println!("{line}");
    } else {
        print!("{}", rep.metrics.table());
    }
    Ok(())
}

/// A log that cannot be reported: exit 2, one line naming the file.
pub(super) fn input_error(log: &Path, e: &ReportError) -> CliError {
    let message = match e {
        ReportError::Log(inner) => inner.to_string(),
        other => other.to_string(),
    };
    // One line, whatever the cause says.
    let message = message.replace(['\n', '\r'], " ");
    CliError::Input(InputError::new(log, "", message))
}

/// An output that cannot be written: exit 1, naming the file.
pub(super) fn output_error(path: &Path, what: &'static str, e: ReportError) -> CliError {
    match e {
        ReportError::Write { source, .. } => CliError::Output {
            path: path.to_path_buf(),
            what,
            source,
        },
        source => CliError::Report {
            path: path.to_path_buf(),
            source: Box::new(source),
        },
    }
}
