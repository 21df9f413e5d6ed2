//! `platoon sim`: the whole platoon in one process, tick by tick.
//!
//! All vehicles act on the same tick from what they had at its start: deliveries of the
//! packets sent on the previous tick first, then every controller from the same world
//! state, then one plant update with all inputs. The multi-process runtime runs the same
//! world, channel and controllers in the same order, so both give the same digest.

use std::path::{Path, PathBuf};
use std::time::Instant;

use platoon_shared::config::LoadedConfig;
use platoon_shared::predictor::MbcPacket;
use platoon_shared::runlog::{self, Delivery, LinkEvent, RunHeader, TickRecord, VehicleTick};
use platoon_shared::vehicle::{VehicleController, VehicleSetup};

use crate::channel::Channel;
use crate::summary::{RunIdentity, Summary, SummaryBuilder};
use crate::world::{World, WorldSetup};

/// How to run a simulation.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// Seed of the channel (overrides the config's).
    pub seed: Option<u64>,
    /// Duration in seconds (overrides the config's).
    pub duration: Option<f64>,
    /// Run log path.
    pub out: PathBuf,
    /// Write every step problem as `DIR/t<tick>-v<vehicle>.json`.
    pub dump_instances: Option<PathBuf>,
    /// The run id.
    pub run_id: String,
    /// Show a progress bar (on a terminal).
    pub progress: bool,
}

