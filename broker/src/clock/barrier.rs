//! The lockstep barrier: waiting for every live vehicle's command of one tick.
//!
//! Commands are matched by their tick tag and the sender's incarnation, never by arrival
//! order: a late command of an earlier tick is dropped, one of this tick is kept once per
//! vehicle. Wake-up events coalesce, so after every wake-up the queue is drained. While
//! it waits, the barrier watches the node registry, so a dead vehicle is given up on at
//! once instead of at the deadline, and it answers restarted vehicles' READY with their
//! hand-over.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use platoon_shared::predictor::MbcPacket;
use platoon_shared::runlog::Event;
use platoon_shared::vehicle::VehicleController;
use platoon_wire::agent_to_broker::{kind, CommandMsg};
use platoon_wire::broker_to_agent::HandoverMsg;
use platoon_wire::state::WireState;
use platoon_wire::FORMAT_VERSION;

use super::ports::ClockPorts;
use super::supervise::{vehicle_nodes, Slot};

/// A vehicle's command for the tick, copied out of shared memory.
#[derive(Clone, Debug)]
pub struct Command {
    /// Input.
    pub u: f64,
    /// Mode.
    pub mode: u8,
    /// Wire status code.
    pub status: u8,
    /// Relaxations solved.
    pub nodes: u64,
    /// Controller step time (us).
    pub solve_time_us: f64,
    /// Outgoing packet.
    pub packet: Option<MbcPacket>,
    /// Packets the vehicle rejected this tick.
    pub packets_rejected: u32,
    /// 1 if the vehicle's outgoing packet could not be decoded (and was dropped).
    pub undecodable: u32,
}

/// What arrived from one vehicle for a tick.
#[derive(Clone, Debug)]
pub enum Received {
    /// Its command.
    Command(Command),
    /// Nothing by the deadline (or the vehicle is down).
    Missing,
}

const SLICE: Duration = Duration::from_millis(20);

/// Waits until every vehicle has said it is ready (first incarnations).
pub fn wait_ready(
    ports: &ClockPorts,
    slots: &mut [Slot],
    timeout: Duration,
    terminate: &AtomicBool,
) -> Result<(), String> {
    let deadline = Instant::now() + timeout;
    while !slots.iter().all(|s| s.up) {
        if terminate.load(Ordering::Relaxed) {
            return Err("interrupted while waiting for the vehicle agents".into());
        }
        if Instant::now() > deadline {
            let absent: Vec<String> = (0..slots.len())
                .filter(|&i| !slots[i].up)
                .map(|i| i.to_string())
                .collect();
            return Err(format!(
                "vehicle agents {} did not attach within {:.1} s",
                absent.join(", "),
                timeout.as_secs_f64()
            ));
        }
        let _ = ports.command_listener.timed_wait(|_| {}, SLICE);
        while let Ok(Some(sample)) = ports.commands.receive() {
            let i = sample.vehicle as usize;
            if sample.format_version == FORMAT_VERSION
                && sample.kind == kind::READY
                && i < slots.len()
            {
                slots[i].up = true;
                slots[i].incarnation = sample.incarnation;
            }
        }
    }
    Ok(())
}

/// Collects the commands of `tick` from every vehicle that is up, until all are in, the
/// deadline passes, or the vehicles still missing are dead.
#[allow(clippy::too_many_arguments)]
pub fn collect(
    ports: &ClockPorts,
    run_id: &str,
    slots: &mut [Slot],
    tick: u64,
    deadline: Instant,
    terminate: &AtomicBool,
    events: &mut Vec<Event>,
) -> Result<Vec<Received>, String> {
    let n = slots.len();
    let mut got: Vec<Received> = vec![Received::Missing; n];
    let mut last_check = Instant::now();
    loop {
        while let Some(sample) = ports
            .commands
            .receive()
            .map_err(|e| format!("command receive: {e:?}"))?
        {
            let i = sample.vehicle as usize;
            if sample.format_version != FORMAT_VERSION || i >= n {
                continue;
            }
            let slot = &mut slots[i];
            if sample.kind == kind::READY
                && sample.incarnation > slot.incarnation
                && slot.pending != Some(sample.incarnation)
            {
                // It joins at the next tick, handed the state as of the end of this one
                // (this tick's tick message went out before it could subscribe).
                slot.pending = Some(sample.incarnation);
                events.push(Event::AgentRestart { vehicle: i as u32 });
            } else if sample.kind == kind::COMMAND
                && sample.tick == tick
                && sample.incarnation == slot.incarnation
                && matches!(got[i], Received::Missing)
            {
                got[i] = Received::Command(copy(&sample));
                if let Ok(state) = sample.state.to_state() {
                    slot.shadow = VehicleController::restore(slot.shadow.setup().clone(), state);
                }
            }
        }
        let waiting: Vec<usize> = (0..n)
            .filter(|&i| slots[i].up && matches!(got[i], Received::Missing))
            .collect();
        if waiting.is_empty() {
            return Ok(got);
        }
        let now = Instant::now();
        if now >= deadline || terminate.load(Ordering::Relaxed) {
            return Ok(got);
        }
        if now.duration_since(last_check) >= SLICE {
            last_check = now;
            let mut died = false;
            for (i, alive, pid) in vehicle_nodes(run_id, n) {
                if alive {
                    slots[i].pid = pid;
                } else if slots[i].up && waiting.contains(&i) {
                    slots[i].up = false;
                    died = true;
                    events.push(Event::Note {
                        text: format!("vehicle {i} died (incarnation {})", slots[i].incarnation),
                    });
                }
            }
            if died {
                // Frees the dead process's port slots for its successor.
                let _ = ports.node.try_cleanup_dead_nodes();
            }
        }
        let _ = ports
            .command_listener
            .timed_wait(|_| {}, (deadline - now).min(SLICE));
    }
}

/// Hands a restarted vehicle its state and counts it in from the next tick on.
pub fn admit(ports: &ClockPorts, vehicle: usize, slot: &mut Slot) -> Result<(), String> {
    let Some(incarnation) = slot.pending.take() else {
        return Ok(());
    };
    handover(ports, vehicle, incarnation, &slot.shadow)?;
    slot.incarnation = incarnation;
    slot.up = true;
    slot.silent_since = None;
    slot.misses = 0;
    Ok(())
}

fn handover(
    ports: &ClockPorts,
    vehicle: usize,
    incarnation: u64,
    shadow: &VehicleController,
) -> Result<(), String> {
    let state = WireState::from_state(shadow.state()).map_err(|e| e.to_string())?;
    ports.publish_handover(HandoverMsg {
        format_version: FORMAT_VERSION,
        vehicle: vehicle as u32,
        incarnation,
        state,
    })
}

fn copy(msg: &CommandMsg) -> Command {
    // An undecodable packet (another format version) cannot travel the channel; it is
    // rejected here, on its receiver's behalf, and counted like the receiver's rejects.
    let decoded = (msg.has_packet != 0).then(|| msg.packet.to_packet());
    let undecodable = u32::from(matches!(decoded, Some(Err(_))));
    Command {
        u: msg.u,
        mode: msg.mode,
        status: msg.status,
        nodes: msg.nodes,
        solve_time_us: msg.solve_time_us,
        packet: decoded.and_then(Result::ok),
        packets_rejected: msg.packets_rejected,
        undecodable,
    }
}
