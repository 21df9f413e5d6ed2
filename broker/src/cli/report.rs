//! `platoon report LOG... [--svg FILE] [--plot PANELS] [--csv FILE] [--json]`: the
//! metrics of run logs, and optionally a figure and a per-tick table.
//!
//! Exit codes (interfaces.md): a file that is not a readable run log (missing, random
//! bytes, damaged, a header whose config does not parse) is bad input, exit 2 with one
//! line naming the file, as are a figure of another kind than `.svg`/`.png`, a CSV of
//! several logs and logs of different vehicle counts in one figure: all checked before
//! anything is written. A cut-off log (no footer) is reported from its complete ticks
//! after a warning on stderr containing `truncated`, exit 0. A figure or table that
//! cannot be written is a failure, exit 1, naming the file.

use std::path::{Path, PathBuf};

use super::CliError;
use crate::input::InputError;
use crate::report::compare::{self, PanelKind, Run};
use crate::report::figure;
use crate::report::{self, csv, Report, ReportError};

/// What `platoon report` was asked.
pub struct ReportArgs {
    /// The run logs.
    pub logs: Vec<PathBuf>,
    /// The figure file.
    pub svg: Option<PathBuf>,
    /// The figure's panels (empty: the paper's figure for one log, every panel else).
    pub plot: Vec<PanelKind>,
    /// The CSV file.
    pub csv: Option<PathBuf>,
    /// JSON on stdout.
    pub json: bool,
}

/// Reports the logs: prints the metrics (a table per log on stdout, or JSON), writes the
/// figure and the CSV table if asked.
pub fn run(args: &ReportArgs) -> Result<(), CliError> {
    check_flags(args)?;
    let mut reports = Vec::with_capacity(args.logs.len());
    for log in &args.logs {
        let rep = report::report(log).map_err(|e| input_error(log, &e))?;
        if let Some(warning) = rep.truncation_warning(log) {
            tracing::warn!("{warning}");
        }
        reports.push(rep);
    }
    if let Some(path) = &args.svg {
        write_figure(args, &reports, path)?;
    }
    if let (Some(path), [rep]) = (&args.csv, reports.as_slice()) {
        csv::write_csv(&rep.log, &rep.config, path).map_err(|e| output_error(path, "table", e))?;
    }
    print_metrics(args, &reports)
}

/// Every flag that can be checked before a log is read.
fn check_flags(args: &ReportArgs) -> Result<(), CliError> {
    for (flag, path) in [("--svg", &args.svg), ("--csv", &args.csv)] {
        let Some(path) = path else { continue };
        if let Some(log) = args.logs.iter().find(|l| super::args::same_file(path, l)) {
            let why = format!("{}: is a run log being reported", log.display());
            return Err(InputError::flag(flag, why).into());
        }
    }
    if let Some(svg) = &args.svg {
        super::args::check_figure(svg)?;
    }
    if args.csv.is_some() && args.logs.len() > 1 {
        let why = "a table is written for one log at a time".to_string();
        return Err(InputError::flag("--csv", why).into());
    }
    if !args.plot.is_empty() && args.svg.is_none() {
        let why = "the panels are those of a figure: give --svg FILE".to_string();
        return Err(InputError::flag("--plot", why).into());
    }
    Ok(())
}

/// The paper's figure for one log without `--plot`, the chosen panels otherwise.
fn write_figure(args: &ReportArgs, reports: &[Report], path: &Path) -> Result<(), CliError> {
    if let ([rep], true) = (reports, args.plot.is_empty()) {
        return figure::write_figure(&rep.log, &rep.config, path)
            .map_err(|e| output_error(path, "figure", e));
    }
    let runs: Vec<Run<'_>> = args
        .logs
        .iter()
        .zip(reports)
        .map(|(log, rep)| {
            Run::of(
                run_name(rep).unwrap_or_else(|| legend_name(log, &args.logs)),
                rep,
            )
        })
        .collect();
    compare::check_runs(&runs).map_err(|why| InputError::flag("--svg", why))?;
    compare::write(&runs, &PanelKind::resolve(&args.plot), path)
        .map_err(|e| output_error(path, "figure", e))
}

/// The name a run was given with `--name`, when it was (its id's name is not the one its
/// config's file name gives).
fn run_name(rep: &Report) -> Option<String> {
    let h = &rep.log.header;
    let stem = Path::new(&h.config_path)
        .file_stem()?
        .to_string_lossy()
        .into_owned();
    let name = platoon_wire::names::run_name(&h.run_id);
    // Sweep runs have content-hash ids without a name.
    let has_name = name != h.run_id;
    (has_name && name != platoon_wire::names::name_for(&stem)).then(|| name.to_string())
}

/// A log's name in a legend: its file name, or its path when two logs share the name.
fn legend_name(log: &Path, all: &[PathBuf]) -> String {
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned());
    let own = name(log);
    let shared = all.iter().filter(|p| name(p) == own).count() > 1;
    match own {
        Some(n) if !shared => n,
        _ => log.display().to_string(),
    }
}

fn print_metrics(args: &ReportArgs, reports: &[Report]) -> Result<(), CliError> {
    let json_error = |e: serde_json::Error| CliError::Report {
        path: args.logs[0].clone(),
        source: Box::new(ReportError::Json(e)),
    };
    match (reports, args.json) {
        ([rep], true) => println!(
            "{}",
            serde_json::to_string(&rep.metrics).map_err(json_error)?
        ),
        ([rep], false) => print!("{}", rep.metrics.table()),
        (_, true) => {
            let all: Vec<serde_json::Value> = args
                .logs
                .iter()
                .zip(reports)
                .map(|(log, rep)| serde_json::json!({"log": log, "metrics": rep.metrics}))
                .collect();
            println!("{}", serde_json::to_string(&all).map_err(json_error)?);
        }
        (_, false) => {
            for (log, rep) in args.logs.iter().zip(reports) {
                println!("== {}", log.display());
                print!("{}", rep.metrics.table());
            }
        }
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
