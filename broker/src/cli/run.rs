//! `platoon run CONFIG` (the launcher) and `platoon clock` (the clock agent it starts).

use super::args::{ClockArgs, RealtimeArgs, RunArgs};
use super::conclude::conclude;
use super::CliError;
use crate::clock::{self, ClockOptions};
use crate::input::InputError;
use crate::launcher::{self, LaunchOptions};
use crate::plan::RunPlan;

/// Runs `platoon run`; returns the exit code.
pub fn run(args: &RunArgs, realtime: &RealtimeArgs) -> Result<i32, CliError> {
    let rate = realtime.rate()?;
    let fault = realtime.fault.as_deref().map(parse_fault).transpose()?;
    let resolved = args.resolve()?;
    let terminate = platoon_wire::process::termination_flag();
    let options = LaunchOptions {
        plan: RunPlan {
            run_id: resolved.run_id.clone(),
            seed: resolved.seed,
            loaded: resolved.loaded,
            overrides: resolved.overrides,
            ticks: resolved.ticks,
            out: resolved.out.clone(),
            realtime: realtime.realtime,
            rate,
        },
        trivial: realtime.trivial_controllers,
        fault,
    };
    launcher::preflight(&options)?;
    // The launcher's first line, which scripts and the soak read the run id from.
    tracing::info!("run {}, log {}", resolved.run_id, resolved.out.display());
    let outcome = launcher::launch(&options, &terminate);
    if let Some(failure) = &outcome.failure {
        eprintln!("platoon run: {failure}");
    }
    let Some(summary) = &outcome.summary else {
        return Ok(if outcome.interrupted { 130 } else { 1 });
    };
    let code = conclude(args, &resolved.out, summary, outcome.interrupted);
    Ok(if code == 0 && outcome.failure.is_some() {
        1
    } else {
        code
    })
}

/// Runs the clock agent (`platoon clock`, started by the launcher).
pub fn clock(args: &ClockArgs) -> Result<i32, CliError> {
    // Orphan guard: if the launcher dies (even by SIGKILL) the kernel sends SIGTERM,
    // and the clock ends the run in order (log closed, vehicles told).
    platoon_wire::process::die_with_parent();
    let overrides = platoon_shared::config::overrides::parse_all(&args.set)?;
    let loaded = platoon_files::load_config_with(&args.config, &overrides)?;
    let terminate = platoon_wire::process::termination_flag();
    let options = ClockOptions {
        plan: RunPlan {
            run_id: args.run_id.clone(),
            loaded,
            overrides: args.set.clone(),
            seed: args.seed,
            ticks: args.ticks,
            out: args.out.clone(),
            realtime: args.realtime,
            rate: args.rate,
        },
        barrier_stats: args.barrier_stats,
    };
    clock::run(&options, &terminate)?;
    Ok(0)
}

/// `VEHICLE:FAULT` of `--fault`.
fn parse_fault(spec: &str) -> Result<(usize, String), CliError> {
    let bad = || InputError::flag("--fault", format!("{spec}: expected VEHICLE:FAULT"));
    let (vehicle, fault) = spec.split_once(':').ok_or_else(bad)?;
    Ok((vehicle.parse().map_err(|_| bad())?, fault.to_string()))
}
