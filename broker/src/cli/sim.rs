//! `platoon sim CONFIG`: the whole platoon in one process.

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use super::args::RunArgs;
use super::conclude::conclude;
use super::CliError;
use crate::sim::{self, SimOptions};

/// Runs `platoon sim` on `threads` threads (default: the machine's cores); returns the
/// exit code.
pub fn run(
    args: &RunArgs,
    dump_instances: Option<PathBuf>,
    threads: Option<usize>,
) -> Result<i32, CliError> {
    let resolved = args.resolve()?;
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let options = SimOptions {
        threads,
        seed: resolved.seed,
        ticks: resolved.ticks,
        out: Some(resolved.out.clone()),
        dump_instances,
        run_id: resolved.run_id.clone(),
        progress: tracing::enabled!(tracing::Level::INFO),
    };
    tracing::info!("run {}, log {}", resolved.run_id, resolved.out.display());
    let terminate = platoon_wire::process::termination_flag();
    let summary = sim::run(&resolved.loaded, &options, &terminate)?;
    let interrupted = terminate.load(Ordering::Relaxed) && !summary.complete;
    Ok(conclude(args, &resolved.out, &summary, interrupted))
}
