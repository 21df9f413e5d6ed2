//! The `platoon` command line: one binary, one subcommand per job.
//!
//! Exit codes are the contract of `docs/interfaces.md`: 0 success, 1 the run itself
//! failed (or collided, with `--fail-on-collision`), 2 bad input (one line on stderr
//! naming the file and field, or the flag), 130 after a signal. Nothing here panics on
//! input: every failure is a [`CliError`], mapped to its code in one place.

mod args;
mod check;
mod conclude;
mod error;
mod export;
mod gp;
mod join;
mod report;
mod run;
mod sim;
mod soak;
mod solve;
mod sweep;

use std::path::PathBuf;

use clap::Subcommand;

pub use error::CliError;

/// The broker's subcommands (the root binary adds the agents' ones).
#[derive(Subcommand)]
pub enum Command {
    /// Solve one step problem (JSON instance) and print the plan as JSON.
    Solve {
        /// The instance file (interfaces.md, "Step-problem instance").
        file: PathBuf,
        /// Maximum number of relaxations the branch and bound may solve.
        #[arg(long, default_value_t = platoon_shared::miqp::DEFAULT_NODE_BUDGET)]
        node_budget: u64,
        /// Solve every node with clarabel (the reference path) instead of the
        /// warm-started active-set solver.
        #[arg(long)]
        reference: bool,
        /// Also write the built problem (after presolve and big-M) in LP format to this
        /// file, for a solver outside the project; written after the timed solve.
        #[arg(long, value_name = "FILE")]
        write_lp: Option<PathBuf>,
    },
    /// Fit the GP speed model to a window and predict at query times, as JSON.
    Gp {
        /// `{"times": [...], "speeds": [...], "query": [...]}`
        file: PathBuf,
    },
    /// Validate a scenario config without running it.
    Check {
        /// Scenario config (TOML).
        config: PathBuf,
        /// Change a config value before checking (`--set tau=0.5`); any number.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Report run logs: metrics table (or --json), optional figure and CSV; several logs
    /// are laid side by side in one figure.
    Report {
        /// The run logs (of `sim` or `run`); several to compare (same vehicle count).
        #[arg(required = true, value_name = "LOG")]
        logs: Vec<PathBuf>,
        /// Write the figure, SVG or PNG by the file's extension: the paper's four panels
        /// for one log, the --plot panels of every log otherwise.
        #[arg(long, value_name = "FILE")]
        svg: Option<PathBuf>,
        /// The figure's panels (comma-separated or repeated).
        #[arg(long, value_enum, value_delimiter = ',', value_name = "PANELS")]
        plot: Vec<crate::report::compare::PanelKind>,
        /// Write one row per tick and vehicle (one log only).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print the metrics as one JSON object (an array of {"log", "metrics"} for
        /// several logs).
        #[arg(long)]
        json: bool,
    },
    /// Simulate a scenario with every vehicle in this one process.
    Sim {
        /// What to run, and what to write.
        #[command(flatten)]
        run: args::RunArgs,
        /// Write every step problem solved as DIR/tTICK-vVEHICLE.json (one file per tick and vehicle).
        #[arg(long, value_name = "DIR")]
        dump_instances: Option<PathBuf>,
        /// Solve the vehicles of a tick on this many threads (default: the machine's
        /// cores); the trajectory does not depend on it.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=1024))]
        threads: Option<u16>,
    },
    /// Run the platoon with one OS process per vehicle under a clock agent.
    Run {
        /// What to run, and what to write.
        #[command(flatten)]
        run: args::RunArgs,
        /// Pacing, and the test and benchmark hooks.
        #[command(flatten)]
        realtime: args::RealtimeArgs,
        /// Vehicles on another host.
        #[command(flatten)]
        link: args::ListenArgs,
    },
    /// Run some vehicles of a run whose clock agent is on another host (`run --listen`),
    /// through a link (builds with the `zenoh` feature).
    Join(join::JoinArgs),
    /// A real-time run with random vehicle kills: restarts, collisions, memory, files.
    Soak(soak::SoakArgs),
    /// (internal) The clock agent of a run; started by `platoon run`.
    #[command(hide = true)]
    Clock(args::ClockArgs),
    /// Monte Carlo sweeps: many seeded runs of a spec, collision probabilities with
    /// confidence intervals.
    Sweep {
        /// `run` or `report`.
        #[command(subcommand)]
        command: sweep::SweepCommand,
    },
    /// Rerun the resolved config a run log records and compare it tick by tick (exit 0
    /// equal, 1 different).
    Verify {
        /// The run log (of `sim` or `run`).
        log: PathBuf,
        /// Print the verdict as one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Convert a run log for other tools: `--mcap FILE` writes an MCAP file (Foxglove)
    /// with one channel per vehicle and one for the platoon.
    Export {
        /// The run log.
        log: PathBuf,
        /// The MCAP file to write.
        #[arg(long, value_name = "FILE")]
        mcap: PathBuf,
    },
}

impl Command {
    /// The subcommand's name as typed (`sweep run`, `clock` for the internal clock agent):
    /// what its log lines start with.
    pub fn name(&self) -> &'static str {
        match self {
            Command::Solve { .. } => "solve",
            Command::Gp { .. } => "gp",
            Command::Check { .. } => "check",
            Command::Report { .. } => "report",
            Command::Sim { .. } => "sim",
            Command::Run { .. } => "run",
            Command::Join(_) => "join",
            Command::Soak(_) => "soak",
            Command::Clock(_) => "clock",
            Command::Sweep { command } => command.name(),
            Command::Verify { .. } => "verify",
            Command::Export { .. } => "export",
        }
    }
}

/// Runs one broker subcommand and returns the process exit code.
pub fn run(command: Command) -> i32 {
    let result = match command {
        Command::Solve {
            file,
            node_budget,
            reference,
            write_lp,
        } => solve::run(&file, node_budget, reference, write_lp.as_deref()).map(|()| 0),
        Command::Gp { file } => gp::run(&file).map(|()| 0),
        Command::Check { config, set } => check::run(&config, &set).map(|()| 0),
        Command::Report {
            logs,
            svg,
            plot,
            csv,
            json,
        } => report::run(&report::ReportArgs {
            logs,
            svg,
            plot,
            csv,
            json,
        })
        .map(|()| 0),
        Command::Sim {
            run,
            dump_instances,
            threads,
        } => sim::run(&run, dump_instances, threads.map(usize::from)),
        Command::Run {
            run: args,
            realtime,
            link,
        } => run::run(&args, &realtime, &link),
        Command::Join(args) => join::run(&args),
        Command::Soak(args) => soak::run(&args),
        Command::Clock(args) => run::clock(&args),
        Command::Sweep { command } => sweep::run(command),
        Command::Verify { log, json } => sweep::verify(&log, json),
        Command::Export { log, mcap } => export::run(&log, &mcap).map(|()| 0),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("platoon: {e}");
            e.exit_code()
        }
    }
}
