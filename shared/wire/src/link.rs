//! What crosses a link between hosts besides ticks and commands: a joining host's
//! handshake, heartbeats both ways, and restart reports.
//!
//! A host that runs some of a run's vehicles (`platoon join`) is not in the clock
//! agent's process table nor in its node registry: the link mirrors services, not
//! nodes. So the clock agent learns of it only through these messages: `HELLO`
//! (which vehicles, and a hash of the program version and the resolved config, so that
//! a host with another config or build is refused), then a `HEARTBEAT` every
//! [`HEARTBEAT_PERIOD`]; a host silent for the run's link timeout has its vehicles put
//! on the actuator watchdog. The clock agent answers `WELCOME` or `REFUSED`, beats
//! too (so a host notices a dead clock agent and stops its vehicles) and says `END`
//! when the run is over.
//!
//! Both types are plain fixed-size records: every field is checked by its reader
//! ([`HostMsg::check`], [`ClockMsg::check`]) before use, as a packet is.

use std::time::Duration;

use iceoryx2::prelude::ZeroCopySend;

use crate::FORMAT_VERSION;

/// How often each side of a link says it is alive.
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(100);

/// Kind of a [`HostMsg`].
pub mod host_kind {
    /// A host offers to run vehicles `first..=last` of the run.
    pub const HELLO: u8 = 1;
    /// The host is alive.
    pub const HEARTBEAT: u8 = 2;
    /// The host restarted one of its vehicles' processes.
    pub const RESTART: u8 = 3;
}

/// Kind of a [`ClockMsg`].
pub mod clock_kind {
    /// The host's HELLO is accepted: start the vehicles.
    pub const WELCOME: u8 = 1;
    /// The host's HELLO is refused ([`super::refusal`]).
    pub const REFUSED: u8 = 2;
    /// The clock agent is alive.
    pub const HEARTBEAT: u8 = 3;
    /// The run is over.
    pub const END: u8 = 4;
}

/// Why a host was refused.
pub mod refusal {
    /// Its program version or resolved config differs from the run's.
    pub const MISMATCH: u8 = 1;
    /// It offered other vehicles than the run's remote ones (all of them, from one host).
    pub const VEHICLES: u8 = 2;
    /// Another host has joined the run already.
    pub const TAKEN: u8 = 3;

    /// What a refusal code means, for a person.
    pub fn describe(code: u8) -> &'static str {
        match code {
            MISMATCH => "its program version or config differs from the run's",
            VEHICLES => "the run expects all its remote vehicles, and only those, from one host",
            TAKEN => "another host has joined the run already",
            _ => "an unknown reason",
        }
    }
}

/// A joining host's message to the clock agent.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("platoon::HostMsg")]
pub struct HostMsg {
    /// [`FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// First vehicle the host runs.
    pub first_vehicle: u32,
    /// Last vehicle the host runs (inclusive).
    pub last_vehicle: u32,
    /// RESTART: the vehicle restarted.
    pub vehicle: u32,
    /// The host's id (random per `join` process).
    pub host: u64,
    /// Message number from this host, from 0.
    pub seq: u64,
    /// SHA-256 of the program version and the resolved config.
    pub run_hash: [u8; 32],
    /// [`host_kind`].
    pub kind: u8,
    /// Zero.
    pub reserved: [u8; 7],
}

/// The clock agent's message to the joining hosts.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("platoon::ClockMsg")]
pub struct ClockMsg {
    /// [`FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// REFUSED: [`refusal`].
    pub reason: u32,
    /// WELCOME, REFUSED: the host addressed; 0 for every host.
    pub host: u64,
    /// The clock agent's current tick.
    pub tick: u64,
    /// The ticks the run has in all (a host whose clock agent falls silent after the
    /// last one takes the run for over).
    pub ticks: u64,
    /// [`clock_kind`].
    pub kind: u8,
    /// Zero.
    pub reserved: [u8; 7],
}

/// Why a link message is not used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LinkMsgError {
    /// Written by another format version.
    #[error("format version {0}, expected {FORMAT_VERSION}")]
    FormatVersion(u32),
    /// A kind no writer of this format sends.
    #[error("unknown kind {0}")]
    Kind(u8),
    /// A vehicle range that is empty or past the platoon.
    #[error("vehicles {first}..={last} in a platoon of {vehicles}")]
    Vehicles {
        /// First vehicle.
        first: u32,
        /// Last vehicle.
        last: u32,
        /// The platoon's size.
        vehicles: usize,
    },
    /// A restart report for a vehicle the host does not run.
    #[error("a restart of vehicle {0}, which the host does not run")]
    Restart(u32),
}

