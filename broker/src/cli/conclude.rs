//! How `sim` and `run` end: the summary first (never lost), then the files asked for,
//! then the exit code.

use std::path::Path;

use platoon_shared::metrics::Summary;

use super::args::RunArgs;
use super::CliError;
use crate::report::{self, csv, figure};

/// Prints `summary` (one JSON line with `--json`, else the table), writes the figure and
/// table asked for, and returns the exit code: 130 when stopped by a signal, 1 when an
/// output failed or (with `--fail-on-collision`) the run collided, 0 otherwise.
pub fn conclude(args: &RunArgs, log: &Path, summary: &Summary, interrupted: bool) -> i32 {
    if args.json {
        match serde_json::to_string(summary) {
            Ok(line) => println!("{line}"),
            Err(e) => {
                eprintln!("platoon: cannot print the summary: {e}");
                return 1;
            }
        }
    } else {
        print!("{}", summary.table());
    }
    let mut code = 0;
    if let Err(e) = write_outputs(args, log) {
        eprintln!("platoon: {e}");
        code = e.exit_code();
    }
    if interrupted {
        130
    } else if code != 0 {
        code
    } else if args.fail_on_collision && !summary.collisions.is_empty() {
        eprintln!(
            "platoon: {} collision(s) (--fail-on-collision)",
            summary.collisions.len()
        );
        1
    } else {
        0
    }
}

/// The figure and the CSV table of the log at `log`, if asked for.
fn write_outputs(args: &RunArgs, log: &Path) -> Result<(), CliError> {
    if args.svg.is_none() && args.csv.is_none() {
        return Ok(());
    }
    let rep = report::report(log).map_err(|source| CliError::Report {
        path: log.to_path_buf(),
        source: Box::new(source),
    })?;
    if let Some(path) = &args.svg {
        figure::write_figure(&rep.log, &rep.config, path)
            .map_err(|e| super::report::output_error(path, "figure", e))?;
    }
    if let Some(path) = &args.csv {
        csv::write_csv(&rep.log, &rep.config, path)
            .map_err(|e| super::report::output_error(path, "table", e))?;
    }
    Ok(())
}
