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

use platoon_shared::config::LoadedConfig;
use platoon_shared::metrics::{RunIdentity, RunParams, Summary, SummaryBuilder};
use platoon_shared::runlog::{self, RunHeader};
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
    /// Run log path.
    pub out: PathBuf,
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
/// summary (`complete` false when stopped early). The log is closed with its footer
/// either way and holds every finished tick.
pub fn run(
    loaded: &LoadedConfig,
    options: &SimOptions,
    terminate: &AtomicBool,
) -> Result<Summary, SimError> {
    let c = &loaded.config;
    let header = RunHeader::new(&options.run_id, "sim", loaded, options.seed, options.ticks);
    let log_err = |source| SimError::Log {
        path: options.out.display().to_string(),
        source,
    };
    let mut log = platoon_files::create_log(&options.out, &header).map_err(log_err)?;
    if let Some(dir) = &options.dump_instances {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Dump {
            path: dir.display().to_string(),
            source,
        })?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads.max(1))
        .build()
        .map_err(|e| SimError::Threads {
            threads: options.threads,
            detail: e.to_string(),
        })?;
    let mut platoon = Platoon::new(c, options.seed);
    let mut controllers: Vec<VehicleController> = (0..c.vehicles)
        .map(|i| VehicleController::new(VehicleSetup::from_config(c, i as u32)))
        .collect();
    let mut summary = SummaryBuilder::new(c);
    let bar = progress_bar(options.progress, options.ticks);
    let started = Instant::now();
    for _ in 0..options.ticks {
        if terminate.load(Ordering::Relaxed) {
            break;
        }
        let start = platoon.begin();
        let dump = options.dump_instances.as_deref();
        let replies = pool.install(|| step_controllers(&mut controllers, &start, dump))?;
        let record = match platoon.finish(start, replies, Vec::new()) {
            Ok(record) => record,
            Err(e) => {
                // The ticks already recorded stay readable: close the log first.
                log.finish().map_err(log_err)?;
                return Err(SimError::World(e));
            }
        };
        summary.add(&record);
        log.write_tick(&record).map_err(log_err)?;
        if let Some(bar) = &bar {
            bar.inc(1);
        }
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let wall_time_s = started.elapsed().as_secs_f64();
    let footer = log.finish().map_err(log_err)?;
    Ok(summary.finish(RunIdentity {
        run_id: options.run_id.clone(),
        digest: footer.digest,
        log: options.out.display().to_string(),
        wall_time_s,
        deterministic: true,
        ticks_planned: options.ticks,
        params: RunParams::of(c, options.seed, options.ticks),
        version: crate::version(),
    }))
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
        "{bar:40} {pos}/{len} ticks  {elapsed} (eta {eta})",
    )
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    Some(bar)
}
