//! The clock agent's ends of the run's services.

use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2_bb_container::vector::{StaticVec, Vector as _};
use platoon_shared::runlog::{SolveStatus, TickRecord};
use platoon_shared::vehicle::{Arrival, SensorReading};
use platoon_wire::agent_to_broker::CommandMsg;
use platoon_wire::broker_to_agent::{HandoverMsg, TickEntry, TickMsg};
use platoon_wire::iox::{self, RunLimits, RunServices, VehicleServices};
use platoon_wire::names;
use platoon_wire::telemetry::{TelemetryEntry, TelemetryMsg};
use platoon_wire::{WirePacket, FORMAT_VERSION};

use platoon_wire::iox::failed as e;
use platoon_wire::WireError;

use super::error::ClockError;

/// Every port the clock agent holds.
pub struct ClockPorts {
    /// The clock's node (kept alive for the run: vehicles watch it).
    pub node: Node<ipc::Service>,
    /// One tick publisher per vehicle, on the vehicle's own service.
    ticks: Vec<Publisher<ipc::Service, TickMsg, ()>>,
    wake_vehicles: Notifier<ipc::Service>,
    /// Commands from the vehicles.
    pub commands: Subscriber<ipc::Service, CommandMsg, ()>,
    /// Wake-ups from the vehicles.
    pub command_listener: Listener<ipc::Service>,
    /// One hand-over publisher per vehicle.
    handovers: Vec<Publisher<ipc::Service, HandoverMsg, ()>>,
    telemetry: Publisher<ipc::Service, TelemetryMsg, ()>,
    wake_monitors: Notifier<ipc::Service>,
}

impl ClockPorts {
    /// Creates the clock's node and opens its ports on the services of run `run_id` of
    /// `vehicles` vehicles.
    pub fn open(run_id: &str, vehicles: usize, linked: bool) -> Result<Self, ClockError> {
        let node = iox::node(&names::clock_node(run_id))?;
        let limits = if linked {
            RunLimits::linked(vehicles)
        } else {
            RunLimits::new(vehicles)
        };
        let s = RunServices::open(&node, run_id, limits)?;
        let mut ticks = Vec::with_capacity(vehicles);
        let mut handovers = Vec::with_capacity(vehicles);
        for id in 0..vehicles {
            let own = VehicleServices::open(&node, run_id, id as u32, limits)?;
            ticks.push(iox::publisher(&own.tick, "tick publisher")?);
            handovers.push(iox::publisher(&own.handover, "hand-over publisher")?);
        }
        Ok(Self {
            ticks,
            wake_vehicles: iox::notifier(&s.tick_event, "tick notifier")?,
            commands: iox::subscriber(&s.command, "command subscriber")?,
            command_listener: iox::listener(&s.command_event, "command listener")?,
            handovers,
            telemetry: iox::publisher(&s.telemetry, "telemetry publisher")?,
            wake_monitors: iox::notifier(&s.telemetry_event, "telemetry notifier")?,
            node,
        })
    }

    /// Sends every vehicle its tick message (`msg(vehicle)`), then wakes them all.
    fn send_ticks(
        &self,
        mut msg: impl FnMut(usize) -> Result<TickMsg, ClockError>,
    ) -> Result<(), ClockError> {
        for (i, publisher) in self.ticks.iter().enumerate() {
            iox::send(publisher, msg(i)?, "tick publisher")?;
        }
        self.wake_vehicles.notify().map_err(e("tick notify"))?;
        Ok(())
    }

