//! The vehicle process's loop: attach, (after a restart) take the hand-over, then
//! answer every tick until the run ends.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use platoon_shared::vehicle::{Arrival, VehicleController, VehicleSetup};
use platoon_wire::agent_to_broker::{kind, shield, status, CommandMsg};
use platoon_wire::broker_to_agent::TickMsg;
use platoon_wire::iox;
use platoon_wire::process::ProcessWatch;
use platoon_wire::state::WireState;
use platoon_wire::{WirePacket, FORMAT_VERSION};

use super::error::{AgentError, FaultError};
use super::ports::VehiclePorts;
use super::receive::accept_packet;
use crate::liveness;

/// Command line of a vehicle process (`platoon vehicle ...`, started by the launcher).
#[derive(clap::Args, Debug, Clone)]
pub struct VehicleArgs {
    /// The run to join.
    #[arg(long)]
    pub run_id: String,
    /// This vehicle's index (0 = leader).
    #[arg(long)]
    pub vehicle_id: u32,
    /// The run's scenario config.
    #[arg(long)]
    pub config: PathBuf,
    /// The run's `--set` overrides of the config, in order.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// The clock agent's process id: the vehicle leaves when that process is gone.
    /// Absent on a host that joined the run through a link: there the clock agent is
    /// another host's process, and `platoon join` (this process's parent) stops the
    /// vehicle when the clock agent's heartbeat stops.
    #[arg(long)]
    pub clock_pid: Option<u32>,
    /// The run spans hosts: its services have the linked QoS.
    #[arg(long)]
    pub linked: bool,
    /// 0 for the first process of this vehicle, n for its n-th restart (it then waits
    /// for the clock agent's hand-over before it takes a tick).
    #[arg(long, default_value_t = 0)]
    pub incarnation: u64,
    /// (tests only) Misbehave: `crash-after:N` (abort at tick N), `hang-after:N` (stop
    /// answering at tick N, stay alive), `garbage-packets` (send malformed packets),
    /// `bad-commands` (send NaN and out-of-bounds inputs).
    #[arg(long, hide = true)]
    pub fault: Option<Fault>,
    /// (benchmarks only) Answer every tick at once with u = 0, solving nothing: what is
    /// left of a tick is the runtime's own overhead.
    #[arg(long, hide = true)]
    pub trivial: bool,
}

/// A deliberate misbehaviour, for the fault tests (tests/fixtures).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// Abort (as a crash would) when tick N arrives.
    CrashAfter(u64),
    /// Stop answering from tick N on, staying alive.
    HangAfter(u64),
    /// Corrupt every outgoing packet (NaN horizon, bad hyper-parameters, wrong sender).
    GarbagePackets,
    /// Replace every other input by NaN, an infinity or a value far out of bounds.
    BadCommands,
}

impl std::str::FromStr for Fault {
    type Err = FaultError;
    fn from_str(s: &str) -> Result<Self, FaultError> {
        let tick = |n: &str| n.parse::<u64>().map_err(|_| FaultError(s.to_string()));
        match s.split_once(':') {
            Some(("crash-after", n)) => Ok(Fault::CrashAfter(tick(n)?)),
            Some(("hang-after", n)) => Ok(Fault::HangAfter(tick(n)?)),
            None if s == "garbage-packets" => Ok(Fault::GarbagePackets),
            None if s == "bad-commands" => Ok(Fault::BadCommands),
            _ => Err(FaultError(s.to_string())),
        }
    }
}

/// How often the agent checks that its run still exists while it waits.
const LIVENESS_PERIOD: Duration = Duration::from_millis(100);
/// The clock hands the state over at the start of its next tick, which a barrier waiting
/// for a hung vehicle can delay by up to the hang timeout; this much more is allowed.
const HANDOVER_SLACK: Duration = Duration::from_secs(10);

/// Runs the vehicle agent; returns the process exit code.
pub fn run(args: &VehicleArgs) -> i32 {
    platoon_wire::process::die_with_parent();
    platoon_wire::memory::lock_for_real_time(platoon_wire::memory::AGENT_HEAP_RESERVE);
    platoon_shared::qp::detect_cpu_features();
    match run_inner(args) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("platoon vehicle {}: {e}", args.vehicle_id);
            1
        }
    }
}

/// Whether the loop goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Flow {
    Continue,
    Stop,
}

/// The vehicle's side of the run, apart from its ports.
struct Vehicle<'a> {
    args: &'a VehicleArgs,
    controller: VehicleController,
    terminate: Arc<AtomicBool>,
    parent: u32,
    clock: Option<ProcessWatch>,
    last_tick: Option<u64>,
}

