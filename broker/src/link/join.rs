//! `platoon join`: this host runs some of a run's vehicles; the clock agent runs on
//! another host, reached through a link.
//!
//! The link comes first (it mirrors the run's services into this host's domain), then
//! the run is found by the clock agent's link service appearing, then the handshake:
//! HELLO with the hash of this program and config, until the clock agent says WELCOME
//! or REFUSED. Only then do the vehicles start, supervised as the launcher supervises
//! its own (same restart policy; each restart reported to the clock agent). The host
//! beats every 100 ms; when the clock agent's beat stops for the run's link timeout,
//! it stops its vehicles and exits 1; when the clock agent says END, its vehicles have
//! seen the run's last tick and leave on their own.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use platoon_shared::config::LoadedConfig;
use platoon_wire::iox::{self, LinkServices, RunLimits};
use platoon_wire::link::{clock_kind, host_kind, refusal, ClockMsg, HostMsg, HEARTBEAT_PERIOD};
use platoon_wire::names;

use super::bridge::{LinkSetup, LinkThread, Wake};
use super::endpoints::{Endpoints, LinkError, TlsFiles};
use crate::launcher::LaunchError;
use crate::plan::VehicleRange;
use crate::supervisor::{note_failures, start_due, stop, Agent, Restarts, STOP_GRACE};

/// How often the host looks at its link services and its vehicles.
const POLL: Duration = Duration::from_millis(10);

/// What `platoon join` was asked to do.
#[derive(Clone, Debug)]
pub struct JoinOptions {
    /// The run's config, as this host has it (`--set` applied).
    pub loaded: LoadedConfig,
    /// The `--set` arguments, for the vehicle processes.
    pub overrides: Vec<String>,
    /// The vehicles this host runs.
    pub vehicles: VehicleRange,
    /// The clock agent's host's endpoint.
    pub connect: String,
    /// TLS files, for a `tls/` endpoint.
    pub tls: Option<TlsFiles>,
    /// (tests only) A misbehaviour for one vehicle's first process: (vehicle, fault).
    pub fault: Option<(usize, String)>,
    /// (benchmarks only) Vehicles answer at once without solving.
    pub trivial: bool,
}