    /// Publishes tick `tick`: every vehicle's reading and the packet delivered to it.
    pub fn publish_tick(
        &self,
        tick: u64,
        readings: &[SensorReading],
        inbox: &[Arrival],
    ) -> Result<(), ClockError> {
        let vehicles = readings.len().max(inbox.len());
        if readings.len() != self.ticks.len() || inbox.len() != self.ticks.len() {
            return Err(WireError::Capacity {
                what: "the tick's vehicles",
                len: vehicles,
                capacity: self.ticks.len(),
            }
            .into());
        }
        self.send_ticks(|i| {
            let r = &readings[i];
            let arrival = &inbox[i];
            let (has_packet, packet) = match &arrival.packet {
                Some(p) => (1, WirePacket::from_packet(p)?),
                None => (0, WirePacket::empty()),
            };
            let entry = TickEntry {
                gap: r.gap.unwrap_or(0.0),
                dv: r.dv,
                v: r.v,
                a: r.a,
                vehicle: i as u32,
                has_gap: u8::from(r.gap.is_some()),
                has_packet,
                lost: u8::try_from(arrival.lost).unwrap_or(u8::MAX),
                reserved: 0,
                packet,
            };
            Ok(TickMsg {
                format_version: FORMAT_VERSION,
                shutdown: 0,
                tick,
                entry,
            })
        })
    }

    /// Publishes a hand-over for a restarted vehicle (`msg.vehicle`).
    pub fn publish_handover(&self, msg: HandoverMsg) -> Result<(), ClockError> {
        let publisher = self
            .handovers
            .get(msg.vehicle as usize)
            .ok_or_else(|| too_many(msg.vehicle as usize + 1))?;
        Ok(iox::send(publisher, msg, "hand-over publisher")?)
    }

    /// Publishes the telemetry of one recorded tick.
    pub fn publish_telemetry(
        &self,
        record: &TickRecord,
        ts: f64,
        packets: [u64; 2],
    ) -> Result<(), ClockError> {
        let mut entries = StaticVec::new();
        for (i, v) in record.vehicles.iter().enumerate() {
            let entry = TelemetryEntry {
                gap: v.gap.unwrap_or(0.0),
                v: v.speed,
                a: v.accel,
                u: v.input,
                packet_age: v.packet_age.unwrap_or(0),
                packets_lost: v.packets_lost,
                solve_time_us: v.solve_time_us,
                vehicle: i as u32,
                mode: v.mode.into(),
                has_gap: u8::from(v.gap.is_some()),
                has_packet_age: u8::from(v.packet_age.is_some()),
                watchdog: u8::from(v.status == SolveStatus::Watchdog),
                shield: platoon_wire::agent_to_broker::shield::encode(v.shield).0,
            };
            entries
                .push(entry)
                .map_err(|_| too_many(record.vehicles.len()))?;
        }
        let msg = TelemetryMsg {
            format_version: FORMAT_VERSION,
            finished: 0,
            tick: record.tick,
            ts,
            packets_scheduled: packets[0],
            packets_delivered: packets[1],
            entries,
        };
        self.send_telemetry(msg)
    }

    fn send_telemetry(&self, msg: TelemetryMsg) -> Result<(), ClockError> {
        iox::send(&self.telemetry, msg, "telemetry publisher")?;
        // A monitor that misses a wake-up catches up at its next poll.
        let _ = self.wake_monitors.notify();
        Ok(())
    }

    /// Tells vehicles and monitors that the run is over.
    pub fn publish_shutdown(&self) -> Result<(), ClockError> {
        self.send_ticks(|i| {
            Ok(TickMsg {
                format_version: FORMAT_VERSION,
                shutdown: 1,
                tick: u64::MAX,
                entry: TickEntry::empty(i as u32),
            })
        })?;
        let msg = TelemetryMsg {
            format_version: FORMAT_VERSION,
            finished: 1,
            tick: u64::MAX,
            ts: 0.0,
            packets_scheduled: 0,
            packets_delivered: 0,
            entries: StaticVec::new(),
        };
        self.send_telemetry(msg)
    }
}

fn too_many(vehicles: usize) -> WireError {
    WireError::Capacity {
        what: "the platoon",
        len: vehicles,
        capacity: platoon_wire::MAX_VEHICLES,
    }
}
