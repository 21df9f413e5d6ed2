//! The clock agent: owner of time, physics and the radio channel in a multi-process run.
//!
//! The physics and the channel are the shared tick ([`Platoon`]), the same step
//! `platoon sim` takes; this module is transport and supervision around it. Each tick
//! it publishes what the tick fixed at its start (every reading and delivered packet),
//! waits for every vehicle's command (a barrier on tick-tagged messages, never on arrival
//! order), hands the replies to the tick, writes the record to the run log and publishes
//! it as telemetry.
//!
//! Lockstep (the default) waits as long as the agents need, up to the hang timeout, so
//! its trajectory is that of `platoon sim` bit for bit. `--realtime` paces ticks at
//! ts / rate of wall time; a command missing at its deadline becomes a missing reply,
//! which the tick replaces by the actuator watchdog's input.

mod barrier;
mod error;
mod hosts;
mod ports;
mod supervise;
mod watch;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use platoon_shared::metrics::Percentiles;
use platoon_shared::runlog::{Event, RunHeader};
use platoon_shared::tick::Platoon;

use crate::plan::RunPlan;
pub use error::ClockError;
use hosts::Hosts;
pub use hosts::RemotePlan;
use ports::ClockPorts;
use supervise::Slot;

/// How to run the clock agent.
#[derive(Clone, Debug)]
pub struct ClockOptions {
    /// The run.
    pub plan: RunPlan,
    /// Print barrier-time percentiles on stderr at the end.
    pub barrier_stats: bool,
}

/// How the clock agent's run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct ClockReport {
    /// Ticks executed.
    pub ticks: u64,
    /// Stopped early by a signal.
    pub interrupted: bool,
}

/// Runs the clock agent until the last tick or a termination signal.
pub fn run(options: &ClockOptions, terminate: &AtomicBool) -> Result<ClockReport, ClockError> {
    let started = Instant::now();
    let plan = &options.plan;
    let c = &plan.loaded.config;
    let remote = plan.remote_plan();
    let ports = ClockPorts::open(&plan.run_id, c.vehicles, remote.is_some())?;
    let hosts = match remote {
        Some(remote) => Hosts::start(remote)?,
        None => Hosts::none(),
    };
    let source = if plan.realtime {
        "run --realtime"
    } else {
        "run"
    };
    let header = RunHeader::new(&plan.run_id, source, &plan.loaded, plan.seed, plan.ticks);
    let log_err = |source| ClockError::Log {
        path: plan.out.display().to_string(),
        source,
    };
    let mut log = platoon_files::create_log(&plan.out, &header).map_err(log_err)?;
    let mut slots: Vec<Slot> = (0..c.vehicles).map(|_| Slot::default()).collect();
    let start_timeout = Duration::from_secs_f64(c.runtime.start_timeout);
    barrier::wait_ready(&ports, &hosts, &mut slots, start_timeout, terminate)?;
    let attached = started.elapsed();

    let mut platoon = Platoon::new(c, plan.seed);
    let mut pacing = Pacing::new(plan, c.ts);
    let hang_timeout = supervise::hang_timeout(c.runtime.hang_timeout);
    let mut executed = 0;
    let mut interrupted = false;
    let mut barrier_us: Vec<f64> = Vec::new();
    let mut progress = watch::RunProgress::new(plan.ticks, c.ts);
    // Delivery decisions so far and the packets delivered, for the monitors.
    let mut packets = [0u64; 2];
    for tick in 0..plan.ticks {
        if terminate.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let mut events = Vec::new();
        let tick_start = match pacing.wait_for(tick, terminate) {
            Wait::Due(at) => at,
            Wait::Stalled { at, seconds } => {
                events.push(Event::Stall { seconds });
                at
            }
            Wait::Terminated => {
                interrupted = true;
                break;
            }
        };
        hosts.drain(tick, &mut events);
        let start = platoon.begin();
        for (i, slot) in slots.iter_mut().enumerate() {
            barrier::admit(&ports, &hosts, i, slot, platoon.controller(i))?;
        }
        let published = Instant::now();
        ports.publish_tick(tick, &start.readings, &start.inbox)?;
        let deadline = pacing.deadline(tick_start, hang_timeout);
        let replies = barrier::collect(
            &ports,
            &hosts,
            &mut slots,
            tick,
            deadline,
            terminate,
            &mut events,
        )?;
        let barrier = published.elapsed().as_secs_f64() * 1e6;
        barrier_us.push(barrier);
        supervise::watch_silence(&mut slots, &replies, tick_start, hang_timeout, &mut events);
        let record = match platoon.finish(start, replies, events) {
            Ok(record) => record,
            Err(e) => {
                // The ticks already recorded stay readable; the vehicles are told to stop.
                ports.publish_shutdown()?;
                log.finish().map_err(log_err)?;
                return Err(ClockError::World(e));
            }
        };
        log.write_tick(&record).map_err(log_err)?;
        packets[0] += record.deliveries.len() as u64;
        packets[1] += record.packets_delivered();
        ports.publish_telemetry(&record, c.ts, packets)?;
        progress.tick(&record, barrier);
        executed += 1;
    }
    progress.finish();
    if options.barrier_stats {
        print_barrier_stats(&barrier_us, attached);
    }
    ports.publish_shutdown()?;
    log.finish().map_err(log_err)?;
    Ok(ClockReport {
        ticks: executed,
        interrupted,
    })
}

