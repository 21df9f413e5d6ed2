//! The command-line options of `sim`, `run` and the clock agent, and the checks they pass
//! before anything runs.
//!
//! A run can take minutes; a mistake in a flag or an output path must not surface only at
//! its end. So every flag is checked against its documented range, and every output path
//! is tried for writing, before the first tick. Errors about a flag name the flag
//! (`--duration: ...`), not the config.

use std::path::{Path, PathBuf};

use platoon_shared::config::validate::{run_ticks, TicksError};
use platoon_shared::config::{self, LoadedConfig, MAX_TICKS};

use super::CliError;
use crate::input::InputError;

/// Slowest and fastest `--rate` of a real-time run (times real time).
pub const RATE_RANGE: (f64, f64) = (1e-3, 1e3);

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
    /// Simulated duration in seconds, a whole number of ticks (default: the config's).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Change a config value: a dotted key and a TOML value (`--set tau=0.5`,
    /// `--set channel.model=gilbert-elliott`); any number, applied in order.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print the run summary as one JSON object on stdout (and nothing else there).
    #[arg(long)]
    pub json: bool,
    /// Also write the four-panel figure of the run to this SVG file.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// Also write one CSV row per tick and vehicle to this file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Exit 1 when the run had a collision (a collision is otherwise a result: exit 0).
    #[arg(long)]
    pub fail_on_collision: bool,
    /// Name the run: its id becomes NAME-<ULID> (default: the config's file name), and
    /// `platoon monitor --run NAME` finds it. a-z, 0-9 and single dashes, at most 37.
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
}

/// Options of `platoon run` beyond those it shares with `sim`.
#[derive(clap::Args, Debug, Clone)]
pub struct RealtimeArgs {
    /// Pace ticks in wall time (ts per tick, divided by --rate).
    #[arg(long)]
    pub realtime: bool,
    /// Speed-up of real time with --realtime, from 0.001 to 1000 (2 = twice as fast).
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// (tests only) VEHICLE:FAULT — start that vehicle's first process misbehaving
    /// (crash-after:N, hang-after:N, garbage-packets, bad-commands).
    #[arg(long, hide = true)]
    pub fault: Option<String>,
    /// (benchmarks only) Vehicles answer at once without solving; the clock agent prints
    /// the barrier time per tick on stderr.
    #[arg(long, hide = true)]
    pub trivial_controllers: bool,
}

/// A run across hosts: where this host's side of the link listens or connects, and its
/// TLS files.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct TlsArgs {
    /// CA certificate (PEM) both hosts' certificates are signed by: a `tls/` link
    /// with mutual TLS.
    #[arg(long, value_name = "FILE", requires_all = ["tls_cert", "tls_key"])]
    pub tls_ca: Option<PathBuf>,
    /// This host's certificate (PEM).
    #[arg(long, value_name = "FILE", requires_all = ["tls_ca", "tls_key"])]
    pub tls_cert: Option<PathBuf>,
    /// This host's private key (PEM).
    #[arg(long, value_name = "FILE", requires_all = ["tls_ca", "tls_cert"])]
    pub tls_key: Option<PathBuf>,
}

/// Options of `platoon run` for a run across hosts.
#[derive(clap::Args, Debug, Clone)]
pub struct ListenArgs {
    /// Listen for hosts joining the run (`platoon join`) on this endpoint only:
    /// tcp/ADDR:PORT, or tls/ADDR:PORT with the --tls files.
    #[arg(long, value_name = "ENDPOINT", requires = "remote_vehicles")]
    pub listen: Option<String>,
    /// The vehicles that run on the joining host (A..B: A to B, both included); the
    /// run waits for them to join.
    #[arg(long, value_name = "A..B", requires = "listen")]
    pub remote_vehicles: Option<crate::plan::VehicleRange>,
    /// TLS files of this host.
    #[command(flatten)]
    pub tls: TlsArgs,
}

/// Arguments of the internal `platoon clock` subcommand.
#[derive(clap::Args, Debug, Clone)]
pub struct ClockArgs {
    /// The run id.
    #[arg(long)]
    pub run_id: String,
    /// Scenario config.
    #[arg(long)]
    pub config: PathBuf,
    /// The run's `--set` overrides, as given to the launcher.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seed of the channel.
    #[arg(long)]
    pub seed: u64,
    /// Ticks to run.
    #[arg(long)]
    pub ticks: u64,
    /// Run log path.
    #[arg(long)]
    pub out: PathBuf,
    /// Pace in wall time.
    #[arg(long)]
    pub realtime: bool,
    /// Speed-up of real time.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Print barrier-time percentiles (publish to last command) on stderr at the end.
    #[arg(long, hide = true)]
    pub barrier_stats: bool,
    /// The vehicles that run on another host, joined through a link.
    #[arg(long, value_name = "A..B")]
    pub remote_vehicles: Option<crate::plan::VehicleRange>,
}

/// A run, resolved from the command line and checked.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The scenario, `--set` applied.
    pub loaded: LoadedConfig,
    /// The `--set` arguments as given (the run's other processes apply them too).
    pub overrides: Vec<String>,
    /// The run id.
    pub run_id: String,
    /// Seed of the channel.
    pub seed: u64,
    /// Ticks to run.
    pub ticks: u64,
    /// The run log.
    pub out: PathBuf,
}

