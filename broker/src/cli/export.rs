//! `platoon export RUN_LOG --mcap FILE`: a run log in another tool's format.
//!
//! The log is read exactly as `platoon report` reads it (the same errors, exit 2 for a
//! file that is not a usable run log, a warning for a cut-off one); the output path is
//! checked before the log is read, and a file that cannot be written is exit 1.

use std::path::Path;

use super::report::{input_error, output_error};
use super::CliError;
use crate::input::InputError;
use crate::report::{self, mcap};

/// Writes the run log at `log` as an MCAP file at `out`.
pub fn run(log: &Path, out: &Path) -> Result<(), CliError> {
    if super::args::same_file(out, log) {
        let why = format!("{}: is the run log being exported", log.display());
        return Err(InputError::flag("--mcap", why).into());
    }
    if out.extension().and_then(|e| e.to_str()) != Some("mcap") {
        let why = format!("{}: must end in .mcap", out.display());
        return Err(InputError::flag("--mcap", why).into());
    }
    let rep = report::report(log).map_err(|e| input_error(log, &e))?;
    if let Some(warning) = rep.truncation_warning(log) {
        tracing::warn!("{warning}");
    }
    mcap::write_mcap(&rep.log, &rep.config, out).map_err(|e| output_error(out, "MCAP file", e))
}
