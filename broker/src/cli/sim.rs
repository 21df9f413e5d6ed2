//! `platoon sim CONFIG`: the whole platoon in one process.

use std::path::{Path, PathBuf};

use platoon_shared::config;

use super::CliError;
use crate::input::InputError;
use crate::sim::{self, SimOptions};

/// Command-line options of `sim` (and of `run`, which shares them).
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Scenario config (TOML).
    pub config: PathBuf,
    /// Run log to write (default: runs/<run id>.log).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the channel (default: the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Simulated duration in seconds (default: the config's).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Print the run summary as one JSON object on the last stdout line.
    #[arg(long)]
    pub json: bool,
    /// Also write the four-panel figure of the run to this SVG file.
    #[arg(long)]
    pub svg: Option<PathBuf>,
}

/// A run id unique on this machine: the config's name and 32 bits from the clock and
/// the process id. (Ids never enter the trajectory or its digest.)
pub fn new_run_id(config: &Path) -> String {
    let stem = config
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("run")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect::<String>();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let mut x = (nanos as u64) ^ (u64::from(std::process::id()) << 32);
    x = (x ^ (x >> 33)).wrapping_mul(0xff51_afd7_ed55_8ccd);
    x ^= x >> 33;
    format!("{stem}-{:08x}", x as u32)
}

/// Loads and validates a scenario, turning every problem into an exit-2 input error.
pub fn load_config(path: &Path) -> Result<config::LoadedConfig, CliError> {
    config::load(path).map_err(|e| CliError::Invalid(e.to_string()))
}

/// Checks the `--duration` override.
pub fn check_duration(path: &Path, duration: Option<f64>) -> Result<(), CliError> {
    match duration {
        Some(d) if !(d.is_finite() && d > 0.0) => Err(CliError::Input(InputError::new(
            path,
            "--duration",
            "must be a positive number of seconds",
        ))),
        _ => Ok(()),
    }
}

/// Runs `platoon sim`.
pub fn run(args: &RunArgs, dump_instances: Option<PathBuf>) -> Result<i32, CliError> {
    let loaded = load_config(&args.config)?;
    check_duration(&args.config, args.duration)?;
    let run_id = new_run_id(&args.config);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{run_id}.log")));
    let options = SimOptions {
        seed: args.seed.unwrap_or(loaded.config.seed),
        ticks: loaded.config.ticks_for(args.duration),
        out: out.clone(),
        dump_instances,
        run_id: run_id.clone(),
        progress: true,
    };
    eprintln!("platoon sim: run {run_id}, log {}", out.display());
    let terminate = platoon_wire::process::termination_flag();
    let summary =
        sim::run(&loaded, &options, &terminate).map_err(|e| CliError::Failed(e.to_string()))?;
    if let Some(svg) = &args.svg {
        write_figure(&out, svg)?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary).expect("summaries serialise")
        );
    } else {
        print!("{}", summary.table());
    }
    Ok(if summary.complete { 0 } else { 130 })
}

/// Writes the four-panel figure of the log at `log` to `svg`.
pub fn write_figure(log: &Path, svg: &Path) -> Result<(), CliError> {
    let failed = |e: crate::report::ReportError| CliError::Failed(e.to_string());
    let report = crate::report::report(log).map_err(failed)?;
    crate::report::figure::write_svg(&report.log, &report.config, svg).map_err(failed)
}
