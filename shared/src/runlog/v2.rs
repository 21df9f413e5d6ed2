//! Reading logs of format version 2, written before vehicles carried the safety shield's
//! record (see `v1.rs` for why old layouts keep mirrors of their own).

use serde::Deserialize;

use super::record::{Delivery, Event, LinkEvent, SolveStatus, TickRecord, VehicleTick};
use crate::vehicle::Mode;

/// A vehicle of version 2: no shield record.
#[derive(Deserialize)]
struct VehicleTickV2 {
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
    measured_gap: Option<f64>,
    measured_dv: Option<f64>,
}

impl From<VehicleTickV2> for VehicleTick {
    fn from(v: VehicleTickV2) -> Self {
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
            measured_gap: v.measured_gap,
            measured_dv: v.measured_dv,
            // Version 2 had no shield.
            shield: None,
        }
    }
}

/// A tick record of version 2 (its deliveries and events are today's).
#[derive(Deserialize)]
pub(super) struct TickRecordV2 {
    tick: u64,
    vehicles: Vec<VehicleTickV2>,
    deliveries: Vec<Delivery>,
    events: Vec<Event>,
}

impl From<TickRecordV2> for TickRecord {
    fn from(old: TickRecordV2) -> Self {
        TickRecord {
            tick: old.tick,
            vehicles: old.vehicles.into_iter().map(VehicleTick::from).collect(),
            deliveries: old.deliveries,
            events: old.events,
        }
    }
}
