//! The one `platoon` executable: every process of a run is this binary with another
//! subcommand, so a launcher always finds its agents beside itself and `cargo run`
//! builds all of them at once.
//!
//! The clock agent, simulator and tools live in `platoon-broker`, the vehicle agents and
//! monitors in `platoon-agents`; neither links the other. Only this file sees both.

mod logging;
mod shell;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "platoon",
    version,
    about = "CACC platoon runtime with hybrid stochastic MPC"
)]
struct Cli {
    #[command(subcommand)]
    command: Top,
    #[command(flatten)]
    verbosity: logging::Verbosity,
}

#[derive(Subcommand)]
enum Top {
    #[command(flatten)]
    Broker(Box<platoon_broker::cli::Command>),
    /// (internal) One vehicle agent of a run; started by `platoon run`.
    #[command(hide = true)]
    Vehicle(platoon_agents::vehicle::VehicleArgs),
    /// Watch a live run: every vehicle's gap, speed, input, mode, link and solve time.
    Monitor(platoon_agents::monitor::MonitorArgs),
    /// Print a shell completion script (`source <(platoon completions bash)`).
    Completions(shell::CompletionsArgs),
    /// Print the man page (roff), or write one per subcommand with --dir.
    Man(shell::ManArgs),
}

fn main() {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    logging::init(log_prefix(&cli.command), cli.verbosity);
    let code = match cli.command {
        Top::Broker(command) => platoon_broker::cli::run(*command),
        Top::Vehicle(args) => platoon_agents::vehicle::run(&args),
        Top::Monitor(args) => platoon_agents::monitor::run(&args),
        Top::Completions(args) => shell::completions::<Cli>(&args),
        Top::Man(args) => shell::man::<Cli>(&args),
    };
    std::process::exit(code);
}

/// What the log lines of this process start with.
fn log_prefix(command: &Top) -> String {
    match command {
        Top::Broker(command) => match **command {
            platoon_broker::cli::Command::Clock(_) => "clock: ".to_string(),
            ref command => format!("platoon {}: ", command.name()),
        },
        Top::Vehicle(args) => format!("vehicle {}: ", args.vehicle_id),
        Top::Monitor(_) => "monitor: ".to_string(),
        Top::Completions(_) => "platoon completions: ".to_string(),
        Top::Man(_) => "platoon man: ".to_string(),
    }
}
