//! `platoon run`: the launcher of a multi-process run.
//!
//! It starts the clock agent and one vehicle process per vehicle — all its own children,
//! found beside its own executable, each in its own process group so that a terminal's
//! Ctrl-C reaches the launcher alone — waits for them, and prints the same summary as
//! `platoon sim`, computed from the run log by the same code. The launcher owns signals:
//! on SIGINT or SIGTERM it stops the run (the clock agent first, so the log is closed
//! properly; then graceful, SIGTERM, SIGKILL for what is left) and exits 130.

use std::path::{Path, PathBuf};
use std::process::ExitStatus;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use platoon_shared::runlog;

use crate::plan::RunPlan;
use crate::supervisor::{note_failures, start_due, stop, Agent, Restarts, STOP_GRACE};
use platoon_shared::metrics::{RunIdentity, RunParams, Summary, SummaryBuilder};

/// How to launch a run.
#[derive(Clone, Debug)]
pub struct LaunchOptions {
    /// The run.
    pub plan: RunPlan,
    /// (tests only) A misbehaviour for one vehicle's first process: (vehicle, fault).
    pub fault: Option<(usize, String)>,
    /// (benchmarks only) Vehicles answer at once without solving; the clock reports the
    /// barrier time per tick.
    pub trivial: bool,
}