impl HostMsg {
    /// A message of `kind` from `host` running `vehicles`.
    pub fn new(kind: u8, host: u64, vehicles: (u32, u32), run_hash: [u8; 32]) -> Self {
        Self {
            format_version: FORMAT_VERSION,
            first_vehicle: vehicles.0,
            last_vehicle: vehicles.1,
            vehicle: 0,
            host,
            seq: 0,
            run_hash,
            kind,
            reserved: [0; 7],
        }
    }

    /// Checks every field against a platoon of `vehicles`: the version, the kind, the
    /// range (non-empty, inside the platoon) and a restarted vehicle inside the range.
    pub fn check(&self, vehicles: usize) -> Result<(), LinkMsgError> {
        if self.format_version != FORMAT_VERSION {
            return Err(LinkMsgError::FormatVersion(self.format_version));
        }
        if !matches!(
            self.kind,
            host_kind::HELLO | host_kind::HEARTBEAT | host_kind::RESTART
        ) {
            return Err(LinkMsgError::Kind(self.kind));
        }
        let (first, last) = (self.first_vehicle, self.last_vehicle);
        if first > last || last as usize >= vehicles {
            return Err(LinkMsgError::Vehicles {
                first,
                last,
                vehicles,
            });
        }
        if self.kind == host_kind::RESTART && !(first..=last).contains(&self.vehicle) {
            return Err(LinkMsgError::Restart(self.vehicle));
        }
        Ok(())
    }
}

impl ClockMsg {
    /// A message of `kind` to `host` (0: every host) at `tick` of `ticks`.
    pub fn new(kind: u8, host: u64, (tick, ticks): (u64, u64)) -> Self {
        Self {
            format_version: FORMAT_VERSION,
            reason: 0,
            host,
            tick,
            ticks,
            kind,
            reserved: [0; 7],
        }
    }

    /// Checks the version and the kind.
    pub fn check(&self) -> Result<(), LinkMsgError> {
        if self.format_version != FORMAT_VERSION {
            return Err(LinkMsgError::FormatVersion(self.format_version));
        }
        if !matches!(
            self.kind,
            clock_kind::WELCOME | clock_kind::REFUSED | clock_kind::HEARTBEAT | clock_kind::END
        ) {
            return Err(LinkMsgError::Kind(self.kind));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_messages_are_checked_field_by_field() {
        let hello = HostMsg::new(host_kind::HELLO, 7, (5, 9), [1; 32]);
        assert_eq!(hello.check(10), Ok(()));
        let vehicles = |first, last| LinkMsgError::Vehicles {
            first,
            last,
            vehicles: 10,
        };
        let with = |f: fn(&mut HostMsg)| {
            let mut m = hello;
            f(&mut m);
            m.check(10)
        };
        assert_eq!(with(|m| m.last_vehicle = 10), Err(vehicles(5, 10)));
        assert_eq!(with(|m| m.first_vehicle = 6), Ok(()));
        assert_eq!(
            with(|m| m.first_vehicle = u32::MAX),
            Err(vehicles(u32::MAX, 9))
        );
        assert_eq!(with(|m| m.kind = 0), Err(LinkMsgError::Kind(0)));
        assert_eq!(
            with(|m| m.format_version = 4),
            Err(LinkMsgError::FormatVersion(4))
        );
        let restart = |m: &mut HostMsg| {
            m.kind = host_kind::RESTART;
            m.vehicle = 4;
        };
        assert_eq!(with(restart), Err(LinkMsgError::Restart(4)));
    }

    #[test]
    fn clock_messages_are_checked() {
        assert_eq!(ClockMsg::new(clock_kind::END, 0, (3, 3)).check(), Ok(()));
        let mut m = ClockMsg::new(clock_kind::WELCOME, 1, (0, 3));
        m.kind = 9;
        assert_eq!(m.check(), Err(LinkMsgError::Kind(9)));
        m.format_version = 1;
        assert_eq!(m.check(), Err(LinkMsgError::FormatVersion(1)));
    }
}