impl RunArgs {
    /// Loads the config, checks every flag and output path, and names the run.
    pub fn resolve(&self) -> Result<Resolved, CliError> {
        let overrides = config::overrides::parse_all(&self.set)?;
        let loaded = platoon_files::load_config_with(&self.config, &overrides)?;
        let ticks = ticks_of_duration(&loaded, self.duration)?;
        let run_id = match &self.name {
            Some(name) => named_run_id(name)?,
            None => new_run_id(&self.config),
        };
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("runs").join(format!("{run_id}.log")));
        let inputs = [self.config.as_path()];
        check_output("--out", &out, &inputs)?;
        if let Some(svg) = &self.svg {
            check_figure(svg)?;
            check_output("--svg", svg, &inputs)?;
        }
        if let Some(csv) = &self.csv {
            check_output("--csv", csv, &inputs)?;
        }
        for (flag, path) in [("--svg", &self.svg), ("--csv", &self.csv)] {
            if path.as_deref().is_some_and(|p| same_file(p, &out)) {
                return Err(InputError::flag(flag, "is the run log (--out) itself").into());
            }
        }
        Ok(Resolved {
            seed: self.seed.unwrap_or(loaded.config.seed),
            loaded,
            overrides: self.set.clone(),
            run_id,
            ticks,
            out,
        })
    }
}

impl RealtimeArgs {
    /// The checked `--rate` (1 when not given).
    pub fn rate(&self) -> Result<f64, CliError> {
        let Some(rate) = self.rate else {
            return Ok(1.0);
        };
        if !self.realtime {
            return Err(InputError::flag("--rate", "applies only with --realtime").into());
        }
        let (lo, hi) = RATE_RANGE;
        if !(rate.is_finite() && (lo..=hi).contains(&rate)) {
            return Err(InputError::flag(
                "--rate",
                format!("{rate} is not a number from {lo} to {hi}"),
            )
            .into());
        }
        Ok(rate)
    }
}

/// The ticks of `--duration` (the config's duration without it).
pub(super) fn ticks_of_duration(
    loaded: &LoadedConfig,
    duration: Option<f64>,
) -> Result<u64, CliError> {
    let Some(d) = duration else {
        return Ok(loaded.config.ticks());
    };
    let ts = loaded.config.ts;
    let why = match run_ticks(d, ts) {
        Ok(ticks) => return Ok(ticks),
        Err(TicksError::NotFinite | TicksError::NotPositive) => {
            format!("{d} is not a positive number of seconds")
        }
        Err(TicksError::UnderOneTick) => format!("{d} s is less than one tick (ts = {ts} s)"),
        Err(TicksError::NotWhole) => format!("{d} s is not a whole number of ticks (ts = {ts} s)"),
        Err(TicksError::TooMany) => format!("{d} s is more than {MAX_TICKS} ticks"),
    };
    Err(InputError::flag("--duration", why).into())
}

/// `--svg PATH` names a figure file this build writes (`.svg` or `.png`).
pub(super) fn check_figure(path: &Path) -> Result<(), CliError> {
    crate::report::figure::FigureFormat::of_file(path)
        .map(drop)
        .map_err(|why| InputError::flag("--svg", why).into())
}

/// `path` ends in `.ext` (case-insensitive); the only format written for `flag`.
pub(super) fn check_extension(flag: &str, path: &Path, ext: &str) -> Result<(), CliError> {
    let ok = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext));
    if ok {
        return Ok(());
    }
    Err(InputError::flag(
        flag,
        format!(
            "{}: only {} files are written (the name must end in .{ext})",
            path.display(),
            ext.to_uppercase()
        ),
    )
    .into())
}

/// Whether `a` and `b` name the same file (both exist and resolve to one path, or are
/// the same path as written).
pub(super) fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// `path` can be written and is none of the `inputs`: its folder exists (or is
/// created) and the file can be created there. A probe file that did not exist before
/// is removed again.
pub(super) fn check_output(flag: &str, path: &Path, inputs: &[&Path]) -> Result<(), CliError> {
    let bad = |why: String| -> CliError {
        InputError::flag(flag, format!("{}: {why}", path.display())).into()
    };
    if path.is_dir() {
        return Err(bad("is a folder".into()));
    }
    if let Some(input) = inputs.iter().find(|input| same_file(path, input)) {
        return Err(bad(format!(
            "is the input {}; it would be overwritten",
            input.display()
        )));
    }
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| bad(format!("cannot create its folder: {e}")))?;
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .map_err(|e| bad(format!("cannot be written: {e}")))?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

/// The id of a run named `name` by `--name`: `name` and a fresh ULID, refused unless
/// the id keeps the name exactly (so that `monitor --run NAME` finds it).
fn named_run_id(name: &str) -> Result<String, CliError> {
    let id = platoon_wire::names::new_run_id(name);
    if platoon_wire::names::run_name(&id) == name {
        return Ok(id);
    }
    let why = format!(
        "{name:?}: a name is 1 to {} characters of a-z, 0-9 and single dashes, not at either end",
        platoon_wire::names::MAX_NAME
    );
    Err(InputError::flag("--name", why).into())
}

/// A run id unique across hosts: the config's name (by the one rule of
/// [`platoon_wire::names::run_id_for`]) and a fresh ULID. (Ids never enter the
/// trajectory or its digest.)
pub fn new_run_id(config: &Path) -> String {
    let stem = config
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    platoon_wire::names::new_run_id(&stem)
}
