//! What the clock agent sends each vehicle: its part of the tick, and a hand-over after
//! a restart.
//!
//! Both travel on the vehicle's own services ([`crate::iox::VehicleServices`]): a
//! vehicle maps its own tick and nothing of the others', so the shared memory of a run
//! grows with the number of vehicles, not with its square.

use iceoryx2::prelude::ZeroCopySend;
use platoon_shared::vehicle::SensorReading;

use crate::packet::WirePacket;
use crate::state::WireState;

/// One vehicle's part of a tick: its sensor reading and the packet delivered to it.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::TickEntry")]
pub struct TickEntry {
    /// Radar gap (m), meaningful when `has_gap`.
    pub gap: f64,
    /// Predecessor speed minus own speed (m/s).
    pub dv: f64,
    /// Own speed (m/s).
    pub v: f64,
    /// Own acceleration (m/s^2).
    pub a: f64,
    /// The vehicle.
    pub vehicle: u32,
    /// 1 for followers (the leader has no radar target).
    pub has_gap: u8,
    /// 1 if a packet was delivered at the start of this tick.
    pub has_packet: u8,
    /// Deliveries due at this tick that did not arrive (dropped, the sender silent),
    /// at most 255.
    pub lost: u8,
    /// Padding (explicit, so the layout is the same everywhere).
    pub reserved: u8,
    /// The delivered packet, when `has_packet`.
    pub packet: WirePacket,
}

impl TickEntry {
    /// The entry of `vehicle` with nothing in it (the shutdown tick's).
    pub fn empty(vehicle: u32) -> Self {
        Self {
            gap: 0.0,
            dv: 0.0,
            v: 0.0,
            a: 0.0,
            vehicle,
            has_gap: 0,
            has_packet: 0,
            lost: 0,
            reserved: 0,
            packet: WirePacket::empty(),
        }
    }

    /// The sensor reading at `tick`.
    pub fn reading(&self, tick: u64) -> SensorReading {
        SensorReading {
            tick,
            gap: (self.has_gap != 0).then_some(self.gap),
            dv: self.dv,
            v: self.v,
            a: self.a,
        }
    }
}

/// The tick the clock publishes to one vehicle.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::TickMsg")]
pub struct TickMsg {
    /// [`crate::FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// 1 when the run is over: vehicles exit.
    pub shutdown: u32,
    /// The tick.
    pub tick: u64,
    /// The vehicle's reading and delivered packet.
    pub entry: TickEntry,
}

/// The state a restarted vehicle resumes from.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::HandoverMsg")]
pub struct HandoverMsg {
    /// [`crate::FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// The vehicle it is for.
    pub vehicle: u32,
    /// Incarnation of the vehicle process it is for (1 = first restart).
    pub incarnation: u64,
    /// The controller state to resume from.
    pub state: WireState,
}