/// Why a multi-process run could not be launched or did not finish.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// The launcher cannot find its own executable (the agents are its subcommands).
    #[error("cannot find the platoon executable: {0}")]
    NoExecutable(std::io::Error),
    /// A process could not be started.
    #[error("cannot start {name} ({}): {source}", exe.display())]
    Spawn {
        /// Which process.
        name: String,
        /// The executable.
        exe: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A vehicle process kept failing: its restarts within the window are used up.
    #[error("{name} exited with {status}: {restarts} restarts within {window} s, no more")]
    GaveUp {
        /// Which vehicle.
        name: String,
        /// Its last exit status.
        status: ExitStatus,
        /// Restarts allowed within the window.
        restarts: u32,
        /// The window (s).
        window: f64,
    },
    /// This user's iceoryx2 folder or files are not private (another user's, or open).
    #[error(transparent)]
    NotPrivate(#[from] platoon_wire::iox::IoxError),
    /// The open-files limit is below what the run needs.
    #[error(transparent)]
    OpenFiles(#[from] platoon_wire::process::OpenFilesLimit),
    /// The clock agent failed.
    #[error("the clock agent exited with {}", .0.map_or("no status".to_string(), |s| s.to_string()))]
    Clock(Option<ExitStatus>),
}

/// How a launched run ended.
pub struct LaunchOutcome {
    /// The summary of what ran (from the log).
    pub summary: Option<Summary>,
    /// Stopped by a signal.
    pub interrupted: bool,
    /// Why the run failed, if it did.
    pub failure: Option<LaunchError>,
}

/// The run id in the launcher's first line on stderr, `platoon run: run ID, log PATH`
/// (how the soak and scripts learn which run they started).
pub fn run_id_of_banner(line: &str) -> Option<String> {
    let rest = line.strip_prefix("platoon run: run ")?;
    let id = rest.split(',').next()?.trim();
    (!id.is_empty()).then(|| id.to_string())
}

/// The environment variable through which the launcher gives the clock agent and the
/// vehicles its own log level (`RUST_LOG`, when set, still decides in every process).
pub const LOG_LEVEL_VAR: &str = "PLATOON_LOG";

/// The executable of this program (vehicle and clock agents are subcommands of it).
pub fn own_executable() -> Result<PathBuf, LaunchError> {
    std::env::current_exe().map_err(LaunchError::NoExecutable)
}

/// The command line of vehicle `i`'s process of `incarnation` (the first one carries
/// the test fault of `options`, if any).
fn vehicle_args(
    options: &LaunchOptions,
    (config, clock_pid): (&str, u32),
    i: usize,
    incarnation: u64,
) -> Vec<String> {
    let mut args: Vec<String> = vec![
        "vehicle".to_string(),
        "--run-id".into(),
        options.plan.run_id.clone(),
        "--vehicle-id".into(),
        i.to_string(),
        "--config".into(),
        config.to_string(),
        "--clock-pid".into(),
        clock_pid.to_string(),
        "--incarnation".into(),
        incarnation.to_string(),
    ];
    args.extend(set_args(&options.plan.overrides));
    if !options.plan.remote.is_empty() {
        args.push("--linked".into());
    }
    if options.trivial {
        args.push("--trivial".into());
    }
    if let Some((vehicle, fault)) = &options.fault {
        if *vehicle == i && incarnation == 0 {
            args.extend(["--fault".to_string(), fault.clone()]);
        }
    }
    args
}

/// The command line of the clock agent of `options`' run.
fn clock_args(options: &LaunchOptions, config: &str) -> Vec<String> {
    let plan = &options.plan;
    let mut args: Vec<String> = vec![
        "clock".into(),
        "--run-id".into(),
        plan.run_id.clone(),
        "--config".into(),
        config.to_string(),
        "--seed".into(),
        plan.seed.to_string(),
        "--ticks".into(),
        plan.ticks.to_string(),
        "--out".into(),
        plan.out.display().to_string(),
        "--rate".into(),
        plan.rate.to_string(),
    ];
    args.extend(set_args(&plan.overrides));
    if plan.realtime {
        args.push("--realtime".into());
    }
    if options.trivial {
        args.push("--barrier-stats".into());
    }
    if let (Some(first), Some(last)) = (plan.remote.first(), plan.remote.last()) {
        args.extend(["--remote-vehicles".to_string(), format!("{first}..{last}")]);
    }
    args
}

/// `--set KEY=VALUE` for each override, in order.
fn set_args(overrides: &[String]) -> Vec<String> {
    overrides.iter().map(|o| format!("--set={o}")).collect()
}

/// What a run needs of the machine before any process starts: this user's iceoryx2
/// folder private, and an open-files limit the run's processes (which inherit it) can
/// live with. Call it before [`launch`] (and before announcing the run).
pub fn preflight(options: &LaunchOptions) -> Result<(), LaunchError> {
    platoon_wire::private::prepare()?;
    let vehicles = options.plan.loaded.config.vehicles;
    platoon_wire::process::raise_open_files_limit(vehicles)?;
    Ok(())
}

/// Runs the platoon, [`preflight`] done; `terminate` is set by the launcher's signal
/// handler.
pub fn launch(options: &LaunchOptions, terminate: &AtomicBool) -> LaunchOutcome {
    let started = Instant::now();
    let mut outcome = LaunchOutcome {
        summary: None,
        interrupted: false,
        failure: None,
    };
    let exe = match own_executable() {
        Ok(exe) => exe,
        Err(e) => {
            outcome.failure = Some(e);
            return outcome;
        }
    };
    let config = options.plan.loaded.path.display().to_string();
    let mut clock = match Agent::spawn("clock agent".into(), &exe, &clock_args(options, &config)) {
        Ok(a) => a,
        Err(e) => {
            outcome.failure = Some(e);
            return outcome;
        }
    };
    let mut vehicles = Vec::new();
    let local = (0..options.plan.loaded.config.vehicles)
        .filter(|i| !options.plan.remote.contains(&(*i as u32)));
    let ids: Vec<usize> = local.collect();
    for &i in &ids {
        match Agent::spawn(
            format!("vehicle {i}"),
            &exe,
            &vehicle_args(options, (&config, clock.child.id()), i, 0),
        ) {
            Ok(a) => vehicles.push(a),
            Err(e) => {
                outcome.failure = Some(e);
                clock.signal(libc::SIGTERM);
                break;
            }
        }
    }
    let restarts = supervise(
        options,
        terminate,
        (&exe, &config),
        &mut clock,
        (&ids, &mut vehicles),
        &mut outcome,
    );
    let clock_status = clock.status;
    stop(&mut vehicles, STOP_GRACE);
    if outcome.failure.is_none()
        && !clock_status.is_some_and(|s| s.success())
        && !outcome.interrupted
    {
        outcome.failure = Some(LaunchError::Clock(clock_status));
    }
    cleanup_stale_resources(&options.plan.run_id);
    outcome.summary = summarise(options, started.elapsed().as_secs_f64()).map(|mut s| {
        // The clock logs a restart when the new process says READY; one killed before
        // that is a restart all the same, and the launcher counted it.
        s.agent_restarts = s.agent_restarts.max(restarts);
        s
    });
    outcome
}

/// Supervises until the clock agent is done: a vehicle process that fails is restarted
/// under the restart policy, and its new incarnation takes its state over from the clock
/// agent; a signal stops the run through the clock agent. Returns the restarts made.
fn supervise(
    options: &LaunchOptions,
    terminate: &AtomicBool,
    (exe, config): (&Path, &str),
    clock: &mut Agent,
    (ids, vehicles): (&[usize], &mut [Agent]),
    outcome: &mut LaunchOutcome,
) -> u64 {
    let platoon = options.plan.loaded.config.vehicles;
    let mut restarts = Restarts::new(&options.plan.loaded.config.runtime, platoon);
    let mut stopping_since: Option<Instant> = None;
    while clock.poll().is_none() {
        if terminate.load(Ordering::Relaxed) && !outcome.interrupted {
            outcome.interrupted = true;
            stopping_since = Some(Instant::now());
            clock.signal(libc::SIGTERM);
        }
        // A clock agent that does not end within the grace period is killed: the log
        // keeps every tick it wrote, and nothing of the run may outlive the launcher.
        if stopping_since.is_some_and(|at| at.elapsed() >= STOP_GRACE) {
            clock.signal(libc::SIGKILL);
        }
        let restart = !outcome.interrupted;
        if let Some(gave_up) = note_failures(&mut restarts, (ids, vehicles), restart) {
            outcome.failure.get_or_insert(gave_up);
        }
        let spawn = |i, incarnation| {
            let args = vehicle_args(options, (config, clock.child.id()), i, incarnation);
            Agent::spawn(format!("vehicle {i}"), exe, &args)
        };
        if let (_, Some(e)) = start_due(&mut restarts, (ids, vehicles), spawn) {
            outcome.failure.get_or_insert(e);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    restarts.count.iter().map(|&n| u64::from(n)).sum()
}

/// Creating a node makes iceoryx2 remove the resources of dead nodes (a killed agent's);
/// what it cannot see (a node killed while it was being created) goes by
/// [`platoon_wire::private::remove_orphaned_node_details`].
pub fn cleanup_stale_resources(run_id: &str) {
    cleanup_dead_nodes(run_id);
    platoon_wire::private::remove_orphaned_node_details(Duration::from_secs(1));
}

fn cleanup_dead_nodes(run_id: &str) {
    // A few rounds: a process reaped a moment ago may not be registered dead yet.
    for _ in 0..3 {
        match platoon_wire::iox::node(&format!("platoon-launcher-{run_id}")) {
            Ok(node) => {
                let state = node.try_cleanup_dead_nodes();
                if state.cleanups == 0 && state.failed_cleanups == 0 {
                    return;
                }
            }
            Err(_) => return,
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The summary of what the log holds (everything before a cut, if the run was cut).
pub fn summarise(options: &LaunchOptions, wall_time_s: f64) -> Option<Summary> {
    let log = platoon_files::read_log(&options.plan.out).ok()?;
    let mut builder = SummaryBuilder::new(&options.plan.loaded.config);
    let mut deterministic = true;
    for tick in &log.ticks {
        builder.add(tick);
        // Only a watchdog tick in lockstep makes a lockstep run timing-dependent.
        if !options.plan.realtime
            && tick
                .vehicles
                .iter()
                .any(|v| v.status == runlog::SolveStatus::Watchdog)
        {
            deterministic = false;
        }
    }
    Some(builder.finish(RunIdentity {
        run_id: options.plan.run_id.clone(),
        digest: log.footer.map(|f| f.digest).unwrap_or_else(|| {
            let mut d = runlog::TrajectoryDigest::new();
            log.ticks.iter().for_each(|t| d.update(t));
            d.hex()
        }),
        log: options.plan.out.display().to_string(),
        wall_time_s,
        deterministic: deterministic && !options.plan.realtime,
        ticks_planned: options.plan.ticks,
        params: RunParams::of(
            &options.plan.loaded.config,
            options.plan.seed,
            options.plan.ticks,
        ),
        version: crate::version(),
    }))
}

/// Complete ticks in the run log at `path` so far (0 if there is none yet).
pub fn log_ticks(path: &Path) -> usize {
    platoon_files::read_log(path).map_or(0, |l| l.ticks.len())
}
