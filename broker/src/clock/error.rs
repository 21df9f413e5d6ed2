//! Why the clock agent stopped a run.

use platoon_shared::runlog::RunLogError;
use platoon_shared::tick::TickError;
use platoon_wire::iox::IoxError;
use platoon_wire::WireError;

/// A failure of the clock agent (exit 1: the run itself failed).
#[derive(Debug, thiserror::Error)]
pub enum ClockError {
    /// An iceoryx2 port could not be opened or used.
    #[error(transparent)]
    Iox(#[from] IoxError),
    /// A message did not fit the wire's fixed capacities.
    #[error("wire: {0}")]
    Wire(#[from] WireError),
    /// The run log could not be written.
    #[error("run log {path}: {source}")]
    Log {
        /// The log path.
        path: String,
        /// The cause.
        source: RunLogError,
    },
    /// The plant left the finite numbers (the log keeps every tick before it).
    #[error("{0}")]
    World(#[from] TickError),
    /// Vehicle agents did not attach in time.
    #[error("vehicle agents {absent} did not attach within {seconds:.1} s")]
    Attach {
        /// The vehicles still absent, comma-separated.
        absent: String,
        /// The start timeout (s).
        seconds: f64,
    },
    /// A thread of the clock agent could not be started.
    #[error("cannot start a thread: {0}")]
    Thread(String),
    /// A shutdown signal arrived before every vehicle attached.
    #[error("interrupted while waiting for the vehicle agents")]
    Interrupted,
}
