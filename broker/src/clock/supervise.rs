//! What the clock agent knows of each vehicle process: up or down, which incarnation,
//! and a current copy of its controller state.
//!
//! Death is seen through iceoryx2's node registry (a SIGKILLed process shows as a dead
//! node at once); silence is timed here. A dead vehicle is driven by the actuator
//! watchdog until its restarted process says READY with a newer incarnation; it is then
//! handed the state it would have had, and resumes.

use std::time::{Duration, Instant};

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;
use platoon_shared::vehicle::{VehicleController, VehicleSetup};
use platoon_wire::names;

/// One vehicle as the clock sees it.
pub struct Slot {
    /// Incarnation of the process the clock listens to (0 = first start).
    pub incarnation: u64,
    /// Whether that process is believed alive and attached.
    pub up: bool,
    /// The vehicle's controller as of the end of the last tick (commands update it;
    /// missed ticks are replayed into it with the watchdog's input).
    pub shadow: VehicleController,
    /// Ticks in a row without a command.
    pub misses: u64,
    /// Since when it has been alive but silent.
    pub silent_since: Option<Instant>,
    /// Its process id, as its node reports it.
    pub pid: Option<u32>,
    /// A restarted process that said READY and waits for its hand-over (incarnation).
    pub pending: Option<u64>,
}

impl Slot {
    /// A slot for a vehicle that has not attached yet.
    pub fn new(setup: VehicleSetup) -> Self {
        Self {
            incarnation: 0,
            up: false,
            shadow: VehicleController::new(setup),
            misses: 0,
            silent_since: None,
            pid: None,
            pending: None,
        }
    }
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

/// How long a vehicle may stay alive and silent before it is killed.
pub fn hang_timeout(seconds: f64) -> Duration {
    Duration::from_secs_f64(seconds.max(0.0))
}
