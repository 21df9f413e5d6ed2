//! Reading logs of format version 1, written before deliveries carried `silent`.
//!
//! Why a copy of the old record types: the payloads are bincode, which has no field
//! names, so a record of another layout cannot be decoded into today's types. Each
//! older version keeps its own mirror here, decoded and then converted; nothing else in
//! the crate knows that old versions exist. (Version 1's events are a prefix of today's
//! list, in the same order, so they decode into today's [`Event`] unchanged.)

use serde::Deserialize;

use super::record::{Delivery, Event, TickRecord, VehicleTick};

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
    vehicles: Vec<VehicleTick>,
    deliveries: Vec<DeliveryV1>,
    events: Vec<Event>,
}

impl From<TickRecordV1> for TickRecord {
    fn from(old: TickRecordV1) -> Self {
        TickRecord {
            tick: old.tick,
            vehicles: old.vehicles,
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
