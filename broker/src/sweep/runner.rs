//! `platoon sweep run`: the runs of a spec, N at a time, results appended as they finish.
//!
//! Each run is the `sim` path on one thread (a sweep's parallelism is across runs, so
//! `-j` and `sim --threads` never nest); rayon's work-stealing pool hands the next run
//! to whichever thread is free. A run's result depends only on its resolved config, so it
//! does not depend on N or on the order runs finish in (`runs.jsonl` may be in any order;
//! `sweep report` sorts). On a signal no new run starts; those running finish and are
//! recorded, so an interrupted sweep resumes where it stopped.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::results::{Appender, ResultLine, SPEC_COPY};
use super::run_id::run_id;
use super::spec::{PlannedRun, SweepSpec};
use crate::input::InputError;
use crate::sim::{self, SimOptions};

/// Which runs of a spec this process runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard, 0 <= index < count.
    pub index: usize,
    /// Shards in all.
    pub count: usize,
}

impl Shard {
    /// Whether run `k` is this shard's: k mod count = index.
    pub fn owns(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The results folder.
    pub out: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    /// Only this shard's runs.
    pub shard: Option<Shard>,
    /// Only the run with this id.
    pub only: Option<String>,
    /// Keep each run's log as `DIR/logs/RUN_ID.log`.
    pub logs: bool,
    /// Show a progress bar on a terminal (plain lines otherwise).
    pub progress: bool,
}

/// What a sweep did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SweepOutcome {
    /// The spec file.
    pub spec: String,
    /// The results folder.
    pub out: String,
    /// Runs this process was to do (its shard, or the one of `--only`).
    pub runs: usize,
    /// Runs done now.
    pub done: usize,
    /// Runs already recorded, skipped.
    pub skipped: usize,
    /// Runs that failed (recorded with their error).
    pub failed: usize,
    /// Stopped by a signal before every run was done.
    pub interrupted: bool,
    /// Wall time (s).
    pub wall_time_s: f64,
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The folder, the spec or a flag is unusable (exit 2).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The base config is unusable (exit 2).
    #[error(transparent)]
    Config(#[from] Box<platoon_shared::config::ConfigError>),
    /// A result could not be recorded (exit 1).
    #[error("{}: cannot append a result: {source}", path.display())]
    Write {
        /// The results file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The worker threads could not be started (exit 1).
    #[error("cannot start {0} sweep threads")]
    Threads(usize),
}

/// Prepares `dir` for `spec`'s results: creates it, or checks that it holds this spec's.
fn prepare(dir: &Path, spec: &SweepSpec) -> Result<(), InputError> {
    let copy = dir.join(SPEC_COPY);
    if copy.exists() {
        let existing = std::fs::read_to_string(&copy)
            .map_err(|e| InputError::flag("--out", format!("{}: {e}", copy.display())))?;
        if existing != spec.text {
            return Err(InputError::flag(
                "--out",
                format!(
                    "{} holds the results of another spec ({} differs from {}); nothing was changed",
                    dir.display(),
                    copy.display(),
                    spec.path.display()
                ),
            ));
        }
        return Ok(());
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| InputError::flag("--out", format!("{}: cannot create: {e}", dir.display())))?;
    std::fs::write(&copy, &spec.text)
        .map_err(|e| InputError::flag("--out", format!("{}: cannot write: {e}", copy.display())))
}

/// Runs `spec` into `options.out`; `terminate` stops it between runs.
pub fn run(
    spec: &SweepSpec,
    options: &SweepOptions,
    terminate: &AtomicBool,
) -> Result<SweepOutcome, SweepError> {
    let started = Instant::now();
    let shard = options.shard.unwrap_or(Shard { index: 0, count: 1 });
    let planned = spec.plan(|k| shard.owns(k)).map_err(|e| match e {
        super::spec::CliPlanError::Input(e) => SweepError::Input(e),
        super::spec::CliPlanError::Config(e) => SweepError::Config(e),
    })?;
    let mut runs: Vec<(String, PlannedRun)> = planned
        .into_iter()
        .map(|p| (run_id(&p.loaded.config), p))
        .collect();
    if let Some(only) = &options.only {
        runs.retain(|(id, _)| id == only);
        if runs.is_empty() {
            return Err(InputError::flag(
                "--only",
                format!("{only}: no run of this spec (or shard) has this id"),
            )
            .into());
        }
    }
    prepare(&options.out, spec)?;
    let (appender, existing) = Appender::open(&options.out)?;
    let recorded: HashSet<String> = existing.into_iter().map(|l| l.run_id).collect();
    let total = runs.len();
    runs.retain(|(id, _)| !recorded.contains(id));
    let skipped = total - runs.len();
    if options.logs {
        let logs = options.out.join("logs");
        std::fs::create_dir_all(&logs)
            .map_err(|e| InputError::flag("--out", format!("{}: {e}", logs.display())))?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs.max(1))
        .build()
        .map_err(|_| SweepError::Threads(options.jobs))?;
    let progress = super::progress::Progress::new(options.progress, runs.len(), skipped);
    let appender = Mutex::new(appender);
    let (done, failed) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let write_error: Mutex<Option<SweepError>> = Mutex::new(None);
    let never = AtomicBool::new(false);
    pool.install(|| {
        runs.par_iter().with_max_len(1).for_each(|(id, planned)| {
            if terminate.load(Ordering::Relaxed) || write_error.lock().is_ok_and(|e| e.is_some()) {
                return;
            }
            let line = one_run(id, planned, options, &never);
            failed.fetch_add(usize::from(line.error.is_some()), Ordering::Relaxed);
            let mut file = appender
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if let Err(source) = file.append(&line) {
                let path = file.path().to_path_buf();
                *write_error
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner) =
                    Some(SweepError::Write { path, source });
                return;
            }
            drop(file);
            done.fetch_add(1, Ordering::Relaxed);
            progress.tick(line.error.is_some());
        });
    });
    progress.finish();
    if let Some(e) = write_error
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
    {
        return Err(e);
    }
    let done = done.into_inner();
    Ok(SweepOutcome {
        spec: spec.path.display().to_string(),
        out: options.out.display().to_string(),
        runs: total,
        done,
        skipped,
        failed: failed.into_inner(),
        interrupted: done + skipped < total,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

/// Runs one planned run; its result line (with the error, if it failed).
fn one_run(
    id: &str,
    planned: &PlannedRun,
    options: &SweepOptions,
    never: &AtomicBool,
) -> ResultLine {
    let c = &planned.loaded.config;
    let log = options
        .logs
        .then(|| options.out.join("logs").join(format!("{id}.log")));
    let sim_options = SimOptions {
        seed: c.seed,
        ticks: c.ticks(),
        out: log,
        dump_instances: None,
        run_id: id.to_string(),
        progress: false,
        threads: 1,
    };
    let params = planned
        .params
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
            )
        })
        .collect();
    let mut line = ResultLine {
        run_id: id.to_string(),
        index: planned.index,
        variant: planned.variant.clone(),
        params,
        version: crate::version(),
        summary: None,
        error: None,
    };
    match sim::run(&planned.loaded, &sim_options, never) {
        Ok(summary) => line.summary = serde_json::to_value(&summary).ok(),
        Err(e) => line.error = Some(e.to_string()),
    }
    line
}
