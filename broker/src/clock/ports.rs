//! The clock agent's ends of the run's services.

use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2_bb_container::vector::{StaticVec, Vector as _};
use platoon_shared::predictor::MbcPacket;
use platoon_shared::runlog::{SolveStatus, TickRecord};
use platoon_shared::vehicle::SensorReading;
use platoon_wire::agent_to_broker::CommandMsg;
use platoon_wire::broker_to_agent::{HandoverMsg, TickEntry, TickMsg};
use platoon_wire::iox::{self, RunServices};
use platoon_wire::names;
use platoon_wire::telemetry::{TelemetryEntry, TelemetryMsg};
use platoon_wire::{WirePacket, FORMAT_VERSION};

use platoon_wire::iox::failed as e;

/// Every port the clock agent holds.
pub struct ClockPorts {
    /// The clock's node (kept alive for the run: vehicles watch it).
    pub node: Node<ipc::Service>,
    ticks: Publisher<ipc::Service, TickMsg, ()>,
    wake_vehicles: Notifier<ipc::Service>,
    /// Commands from the vehicles.
    pub commands: Subscriber<ipc::Service, CommandMsg, ()>,
    /// Wake-ups from the vehicles.
    pub command_listener: Listener<ipc::Service>,
    handovers: Publisher<ipc::Service, HandoverMsg, ()>,
    telemetry: Publisher<ipc::Service, TelemetryMsg, ()>,
    wake_monitors: Notifier<ipc::Service>,
}

impl ClockPorts {
    /// Creates the clock's node and opens its ports on the run's services.
    pub fn open(run_id: &str) -> Result<Self, String> {
        let node = iox::node(&names::clock_node(run_id)).map_err(|e| e.to_string())?;
        let s = RunServices::open(&node, run_id).map_err(|e| e.to_string())?;
        Ok(Self {
            ticks: s
                .tick
                .publisher_builder()
                .create()
                .map_err(e("tick publisher"))?,
            wake_vehicles: s
                .tick_event
                .notifier_builder()
                .create()
                .map_err(e("tick notifier"))?,
            commands: s
                .command
                .subscriber_builder()
                .create()
                .map_err(e("command subscriber"))?,
            command_listener: s
                .command_event
                .listener_builder()
                .create()
                .map_err(e("command listener"))?,
            handovers: s
                .handover
                .publisher_builder()
                .create()
                .map_err(e("hand-over publisher"))?,
            telemetry: s
                .telemetry
                .publisher_builder()
                .create()
                .map_err(e("telemetry publisher"))?,
            wake_monitors: s
                .telemetry_event
                .notifier_builder()
                .create()
                .map_err(e("telemetry notifier"))?,
            node,
        })
    }

    fn send_tick(&self, msg: TickMsg) -> Result<(), String> {
        let sample = self.ticks.loan_uninit().map_err(e("tick loan"))?;
        sample.write_payload(msg).send().map_err(e("tick send"))?;
        self.wake_vehicles.notify().map_err(e("tick notify"))?;
        Ok(())
    }

    /// Publishes tick `tick`: every vehicle's reading and the packet delivered to it.
    pub fn publish_tick(
        &self,
        tick: u64,
        readings: &[SensorReading],
        inbox: &[Option<MbcPacket>],
    ) -> Result<(), String> {
        let mut entries = StaticVec::new();
        for (i, (r, packet)) in readings.iter().zip(inbox).enumerate() {
            let (has_packet, packet) = match packet {
                Some(p) => (1, WirePacket::from_packet(p).map_err(|e| e.to_string())?),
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
                reserved: [0; 2],
                packet,
            };
            entries
                .push(entry)
                .map_err(|_| "more vehicles than the wire carries".to_string())?;
        }
        self.send_tick(TickMsg {
            format_version: FORMAT_VERSION,
            shutdown: 0,
            tick,
            entries,
        })
    }

    /// Publishes a hand-over for a restarted vehicle.
    pub fn publish_handover(&self, msg: HandoverMsg) -> Result<(), String> {
        let sample = self.handovers.loan_uninit().map_err(e("hand-over loan"))?;
        sample
            .write_payload(msg)
            .send()
            .map_err(e("hand-over send"))?;
        Ok(())
    }

    /// Publishes the telemetry of one recorded tick.
    pub fn publish_telemetry(&self, record: &TickRecord, finished: bool) -> Result<(), String> {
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
                mode: v.mode,
                has_gap: u8::from(v.gap.is_some()),
                has_packet_age: u8::from(v.packet_age.is_some()),
                watchdog: u8::from(v.status == SolveStatus::Watchdog),
            };
            entries
                .push(entry)
                .map_err(|_| "more vehicles than the wire carries".to_string())?;
        }
        let msg = TelemetryMsg {
            format_version: FORMAT_VERSION,
            finished: u32::from(finished),
            tick: record.tick,
            entries,
        };
        let sample = self.telemetry.loan_uninit().map_err(e("telemetry loan"))?;
        sample
            .write_payload(msg)
            .send()
            .map_err(e("telemetry send"))?;
        let _ = self.wake_monitors.notify();
        Ok(())
    }

    /// Tells vehicles and monitors that the run is over.
    pub fn publish_shutdown(&self) -> Result<(), String> {
        self.send_tick(TickMsg {
            format_version: FORMAT_VERSION,
            shutdown: 1,
            tick: u64::MAX,
            entries: StaticVec::new(),
        })?;
        let msg = TelemetryMsg {
            format_version: FORMAT_VERSION,
            finished: 1,
            tick: u64::MAX,
            entries: StaticVec::new(),
        };
        let sample = self.telemetry.loan_uninit().map_err(e("telemetry loan"))?;
        sample
            .write_payload(msg)
            .send()
            .map_err(e("telemetry send"))?;
        let _ = self.wake_monitors.notify();
        Ok(())
    }
}