fn run_inner(args: &VehicleArgs) -> Result<(), AgentError> {
    let parent = liveness::parent_pid();
    let terminate = platoon_wire::process::termination_flag();
    let overrides = platoon_shared::config::overrides::parse_all(&args.set)?;
    let loaded = platoon_files::load_config_with(&args.config, &overrides)?;
    let id = args.vehicle_id;
    if id as usize >= loaded.config.vehicles {
        return Err(AgentError::NoSuchVehicle {
            id,
            vehicles: loaded.config.vehicles,
        });
    }
    let clock = match args.clock_pid {
        Some(pid) => Some(liveness::watch_clock(pid, parent).ok_or(AgentError::ClockGone)?),
        None => None,
    };
    let setup = VehicleSetup::from_config(&loaded.config, id);
    let vehicles = loaded.config.vehicles;
    let limits = if args.linked {
        iox::RunLimits::linked(vehicles)
    } else {
        iox::RunLimits::new(vehicles)
    };
    let ports = VehiclePorts::open(&args.run_id, id, limits)?;
    let mut vehicle = Vehicle {
        args,
        controller: VehicleController::new(setup),
        terminate,
        parent,
        clock,
        last_tick: None,
    };
    ports.send(vehicle.message(kind::READY, u64::MAX)?)?;
    if args.incarnation > 0 {
        let hang = Duration::try_from_secs_f64(loaded.config.runtime.hang_timeout)
            .unwrap_or(Duration::ZERO);
        vehicle.await_handover(&ports, hang + HANDOVER_SLACK)?;
    }
    vehicle.serve(&ports)
}

