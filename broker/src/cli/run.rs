//! `platoon run CONFIG` (the launcher) and `platoon clock` (the clock agent it starts).

use std::path::PathBuf;

use platoon_wire::{MAX_HORIZON, MAX_VEHICLES, MAX_WINDOW};

use super::sim::{check_duration, load_config, new_run_id, write_figure, RunArgs};
use super::CliError;
use crate::clock::{self, ClockOptions};
use crate::input::InputError;
use crate::launcher::{self, LaunchOptions};
use crate::plan::RunPlan;

/// Options of `platoon run` beyond those it shares with `sim`.
#[derive(clap::Args, Debug, Clone)]
pub struct RealtimeArgs {
    /// Pace ticks in wall time (ts per tick, divided by --rate).
    #[arg(long)]
    pub realtime: bool,
    /// Speed-up of real time with --realtime (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// (tests only) VEHICLE:FAULT — start that vehicle's first process misbehaving
    /// (crash-after:N, hang-after:N, garbage-packets).
    #[arg(long, hide = true)]
    pub fault: Option<String>,
    /// (benchmarks only) Vehicles answer at once without solving; the clock agent prints
    /// the barrier time per tick on stderr.
    #[arg(long, hide = true)]
    pub trivial_controllers: bool,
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
}

/// Fields the wire cannot carry beyond its capacities.
fn check_wire_limits(
    args: &RunArgs,
    loaded: &platoon_shared::config::LoadedConfig,
) -> Result<(), CliError> {
    let c = &loaded.config;
    let limit = |field: &str, value: usize, max: usize| {
        if value > max {
            Err(CliError::Input(InputError::new(
                &args.config,
                field,
                format!("is {value}; a multi-process run carries at most {max}"),
            )))
        } else {
            Ok(())
        }
    };
    limit("vehicles", c.vehicles, MAX_VEHICLES)?;
    limit("horizon", c.horizon, MAX_HORIZON)?;
    limit("gp.window", c.gp.window, MAX_WINDOW)
}

/// Runs `platoon run`.
pub fn run(args: &RunArgs, realtime: &RealtimeArgs) -> Result<i32, CliError> {
    let loaded = load_config(&args.config)?;
    check_duration(&args.config, args.duration)?;
    check_wire_limits(args, &loaded)?;
    if !(realtime.rate.is_finite() && realtime.rate > 0.0) {
        return Err(CliError::Input(InputError::new(
            &args.config,
            "--rate",
            "must be a positive number",
        )));
    }
    let terminate = platoon_wire::process::termination_flag();
    let run_id = new_run_id(&args.config);
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("{run_id}.log")));
    let ticks = loaded.config.ticks_for(args.duration);
    let options = LaunchOptions {
        plan: RunPlan {
            run_id: run_id.clone(),
            seed: args.seed.unwrap_or(loaded.config.seed),
            loaded,
            ticks,
            out: out.clone(),
            realtime: realtime.realtime,
            rate: realtime.rate,
        },
        trivial: realtime.trivial_controllers,
        fault: match &realtime.fault {
            None => None,
            Some(spec) => Some(parse_fault(&args.config, spec)?),
        },
    };
    println!("platoon run: run {run_id}, log {}", out.display());
    let outcome = launcher::launch(&options, terminate);
    if let Some(failure) = &outcome.failure {
        eprintln!("platoon run: {failure}");
    }
    if let Some(summary) = &outcome.summary {
        if let Some(svg) = &args.svg {
            if let Err(e) = write_figure(&out, svg) {
                eprintln!("platoon run: {e}");
            }
        }
        if args.json {
            println!(
                "{}",
                serde_json::to_string(summary).expect("summaries serialise")
            );
        } else {
            print!("{}", summary.table());
        }
    }
    Ok(if outcome.interrupted {
        130
    } else if outcome.failure.is_some() || outcome.summary.is_none() {
        1
    } else {
        0
    })
}

/// Runs the clock agent (`platoon clock`, started by the launcher).
pub fn clock(args: &ClockArgs) -> Result<i32, CliError> {
    // Orphan guard: if the launcher dies (even by SIGKILL) the kernel sends SIGTERM,
    // and the clock ends the run in order (log closed, vehicles told).
    platoon_wire::process::die_with_parent();
    let loaded = load_config(&args.config)?;
    let terminate = platoon_wire::process::termination_flag();
    let options = ClockOptions {
        plan: RunPlan {
            run_id: args.run_id.clone(),
            loaded,
            seed: args.seed,
            ticks: args.ticks,
            out: args.out.clone(),
            realtime: args.realtime,
            rate: args.rate,
        },
        barrier_stats: args.barrier_stats,
    };
    match clock::run(&options, terminate) {
        Ok(_) => Ok(0),
        Err(e) => Err(CliError::Failed(format!("clock agent: {e}"))),
    }
}

/// `VEHICLE:FAULT` of `--fault`.
fn parse_fault(config: &std::path::Path, spec: &str) -> Result<(usize, String), CliError> {
    let bad = || {
        CliError::Input(InputError::new(
            config,
            "--fault",
            format!("{spec}: expected VEHICLE:FAULT"),
        ))
    };
    let (vehicle, fault) = spec.split_once(':').ok_or_else(bad)?;
    Ok((vehicle.parse().map_err(|_| bad())?, fault.to_string()))
}
