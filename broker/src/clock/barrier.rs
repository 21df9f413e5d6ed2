//! The lockstep barrier: waiting for every vehicle's command of one tick.
//!
//! Commands are matched by their tick tag, never by arrival order: a late command of an
//! earlier tick is dropped, one of this tick is kept once per vehicle. Wake-up events
//! coalesce, so after every wake-up the command queue is drained completely.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use platoon_shared::predictor::MbcPacket;
use platoon_wire::agent_to_broker::{kind, CommandMsg};
use platoon_wire::FORMAT_VERSION;

use super::ports::ClockPorts;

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
    /// Tick the vehicle's newest packet was sent (None before the first).
    pub last_packet_sent: Option<u64>,
    /// Scheduled deliveries lost so far.
    pub packets_lost: u64,
}

impl Command {
    /// Age of the vehicle's newest packet at `tick`.
    pub fn packet_age(&self, tick: u64) -> Option<u64> {
        self.last_packet_sent.map(|sent| tick.saturating_sub(sent))
    }
}

/// What arrived from one vehicle for a tick.
#[derive(Clone, Debug)]
pub enum Received {
    /// Its command.
    Command(Command),
    /// Nothing by the deadline.
    Missing,
}

/// Per-vehicle bookkeeping across ticks.
pub struct Barrier {
    vehicles: usize,
    last_link: Vec<(Option<u64>, u64)>,
}

const SLICE: Duration = Duration::from_millis(20);

impl Barrier {
    /// A barrier for `vehicles` vehicles.
    pub fn new(vehicles: usize) -> Self {
        Self {
            vehicles,
            last_link: vec![(None, 0); vehicles],
        }
    }

    /// The last known link state of vehicle `i` (for watchdog ticks): packet age, lost.
    pub fn last_link(&self, i: usize, tick: u64) -> (Option<u64>, u64) {
        let (sent, lost) = self.last_link[i];
        (sent.map(|s| tick.saturating_sub(s)), lost)
    }

    /// Waits until every vehicle has said it is ready.
    pub fn wait_ready(
        &mut self,
        ports: &ClockPorts,
        timeout: Duration,
        terminate: &AtomicBool,
    ) -> Result<(), String> {
        let deadline = Instant::now() + timeout;
        let mut ready = vec![false; self.vehicles];
        while !ready.iter().all(|r| *r) {
            if terminate.load(Ordering::Relaxed) {
                return Err("interrupted while waiting for the vehicle agents".into());
            }
            if Instant::now() > deadline {
                let absent: Vec<String> = (0..self.vehicles)
                    .filter(|&i| !ready[i])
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
                    && i < self.vehicles
                {
                    ready[i] = true;
                }
            }
        }
        Ok(())
    }

    /// Collects the commands of `tick` until all are in or `deadline` passes.
    pub fn collect(
        &mut self,
        ports: &ClockPorts,
        tick: u64,
        deadline: Instant,
        terminate: &AtomicBool,
    ) -> Result<Vec<Received>, String> {
        let mut got: Vec<Received> = vec![Received::Missing; self.vehicles];
        let mut count = 0;
        loop {
            while let Some(sample) = ports
                .commands
                .receive()
                .map_err(|e| format!("command receive: {e:?}"))?
            {
                let i = sample.vehicle as usize;
                if sample.format_version != FORMAT_VERSION || i >= self.vehicles {
                    continue;
                }
                if sample.kind == kind::COMMAND
                    && sample.tick == tick
                    && matches!(got[i], Received::Missing)
                {
                    let cmd = copy(&sample);
                    self.last_link[i] = (cmd.last_packet_sent, cmd.packets_lost);
                    got[i] = Received::Command(cmd);
                    count += 1;
                }
            }
            if count == self.vehicles {
                return Ok(got);
            }
            let now = Instant::now();
            if now >= deadline || terminate.load(Ordering::Relaxed) {
                return Ok(got);
            }
            let _ = ports
                .command_listener
                .timed_wait(|_| {}, (deadline - now).min(SLICE));
        }
    }
}

fn copy(msg: &CommandMsg) -> Command {
    let packet = if msg.has_packet != 0 {
        msg.packet.to_packet().ok()
    } else {
        None
    };
    let last_packet_sent =
        (msg.state.has_last_packet != 0).then_some(msg.state.last_packet.tick_sent);
    Command {
        u: msg.u,
        mode: msg.mode,
        status: msg.status,
        nodes: msg.nodes,
        solve_time_us: msg.solve_time_us,
        packet,
        packets_rejected: msg.packets_rejected,
        last_packet_sent,
        packets_lost: msg.state.packets_lost,
    }
}
