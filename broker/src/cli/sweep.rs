//! `platoon sweep run SPEC --out DIR ...` and `platoon sweep report DIR...`, and
//! `platoon verify LOG`: the command-line side of [`crate::sweep`] and [`crate::verify`].
//!
//! Humans read stderr (progress) and the table; with `--json` stdout is exactly one JSON
//! object. Exit codes: 0 done, 1 some run failed (or a verified log differs), 2 bad
//! input (spec, folder, flag), 130 interrupted.

use std::path::PathBuf;

use clap::Subcommand;

use super::CliError;
use crate::input::InputError;
use crate::sweep::{self, Shard, SweepOptions, SweepSpec};

/// The sweep subcommands.
#[derive(Subcommand, Debug)]
pub enum SweepCommand {
    /// Run a sweep spec's runs (resuming: runs already in DIR are skipped).
    Run {
        /// The sweep spec (TOML).
        spec: PathBuf,
        /// The results folder (`runs.jsonl`, `spec.toml`, `logs/`).
        #[arg(long)]
        out: PathBuf,
        /// Runs at a time (default: the machine's cores).
        #[arg(short = 'j', long = "jobs", value_parser = clap::value_parser!(u16).range(1..=1024))]
        jobs: Option<u16>,
        /// Only the runs k with k mod N = I (a cluster job's share), `I/N`; default from
        /// SLURM_ARRAY_TASK_* when set.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        /// Only the run with this id (to reproduce one result, e.g. with --logs).
        #[arg(long, value_name = "ID")]
        only: Option<String>,
        /// Keep each run's log as DIR/logs/RUN_ID.log.
        #[arg(long)]
        logs: bool,
        /// Change a config value of every run (after the spec's `set`); any number.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print what the sweep did as one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Report the results of one or more folders of one spec.
    Report {
        /// The results folders (shards of one sweep merge).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Print the report as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Print the groups as a Markdown table instead of the plain one.
        #[arg(long, conflicts_with = "json")]
        markdown: bool,
        /// Also write one CSV row per group.
        #[arg(long, value_name = "FILE")]
        csv: Option<PathBuf>,
        /// Also draw collision probability against the first numeric axis (SVG).
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
    },
}

impl SweepCommand {
    /// `sweep run` or `sweep report`.
    pub fn name(&self) -> &'static str {
        match self {
            SweepCommand::Run { .. } => "sweep run",
            SweepCommand::Report { .. } => "sweep report",
        }
    }
}

/// Runs one sweep subcommand.
pub fn run(command: SweepCommand) -> Result<i32, CliError> {
    match command {
        SweepCommand::Run {
            spec,
            out,
            jobs,
            shard,
            only,
            logs,
            set,
            json,
        } => run_sweep(
            &spec,
            out,
            (jobs, shard.as_deref(), only),
            (logs, json),
            &set,
        ),
        SweepCommand::Report {
            dirs,
            json,
            markdown,
            csv,
            svg,
        } => report(&dirs, (json, markdown), csv.as_deref(), svg.as_deref()),
    }
}

/// `I/N`, checked.
fn parse_shard(flag: &str, text: &str) -> Result<Shard, InputError> {
    let bad = || InputError::flag(flag, format!("{text}: expected I/N with 0 <= I < N"));
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (index, count): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if count == 0 || index >= count {
        return Err(bad());
    }
    Ok(Shard { index, count })
}

/// The shard of `--shard`, else of a SLURM job array (I = TASK_ID - TASK_MIN, N =
/// TASK_COUNT), else none.
fn shard_of(flag: Option<&str>) -> Result<Option<Shard>, InputError> {
    if let Some(text) = flag {
        return parse_shard("--shard", text).map(Some);
    }
    let Ok(count) = std::env::var("SLURM_ARRAY_TASK_COUNT") else {
        return Ok(None);
    };
    let var = |name: &str| -> Result<usize, InputError> {
        let value = std::env::var(name).unwrap_or_default();
        value
            .trim()
            .parse()
            .map_err(|_| InputError::flag(name, format!("{value:?} is not a task number")))
    };
    let count: usize = count.trim().parse().map_err(|_| {
        InputError::flag(
            "SLURM_ARRAY_TASK_COUNT",
            format!("{count:?} is not a count"),
        )
    })?;
    let (id, min) = (var("SLURM_ARRAY_TASK_ID")?, var("SLURM_ARRAY_TASK_MIN")?);
    let index = id.checked_sub(min).filter(|&i| i < count).ok_or_else(|| {
        InputError::flag(
            "SLURM_ARRAY_TASK_ID",
            format!("{id} - {min} is not a shard of {count} (job arrays need step 1)"),
        )
    })?;
    Ok(Some(Shard { index, count }))
}