impl Vehicle<'_> {
    /// A message of `kind` for `tick` carrying the controller's current state.
    fn message(&self, kind: u8, tick: u64) -> Result<CommandMsg, AgentError> {
        Ok(CommandMsg {
            format_version: FORMAT_VERSION,
            vehicle: self.args.vehicle_id,
            tick,
            incarnation: self.args.incarnation,
            u: 0.0,
            nodes: 0,
            solve_time_us: 0.0,
            shield_lowered_by: 0.0,
            shield_margin: 0.0,
            kind,
            mode: 0,
            status: status::OPTIMAL,
            has_packet: 0,
            shield: shield::OFF,
            packets_rejected: 0,
            pid: std::process::id(),
            packet: WirePacket::empty(),
            state: WireState::from_state(self.controller.state())?,
        })
    }

    /// A restarted process: waits for the clock's hand-over of the state it resumes from.
    fn await_handover(
        &mut self,
        ports: &VehiclePorts,
        timeout: Duration,
    ) -> Result<(), AgentError> {
        let deadline = Instant::now() + timeout;
        let mut asked = Instant::now();
        loop {
            if let Some(handover) = ports.handover(self.args.incarnation)? {
                self.controller.set_state(handover.state.to_state()?);
                return Ok(());
            }
            if Instant::now() > deadline || liveness::terminating(&self.terminate) {
                return Err(AgentError::NoHandover);
            }
            // READY may have gone out before the clock's subscriber was connected.
            if asked.elapsed() >= LIVENESS_PERIOD {
                asked = Instant::now();
                ports.send(self.message(kind::READY, u64::MAX)?)?;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Answers ticks until the run ends, the process is told to stop, or it is orphaned.
    fn serve(&mut self, ports: &VehiclePorts) -> Result<(), AgentError> {
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(iox::failed("waitset"))?;
        let _guard = waitset
            .attach_notification(&ports.tick_listener)
            .map_err(iox::failed("waitset attachment"))?;
        let mut last_check = Instant::now();
        let mut woken = false;
        loop {
            if liveness::terminating(&self.terminate) || liveness::orphaned(self.parent) {
                return Ok(());
            }
            // A woken pass looks once more before it waits (iox::take_notifications).
            if !woken {
                let _ = waitset.wait_and_process_once_with_timeout(
                    |_| CallbackProgression::Stop,
                    LIVENESS_PERIOD,
                );
            }
            woken = iox::take_notifications(&ports.tick_listener);
            if let Some(msg) = ports.newest_tick()? {
                if self.on_tick(ports, &msg)? == Flow::Stop {
                    return Ok(());
                }
            }
            if last_check.elapsed() >= LIVENESS_PERIOD {
                last_check = Instant::now();
                if self.check_run(ports)? == Flow::Stop {
                    return Ok(());
                }
            }
        }
    }

    /// Until the first tick, READY again (the clock may not have been connected when it
    /// first went out); and whether the clock is still there.
    fn check_run(&self, ports: &VehiclePorts) -> Result<Flow, AgentError> {
        if self.last_tick.is_none() {
            ports.send(self.message(kind::READY, u64::MAX)?)?;
        }
        if !self.clock.as_ref().is_some_and(ProcessWatch::exited) {
            return Ok(Flow::Continue);
        }
        // Its last words may be the shutdown tick, sent just before it left.
        if ports.shutdown_waiting()? {
            return Ok(Flow::Stop);
        }
        Err(AgentError::ClockGone)
    }

    /// One tick message: answered once, unless it ends the run.
    fn on_tick(&mut self, ports: &VehiclePorts, msg: &TickMsg) -> Result<Flow, AgentError> {
        if msg.format_version != FORMAT_VERSION {
            return Err(AgentError::FormatVersion(msg.format_version));
        }
        if msg.shutdown != 0 {
            return Ok(Flow::Stop);
        }
        if self.last_tick.is_some_and(|t| msg.tick <= t) {
            return Ok(Flow::Continue);
        }
        match self.args.fault {
            Some(Fault::CrashAfter(n)) if msg.tick >= n => std::process::abort(),
            Some(Fault::HangAfter(n)) if msg.tick >= n => {
                // Alive but silent: keep the node, answer nothing, until killed.
                while !liveness::terminating(&self.terminate) {
                    std::thread::sleep(Duration::from_millis(50));
                }
                return Ok(Flow::Stop);
            }
            _ => {}
        }
        self.last_tick = Some(msg.tick);
        let reply = if self.args.trivial {
            self.message(kind::COMMAND, msg.tick)?
        } else {
            self.step(msg)?
        };
        ports.send(reply)?;
        Ok(Flow::Continue)
    }

    /// The controller's step on tick `msg`, as the command message to send.
    fn step(&mut self, msg: &TickMsg) -> Result<CommandMsg, AgentError> {
        let id = self.args.vehicle_id;
        let entry = &msg.entry;
        if entry.vehicle != id {
            return Err(AgentError::NoEntry { tick: msg.tick, id });
        }
        let setup = self.controller.setup();
        let mut rejected = 0u32;
        let packet = if entry.has_packet != 0 {
            let accepted = accept_packet(
                &entry.packet,
                id,
                msg.tick,
                setup.params.horizon,
                &setup.gp_fit.bounds,
            );
            accepted
                .map_err(|reason| {
                    tracing::warn!("tick {}: rejected a packet: {reason}", msg.tick);
                    rejected = 1;
                })
                .ok()
        } else {
            None
        };
        let started = Instant::now();
        // A refused packet counts as a lost delivery, as if it had not arrived.
        let arrival = Arrival {
            packet,
            lost: u32::from(entry.lost) + rejected,
        };
        let out = self.controller.step(&entry.reading(msg.tick), arrival);
        let solve_time_us = started.elapsed().as_secs_f64() * 1e6;
        let mut reply = self.message(kind::COMMAND, msg.tick)?;
        reply.u = out.command.u;
        reply.mode = out.command.mode.into();
        reply.nodes = out.command.nodes;
        reply.solve_time_us = solve_time_us;
        reply.packets_rejected = rejected;
        reply.status = status::encode(out.command.status);
        (reply.shield, reply.shield_lowered_by, reply.shield_margin) =
            shield::encode(out.command.shield);
        if let Some(packet) = &out.packet {
            reply.packet = WirePacket::from_packet(packet)?;
            reply.has_packet = 1;
        }
        match self.args.fault {
            Some(Fault::GarbagePackets) if reply.has_packet != 0 => {
                garble(&mut reply.packet, msg.tick);
            }
            Some(Fault::BadCommands) => reply.u = bad_input(msg.tick).unwrap_or(reply.u),
            _ => {}
        }
        Ok(reply)
    }
}

/// Corrupts a packet in one of several ways, chosen by the tick (the fixture of the
/// malformed-packet tests).
fn garble(packet: &mut WirePacket, tick: u64) {
    match tick % 4 {
        0 => {
            if let Some(first) = packet.horizon.first_mut() {
                *first = f64::NAN;
            }
        }
        1 => packet.hyper[0] = 1e9,
        2 => packet.sender = packet.sender.wrapping_add(7),
        _ => packet.format_version = FORMAT_VERSION + 1,
    }
}

/// The input a bad-commands vehicle sends instead of its own at `tick` (every other
/// tick): NaN, +infinity, or 1000 m/s^2.
fn bad_input(tick: u64) -> Option<f64> {
    match tick % 6 {
        0 => Some(f64::NAN),
        2 => Some(f64::INFINITY),
        4 => Some(1000.0),
        _ => None,
    }
}
