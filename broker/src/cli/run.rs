//! `platoon run CONFIG` (the launcher) and `platoon clock` (the clock agent it starts).

use super::args::{ClockArgs, ListenArgs, RealtimeArgs, RunArgs};
use super::conclude::conclude;
use super::CliError;
use crate::clock::{self, ClockOptions};
use crate::input::InputError;
use crate::launcher::{self, LaunchOptions};
use crate::plan::RunPlan;

/// What `--listen` and `join` say in a build without the link.
#[cfg(not(feature = "zenoh"))]
pub(super) const NO_LINK: &str =
    "this build has no link between hosts: build it with `--features zenoh`";

/// Runs `platoon run`; returns the exit code.
pub fn run(args: &RunArgs, realtime: &RealtimeArgs, link: &ListenArgs) -> Result<i32, CliError> {
    let rate = realtime.rate()?;
    let fault = realtime.fault.as_deref().map(parse_fault).transpose()?;
    let resolved = args.resolve()?;
    let remote = match link.remote_vehicles {
        Some(range) => {
            range
                .check(resolved.loaded.config.vehicles)
                .map_err(|why| InputError::flag("--remote-vehicles", why))?;
            range.ids()
        }
        None => Vec::new(),
    };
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
            remote,
        },
        trivial: realtime.trivial_controllers,
        fault,
    };
    launcher::preflight(&options)?;
    let outcome = {
        // The link ends after the clock agent: the run's last tick has crossed it.
        let _link = listen(&options.plan, link)?;
        // The launcher's first line, which scripts and the soak read the run id from.
        tracing::info!("run {}, log {}", resolved.run_id, resolved.out.display());
        launcher::launch(&options, &terminate)
    };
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

/// The link to the hosts that join the run, for `--listen`.
#[cfg(feature = "zenoh")]
fn listen(plan: &RunPlan, link: &ListenArgs) -> Result<Option<crate::link::LinkThread>, CliError> {
    use crate::link::{Endpoints, LinkError, LinkSetup, LinkThread, Wake};
    let Some(endpoint) = &link.listen else {
        return Ok(None);
    };
    let names = platoon_wire::names::linked_services(&plan.run_id, plan.remote.iter().copied());
    let setup = LinkSetup {
        endpoints: Endpoints::Listen(endpoint.clone()),
        tls: super::join::tls_files(&link.tls),
        limits: platoon_wire::iox::RunLimits::linked(plan.loaded.config.vehicles),
        filter: Box::new(move |name| names.iter().any(|n| n == name)),
        wake: Wake::Ticks,
        run_id: Some(plan.run_id.clone()),
        remote: plan.remote.clone(),
        node_name: platoon_wire::names::link_node(&plan.run_id),
        open_within: std::time::Duration::ZERO,
    };
    match LinkThread::start(setup) {
        Ok(thread) => Ok(Some(thread)),
        Err(LinkError::Input { flag, why }) => Err(InputError::flag(flag, why).into()),
        Err(e) => Err(CliError::Link(e.to_string())),
    }
}

/// What a build without the link holds instead of one.
#[cfg(not(feature = "zenoh"))]
struct NoLink;

/// Without the link, `--listen` is refused.
#[cfg(not(feature = "zenoh"))]
fn listen(_: &RunPlan, link: &ListenArgs) -> Result<Option<NoLink>, CliError> {
    match link.listen {
        Some(_) => Err(InputError::flag("--listen", NO_LINK).into()),
        None => Ok(None),
    }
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
            remote: args
                .remote_vehicles
                .map(crate::plan::VehicleRange::ids)
                .unwrap_or_default(),
        },
        barrier_stats: args.barrier_stats,
    };
    clock::run(&options, &terminate)?;
    Ok(0)
}

/// `VEHICLE:FAULT` of `--fault`.
pub(super) fn parse_fault(spec: &str) -> Result<(usize, String), CliError> {
    let bad = || InputError::flag("--fault", format!("{spec}: expected VEHICLE:FAULT"));
    let (vehicle, fault) = spec.split_once(':').ok_or_else(bad)?;
    Ok((vehicle.parse().map_err(|_| bad())?, fault.to_string()))
}