fn run_sweep(
    spec: &std::path::Path,
    out: PathBuf,
    (jobs, shard, only): (Option<u16>, Option<&str>, Option<String>),
    (logs, json): (bool, bool),
    set: &[String],
) -> Result<i32, CliError> {
    let shard = shard_of(shard)?;
    let spec = SweepSpec::load(spec)?.with_cli_set(set)?;
    let jobs = jobs.map_or_else(
        || std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
        usize::from,
    );
    let options = SweepOptions {
        out,
        jobs,
        shard,
        only,
        logs,
        progress: tracing::enabled!(tracing::Level::INFO),
    };
    let terminate = platoon_wire::process::termination_flag();
    let outcome = sweep::runner::run(&spec, &options, &terminate)?;
    if json {
        println!(
            "{}",
            serde_json::to_string(&outcome).unwrap_or_else(|_| "{}".into())
        );
    } else {
        tracing::info!(
            "{} of {} runs done now, {} already recorded, {} failed, {:.1} s; results in {}",
            outcome.done,
            outcome.runs,
            outcome.skipped,
            outcome.failed,
            outcome.wall_time_s,
            options.out.join(sweep::results::RESULTS).display()
        );
    }
    Ok(if outcome.interrupted {
        130
    } else if outcome.failed > 0 {
        1
    } else {
        0
    })
}

fn report(
    dirs: &[PathBuf],
    (json, markdown): (bool, bool),
    csv: Option<&std::path::Path>,
    svg: Option<&std::path::Path>,
) -> Result<i32, CliError> {
    let inputs: Vec<&std::path::Path> = dirs.iter().map(PathBuf::as_path).collect();
    for (flag, path, ext) in [("--csv", csv, None), ("--svg", svg, Some("svg"))] {
        if let Some(path) = path {
            if let Some(ext) = ext {
                super::args::check_extension(flag, path, ext)?;
            }
            super::args::check_output(flag, path, &inputs)?;
        }
    }
    let (spec, lines) = sweep::report::merged_lines(dirs)?;
    let report = sweep::report::report(&spec, &lines);
    if let Some(path) = csv {
        report.write_csv(path).map_err(|source| CliError::Output {
            path: path.to_path_buf(),
            what: "table",
            source,
        })?;
    }
    if let Some(path) = svg {
        let text = sweep::figure::render_svg(&report).map_err(|e| CliError::Output {
            path: path.to_path_buf(),
            what: "figure",
            source: std::io::Error::other(e),
        })?;
        std::fs::write(path, text).map_err(|source| CliError::Output {
            path: path.to_path_buf(),
            what: "figure",
            source,
        })?;
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&report).unwrap_or_else(|_| "{}".into())
        );
    } else if markdown {
        print!("{}", report.markdown());
    } else {
        print!("{}", report.table());
    }
    Ok(0)
}

/// `platoon verify LOG [--json]`: 0 equal, 1 different (naming the first tick).
pub fn verify(log: &std::path::Path, json: bool) -> Result<i32, CliError> {
    let verdict = crate::verify::verify(log)?;
    if json {
        println!(
            "{}",
            serde_json::to_string(&verdict).unwrap_or_else(|_| "{}".into())
        );
    }
    match verdict.first_difference {
        None => {
            tracing::info!(
                "{}: equal ({} ticks, digest {})",
                verdict.log,
                verdict.ticks,
                verdict.digest_rerun
            );
            Ok(0)
        }
        Some(tick) => {
            tracing::info!(
                "{}: different from tick {tick} on (digest {} in the log, {} rerun)",
                verdict.log,
                verdict.digest_log,
                verdict.digest_rerun
            );
            Ok(1)
        }
    }
}
