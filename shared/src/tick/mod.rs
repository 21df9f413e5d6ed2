//! # One tick of a platoon run, for every loop that runs one
//!
//! `platoon sim` (every controller in one process), the clock agent of `platoon run`
//! (controllers in their own processes) and every later loop advance the platoon through
//! this one type, so what a tick *is* exists once:
//!
//! 1. [`Platoon::begin`]: the channel decides the deliveries of the packets sent on the
//!    previous tick; every vehicle's sensor reading and delivered packet are fixed.
//! 2. The caller obtains one [`Reply`] per vehicle, however it likes: by calling the
//!    controllers, or over shared memory from other processes.
//! 3. [`Platoon::finish`]: every command is checked ([`command`]); a missing or rejected
//!    one is replaced by the actuator watchdog's input; the plant advances with all
//!    inputs at once; collisions are detected; the tick's record is produced.
//!
//! The platoon also keeps every vehicle's controller state as of the end of the last
//! tick (the "shadow"): the state a command reported, or, for a tick the watchdog drove,
//! the state the vehicle would have had. A restarted vehicle process is handed it, and
//! the packet age and loss count of the record are read from it.
//!
//! Everything here is pure: no clock, no I/O. Timing-dependent decisions (a deadline, a
//! hung process) are the caller's, and reach the tick only as a [`Reply::Missing`].

pub mod command;

pub use command::{Reply, VehicleCommand, INPUT_TOLERANCE};

use crate::channel::{ChainState, Channel};
use crate::config::ScenarioConfig;
use crate::predictor::MbcPacket;
use crate::runlog::{Delivery, Event, LinkEvent, ShieldTick, SolveStatus, TickRecord, VehicleTick};
use crate::sensor::RadarNoise;
use crate::vehicle::{Arrival, Mode, SensorReading, VehicleController, VehicleSetup};
use crate::watchdog::{watchdog, WatchdogInput};
use crate::world::{NonFinite, World, WorldSetup};

/// A tick whose plant update left the finite numbers.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("tick {tick}: {source}")]
pub struct TickError {
    /// The tick.
    pub tick: u64,
    /// The quantity that is not finite.
    pub source: NonFinite,
}

/// What every vehicle gets at the start of a tick.
#[derive(Clone, Debug, PartialEq)]
pub struct TickStart {
    /// The tick.
    pub tick: u64,
    /// Each vehicle's sensor reading, leader first.
    pub readings: Vec<SensorReading>,
    /// What the channel brought each vehicle at the start of the tick.
    pub inbox: Vec<Arrival>,
    /// The deliveries due at this tick.
    pub deliveries: Vec<Delivery>,
    /// The channel's events of this tick (stale packets).
    pub events: Vec<Event>,
}

/// One vehicle as the tick keeps it between ticks.
#[derive(Clone, Debug)]
struct VehicleSlot {
    /// Its controller state as of the end of the last tick.
    shadow: VehicleController,
    /// Input and mode applied on the last tick.
    applied: (f64, Mode),
    /// Ticks in a row driven by the watchdog.
    misses: u64,
    /// The packet it sent on the last tick, for the channel at the start of this one.
    outbox: Option<MbcPacket>,
    /// As a receiver: its Gilbert-Elliott chain.
    chain: ChainState,
    /// As a receiver: deliveries decided but not yet due, in send order.
    in_flight: Vec<InFlight>,
    /// As a receiver: the send tick of the newest packet delivered to it.
    newest_sent: Option<u64>,
}

/// A delivery on its way: decided at its send tick, due at a later one.
#[derive(Clone, Debug)]
struct InFlight {
    tick_sent: u64,
    due: u64,
    /// The packet, unless the channel dropped it or the sender was silent.
    packet: Option<MbcPacket>,
    /// The sender transmitted nothing.
    silent: bool,
}

/// A platoon between two ticks: the world, the channel, and each vehicle's slot.
#[derive(Clone, Debug)]
pub struct Platoon {
    world: World,
    channel: Channel,
    radar: RadarNoise,
    hold_ticks: u64,
    brake_decel: f64,
    vehicles: Vec<VehicleSlot>,
    next_tick: u64,
}

impl Platoon {
    /// The platoon of `config` at tick 0, its channel seeded with `seed`.
    pub fn new(config: &ScenarioConfig, seed: u64) -> Self {
        let vehicles = (0..config.vehicles)
            .map(|i| VehicleSlot {
                shadow: VehicleController::new(VehicleSetup::from_config(config, i as u32)),
                applied: (0.0, Mode::Follow),
                misses: 0,
                outbox: None,
                chain: ChainState::default(),
                in_flight: Vec::new(),
                newest_sent: None,
            })
            .collect();
        Self {
            world: World::new(WorldSetup::from_config(config)),
            channel: Channel::from_config(config, seed),
            radar: RadarNoise::new(&config.sensor, seed),
            hold_ticks: config.watchdog.hold_ticks,
            brake_decel: config.watchdog.brake_decel,
            vehicles,
            next_tick: 0,
        }
    }

