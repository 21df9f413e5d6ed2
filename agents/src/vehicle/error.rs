//! Why a vehicle agent stopped.

use platoon_shared::config::ConfigError;
use platoon_wire::iox::IoxError;
use platoon_wire::WireError;

/// A failure of a vehicle agent (its process exits 1 and the launcher restarts it).
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// The run's config could not be loaded.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The vehicle id is not one of the run's vehicles.
    #[error("no vehicle {id} in a platoon of {vehicles}")]
    NoSuchVehicle {
        /// The id asked for.
        id: u32,
        /// Vehicles in the run.
        vehicles: usize,
    },
    /// An iceoryx2 port could not be opened or used.
    #[error(transparent)]
    Iox(#[from] IoxError),
    /// A message did not fit, or could not be read from, the wire.
    #[error("wire: {0}")]
    Wire(#[from] WireError),
    /// A restarted process got no hand-over of its state in time.
    #[error("no hand-over from the clock agent")]
    NoHandover,
    /// A tick of another format version arrived.
    #[error("tick of format version {0}")]
    FormatVersion(u32),
    /// A tick addressed to another vehicle arrived on this vehicle's service.
    #[error("tick {tick} on vehicle {id}'s service is addressed to another vehicle")]
    NoEntry {
        /// The tick.
        tick: u64,
        /// This vehicle.
        id: u32,
    },
    /// The clock agent's process is gone without a shutdown tick.
    #[error("the clock agent is gone")]
    ClockGone,
}

/// A `--fault` that is not one of the test faults.
#[derive(Debug, thiserror::Error)]
#[error("unknown fault {0:?}: expected crash-after:N, hang-after:N or garbage-packets")]
pub struct FaultError(pub String);
