//! The lockstep barrier: waiting for every live vehicle's command of one tick.
//!
//! Commands are matched by their tick tag and the sender's incarnation, never by arrival
//! order: a late command of an earlier tick is dropped, one of this tick is kept once per
//! vehicle. Wake-up events coalesce, so after every wake-up the queue is drained. While
//! it waits, the barrier watches the vehicle processes, so a dead vehicle is given up on
//! at once instead of at the deadline, and it answers restarted vehicles' READY with
//! their hand-over.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use platoon_shared::runlog::Event;
use platoon_shared::tick::{Reply, VehicleCommand};
use platoon_shared::vehicle::{Mode, VehicleController};
use platoon_wire::agent_to_broker::{kind, CommandMsg};
use platoon_wire::broker_to_agent::HandoverMsg;
use platoon_wire::state::WireState;
use platoon_wire::FORMAT_VERSION;

use iceoryx2::prelude::PayloadHeader;

use super::error::ClockError;
use super::hosts::Hosts;
use super::ports::ClockPorts;
use super::supervise::{self, Pending, Slot};

const SLICE: Duration = Duration::from_millis(20);

/// Waits until every vehicle has said it is ready (first incarnations).
pub fn wait_ready(
    ports: &ClockPorts,
    hosts: &Hosts,
    slots: &mut [Slot],
    timeout: Duration,
    terminate: &AtomicBool,
) -> Result<(), ClockError> {
    let deadline = Instant::now() + timeout;
    while !slots.iter().all(|s| s.up) {
        if terminate.load(Ordering::Relaxed) {
            return Err(ClockError::Interrupted);
        }
        if Instant::now() > deadline {
            let absent: Vec<String> = (0..slots.len())
                .filter(|&i| !slots[i].up)
                .map(|i| i.to_string())
                .collect();
            return Err(ClockError::Attach {
                absent: absent.join(", "),
                seconds: timeout.as_secs_f64(),
            });
        }
        let _ = ports.command_listener.timed_wait(|_| {}, SLICE);
        while let Ok(Some(sample)) = ports.commands.receive() {
            let i = sample.vehicle as usize;
            if sample.format_version == FORMAT_VERSION
                && sample.kind == kind::READY
                && i < slots.len()
                && hosts.misplaced(i, sample.header().node_id()).is_none()
            {
                slots[i].up = true;
                slots[i].incarnation = sample.incarnation;
                slots[i].process = watch(hosts, i, sample.pid);
            }
        }
    }
    Ok(())
}

