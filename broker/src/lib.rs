//! # platoon-broker: the `platoon` command line, the clock agent and the launcher
//!
//! What happens in a run is decided by `platoon-shared` (the model, pure); this crate is
//! what runs it: it reads the clock, starts and supervises processes, and writes files.
//!
//! - [`cli`]: every subcommand's front end, its flags, and the one error type mapped to
//!   exit codes.
//! - [`sim`]: the in-process loop of `platoon sim` around the shared tick.
//! - [`clock`]: the clock agent, transport (iceoryx2 ports, the lockstep barrier) and
//!   supervision (liveness, hang detection, restart hand-over) around the same tick.
//! - [`launcher`], [`plan`]: `platoon run`, one OS process per vehicle under a clock agent.
//! - [`soak`]: a real-time run under random vehicle kills, watched from outside.
//! - [`report`]: `platoon report`'s files (figure, CSV) from a run log.
//! - [`input`], [`leftovers`]: reading JSON inputs with named fields; finding what a run
//!   left behind.
//!
//! It talks to the vehicle agents only through `platoon-wire` and never links
//! `platoon-agents`.

#![deny(missing_docs)]

pub mod cli;
pub mod clock;
pub mod input;
pub mod launcher;
pub mod leftovers;
#[cfg(feature = "zenoh")]
pub mod link;
pub mod plan;
pub mod report;
pub mod sim;
pub mod soak;
mod supervisor;
pub mod sweep;
pub mod verify;

/// The program's version and the commit it was built from: `0.1.0 (1f8caca2b3d4)`
/// (`unknown` outside a git checkout). Run summaries carry it.
pub fn version() -> String {
    format!(
        "{} ({})",
        env!("CARGO_PKG_VERSION"),
        env!("PLATOON_BUILD_COMMIT")
    )
}