    /// Vehicles, leader included.
    pub fn len(&self) -> usize {
        self.vehicles.len()
    }

    /// Whether the platoon has no vehicle (never, for a valid config).
    pub fn is_empty(&self) -> bool {
        self.vehicles.is_empty()
    }

    /// The tick [`Platoon::begin`] starts next.
    pub fn next_tick(&self) -> u64 {
        self.next_tick
    }

    /// The world (plant and radar).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Vehicle `i`'s controller as of the end of the last tick (what a restarted
    /// process is handed). Panics if `i` is not a vehicle of the platoon.
    pub fn controller(&self, i: usize) -> &VehicleController {
        &self.vehicles[i].shadow
    }

    /// Starts the next tick: the deliveries decided, the readings taken.
    pub fn begin(&mut self) -> TickStart {
        let tick = self.next_tick;
        let (deliveries, inbox, events) = self.deliver(tick);
        // What each controller sees: the radar's measurement of the true world.
        let readings = (0..self.len())
            .map(|i| self.radar.measure(self.world.reading(i, tick), i))
            .collect();
        TickStart {
            tick,
            readings,
            inbox,
            deliveries,
            events,
        }
    }

    /// The channel at the start of `tick`: the packets sent at `tick - 1` are decided
    /// (every outbox is emptied: a packet is transmitted once), then every delivery due
    /// now is recorded and handed over. A receiver keeps the packet with the newest send
    /// tick; an older one that arrives after it is stale (an event, not a loss).
    fn deliver(&mut self, tick: u64) -> (Vec<Delivery>, Vec<Arrival>, Vec<Event>) {
        let n = self.len();
        let mut sent: Vec<Option<MbcPacket>> =
            self.vehicles.iter_mut().map(|v| v.outbox.take()).collect();
        if tick >= 1 && self.channel.scheduled(tick - 1) {
            for receiver in 1..n {
                // A vehicle without V2X has no radio: nothing is scheduled from or to
                // it, and nothing is lost.
                let radio = |i: usize| self.vehicles[i].shadow.setup().kind.has_v2x();
                if !(radio(receiver - 1) && radio(receiver)) {
                    continue;
                }
                let packet = sent[receiver - 1].take();
                let slot = &mut self.vehicles[receiver];
                let fate = self
                    .channel
                    .decide(tick - 1, receiver as u32, &mut slot.chain);
                slot.in_flight.push(InFlight {
                    tick_sent: tick - 1,
                    due: fate.due,
                    silent: packet.is_none(),
                    packet: packet.filter(|_| !fate.dropped),
                });
            }
        }
        let mut deliveries = Vec::new();
        let mut inbox = vec![Arrival::default(); n];
        let mut events = Vec::new();
        for receiver in 1..n {
            let slot = &mut self.vehicles[receiver];
            let (due, later): (Vec<InFlight>, Vec<InFlight>) =
                slot.in_flight.drain(..).partition(|f| f.due <= tick);
            slot.in_flight = later;
            let arrival = &mut inbox[receiver];
            for flight in due {
                deliveries.push(Delivery {
                    sender: (receiver - 1) as u32,
                    receiver: receiver as u32,
                    tick_sent: flight.tick_sent,
                    delivered: flight.packet.is_some(),
                    silent: flight.silent,
                });
                let Some(packet) = flight.packet else {
                    arrival.lost += 1;
                    continue;
                };
                if slot
                    .newest_sent
                    .is_some_and(|newest| flight.tick_sent <= newest)
                {
                    events.push(Event::PacketStale {
                        receiver: receiver as u32,
                        tick_sent: flight.tick_sent,
                    });
                    continue;
                }
                slot.newest_sent = Some(flight.tick_sent);
                // Due ones come in send order: a later one replaces an earlier one.
                if let Some(older) = arrival.packet.replace(packet) {
                    events.push(Event::PacketStale {
                        receiver: receiver as u32,
                        tick_sent: older.tick_sent,
                    });
                }
            }
        }
        (deliveries, inbox, events)
    }

    /// Finishes the tick `start` began with one reply per vehicle (leader first): checks
    /// and applies the commands, advances the plant, and returns the tick's record.
    /// `events` are the caller's own for this tick (restarts, rejected packets, notes);
    /// the tick appends its own (deadline misses, rejected commands, collisions).
    ///
    /// A reply list shorter than the platoon counts the absent vehicles as missing.
    ///
    /// `Err` when the plant left the finite numbers (only a config outside the physical
    /// ranges can do that): the tick is not recorded and the run must stop.
    pub fn finish(
        &mut self,
        mut start: TickStart,
        replies: Vec<Reply>,
        caller_events: Vec<Event>,
    ) -> Result<TickRecord, TickError> {
        let tick = start.tick;
        let mut events = std::mem::take(&mut start.events);
        events.extend(caller_events);
        let mut replies = replies.into_iter();
        let mut rows = Vec::with_capacity(self.len());
        for i in 0..self.len() {
            let reply = replies.next().unwrap_or(Reply::Missing);
            rows.push(self.apply(i, &start, reply, &mut events));
        }
        let inputs: Vec<f64> = self.vehicles.iter().map(|v| v.applied.0).collect();
        events.extend(self.world.step(&inputs));
        self.world
            .check_finite()
            .map_err(|source| TickError { tick, source })?;
        let vehicles = rows
            .into_iter()
            .enumerate()
            .map(|(i, row)| self.vehicle_tick(i, &start, &row))
            .collect();
        self.next_tick = tick + 1;
        Ok(TickRecord {
            tick,
            vehicles,
            deliveries: start.deliveries,
            events,
        })
    }

