//! The one error type of the command line, and the one place failures become exit codes.
//!
//! Every subcommand returns a [`CliError`]; each variant wraps the error of one boundary
//! (input files and flags, config, simulator, clock agent, launcher, soak, report
//! outputs), so a message is written where the failure is understood and mapped to its
//! exit code here: 2 for bad input (one line naming the file and field, or the flag),
//! 1 when the job itself failed.

use std::path::PathBuf;

use platoon_shared::config::ConfigError;

use crate::clock::ClockError;
use crate::input::InputError;
use crate::launcher::LaunchError;
use crate::report::ReportError;
use crate::sim::SimError;
use crate::soak::SoakError;
use crate::sweep::SweepError;
use crate::verify::VerifyError;

/// A failure of a subcommand.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// An input file or a flag is unusable (exit 2).
    #[error(transparent)]
    Input(#[from] InputError),
    /// A scenario config is unusable (exit 2).
    #[error(transparent)]
    Config(Box<ConfigError>),
    /// The in-process simulation failed (exit 1).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The clock agent failed (exit 1).
    #[error("clock agent: {0}")]
    Clock(#[from] ClockError),
    /// A multi-process run could not be launched (exit 1).
    #[error(transparent)]
    Launch(#[from] LaunchError),
    /// The soak could not be carried out (exit 1).
    #[error(transparent)]
    Soak(#[from] SoakError),
    /// A sweep could not be carried out (exit 2 for bad input, 1 otherwise).
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// A log could not be verified (exit 2 for a bad log, 1 when the rerun failed).
    #[error(transparent)]
    Verify(#[from] VerifyError),
    /// An output file (figure, table, LP file) could not be written (exit 1).
    #[error("{}: cannot write the {what}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// What it is (`figure`, `table`, `LP file`).
        what: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// A run across hosts failed on its link (exit 1).
    #[error("{0}")]
    Link(String),
    /// A report output could not be produced (exit 1).
    #[error("{}: {source}", path.display())]
    Report {
        /// The file it was for.
        path: PathBuf,
        /// The cause.
        source: Box<ReportError>,
    },
}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError::Config(Box::new(e))
    }
}

impl CliError {
    /// The process exit code of this failure.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) | CliError::Config(_) => 2,
            CliError::Sweep(SweepError::Input(_) | SweepError::Config(_)) => 2,
            CliError::Verify(VerifyError::Input(_)) => 2,
            CliError::Sweep(_) | CliError::Verify(_) => 1,
            CliError::Sim(_)
            | CliError::Clock(_)
            | CliError::Launch(_)
            | CliError::Soak(_)
            | CliError::Output { .. }
            | CliError::Link(_)
            | CliError::Report { .. } => 1,
        }
    }
}
