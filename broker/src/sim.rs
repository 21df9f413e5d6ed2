//! `platoon sim`: the whole platoon in one process, tick by tick.
//!
//! Each tick is the shared [`Platoon`] step; the controllers are called here, in vehicle
//! order, from the readings and deliveries the tick fixed at its start. The clock agent of
//! `platoon run` drives the very same step with commands from other processes, so both
//! give the same digest.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use platoon_shared::config::{LoadedConfig, ScenarioConfig};
use platoon_shared::metrics::{RunIdentity, RunParams, Summary, SummaryBuilder};
use platoon_shared::runlog::{self, RunHeader, TickRecord};
use platoon_shared::step::StepInstance;
use platoon_shared::tick::{Platoon, Reply, TickError, TickStart, VehicleCommand};
use platoon_shared::vehicle::{VehicleController, VehicleSetup};

/// How to run a simulation.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// Seed of the channel.
    pub seed: u64,
    /// Ticks to run.
    pub ticks: u64,
    /// Run log path (`None`: no log; the digest is computed all the same).
    pub out: Option<PathBuf>,
    /// Write every step problem as `DIR/t<tick>-v<vehicle>.json`.
    pub dump_instances: Option<PathBuf>,
    /// The run id.
    pub run_id: String,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
    /// Threads that solve the vehicles of a tick (at least 1).
    pub threads: usize,
}

/// Why a simulation stopped short.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The run log could not be written.
    #[error("run log {path}: {source}")]
    Log {
        /// The log path.
        path: String,
        /// The cause.
        source: runlog::RunLogError,
    },
    /// The plant left the finite numbers (the log keeps every tick before it).
    #[error("{0}")]
    World(#[from] TickError),
    /// The solver threads could not be started.
    #[error("cannot start {threads} solver threads: {detail}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// The cause.
        detail: String,
    },
    /// An instance could not be dumped.
    #[error("instance dump {path}: {source}")]
    Dump {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// Runs the scenario until its last tick or until `terminate` is set; returns the
/// summary (`complete` false when stopped early). The log, when there is one, is closed
/// with its footer either way and holds every finished tick.
pub fn run(
    loaded: &LoadedConfig,
    options: &SimOptions,
    terminate: &AtomicBool,
) -> Result<Summary, SimError> {
    let header = RunHeader::new(&options.run_id, "sim", loaded, options.seed, options.ticks);
    match &options.out {
        Some(path) => {
            let log_err = |source| SimError::Log {
                path: path.display().to_string(),
                source,
            };
            let log = platoon_files::create_log(path, &header).map_err(log_err)?;
            run_into(loaded, options, terminate, log, &path.display().to_string())
        }
        None => {
            let log = runlog::RunLogWriter::new(std::io::sink(), &header).map_err(|source| {
                SimError::Log {
                    path: String::new(),
                    source,
                }
            })?;
            run_into(loaded, options, terminate, log, "")
        }
    }
}

/// The records of a run of `loaded` with `seed` for `ticks` ticks, on one thread, no log
/// written (how `verify` reruns a log).
pub fn records(
    loaded: &LoadedConfig,
    seed: u64,
    ticks: u64,
    terminate: &AtomicBool,
) -> Result<Vec<TickRecord>, SimError> {
    let mut out = Vec::with_capacity(ticks as usize);
    drive(
        &loaded.config,
        (seed, ticks, 1),
        None,
        terminate,
        |record| {
            out.push(record.clone());
            Ok(())
        },
    )?;
    Ok(out)
}

/// [`run`] into the open `log` (named `log_name` in errors and the summary).
fn run_into<W: std::io::Write>(
    loaded: &LoadedConfig,
    options: &SimOptions,
    terminate: &AtomicBool,
    mut log: runlog::RunLogWriter<W>,
    log_name: &str,
) -> Result<Summary, SimError> {
    let c = &loaded.config;
    let log_err = |source| SimError::Log {
        path: log_name.to_string(),
        source,
    };
    if let Some(dir) = &options.dump_instances {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Dump {
            path: dir.display().to_string(),
            source,
        })?;
    }
    let mut summary = SummaryBuilder::new(c);
    let bar = progress_bar(options.progress, options.ticks);
    let started = Instant::now();
    let driven = drive(
        c,
        (options.seed, options.ticks, options.threads),
        options.dump_instances.as_deref(),
        terminate,
        |record| {
            summary.add(record);
            log.write_tick(record).map_err(log_err)?;
            if let Some(bar) = &bar {
                tick_message(bar, record.tick, c.ts, started);
            }
            Ok(())
        },
    );
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    if let Err(e) = driven {
        // The ticks already recorded stay readable: close the log first.
        if matches!(e, SimError::World(_)) {
            log.finish().map_err(log_err)?;
        }
        return Err(e);
    }
    let wall_time_s = started.elapsed().as_secs_f64();
    let footer = log.finish().map_err(log_err)?;
    Ok(summary.finish(RunIdentity {
        run_id: options.run_id.clone(),
        digest: footer.digest,
        log: log_name.to_string(),
        wall_time_s,
        deterministic: true,
        ticks_planned: options.ticks,
        params: RunParams::of(c, options.seed, options.ticks),
        version: crate::version(),
    }))
}

