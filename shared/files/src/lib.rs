//! # platoon-files: the model's files, on disk
//!
//! `platoon-shared` decides what happens in a run and does no I/O; the formats of its
//! files (the scenario TOML, the run log's frames) are defined there as pure functions of
//! text and bytes. This crate is the thin layer that touches the file system: it reads a
//! scenario config from a path, creates a run log file and reads one back. Every process
//! that needs a file (the command line, the clock agent, a vehicle agent) goes through
//! it, so the model crate stays free of paths and file handles.
//!
//! It may depend on `platoon-shared` only.

#![deny(missing_docs)]

use std::fs::File;
use std::io::{BufWriter, Read};
use std::path::Path;

use platoon_shared::config::{self, ConfigError, LoadedConfig};
use platoon_shared::runlog::{self, RunHeader, RunLog, RunLogError, RunLogWriter};

/// Reads, parses and validates the scenario config at `path`.
///
/// Errors: [`ConfigError::Unreadable`] when the file cannot be read as UTF-8 text, and
/// every error of [`config::parse`].
pub fn load_config(path: &Path) -> Result<LoadedConfig, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Unreadable {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    let config = config::parse(path, &text)?;
    Ok(LoadedConfig {
        config,
        text,
        path: path.to_path_buf(),
    })
}

/// Creates (or truncates) the run log at `path`, creating missing parent folders, and
/// writes its header. The writer flushes after every tick.
pub fn create_log(
    path: &Path,
    header: &RunHeader,
) -> Result<RunLogWriter<BufWriter<File>>, RunLogError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)?;
    }
    let file = File::create(path)?;
    RunLogWriter::new(BufWriter::new(file), header)
}

/// Reads the run log at `path` (see [`runlog::read_bytes`]).
///
/// The magic and version are checked on the first bytes before the rest of the file is
/// read, so a path to something that is not a run log (even an endless device) fails at
/// once.
pub fn read_log(path: &Path) -> Result<RunLog, RunLogError> {
    let mut file = File::open(path)?;
    let mut bytes = Vec::new();
    (&mut file)
        .take(runlog::PREAMBLE_LEN as u64)
        .read_to_end(&mut bytes)?;
    runlog::check_preamble(&bytes)?;
    file.read_to_end(&mut bytes)?;
    runlog::read_bytes(&bytes)
}
