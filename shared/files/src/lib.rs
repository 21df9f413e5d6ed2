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

/// Largest leader profile file read (bytes): a million rows fit well within it.
pub const MAX_PROFILE_BYTES: u64 = 64 << 20;

/// Reads, parses and validates the scenario config at `path` (no overrides).
///
/// Errors: [`ConfigError::Unreadable`] when the file cannot be read as UTF-8 text, and
/// every error of [`config::parse`].
pub fn load_config(path: &Path) -> Result<LoadedConfig, ConfigError> {
    load_config_with(path, &[])
}

/// Reads the scenario config at `path`, applies `overrides` (`--set`, in order) and
/// validates the result; reads a leader profile CSV and records its content.
///
/// The loaded config's [`LoadedConfig::text`] is the resolved config: the file's text
/// with the overridden values edited in and a `leader.profile_csv` path replaced by the
/// file's content (`leader.profile_csv_text`), so that it alone reproduces the run. A
/// profile path written in the file is relative to the file's folder; one given with
/// `--set` is relative to the current directory, as any path on a command line.
///
/// Errors: as [`load_config`], plus [`ConfigError::Override`] for an override at fault
/// and errors naming the profile file (`profiles/x.csv: line 3, column 2 (speed_mps):
/// ...`).
pub fn load_config_with(
    path: &Path,
    overrides: &[config::Override],
) -> Result<LoadedConfig, ConfigError> {
    let text = read_config_text(path)?;
    resolve_config(path, &text, overrides)
}

/// The text of the config file at `path` (for [`resolve_config`], when one file is
/// resolved many times, as a sweep's runs are).
pub fn read_config_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::Unreadable {
        file: path.display().to_string(),
        message: e.to_string(),
    })
}

/// [`load_config_with`] of the file `path` whose text is `text` (already read).
pub fn resolve_config(
    path: &Path,
    text: &str,
    overrides: &[config::Override],
) -> Result<LoadedConfig, ConfigError> {
    let (mut resolved, mut config) = config::parse_with(path, text, overrides)?;
    if let Some(csv_path) = config.leader.profile_csv.clone() {
        let from_flag = overrides.iter().any(|o| o.key == "leader.profile_csv");
        let base = if from_flag { None } else { path.parent() };
        let csv_file =
            base.map_or_else(|| Path::new(&csv_path).to_path_buf(), |b| b.join(&csv_path));
        let csv = read_profile(&csv_file)?;
        resolved = config::overrides::embed_profile_csv(&resolved, &csv)?;
        config = config::parse(path, &resolved)?;
    }
    Ok(LoadedConfig {
        config,
        text: resolved,
        path: path.to_path_buf(),
    })
}

/// The text of a leader profile file, checked as a profile (errors name the file, the
/// line and the column).
fn read_profile(path: &Path) -> Result<String, ConfigError> {
    let file = path.display().to_string();
    let unreadable = |message: String| ConfigError::Unreadable {
        file: file.clone(),
        message,
    };
    let mut text = String::new();
    File::open(path)
        .and_then(|f| f.take(MAX_PROFILE_BYTES + 1).read_to_string(&mut text))
        .map_err(|e| unreadable(e.to_string()))?;
    if text.len() as u64 > MAX_PROFILE_BYTES {
        return Err(unreadable(format!(
            "larger than {} MiB",
            MAX_PROFILE_BYTES >> 20
        )));
    }
    config::profile_csv::parse(&text).map_err(|e| ConfigError::Invalid {
        file,
        field: String::new(),
        message: e.to_string(),
    })?;
    Ok(text)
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
