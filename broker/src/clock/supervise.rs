//! What the clock agent knows of each vehicle process: up or down, which incarnation,
//! since when it is silent. (The vehicle's controller state is the tick's: see
//! `platoon_shared::tick`.)
//!
//! Death is seen through iceoryx2's node registry (a SIGKILLed process shows as a dead
//! node at once); silence is timed here. A dead vehicle is driven by the actuator
//! watchdog until its restarted process says READY with a newer incarnation; it is then
//! handed the state it would have had, and resumes.

use std::time::{Duration, Instant};

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;
use platoon_shared::runlog::Event;
use platoon_shared::tick::Reply;
use platoon_wire::names;

/// One vehicle as the clock sees it (a vehicle that has not attached yet by default).
#[derive(Clone, Debug, Default)]
pub struct Slot {
    /// Incarnation of the process the clock listens to (0 = first start).
    pub incarnation: u64,
    /// Whether that process is believed alive and attached.
    pub up: bool,
    /// Since when it has been alive but silent.
    pub silent_since: Option<Instant>,
    /// Its process id, as its node reports it.
    pub pid: Option<u32>,
    /// A restarted process that said READY and waits for its hand-over (incarnation).
    pub pending: Option<u64>,
}

/// Liveness of every vehicle node of the run: (vehicle, alive, pid).
pub fn vehicle_nodes(run_id: &str, vehicles: usize) -> Vec<(usize, bool, Option<u32>)> {
    let names: Vec<String> = (0..vehicles)
        .map(|i| names::vehicle_node(run_id, i as u32))
        .collect();
    let mut out = Vec::new();
    let config = platoon_wire::iox::config();
    let _ = Node::<ipc::Service>::list(&config, |state| {
        let (alive, details) = match &state {
            NodeState::Alive(v) => (true, v.details().clone()),
            NodeState::Dead(v) => (false, v.details().clone()),
            _ => return CallbackProgression::Continue,
        };
        if let Some(d) = details {
            if let Some(i) = names.iter().position(|n| n == d.name().as_str()) {
                out.push((i, alive, u32::try_from(d.process_id().value()).ok()));
            }
        }
        CallbackProgression::Continue
    });
    out
}

/// Kills a hung vehicle process so that the launcher restarts it.
pub fn kill(pid: u32) {
    // SAFETY: kill(2) with a pid taken from the vehicle's own node record.
    unsafe {
        libc::kill(pid as i32, libc::SIGKILL);
    }
}

/// Times the silence of every vehicle that is up; one silent for `hang_timeout` since
/// the start of its first unanswered tick is killed (the launcher restarts it).
pub fn watch_silence(
    slots: &mut [Slot],
    replies: &[Reply],
    tick_start: Instant,
    hang_timeout: Duration,
    events: &mut Vec<Event>,
) {
    for (i, (slot, reply)) in slots.iter_mut().zip(replies).enumerate() {
        if !matches!(reply, Reply::Missing) {
            slot.silent_since = None;
            continue;
        }
        if !slot.up {
            continue;
        }
        let since = *slot.silent_since.get_or_insert(tick_start);
        if Instant::now().duration_since(since) < hang_timeout {
            continue;
        }
        if let Some(pid) = slot.pid {
            events.push(Event::Note {
                text: format!(
                    "vehicle {i} hung for {:.1} s: killed",
                    hang_timeout.as_secs_f64()
                ),
            });
            kill(pid);
        }
        slot.up = false;
    }
}

/// How long a vehicle may stay alive and silent before it is killed.
pub fn hang_timeout(seconds: f64) -> Duration {
    Duration::from_secs_f64(seconds.max(0.0))
}
