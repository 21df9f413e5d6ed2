//! What a person sees of a multi-process run while it runs: a progress bar on the
//! terminal (the clock agent's stderr is the launcher's), a debug line per tick, and a
//! warning for every restart and rejected command, and for the first deadline miss of
//! each stretch of a vehicle's misses (a vehicle whose host is gone misses every tick to
//! the end; the rest of its stretch is at debug level, and the run log has every one).
//!
//! All of it goes to stderr through `tracing` and indicatif; the run log is the record,
//! this is only a view, so nothing here can change a trajectory.

use std::time::Instant;

use platoon_shared::runlog::{Event, TickRecord};

/// The progress bar of a run (none off a terminal, or with `-q`).
pub struct RunProgress {
    bar: Option<indicatif::ProgressBar>,
    ts: f64,
    started: Instant,
    /// The vehicles whose last tick was a deadline miss.
    missing: Vec<u32>,
}

impl RunProgress {
    /// A bar for `ticks` ticks of `ts` seconds, when stderr is a terminal and info lines
    /// are shown.
    pub fn new(ticks: u64, ts: f64) -> Self {
        let shown = tracing::enabled!(tracing::Level::INFO);
        Self {
            bar: crate::sim::progress_bar(shown, ticks),
            ts,
            started: Instant::now(),
            missing: Vec::new(),
        }
    }

    /// One tick done: advances the bar, writes the tick's debug line and its warnings.
    pub fn tick(&mut self, record: &TickRecord, barrier_us: f64) {
        let simulated = (record.tick + 1) as f64 * self.ts;
        if let Some(bar) = &self.bar {
            crate::sim::tick_message(bar, record.tick, self.ts, self.started);
        }
        let smallest = record.smallest_gap().map_or(f64::INFINITY, |(_, g)| g);
        tracing::debug!(
            "tick {}: t {simulated:.1} s, barrier {barrier_us:.0} us, smallest gap {smallest:.2} m, {} events",
            record.tick,
            record.events.len()
        );
        let mut missing = Vec::new();
        for event in &record.events {
            match event {
                Event::DeadlineMiss { vehicle } => {
                    missing.push(*vehicle);
                    let first = !self.missing.contains(vehicle);
                    log_miss(record.tick, *vehicle, first);
                }
                _ => log_event(record.tick, event),
            }
        }
        self.missing = missing;
    }

    /// The run is over: the bar goes.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// A deadline miss: at warn for the `first` of a stretch, at debug after it.
fn log_miss(tick: u64, vehicle: u32, first: bool) {
    let text = format!("tick {tick}: vehicle {vehicle} missed its deadline; the watchdog drove it");
    if first {
        tracing::warn!("{text}");
    } else {
        tracing::debug!("{text}");
    }
}

/// One event of the run log as a log line: trouble at warn, results at info.
fn log_event(tick: u64, event: &Event) {
    match event {
        Event::Collision {
            follower,
            rel_speed,
        } => {
            tracing::info!("tick {tick}: follower {follower} collided at {rel_speed:.2} m/s");
        }
        Event::DeadlineMiss { vehicle } => log_miss(tick, *vehicle, true),
        // The receiving vehicle's process warns about it itself, with what it saw.
        Event::PacketRejected { vehicle, reason } => {
            tracing::debug!("tick {tick}: vehicle {vehicle} rejected a packet: {reason}");
        }
        Event::AgentRestart { vehicle } => {
            tracing::warn!("tick {tick}: vehicle {vehicle}'s agent restarted");
        }
        Event::Note { text } => tracing::info!("tick {tick}: {text}"),
        Event::Stall { seconds } => {
            tracing::warn!("tick {tick}: the clock agent was stalled {seconds:.2} s");
        }
        Event::CommandRejected { vehicle, reason } => {
            tracing::warn!("tick {tick}: vehicle {vehicle}'s command rejected: {reason}");
        }
        Event::PacketStale {
            receiver,
            tick_sent,
        } => {
            tracing::debug!(
                "tick {tick}: vehicle {receiver} discarded a stale packet of tick {tick_sent}"
            );
        }
    }
}