    /// Applies vehicle `i`'s reply: its command if it passes the check, the watchdog's
    /// input otherwise.
    fn apply(&mut self, i: usize, start: &TickStart, reply: Reply, events: &mut Vec<Event>) -> Row {
        let vehicle = i as u32;
        let command = match reply {
            Reply::Command(command) => {
                match command::rejection(&command, &self.vehicles[i].shadow.setup().params) {
                    None => Ok(command),
                    Some(reason) => Err(Some(reason)),
                }
            }
            Reply::Unreadable(reason) => Err(Some(reason)),
            Reply::Missing => Err(None),
        };
        match command {
            Ok(command) => {
                // The actuator saturates at the plant's limits (which the controller's
                // model may not know: `[[plant_override]]`).
                let u = self.world.plant(i).saturate(command.u);
                let slot = &mut self.vehicles[i];
                slot.misses = 0;
                slot.applied = (u, command.mode);
                slot.outbox = command.packet;
                slot.shadow.set_state(command.state);
                Row {
                    u,
                    mode: command.mode,
                    status: command.status,
                    nodes: command.nodes,
                    solve_time_us: command.solve_time_us,
                    shield: command.shield,
                }
            }
            Err(rejected) => {
                match rejected {
                    Some(reason) => events.push(Event::CommandRejected { vehicle, reason }),
                    None => events.push(Event::DeadlineMiss { vehicle }),
                }
                let (u, mode) = self.watchdog(i, &start.readings[i]);
                let plant = *self.world.plant(i);
                let slot = &mut self.vehicles[i];
                // The shield sits between the watchdog and the actuator, as it sits
                // after the controller in the vehicle.
                let (u, shield) =
                    slot.shadow
                        .skip(&start.readings[i], start.inbox[i].clone(), (u, mode), |u| {
                            plant.saturate(u)
                        });
                slot.applied = (u, mode);
                // The radio is silent while the watchdog drives.
                slot.outbox = None;
                Row {
                    u,
                    mode,
                    status: SolveStatus::Watchdog,
                    nodes: 0,
                    solve_time_us: 0.0,
                    shield,
                }
            }
        }
    }

    /// The actuator watchdog's input and mode for vehicle `i` this tick.
    fn watchdog(&mut self, i: usize, reading: &SensorReading) -> (f64, Mode) {
        let slot = &mut self.vehicles[i];
        slot.misses += 1;
        let params = &slot.shadow.setup().params;
        watchdog(
            params,
            self.hold_ticks,
            self.brake_decel,
            WatchdogInput {
                missing_ticks: slot.misses,
                u_last: slot.applied.0,
                spacing_error: reading
                    .gap
                    .map(|g| g - (params.tau * reading.v + params.d_standstill)),
                v: reading.v,
            },
        )
    }

    /// Vehicle `i`'s line of the record, after the plant update.
    fn vehicle_tick(&self, i: usize, start: &TickStart, row: &Row) -> VehicleTick {
        let (tick, deliveries, measured) = (start.tick, &start.deliveries, &start.readings[i]);
        let body = self.world.bodies()[i];
        let state = self.vehicles[i].shadow.state();
        VehicleTick {
            position: body.position,
            speed: body.speed,
            accel: body.accel,
            input: row.u,
            mode: row.mode,
            gap: self.world.gap(i),
            link: link_event(deliveries, i),
            packet_age: state
                .last_packet
                .as_ref()
                .map(|p| tick.saturating_sub(p.tick_sent)),
            packets_lost: state.packets_lost,
            status: row.status,
            nodes: row.nodes,
            solve_time_us: row.solve_time_us,
            measured_gap: measured.gap,
            measured_dv: (i > 0).then_some(measured.dv),
            shield: row.shield,
        }
    }
}

/// What was applied to one vehicle, before the plant update.
struct Row {
    u: f64,
    mode: Mode,
    status: SolveStatus,
    nodes: u64,
    solve_time_us: f64,
    shield: Option<ShieldTick>,
}

/// What vehicle `i`'s link did, from the tick's delivery decisions.
pub fn link_event(deliveries: &[Delivery], i: usize) -> LinkEvent {
    match deliveries.iter().find(|d| d.receiver as usize == i) {
        None => LinkEvent::Idle,
        Some(d) if d.delivered => LinkEvent::Delivered,
        Some(_) => LinkEvent::Lost,
    }
}

#[cfg(test)]
mod tests;
