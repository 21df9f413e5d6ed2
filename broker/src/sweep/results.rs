//! `DIR/runs.jsonl`: one line per finished run, appended and flushed as each finishes
//! (sweeps.md section 2).
//!
//! The file is the sweep's only state, so it must survive anything: a line is written
//! whole and flushed before the next run's result; on resume a partial last line (the
//! process killed mid-write) is cut off and that run done again; a run id already present
//! is never run twice. Reading accepts the same file gzip-compressed (`runs.jsonl.gz`),
//! the form results are published in.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::input::InputError;

/// The results file's name in a sweep folder.
pub const RESULTS: &str = "runs.jsonl";
/// The compressed form `sweep report` also reads.
pub const RESULTS_GZ: &str = "runs.jsonl.gz";
/// The spec's copy in a sweep folder.
pub const SPEC_COPY: &str = "spec.toml";

/// One line of `runs.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultLine {
    /// The canonical run id.
    pub run_id: String,
    /// The run's index k in its sweep.
    pub index: usize,
    /// Its variant's name.
    pub variant: Option<String>,
    /// Its axis values and seed.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// The program that ran it: version and build commit.
    pub version: String,
    /// The run's summary (`sim --json`), absent when it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<serde_json::Value>,
    /// Why the run failed (an error, not a collision).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The lines of a results file: the complete ones, and whether a partial last line was
/// found (and where the complete ones end, in bytes).
pub struct ReadResults {
    /// The lines, in file order.
    pub lines: Vec<ResultLine>,
    /// Bytes of the complete lines (where a partial last line begins).
    pub complete_bytes: u64,
    /// A last line without its newline, or one that is not a result, was found.
    pub partial_tail: bool,
}

/// Reads `path` (gzip when it ends in `.gz`). A line that is not a result is an error
/// naming the file and the line, except a last line (a write cut short), which is
/// reported as `partial_tail`.
pub fn read(path: &Path) -> Result<ReadResults, InputError> {
    let file =
        File::open(path).map_err(|e| InputError::new(path, "", format!("cannot read: {e}")))?;
    let reader: Box<dyn Read> = if path.extension().is_some_and(|e| e == "gz") {
        Box::new(flate2::read::GzDecoder::new(file))
    } else {
        Box::new(file)
    };
    let mut reader = BufReader::new(reader);
    let mut out = ReadResults {
        lines: Vec::new(),
        complete_bytes: 0,
        partial_tail: false,
    };
    let mut buf = Vec::new();
    let mut number = 0;
    loop {
        buf.clear();
        let n = reader
            .read_until(b'\n', &mut buf)
            .map_err(|e| InputError::new(path, "", format!("cannot read: {e}")))?;
        if n == 0 {
            break;
        }
        number += 1;
        let whole = buf.ends_with(b"\n");
        let parsed = std::str::from_utf8(&buf)
            .ok()
            .and_then(|t| serde_json::from_str::<ResultLine>(t.trim_end()).ok());
        match parsed {
            Some(line) if whole => {
                out.lines.push(line);
                out.complete_bytes += n as u64;
            }
            _ => {
                // Only the last line may be cut: anything after it is corruption.
                let mut rest = Vec::new();
                let _ = reader.read_to_end(&mut rest);
                if !whole || rest.is_empty() {
                    out.partial_tail = true;
                    break;
                }
                return Err(InputError::new(
                    path,
                    format!("line {number}"),
                    "is not a result line of a sweep",
                ));
            }
        }
    }
    Ok(out)
}

/// The results file of a sweep folder, for appending: existing complete lines kept, a
/// partial last line cut off.
pub struct Appender {
    file: File,
    path: PathBuf,
}

impl Appender {
    /// Opens (or creates) `dir/runs.jsonl`; returns it and the lines already there.
    pub fn open(dir: &Path) -> Result<(Self, Vec<ResultLine>), InputError> {
        let path = dir.join(RESULTS);
        let existing = if path.exists() {
            let read = read(&path)?;
            if read.partial_tail {
                let f = OpenOptions::new()
                    .write(true)
                    .open(&path)
                    .map_err(|e| InputError::new(&path, "", format!("cannot write: {e}")))?;
                f.set_len(read.complete_bytes)
                    .map_err(|e| InputError::new(&path, "", format!("cannot cut: {e}")))?;
                tracing::warn!(
                    "{}: a partial last line was dropped; its run is done again",
                    path.display()
                );
            }
            read.lines
        } else {
            Vec::new()
        };
        let file = OpenOptions::new()
            .append(true)
            .create(true)
            .open(&path)
            .map_err(|e| InputError::new(&path, "", format!("cannot write: {e}")))?;
        Ok((Self { file, path }, existing))
    }

    /// Appends one line and flushes it to the file.
    pub fn append(&mut self, line: &ResultLine) -> std::io::Result<()> {
        let mut text = serde_json::to_string(line).map_err(std::io::Error::other)?;
        text.push('\n');
        self.file.write_all(text.as_bytes())?;
        self.file.flush()
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