/// Why a joined host stopped before its run ended.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    /// The link could not be set up.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// iceoryx2 on this host.
    #[error(transparent)]
    Iox(#[from] platoon_wire::iox::IoxError),
    /// No run came through the link in time.
    #[error("no run reached this host through {endpoint} within {seconds:.0} s")]
    NoRun {
        /// The endpoint.
        endpoint: String,
        /// The start timeout (s).
        seconds: f64,
    },
    /// The clock agent did not answer the handshake in time.
    #[error("run {run}: the clock agent did not answer within {seconds:.0} s")]
    NoAnswer {
        /// The run.
        run: String,
        /// The start timeout (s).
        seconds: f64,
    },
    /// The clock agent refused this host.
    #[error("run {run}: refused: {}", refusal::describe(*.reason))]
    Refused {
        /// The run.
        run: String,
        /// The refusal code.
        reason: u8,
    },
    /// The clock agent's heartbeat stopped.
    #[error("run {run}: the clock agent has been silent for {seconds:.1} s; vehicles {vehicles} stopped")]
    ClockLost {
        /// The run.
        run: String,
        /// The link timeout (s).
        seconds: f64,
        /// This host's vehicles.
        vehicles: VehicleRange,
    },
    /// A vehicle could not be started, or kept failing.
    #[error(transparent)]
    Vehicle(#[from] LaunchError),
    /// A shutdown signal arrived.
    #[error("interrupted")]
    Interrupted,
}

/// How a joined host's part of a run ended.
#[derive(Debug)]
pub struct JoinReport {
    /// The run.
    pub run_id: String,
    /// Vehicle restarts this host made.
    pub restarts: u64,
}

/// Joins a run through the link at `options.connect` and runs its vehicles until the
/// run ends; `terminate` is set by the signal handler.
pub fn join(options: &JoinOptions, terminate: &AtomicBool) -> Result<JoinReport, JoinError> {
    let config = &options.loaded.config;
    let limits = RunLimits::linked(config.vehicles);
    let range = options.vehicles;
    let host = ulid::Ulid::generate().random() as u64 | 1;
    let start_timeout =
        Duration::try_from_secs_f64(config.runtime.start_timeout).unwrap_or(Duration::MAX);
    let ours = move |v: u32| (range.first..=range.last).contains(&v);
    let link = LinkThread::start(LinkSetup {
        endpoints: Endpoints::Connect(options.connect.clone()),
        tls: options.tls.clone(),
        limits,
        filter: Box::new(move |name| names::linked_service_run(name, ours).is_some()),
        wake: Wake::Commands,
        run_id: None,
        remote: range.ids(),
        node_name: format!("platoon-join-{host:016x}"),
        open_within: start_timeout,
    })?;
    let run_id = find_run(&options.connect, start_timeout, terminate)?;
    link.set_run(&run_id);
    tracing::info!("run {run_id}: joining with vehicles {range}");
    let node = iox::node(&format!("platoon-join-{run_id}-{host:016x}"))?;
    let services = LinkServices::open(&node, &run_id, limits)?;
    let ports = HostPorts {
        to_clock: iox::publisher(&services.host_to_clock, "host publisher")?,
        from_clock: iox::subscriber(&services.clock_to_host, "clock subscriber")?,
        hello: HostMsg::new(
            host_kind::HELLO,
            host,
            (range.first, range.last),
            crate::plan::run_hash(config),
        ),
    };
    handshake(&ports, &run_id, start_timeout, terminate)?;
    tracing::info!("run {run_id}: welcomed; starting vehicles {range}");
    let result = supervise(options, &run_id, &ports, terminate);
    drop(ports);
    drop(node);
    // The run's last samples are across; the link may go.
    drop(link);
    crate::launcher::cleanup_stale_resources(&run_id);
    result
}

/// The id of the run whose clock agent's link service the link has mirrored here.
fn find_run(
    endpoint: &str,
    timeout: Duration,
    terminate: &AtomicBool,
) -> Result<String, JoinError> {
    let config = iox::config();
    let deadline = Instant::now() + timeout;
    loop {
        let mut found = None;
        let _ = ipc::Service::list(&config, |details| {
            let name = details.static_details.name().as_str();
            found = names::run_of_clock_to_host(name).map(str::to_string);
            if found.is_some() {
                CallbackProgression::Stop
            } else {
                CallbackProgression::Continue
            }
        });
        if let Some(run) = found {
            return Ok(run);
        }
        if terminate.load(Ordering::Relaxed) {
            return Err(JoinError::Interrupted);
        }
        if Instant::now() > deadline {
            return Err(JoinError::NoRun {
                endpoint: endpoint.to_string(),
                seconds: timeout.as_secs_f64(),
            });
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

struct HostPorts {
    to_clock: Publisher<ipc::Service, HostMsg, ()>,
    from_clock: Subscriber<ipc::Service, ClockMsg, ()>,
    /// This host's HELLO (its id, vehicles and hash: every message starts from it).
    hello: HostMsg,
}

impl HostPorts {
    fn send(&self, kind: u8, vehicle: u32) {
        let mut msg = self.hello;
        msg.kind = kind;
        msg.vehicle = vehicle;
        let _ = iox::send(&self.to_clock, msg, "host publisher");
    }

    /// The clock agent's messages for this host (or every host) since the last call,
    /// each checked.
    fn receive(&self) -> Vec<ClockMsg> {
        let mut got = Vec::new();
        while let Ok(Some(sample)) = self.from_clock.receive() {
            let msg = *sample.payload();
            match msg.check() {
                Ok(()) if msg.host == 0 || msg.host == self.hello.host => got.push(msg),
                Ok(()) => {}
                Err(why) => tracing::warn!("rejected a message from the clock agent: {why}"),
            }
        }
        got
    }
}

/// HELLO until WELCOME or REFUSED.
fn handshake(
    ports: &HostPorts,
    run: &str,
    timeout: Duration,
    terminate: &AtomicBool,
) -> Result<(), JoinError> {
    let deadline = Instant::now() + timeout;
    let mut said = Instant::now() - HEARTBEAT_PERIOD;
    loop {
        for msg in ports.receive() {
            match msg.kind {
                clock_kind::WELCOME if msg.host == ports.hello.host => return Ok(()),
                clock_kind::REFUSED if msg.host == ports.hello.host => {
                    return Err(JoinError::Refused {
                        run: run.to_string(),
                        reason: u8::try_from(msg.reason).unwrap_or(u8::MAX),
                    })
                }
                _ => {}
            }
        }
        if terminate.load(Ordering::Relaxed) {
            return Err(JoinError::Interrupted);
        }
        if Instant::now() > deadline {
            return Err(JoinError::NoAnswer {
                run: run.to_string(),
                seconds: timeout.as_secs_f64(),
            });
        }
        if said.elapsed() >= HEARTBEAT_PERIOD {
            said = Instant::now();
            ports.send(host_kind::HELLO, 0);
        }
        std::thread::sleep(POLL);
    }
}

/// The command line of vehicle `i`'s process of `incarnation` on this host.
fn vehicle_args(options: &JoinOptions, run_id: &str, i: u32, incarnation: u64) -> Vec<String> {
    let mut args: Vec<String> = vec![
        "vehicle".into(),
        "--run-id".into(),
        run_id.to_string(),
        "--vehicle-id".into(),
        i.to_string(),
        "--config".into(),
        options.loaded.path.display().to_string(),
        "--incarnation".into(),
        incarnation.to_string(),
        "--linked".into(),
    ];
    args.extend(options.overrides.iter().map(|o| format!("--set={o}")));
    if options.trivial {
        args.push("--trivial".into());
    }
    if let Some((vehicle, fault)) = &options.fault {
        if *vehicle == i as usize && incarnation == 0 {
            args.extend(["--fault".to_string(), fault.clone()]);
        }
    }
    args
}

/// Runs this host's vehicles until the run ends, the clock agent goes silent, or a
/// signal; restarts failed vehicles under the run's restart policy.
fn supervise(
    options: &JoinOptions,
    run_id: &str,
    ports: &HostPorts,
    terminate: &AtomicBool,
) -> Result<JoinReport, JoinError> {
    let exe = crate::launcher::own_executable()?;
    let config = &options.loaded.config;
    let ids: Vec<usize> = options
        .vehicles
        .ids()
        .into_iter()
        .map(|i| i as usize)
        .collect();
    let mut vehicles = Vec::new();
    for &i in &ids {
        match Agent::spawn(
            format!("vehicle {i}"),
            &exe,
            &vehicle_args(options, run_id, i as u32, 0),
        ) {
            Ok(a) => vehicles.push(a),
            Err(e) => {
                stop(&mut vehicles, Duration::ZERO);
                return Err(e.into());
            }
        }
    }
    let timeout = Duration::try_from_secs_f64(config.link.timeout).unwrap_or(Duration::MAX);
    let mut restarts = Restarts::new(&config.runtime, config.vehicles);
    let mut heard = Instant::now();
    let mut beat = Instant::now() - HEARTBEAT_PERIOD;
    let mut ended = None;
    let mut last_tick = false;
    let outcome = loop {
        for msg in ports.receive() {
            heard = Instant::now();
            last_tick |= msg.tick + 1 >= msg.ticks;
            if msg.kind == clock_kind::END {
                ended.get_or_insert_with(Instant::now);
            }
        }
        if beat.elapsed() >= HEARTBEAT_PERIOD {
            beat = Instant::now();
            ports.send(host_kind::HEARTBEAT, 0);
        }
        if terminate.load(Ordering::Relaxed) {
            break Err(JoinError::Interrupted);
        }
        if ended.is_some_and(|at| at.elapsed() >= STOP_GRACE)
            || vehicles
                .iter_mut()
                .all(|v| v.poll().is_some_and(|s| s.success()))
        {
            break Ok(());
        }
        // Silence after the last tick is the end of the run, its END lost with the
        // clock agent's process.
        if ended.is_none() && last_tick && heard.elapsed() >= timeout {
            ended = Some(Instant::now() - STOP_GRACE);
        }
        if ended.is_none() && heard.elapsed() >= timeout {
            break Err(JoinError::ClockLost {
                run: run_id.to_string(),
                seconds: timeout.as_secs_f64(),
                vehicles: options.vehicles,
            });
        }
        if let Err(e) = restart_failed(
            options,
            run_id,
            (&exe, ports),
            (&ids, &mut vehicles),
            &mut restarts,
        ) {
            break Err(e);
        }
        std::thread::sleep(POLL);
    };
    stop(
        &mut vehicles,
        if outcome.is_ok() {
            STOP_GRACE
        } else {
            Duration::ZERO
        },
    );
    outcome.map(|()| JoinReport {
        run_id: run_id.to_string(),
        restarts: restarts.count.iter().map(|&n| u64::from(n)).sum(),
    })
}

/// Schedules the restart of every vehicle that failed and starts those whose backoff is
/// over, each reported to the clock agent.
fn restart_failed(
    options: &JoinOptions,
    run_id: &str,
    (exe, ports): (&Path, &HostPorts),
    (ids, vehicles): (&[usize], &mut [Agent]),
    restarts: &mut Restarts,
) -> Result<(), JoinError> {
    if let Some(gave_up) = note_failures(restarts, (ids, vehicles), true) {
        return Err(gave_up.into());
    }
    let spawn = |i: usize, incarnation| {
        let args = vehicle_args(options, run_id, i as u32, incarnation);
        Agent::spawn(format!("vehicle {i}"), exe, &args)
    };
    let (started, failed) = start_due(restarts, (ids, vehicles), spawn);
    for i in started {
        ports.send(host_kind::RESTART, i as u32);
    }
    failed.map_or(Ok(()), |e| Err(e.into()))
}
