//! `platoon soak CONFIG --duration S --kill-every S --seed N [--json]`.

use std::path::PathBuf;

use super::args::ticks_of_duration;
use super::CliError;
use crate::input::InputError;
use crate::soak::{self, SoakOptions};

/// Command line of `platoon soak`.
#[derive(clap::Args, Debug, Clone)]
pub struct SoakArgs {
    /// Scenario config (TOML).
    pub config: PathBuf,
    /// Wall-clock duration of the soak (s).
    #[arg(long)]
    pub duration: f64,
    /// Mean time between vehicle kills (s), jittered by up to half of it.
    #[arg(long)]
    pub kill_every: f64,
    /// Seed of the kill schedule and of the channel.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the summary as one JSON object on the last stdout line.
    #[arg(long)]
    pub json: bool,
    /// Run log to write (default: runs/soak-<config>-<seed>.log).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs `platoon soak`.
pub fn run(args: &SoakArgs) -> Result<i32, CliError> {
    let loaded = platoon_files::load_config(&args.config)?;
    // The soak's duration is its run's: a whole number of ticks, as for `run`.
    ticks_of_duration(&loaded, Some(args.duration))?;
    let k = args.kill_every;
    if !(k.is_finite() && k > 0.0) {
        return Err(InputError::flag(
            "--kill-every",
            format!("{k} is not a positive number of seconds"),
        )
        .into());
    }
    let options = SoakOptions {
        config: args.config.clone(),
        duration: args.duration,
        kill_every: args.kill_every,
        seed: args.seed,
        out: args
            .out
            .clone()
            .unwrap_or_else(|| soak::default_log(&args.config, args.seed)),
        progress: tracing::enabled!(tracing::Level::INFO),
    };
    let (summary, code) = soak::soak(&options)?;
    if args.json {
        println!("{summary}");
    } else {
        print!("{}", soak::human_summary(&summary));
    }
    Ok(code)
}