/// When ticks start and by when their commands are due.
///
/// In real time, tick t is due at `anchor + t · period`. A host that stalls the clock
/// agent (SIGSTOP, a swapped-out process) would leave every tick after the stall with a
/// deadline already past, and the whole platoon on the watchdog until the schedule had
/// caught up; so a tick found more than one period late re-anchors the schedule at
/// itself, and the stall is reported once.
struct Pacing {
    realtime: bool,
    period: Duration,
    anchor: Instant,
    /// The tick the anchor belongs to.
    anchor_tick: u64,
}

/// What waiting for a tick gave.
enum Wait {
    /// The tick is due now (at this instant).
    Due(Instant),
    /// The tick was more than a period late; the schedule restarts from it.
    Stalled {
        /// Its new start.
        at: Instant,
        /// How late it was (s).
        seconds: f64,
    },
    /// A shutdown signal arrived while waiting.
    Terminated,
}

/// Longest sleep between two looks at the termination flag.
const WAIT_SLICE: Duration = Duration::from_millis(20);

impl Pacing {
    fn new(plan: &RunPlan, ts: f64) -> Self {
        // ts and rate are validated (ts <= 3600 s, rate >= 0.001): the period is finite.
        let period = Duration::try_from_secs_f64(ts / plan.rate).unwrap_or(Duration::MAX);
        Self {
            realtime: plan.realtime,
            period,
            anchor: Instant::now(),
            anchor_tick: 0,
        }
    }

    /// Waits until `tick` is due (real time), in slices that watch `terminate`.
    fn wait_for(&mut self, tick: u64, terminate: &AtomicBool) -> Wait {
        if !self.realtime {
            return Wait::Due(Instant::now());
        }
        let ticks = u32::try_from(tick - self.anchor_tick).unwrap_or(u32::MAX);
        let due = self
            .period
            .checked_mul(ticks)
            .and_then(|d| self.anchor.checked_add(d))
            .unwrap_or_else(Instant::now);
        loop {
            if terminate.load(Ordering::Relaxed) {
                return Wait::Terminated;
            }
            let now = Instant::now();
            let Some(left) = due.checked_duration_since(now) else {
                break;
            };
            std::thread::sleep(left.min(WAIT_SLICE));
        }
        let late = Instant::now().saturating_duration_since(due);
        if late <= self.period {
            return Wait::Due(due);
        }
        let at = Instant::now();
        self.anchor = at;
        self.anchor_tick = tick;
        Wait::Stalled {
            at,
            seconds: late.as_secs_f64(),
        }
    }

    /// The deadline of the commands of a tick that started at `tick_start`.
    fn deadline(&self, tick_start: Instant, hang_timeout: Duration) -> Instant {
        if self.realtime {
            tick_start + self.period
        } else {
            Instant::now() + hang_timeout
        }
    }
}

/// The benchmarks' line: barrier percentiles, and the time from the clock agent's start
/// (its ports on every vehicle's services opened) to every vehicle attached.
fn print_barrier_stats(barrier_us: &[f64], attached: Duration) {
    let p = Percentiles::nearest_rank(barrier_us);
    let f = |x: Option<f64>| x.unwrap_or(f64::NAN);
    eprintln!(
        "barrier_us p50 {:.1} p99 {:.1} max {:.1} ticks {} attach_ms {:.0}",
        f(p.p50),
        f(p.p99),
        f(p.max),
        p.samples,
        attached.as_secs_f64() * 1e3
    );
}