/// The tick loop: `(seed, ticks, threads)`; each record goes to `sink` as it is made.
/// One thread steps the controllers in order without a pool (what a sweep's runs use);
/// more solve the vehicles of a tick in parallel, with the same records.
fn drive(
    c: &ScenarioConfig,
    (seed, ticks, threads): (u64, u64, usize),
    dump: Option<&Path>,
    terminate: &AtomicBool,
    mut sink: impl FnMut(&TickRecord) -> Result<(), SimError>,
) -> Result<(), SimError> {
    let pool = if threads > 1 {
        Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| SimError::Threads {
                    threads,
                    detail: e.to_string(),
                })?,
        )
    } else {
        None
    };
    let mut platoon = Platoon::new(c, seed);
    let mut controllers: Vec<VehicleController> = (0..c.vehicles)
        .map(|i| VehicleController::new(VehicleSetup::from_config(c, i as u32)))
        .collect();
    for _ in 0..ticks {
        if terminate.load(Ordering::Relaxed) {
            break;
        }
        let start = platoon.begin();
        let replies = match &pool {
            Some(pool) => pool.install(|| step_controllers(&mut controllers, &start, dump))?,
            None => controllers
                .iter_mut()
                .enumerate()
                .map(|(i, controller)| step_controller(i, controller, &start, dump))
                .collect::<Result<Vec<_>, _>>()?,
        };
        let record = platoon.finish(start, replies, Vec::new())?;
        sink(&record)?;
    }
    Ok(())
}

/// Every controller's reply to `start`, solved in parallel on the current rayon pool.
/// Each controller reads only its own reading and packet, so the replies (collected in
/// vehicle order) do not depend on the number of threads.
fn step_controllers(
    controllers: &mut [VehicleController],
    start: &TickStart,
    dump_dir: Option<&Path>,
) -> Result<Vec<Reply>, SimError> {
    controllers
        .par_iter_mut()
        .enumerate()
        .map(|(i, controller)| step_controller(i, controller, start, dump_dir))
        .collect()
}

/// Vehicle `i`'s reply to `start`.
fn step_controller(
    i: usize,
    controller: &mut VehicleController,
    start: &TickStart,
    dump_dir: Option<&Path>,
) -> Result<Reply, SimError> {
    let began = Instant::now();
    let out = controller.step(&start.readings[i], start.inbox[i].clone());
    let solve_time_us = began.elapsed().as_secs_f64() * 1e6;
    if let Some(dir) = dump_dir {
        dump(dir, start.tick, i, &out.instance)?;
    }
    Ok(Reply::command(VehicleCommand::from_step(
        out,
        controller.state().clone(),
        solve_time_us,
    )))
}

fn dump(dir: &Path, tick: u64, vehicle: usize, instance: &StepInstance) -> Result<(), SimError> {
    let path = dir.join(format!("t{tick}-v{vehicle}.json"));
    let failed = |source| SimError::Dump {
        path: path.display().to_string(),
        source,
    };
    let text = serde_json::to_string_pretty(instance).map_err(|e| failed(e.into()))?;
    std::fs::write(&path, text).map_err(failed)
}

/// A progress bar on stderr when it is a terminal.
pub fn progress_bar(enabled: bool, ticks: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(ticks);
    let style = indicatif::ProgressStyle::with_template(
        "{bar:40} {pos}/{len} ticks  {msg}  {elapsed} (eta {eta})",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    Some(bar)
}

/// Advances `bar` past `tick` and shows the simulated time and the real-time factor.
pub fn tick_message(bar: &indicatif::ProgressBar, tick: u64, ts: f64, started: Instant) {
    let simulated = (tick + 1) as f64 * ts;
    let factor = simulated / started.elapsed().as_secs_f64().max(1e-9);
    bar.set_message(format!("t {simulated:.1} s, {factor:.1}x real time"));
    bar.inc(1);
}