/// Collects the commands of `tick` from every vehicle that is up, until all are in, the
/// deadline passes, or the vehicles still missing are dead. Transport events (restarts,
/// deaths, packets rejected) go to `events`.
pub fn collect(
    ports: &ClockPorts,
    hosts: &Hosts,
    slots: &mut [Slot],
    tick: u64,
    deadline: Instant,
    terminate: &AtomicBool,
    events: &mut Vec<Event>,
) -> Result<Vec<Reply>, ClockError> {
    let n = slots.len();
    let mut got: Vec<Reply> = vec![Reply::Missing; n];
    let mut last_check = Instant::now();
    loop {
        while let Some(sample) = ports
            .commands
            .receive()
            .map_err(platoon_wire::iox::failed("command receive"))?
        {
            let i = sample.vehicle as usize;
            if sample.format_version != FORMAT_VERSION || i >= n {
                continue;
            }
            if let Some(reason) = hosts.misplaced(i, sample.header().node_id()) {
                events.push(Event::CommandRejected {
                    vehicle: i as u32,
                    reason,
                });
                continue;
            }
            let slot = &mut slots[i];
            if sample.kind == kind::READY
                && sample.incarnation > slot.incarnation
                && slot.pending.as_ref().map(|p| p.incarnation) != Some(sample.incarnation)
            {
                // It joins at the next tick, handed the state as of the end of this one
                // (this tick's tick message went out before it could subscribe).
                slot.pending = Some(Pending {
                    incarnation: sample.incarnation,
                    pid: sample.pid,
                });
                // Its predecessor is gone (on another host, no process watch says so):
                // this tick does not wait for it.
                slot.up = false;
                events.push(Event::AgentRestart { vehicle: i as u32 });
            } else if sample.kind == kind::COMMAND
                && sample.tick == tick
                && sample.incarnation == slot.incarnation
                && matches!(got[i], Reply::Missing)
            {
                got[i] = reply(&sample, n, events);
            }
        }
        let waiting: Vec<usize> = (0..n)
            .filter(|&i| slots[i].up && matches!(got[i], Reply::Missing))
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
            for &i in &waiting {
                if supervise::exited(&slots[i]) {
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
            lose_remote(hosts, slots, events);
        }
        let _ = ports
            .command_listener
            .timed_wait(|_| {}, (deadline - now).min(SLICE));
    }
}

/// Hands a restarted vehicle its state (`controller`, the tick's copy) and counts it in
/// from the next tick on.
pub fn admit(
    ports: &ClockPorts,
    hosts: &Hosts,
    vehicle: usize,
    slot: &mut Slot,
    controller: &VehicleController,
) -> Result<(), ClockError> {
    let Some(Pending { incarnation, pid }) = slot.pending.take() else {
        return Ok(());
    };
    ports.publish_handover(HandoverMsg {
        format_version: FORMAT_VERSION,
        vehicle: vehicle as u32,
        incarnation,
        state: WireState::from_state(controller.state())?,
    })?;
    slot.incarnation = incarnation;
    slot.process = watch(hosts, vehicle, pid);
    slot.up = true;
    slot.silent_since = None;
    Ok(())
}

/// The tick's reply from a command message, copied out of shared memory; the packets
/// its sender rejected on receipt are logged.
/// The watch on vehicle `i`'s process `pid`: none for a vehicle on another host, whose
/// pid means nothing here (it is never watched, so never signalled).
fn watch(hosts: &Hosts, i: usize, pid: u32) -> Option<platoon_wire::process::ProcessWatch> {
    if hosts.is_remote(i) {
        None
    } else {
        supervise::watch_vehicle(pid)
    }
}

/// Takes the vehicles of hosts gone silent off the barrier: the watchdog drives them.
fn lose_remote(hosts: &Hosts, slots: &mut [Slot], events: &mut Vec<Event>) {
    for v in hosts.lost() {
        let Some(slot) = slots.get_mut(v as usize) else {
            continue;
        };
        if slot.up {
            slot.up = false;
            events.push(Event::Note {
                text: format!("vehicle {v} lost with its host"),
            });
        }
    }
}

fn reply(msg: &CommandMsg, vehicles: usize, events: &mut Vec<Event>) -> Reply {
    let vehicle = msg.vehicle;
    for _ in 0..msg.packets_rejected {
        events.push(Event::PacketRejected {
            vehicle,
            reason: "malformed packet from the predecessor".into(),
        });
    }
    // An undecodable packet (another format version) cannot travel the channel; it is
    // rejected here, on its receiver's behalf, and counted like the receiver's rejects.
    let packet = match (msg.has_packet != 0).then(|| msg.packet.to_packet()) {
        Some(Ok(packet)) => Some(packet),
        Some(Err(_)) => {
            if (vehicle as usize) + 1 < vehicles {
                events.push(Event::PacketRejected {
                    vehicle: vehicle + 1,
                    reason: format!("undecodable packet from vehicle {vehicle}"),
                });
            }
            None
        }
        None => None,
    };
    let Some(status) = platoon_wire::agent_to_broker::status::decode(msg.status) else {
        return Reply::Unreadable(format!("unknown solve status code {}", msg.status));
    };
    let mode = match Mode::try_from(msg.mode) {
        Ok(mode) => mode,
        Err(e) => return Reply::Unreadable(e.to_string()),
    };
    let state = match msg.state.to_state() {
        Ok(state) => state,
        Err(e) => return Reply::Unreadable(format!("controller state: {e}")),
    };
    let shield = match platoon_wire::agent_to_broker::shield::decode(
        msg.shield,
        msg.shield_lowered_by,
        msg.shield_margin,
    ) {
        Ok(shield) => shield,
        Err(reason) => return Reply::Unreadable(reason),
    };
    Reply::command(VehicleCommand {
        u: msg.u,
        mode,
        status,
        nodes: msg.nodes,
        solve_time_us: msg.solve_time_us,
        packet,
        state,
        shield,
    })
}
