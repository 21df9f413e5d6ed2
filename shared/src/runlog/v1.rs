//! Reading logs of format version 1, written before deliveries carried `silent` and
//! vehicles their radar's measurements.
//!
//! Why a copy of the old record types: the payloads are bincode, which has no field
//! names, so a record of another layout cannot be decoded into today's types. Each
//! older version keeps its own mirror here, decoded and then converted; nothing else in
//! the crate knows that old versions exist. (Version 1's events are a prefix of today's
//! list, in the same order, so they decode into today's [`Event`] unchanged.)

use serde::Deserialize;

use super::record::{Delivery, Event, LinkEvent, SolveStatus, TickRecord, VehicleTick};
use crate::vehicle::Mode;

/// A vehicle of version 1: no measured gap and speed difference.
#[derive(Deserialize)]
struct VehicleTickV1 {
    position: f64,
    speed: f64,
    accel: f64,
    input: f64,
    mode: Mode,
    gap: Option<f64>,
    link: LinkEvent,
    packet_age: Option<u64>,
    packets_lost: u64,
    status: SolveStatus,
    nodes: u64,
    solve_time_us: f64,
}

impl From<VehicleTickV1> for VehicleTick {
    fn from(v: VehicleTickV1) -> Self {
        VehicleTick {
            position: v.position,
            speed: v.speed,
            accel: v.accel,
            input: v.input,
            mode: v.mode,
            gap: v.gap,
            link: v.link,
            packet_age: v.packet_age,
            packets_lost: v.packets_lost,
            status: v.status,
            nodes: v.nodes,
            solve_time_us: v.solve_time_us,
            // Not recorded in version 1.
            measured_gap: None,
            measured_dv: None,
            shield: None,
        }
    }
}

/// A delivery of version 1: no `silent` flag (a silent sender's delivery reads as lost).
#[derive(Deserialize)]
struct DeliveryV1 {
    sender: u32,
    receiver: u32,
    tick_sent: u64,
    delivered: bool,
}

/// A tick record of version 1.
#[derive(Deserialize)]
pub(super) struct TickRecordV1 {
    tick: u64,
    vehicles: Vec<VehicleTickV1>,
    deliveries: Vec<DeliveryV1>,
    events: Vec<Event>,
}

impl From<TickRecordV1> for TickRecord {
    fn from(old: TickRecordV1) -> Self {
        TickRecord {
            tick: old.tick,
            vehicles: old.vehicles.into_iter().map(VehicleTick::from).collect(),
            deliveries: old
                .deliveries
                .into_iter()
                .map(|d| Delivery {
                    sender: d.sender,
                    receiver: d.receiver,
                    tick_sent: d.tick_sent,
                    delivered: d.delivered,
                    // Version 1 did not record it: every failed delivery reads as the
                    // channel's.
                    silent: false,
                })
                .collect(),
            events: old.events,
        }
    }
}
