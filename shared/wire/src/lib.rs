//! # platoon-wire: what the processes of a run say to each other
//!
//! Processes of a run share nothing but these types and the iceoryx2 services named in
//! [`names`]. Every payload is `#[repr(C)]`, `ZeroCopySend`, with an explicit
//! `#[type_name]` (so services never depend on crate paths) and a format version, and
//! holds fixed-capacity containers only: nothing is serialised on the wire, a sample is
//! read in place from shared memory. Capacities are checked when a message is built
//! ([`WireError`]) and again when it is read (a receiver never trusts a length field).
//!
//! Files are named by direction, as the data flows:
//! [`broker_to_agent`] (the clock's tick and restart hand-over), [`agent_to_broker`]
//! (a vehicle's command and its outgoing packet), [`telemetry`] (the clock's per-tick
//! picture for monitors), [`link`] (a joining host's handshake and heartbeats, both
//! ways). [`packet`] is the MBC packet both directions carry.

#![deny(missing_docs)]

pub mod agent_to_broker;
pub mod broker_to_agent;
pub mod iox;
pub mod link;
pub mod memory;
pub mod names;
pub mod packet;
pub mod private;
pub mod process;
pub mod state;
pub mod telemetry;

pub use packet::{WireError, WirePacket};

/// Version of the message layouts; every message carries it and receivers check it.
pub const FORMAT_VERSION: u32 = 5;
/// Most vehicles a run can have on the wire: the config's bound, so every config that
/// checks can run.
pub const MAX_VEHICLES: usize = platoon_shared::config::MAX_VEHICLES;
/// Most horizon steps a message carries: the step problem's (and the config's) bound.
pub const MAX_HORIZON: usize = platoon_shared::params::MAX_HORIZON;
/// Most GP window samples a packet carries: the config's bound on `gp.window`.
pub const MAX_WINDOW: usize = platoon_shared::config::MAX_GP_WINDOW;
