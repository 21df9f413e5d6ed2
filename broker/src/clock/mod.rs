//! The clock agent: owner of time, physics and the radio channel in a multi-process run.
//!
//! It runs the very world and channel of `platoon sim`. Each tick it publishes every
//! vehicle's sensor reading and delivered packet, waits for every vehicle's command (a
//! barrier on tick-tagged messages, never on arrival order), applies the channel to the
//! outgoing packets, advances the plant, writes the run log and publishes telemetry.
//!
//! Lockstep (the default) waits as long as the agents need, up to the hang timeout, so
//! its trajectory is that of `platoon sim` bit for bit. `--realtime` paces ticks at
//! ts / rate of wall time; a command missing at its deadline is replaced by the actuator
//! watchdog and logged as a deadline miss.

mod barrier;
mod ports;
mod supervise;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use platoon_shared::predictor::MbcPacket;
use platoon_shared::runlog::{self, Event, RunHeader, SolveStatus, TickRecord, VehicleTick};
use platoon_wire::agent_to_broker::status;

use crate::plan::RunPlan;
use crate::sim::{channel, deliver, link_event, world_setup};
use crate::watchdog::{watchdog, WatchdogInput};
use crate::world::World;
use barrier::Received;
use platoon_shared::vehicle::VehicleSetup;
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
pub fn run(options: &ClockOptions, terminate: Arc<AtomicBool>) -> Result<ClockReport, String> {
    let c = &options.plan.loaded.config;
    let n = c.vehicles;
    let ports = ClockPorts::open(&options.plan.run_id)?;
    let header = RunHeader {
        program_version: env!("CARGO_PKG_VERSION").to_string(),
        run_id: options.plan.run_id.clone(),
        source: if options.plan.realtime {
            "run --realtime"
        } else {
            "run"
        }
        .into(),
        config_path: options.plan.loaded.path.display().to_string(),
        config_text: options.plan.loaded.text.clone(),
        seed: options.plan.seed,
        vehicles: n as u32,
        ts: c.ts,
        ticks_planned: options.plan.ticks,
    };
    let mut log = runlog::create(&options.plan.out, &header)
        .map_err(|e| format!("run log {}: {e}", options.plan.out.display()))?;
    let start_timeout = Duration::from_secs_f64(c.runtime.start_timeout);
    let mut slots: Vec<Slot> = (0..n)
        .map(|i| Slot::new(VehicleSetup::from_config(c, i as u32)))
        .collect();
    barrier::wait_ready(&ports, &mut slots, start_timeout, &terminate)?;

    let mut world = World::new(world_setup(&options.plan.loaded));
    let channel = channel(&options.plan.loaded, options.plan.seed);
    let follower = c.follower_params();
    let leader = c.leader_params();
    let mut outbox: Vec<Option<MbcPacket>> = vec![None; n];
    let mut applied: Vec<(f64, u8)> = vec![(0.0, 0); n];
    let period = Duration::from_secs_f64(c.ts / options.plan.rate.max(1e-9));
    let hang_timeout = supervise::hang_timeout(c.runtime.hang_timeout);
    let started = Instant::now();
    let mut executed = 0;
    let mut interrupted = false;
    let mut barrier_us: Vec<f64> = Vec::new();
    for tick in 0..options.plan.ticks {
        if terminate.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let tick_start = if options.plan.realtime {
            let due = started + period.mul_f64(tick as f64);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            due
        } else {
            Instant::now()
        };
        let (deliveries, inbox) = deliver(&channel, tick, &mut outbox);
        let readings: Vec<_> = (0..n).map(|i| world.reading(i, tick)).collect();
        for (i, slot) in slots.iter_mut().enumerate() {
            barrier::admit(&ports, i, slot)?;
        }
        let published = Instant::now();
        ports.publish_tick(tick, &readings, &inbox)?;
        let deadline = if options.plan.realtime {
            tick_start + period
        } else {
            Instant::now() + hang_timeout
        };
        let mut events = Vec::new();
        let received_all = barrier::collect(
            &ports,
            &options.plan.run_id,
            &mut slots,
            tick,
            deadline,
            &terminate,
            &mut events,
        )?;
        barrier_us.push(published.elapsed().as_secs_f64() * 1e6);
        let received = received_all;
        let mut inputs = Vec::with_capacity(n);
        let mut rows = Vec::with_capacity(n);
        for (i, got) in received.into_iter().enumerate() {
            let params = if i == 0 { &leader } else { &follower };
            let slot = &mut slots[i];
            match got {
                Received::Command(cmd) => {
                    slot.misses = 0;
                    slot.silent_since = None;
                    applied[i] = (cmd.u, cmd.mode);
                    outbox[i] = cmd.packet.clone();
                    for _ in 0..cmd.packets_rejected {
                        events.push(Event::PacketRejected {
                            vehicle: i as u32,
                            reason: "malformed packet from the predecessor".into(),
                        });
                    }
                    if cmd.undecodable > 0 && i + 1 < n {
                        events.push(Event::PacketRejected {
                            vehicle: i as u32 + 1,
                            reason: format!("undecodable packet from vehicle {i}"),
                        });
                    }
                    let status = match cmd.status {
                        status::OPTIMAL => SolveStatus::Optimal,
                        status::BUDGET_EXHAUSTED => SolveStatus::BudgetExhausted,
                        _ => SolveStatus::Fallback,
                    };
                    rows.push((cmd.u, cmd.mode, status, cmd.nodes, cmd.solve_time_us));
                }
                Received::Missing => {
                    slot.misses += 1;
                    let reading = &readings[i];
                    let (u, mode) = watchdog(
                        params,
                        c.watchdog.hold_ticks,
                        c.watchdog.brake_decel,
                        WatchdogInput {
                            missing_ticks: slot.misses,
                            u_last: applied[i].0,
                            spacing_error: reading
                                .gap
                                .map(|g| g - (params.tau * reading.v + params.d_standstill)),
                            v: reading.v,
                        },
                    );
                    applied[i] = (u, mode);
                    // The radio is silent while the watchdog drives.
                    outbox[i] = None;
                    slot.shadow.skip(reading, inbox[i].clone(), (u, mode));
                    events.push(Event::DeadlineMiss { vehicle: i as u32 });
                    if slot.up {
                        let since = *slot.silent_since.get_or_insert(tick_start);
                        if Instant::now().duration_since(since) >= hang_timeout {
                            if let Some(pid) = slot.pid {
                                events.push(Event::Note {
                                    text: format!(
                                        "vehicle {i} hung for {:.1} s: killed",
                                        hang_timeout.as_secs_f64()
                                    ),
                                });
                                supervise::kill(pid);
                            }
                            slot.up = false;
                        }
                    }
                    rows.push((u, mode, SolveStatus::Watchdog, 0, 0.0));
                }
            }
            inputs.push(applied[i].0);
        }
        events.extend(world.step(&inputs));
        let vehicles = rows
            .into_iter()
            .enumerate()
            .map(|(i, (u, mode, status, nodes, solve_time_us))| {
                let body = world.bodies()[i];
                let state = slots[i].shadow.state();
                VehicleTick {
                    position: body.position,
                    speed: body.speed,
                    accel: body.accel,
                    input: u,
                    mode,
                    gap: world.gap(i),
                    link: link_event(&deliveries, i),
                    packet_age: state
                        .last_packet
                        .as_ref()
                        .map(|p| tick.saturating_sub(p.tick_sent)),
                    packets_lost: state.packets_lost,
                    status,
                    nodes,
                    solve_time_us,
                }
            })
            .collect::<Vec<_>>();
        let record = TickRecord {
            tick,
            vehicles,
            deliveries,
            events,
        };
        log.write_tick(&record)
            .map_err(|e| format!("run log: {e}"))?;
        ports.publish_telemetry(&record, false)?;
        executed += 1;
    }
    if options.barrier_stats {
        let p = crate::summary::Percentiles::of(&barrier_us);
        eprintln!(
            "barrier_us p50 {:.1} p99 {:.1} max {:.1} ticks {}",
            p.p50,
            p.p99,
            p.max,
            barrier_us.len()
        );
    }
    ports.publish_shutdown()?;
    log.finish().map_err(|e| format!("run log: {e}"))?;
    Ok(ClockReport {
        ticks: executed,
        interrupted,
    })
}
