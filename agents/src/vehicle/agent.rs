//! The vehicle process's loop.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use platoon_shared::config;
use platoon_shared::runlog::SolveStatus;
use platoon_shared::vehicle::{VehicleController, VehicleSetup};
use platoon_wire::agent_to_broker::{kind, status, CommandMsg};
use platoon_wire::broker_to_agent::TickMsg;
use platoon_wire::iox::{self, RunServices};
use platoon_wire::names;
use platoon_wire::state::WireState;
use platoon_wire::{WirePacket, FORMAT_VERSION};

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
    /// 0 for the first process of this vehicle, n for its n-th restart (it then waits
    /// for the clock agent's hand-over before it takes a tick).
    #[arg(long, default_value_t = 0)]
    pub incarnation: u64,
    /// (tests only) Misbehave: `crash-after:N` (abort at tick N), `hang-after:N` (stop
    /// answering at tick N, stay alive), `garbage-packets` (send malformed packets).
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
}

impl std::str::FromStr for Fault {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let tick = |n: &str| n.parse::<u64>().map_err(|e| format!("{s}: {e}"));
        match s.split_once(':') {
            Some(("crash-after", n)) => Ok(Fault::CrashAfter(tick(n)?)),
            Some(("hang-after", n)) => Ok(Fault::HangAfter(tick(n)?)),
            None if s == "garbage-packets" => Ok(Fault::GarbagePackets),
            _ => Err(format!("unknown fault {s}")),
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
    liveness::die_with_parent();
    platoon_wire::memory::lock_for_real_time(platoon_wire::memory::AGENT_HEAP_RESERVE);
    platoon_shared::qp::detect_cpu_features();
    match run_inner(args) {
        Ok(()) => 0,
        Err(message) => {
            eprintln!("platoon vehicle {}: {message}", args.vehicle_id);
            1
        }
    }
}

fn run_inner(args: &VehicleArgs) -> Result<(), String> {
    let parent = liveness::parent_pid();
    let terminate = liveness::termination_flag();
    let loaded = config::load(&args.config).map_err(|e| e.to_string())?;
    let id = args.vehicle_id;
    if id as usize >= loaded.config.vehicles {
        return Err(format!(
            "no vehicle {id} in a platoon of {}",
            loaded.config.vehicles
        ));
    }
    let setup = VehicleSetup::from_config(&loaded.config, id);
    let horizon = setup.params.horizon;
    let gp_bounds = setup.gp_fit.bounds;
    let node = iox::node(&names::vehicle_node(&args.run_id, id)).map_err(|e| e.to_string())?;
    let services = RunServices::open(&node, &args.run_id).map_err(|e| e.to_string())?;
    let ticks = services
        .tick
        .subscriber_builder()
        .create()
        .map_err(iox::failed("tick subscriber"))?;
    let tick_listener = services
        .tick_event
        .listener_builder()
        .create()
        .map_err(iox::failed("tick listener"))?;
    let handovers = services
        .handover
        .subscriber_builder()
        .create()
        .map_err(iox::failed("hand-over subscriber"))?;
    let commands = services
        .command
        .publisher_builder()
        .create()
        .map_err(iox::failed("command publisher"))?;
    let wake_clock = services
        .command_event
        .notifier_builder()
        .create()
        .map_err(iox::failed("clock notifier"))?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(iox::failed("waitset"))?;
    let guard = waitset
        .attach_notification(&tick_listener)
        .map_err(iox::failed("attach"))?;
    let iox_config = iox::config();
    let clock_name = names::clock_node(&args.run_id);

    let send = |msg: CommandMsg| -> Result<(), String> {
        let sample = commands.loan_uninit().map_err(iox::failed("loan"))?;
        sample
            .write_payload(msg)
            .send()
            .map_err(iox::failed("send"))?;
        wake_clock
            .notify_with_custom_event_id(EventId::new(id as usize))
            .map_err(iox::failed("notify"))?;
        Ok(())
    };
    let mut controller = VehicleController::new(setup.clone());
    let ready = command(id, args.incarnation, kind::READY, u64::MAX, &controller)?;
    send(ready)?;

    if args.incarnation > 0 {
        let deadline = Instant::now()
            + Duration::from_secs_f64(loaded.config.runtime.hang_timeout.max(0.0))
            + HANDOVER_SLACK;
        let mut asked = Instant::now();
        'wait: loop {
            while let Some(sample) = handovers.receive().map_err(|e| format!("{e:?}"))? {
                if sample.vehicle == id && sample.incarnation == args.incarnation {
                    let state = sample.state.to_state().map_err(|e| e.to_string())?;
                    controller = VehicleController::restore(setup.clone(), state);
                    break 'wait;
                }
            }
            if Instant::now() > deadline || liveness::terminating(&terminate) {
                return Err("no hand-over from the clock agent".into());
            }
            // READY may have gone out before the clock's subscriber was connected.
            if asked.elapsed() >= LIVENESS_PERIOD {
                asked = Instant::now();
                send(command(
                    id,
                    args.incarnation,
                    kind::READY,
                    u64::MAX,
                    &controller,
                )?)?;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    let mut last_tick: Option<u64> = None;
    let mut last_check = Instant::now();
    loop {
        if liveness::terminating(&terminate) || liveness::orphaned(parent) {
            return Ok(());
        }
        let _ = waitset.wait_and_process_once_with_timeout(
            |attachment| {
                if attachment.has_event_from(&guard) {
                    let _ = tick_listener.try_wait(|_| {});
                }
                CallbackProgression::Continue
            },
            LIVENESS_PERIOD,
        );
        // The newest tick wins; older ones are stale.
        let mut newest: Option<iceoryx2::sample::Sample<ipc::Service, TickMsg, ()>> = None;
        while let Some(sample) = ticks.receive().map_err(|e| format!("{e:?}"))? {
            if newest.as_ref().is_none_or(|n| sample.tick >= n.tick) {
                newest = Some(sample);
            }
        }
        if let Some(msg) = newest {
            if msg.format_version != FORMAT_VERSION {
                return Err(format!("tick of format version {}", msg.format_version));
            }
            if msg.shutdown != 0 {
                return Ok(());
            }
            if last_tick.is_some_and(|t| msg.tick <= t) {
                continue;
            }
            match args.fault {
                Some(Fault::CrashAfter(n)) if msg.tick >= n => std::process::abort(),
                Some(Fault::HangAfter(n)) if msg.tick >= n => {
                    // Alive but silent: keep the node, answer nothing, until killed.
                    while !liveness::terminating(&terminate) {
                        std::thread::sleep(Duration::from_millis(50));
                    }
                    return Ok(());
                }
                _ => {}
            }
            let Some(entry) = msg.entries.get(id as usize) else {
                return Err(format!("tick {} has no entry for vehicle {id}", msg.tick));
            };
            last_tick = Some(msg.tick);
            let mut rejected = 0u32;
            let delivered = if entry.has_packet != 0 {
                match accept_packet(&entry.packet, id, msg.tick, horizon, &gp_bounds) {
                    Ok(p) => Some(p),
                    Err(reason) => {
                        eprintln!(
                            "platoon vehicle {id}: tick {}: rejected: {reason}",
                            msg.tick
                        );
                        rejected = 1;
                        None
                    }
                }
            } else {
                None
            };
            if args.trivial {
                let tick = msg.tick;
                drop(msg);
                send(command(
                    id,
                    args.incarnation,
                    kind::COMMAND,
                    tick,
                    &controller,
                )?)?;
                continue;
            }
            let reading = entry.reading(msg.tick);
            let started = Instant::now();
            let out = controller.step(&reading, delivered);
            let solve_time_us = started.elapsed().as_secs_f64() * 1e6;
            let mut reply = command(id, args.incarnation, kind::COMMAND, msg.tick, &controller)?;
            reply.u = out.command.u;
            reply.mode = out.command.mode;
            reply.nodes = out.command.nodes;
            reply.solve_time_us = solve_time_us;
            reply.packets_rejected = rejected;
            reply.status = match out.command.status {
                SolveStatus::Optimal => status::OPTIMAL,
                SolveStatus::BudgetExhausted => status::BUDGET_EXHAUSTED,
                _ => status::FALLBACK,
            };
            if let Some(packet) = &out.packet {
                reply.packet = WirePacket::from_packet(packet).map_err(|e| e.to_string())?;
                reply.has_packet = 1;
                if args.fault == Some(Fault::GarbagePackets) {
                    garble(&mut reply.packet, msg.tick);
                }
            }
            drop(msg);
            send(reply)?;
        }
        if last_check.elapsed() >= LIVENESS_PERIOD {
            last_check = Instant::now();
            // Until the first tick arrives, the clock may not have been connected when
            // READY went out (a sample reaches only subscribers already connected).
            if last_tick.is_none() {
                send(command(
                    id,
                    args.incarnation,
                    kind::READY,
                    u64::MAX,
                    &controller,
                )?)?;
            }
            if !liveness::node_alive(&iox_config, &clock_name) {
                // Its last words may be the shutdown tick, sent just before it left.
                while let Some(sample) = ticks.receive().map_err(|e| format!("{e:?}"))? {
                    if sample.shutdown != 0 {
                        return Ok(());
                    }
                }
                return Err("the clock agent is gone".into());
            }
        }
    }
}

/// A command message of `kind` for `tick` carrying the controller's current state.
fn command(
    id: u32,
    incarnation: u64,
    kind: u8,
    tick: u64,
    controller: &VehicleController,
) -> Result<CommandMsg, String> {
    Ok(CommandMsg {
        format_version: FORMAT_VERSION,
        vehicle: id,
        tick,
        incarnation,
        u: 0.0,
        nodes: 0,
        solve_time_us: 0.0,
        kind,
        mode: 0,
        status: status::OPTIMAL,
        has_packet: 0,
        packets_rejected: 0,
        packet: WirePacket::empty(),
        state: WireState::from_state(controller.state()).map_err(|e| e.to_string())?,
    })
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
