//! A run across hosts: iceoryx2's link over Zenoh, embedded in `platoon run --listen`
//! (beside the clock agent) and in `platoon join` (beside the remote vehicles).
//!
//! Nothing here is a network protocol of the project's own: the link mirrors the run's
//! iceoryx2 services (pub-sub samples and events) between the two hosts' shared memory
//! domains, so the clock agent and the vehicles use exactly the ports they use on one
//! host, and the lockstep barrier works unchanged. What the link does not do, this
//! module and its callers design around:
//!
//! - It mirrors every service it sees: a filter admits only the run's services that
//!   must cross ([`platoon_wire::names::linked_services`]), never telemetry, never
//!   another run's.
//! - It creates mirrors with its host's default QoS: its config's defaults are the
//!   run's linked QoS ([`platoon_wire::iox::RunLimits::linked`]).
//! - It checks a frame's size, not its content: every message is read through the same
//!   checks as a local one (format version, lengths, finite numbers, sender).
//! - Remote nodes are not in the local node registry: liveness is a heartbeat
//!   ([`platoon_wire::link`]).
//!
//! Zenoh runs with multicast and gossip scouting off, and only the configured
//! endpoints: a listening host is a peer on its endpoint alone, a joining host a
//! client of it that listens on none.

mod bridge;
mod endpoints;
pub mod join;

pub use bridge::{LinkSetup, LinkThread, Wake};
pub use endpoints::{Endpoints, LinkError, TlsFiles};