/// Why a simulation stopped short.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The run log could not be written.
    #[error("run log {path}: {source}")]
    Log {
        /// The log path.
        path: String,
        /// The cause.
        source: runlog::RunLogError,
    },
    /// An instance could not be dumped.
    #[error("instance dump {path}: {source}")]
    Dump {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// The world's setup for a scenario.
pub fn world_setup(loaded: &LoadedConfig) -> WorldSetup {
    let c = &loaded.config;
    WorldSetup {
        vehicles: c.vehicles,
        ts: c.ts,
        f: c.vehicle.f,
        length: c.vehicle.length,
        tau: c.tau,
        d_standstill: c.vehicle.d_standstill,
        initial_speed: c.initial_speed,
    }
}

/// The channel of a scenario with `seed`.
pub fn channel(loaded: &LoadedConfig, seed: u64) -> Channel {
    Channel {
        period_ticks: loaded.config.comm_period_ticks(),
        loss: loaded.config.loss,
        seed,
    }
}

/// The delivery decisions at the start of `tick` and what each vehicle receives.
pub fn deliver(
    channel: &Channel,
    tick: u64,
    outbox: &mut [Option<MbcPacket>],
) -> (Vec<Delivery>, Vec<Option<MbcPacket>>) {
    let n = outbox.len();
    let mut deliveries = Vec::new();
    let mut inbox: Vec<Option<MbcPacket>> = vec![None; n];
    if tick >= 1 && channel.scheduled(tick - 1) {
        for receiver in 1..n {
            let packet = outbox[receiver - 1].take();
            let delivered = packet.is_some() && channel.delivers(tick - 1, receiver as u32);
            deliveries.push(Delivery {
                sender: (receiver - 1) as u32,
                receiver: receiver as u32,
                tick_sent: tick - 1,
                delivered,
            });
            if delivered {
                inbox[receiver] = packet;
            }
        }
    }
    outbox.iter_mut().for_each(|p| *p = None);
    (deliveries, inbox)
}

/// Runs the scenario; returns the summary. The log is complete (with its footer) on
/// success and holds every finished tick otherwise.
pub fn run(loaded: &LoadedConfig, options: &SimOptions) -> Result<Summary, SimError> {
    let c = &loaded.config;
    let seed = options.seed.unwrap_or(c.seed);
    let ticks = match options.duration {
        Some(d) => (d / c.ts).round() as u64,
        None => c.ticks(),
    };
    let n = c.vehicles;
    let header = RunHeader {
        program_version: env!("CARGO_PKG_VERSION").to_string(),
        run_id: options.run_id.clone(),
        source: "sim".into(),
        config_path: loaded.path.display().to_string(),
        config_text: loaded.text.clone(),
        seed,
        vehicles: c.vehicles as u32,
        ts: c.ts,
        ticks_planned: ticks,
    };
    let log_err = |source| SimError::Log {
        path: options.out.display().to_string(),
        source,
    };
    let mut log = runlog::create(&options.out, &header).map_err(log_err)?;
    if let Some(dir) = &options.dump_instances {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Dump {
            path: dir.display().to_string(),
            source,
        })?;
    }
    let mut world = World::new(world_setup(loaded));
    let channel = channel(loaded, seed);
    let mut controllers: Vec<VehicleController> = (0..n)
        .map(|i| VehicleController::new(VehicleSetup::from_config(c, i as u32)))
        .collect();
    let mut outbox: Vec<Option<MbcPacket>> = vec![None; n];
    let mut summary = SummaryBuilder::new(n);
    let bar = progress_bar(options.progress, ticks);
    let started = Instant::now();
    for tick in 0..ticks {
        let (deliveries, inbox) = deliver(&channel, tick, &mut outbox);
        let mut inputs = Vec::with_capacity(n);
        let mut partial = Vec::with_capacity(n);
        for (i, (controller, packet)) in controllers.iter_mut().zip(inbox).enumerate() {
            let reading = world.reading(i, tick);
            let link = link_event(&deliveries, i);
            let start = Instant::now();
            let out = controller.step(&reading, packet);
            let solve_time_us = start.elapsed().as_secs_f64() * 1e6;
            if let Some(dir) = &options.dump_instances {
                dump(dir, tick, i, &out.instance)?;
            }
            inputs.push(out.command.u);
            outbox[i] = out.packet;
            let state = controller.state();
            partial.push((
                out.command,
                link,
                state
                    .last_packet
                    .as_ref()
                    .map(|p| tick - p.tick_sent.min(tick)),
                state.packets_lost,
                solve_time_us,
            ));
        }
        let events = world.step(&inputs);
        let vehicles = partial
            .into_iter()
            .enumerate()
            .map(
                |(i, (command, link, packet_age, packets_lost, solve_time_us))| {
                    let body = world.bodies()[i];
                    VehicleTick {
                        position: body.position,
                        speed: body.speed,
                        accel: body.accel,
                        input: command.u,
                        mode: command.mode,
                        gap: world.gap(i),
                        link,
                        packet_age,
                        packets_lost,
                        status: command.status,
                        nodes: command.nodes,
                        solve_time_us,
                    }
                },
            )
            .collect();
        let record = TickRecord {
            tick,
            vehicles,
            deliveries,
            events,
        };
        summary.add(&record);
        log.write_tick(&record).map_err(log_err)?;
        if let Some(bar) = &bar {
            bar.inc(1);
        }
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let wall_time_s = started.elapsed().as_secs_f64();
    let footer = log.finish().map_err(log_err)?;
    Ok(summary.finish(RunIdentity {
        run_id: options.run_id.clone(),
        vehicles: c.vehicles as u32,
        ts: c.ts,
        digest: footer.digest,
        seed,
        controller: c.controller.name().to_string(),
        log: options.out.display().to_string(),
        wall_time_s,
        deterministic: true,
    }))
}

/// What vehicle `i`'s link did, from the tick's delivery decisions.
pub fn link_event(deliveries: &[Delivery], i: usize) -> LinkEvent {
    match deliveries.iter().find(|d| d.receiver as usize == i) {
        None => LinkEvent::Idle,
        Some(d) if d.delivered => LinkEvent::Delivered,
        Some(_) => LinkEvent::Lost,
    }
}

fn dump(
    dir: &Path,
    tick: u64,
    vehicle: usize,
    instance: &platoon_shared::step::StepInstance,
) -> Result<(), SimError> {
    let path = dir.join(format!("t{tick}-v{vehicle}.json"));
    let text = serde_json::to_string_pretty(instance).expect("instances serialise");
    std::fs::write(&path, text).map_err(|source| SimError::Dump {
        path: path.display().to_string(),
        source,
    })
}

/// A progress bar on stderr when it is a terminal.
pub fn progress_bar(enabled: bool, ticks: u64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(ticks);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} ticks  {elapsed} (eta {eta})",
        )
        .expect("a valid template"),
    );
    Some(bar)
}
