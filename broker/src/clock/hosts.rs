//! The clock agent's side of the host that joined its run through a link.
//!
//! A remote vehicle process is neither the launcher's child (no pidfd) nor in this
//! host's node registry (a link mirrors services, not nodes), so its liveness is its
//! host's heartbeat. A thread of its own answers hosts and beats, so that a long solve
//! or a slow tick never makes the clock agent look dead to them: it welcomes the first
//! host whose HELLO carries the run's hash and offers exactly the run's remote vehicles,
//! refuses any other, and takes a host silent for the run's `[link] timeout` for gone.
//! The barrier asks it which remote vehicles are [`lost`](Hosts::lost): they are
//! driven by the actuator watchdog from then on.
//!
//! One host, not several: every sample from other hosts reaches this host through the
//! one link node, so the clock agent can tell "from the link" from "from here" but not
//! one joined host from another. With a single joined host, "from the link" means "from
//! the host that runs the remote vehicles", so a command is accepted only for the
//! vehicles of the host that sent it.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use platoon_shared::runlog::Event;
use platoon_wire::iox::{self, LinkServices, RunLimits};
use platoon_wire::link::{clock_kind, host_kind, refusal, ClockMsg, HostMsg, HEARTBEAT_PERIOD};
use platoon_wire::names;

use super::error::ClockError;

/// How often the thread looks for host messages.
const POLL: Duration = Duration::from_millis(10);
/// How long the ports stay after END (a few of the link's intervals).
const LAST_WORDS: Duration = Duration::from_millis(50);

/// What the clock agent expects from other hosts.
#[derive(Clone, Debug)]
pub struct RemotePlan {
    /// The run.
    pub run_id: String,
    /// The vehicles that run on other hosts.
    pub vehicles: Vec<u32>,
    /// The platoon's size.
    pub platoon: usize,
    /// The hash a joining host must present (program version and resolved config).
    pub run_hash: [u8; 32],
    /// A host silent this long is gone.
    pub timeout: Duration,
    /// The run's ticks.
    pub ticks: u64,
}

/// One host that said HELLO and was welcomed.
#[derive(Debug)]
struct Host {
    id: u64,
    vehicles: (u32, u32),
    heard: Instant,
    lost: bool,
}

#[derive(Debug, Default)]
struct State {
    hosts: Vec<Host>,
    /// What to write into the log at the next tick.
    events: Vec<Event>,
}

/// The hosts of a linked run (nothing for a run on one host).
pub struct Hosts {
    remote: Vec<u32>,
    /// The node of the link on this host: every sample from another host is its.
    link_node: Option<UniqueNodeId>,
    state: Arc<Mutex<State>>,
    tick: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Hosts {
    /// No remote hosts.
    pub fn none() -> Self {
        Self {
            remote: Vec::new(),
            link_node: None,
            state: Arc::default(),
            tick: Arc::default(),
            stop: Arc::default(),
            thread: None,
        }
    }

    /// Opens the link services of `plan`'s run and starts answering hosts.
    pub fn start(plan: RemotePlan) -> Result<Self, ClockError> {
        let mut hosts = Self::none();
        hosts.remote = plan.vehicles.clone();
        let link_node = find_link_node(&plan.run_id)?;
        hosts.link_node = Some(link_node);
        let (state, tick, stop) = (hosts.state.clone(), hosts.tick.clone(), hosts.stop.clone());
        let (opened, started) = std::sync::mpsc::channel();
        // iceoryx2 ports are not Send: the thread makes its own node and ports.
        let thread = std::thread::Builder::new()
            .name("hosts".into())
            .spawn(move || {
                let ports = match Ports::open(&plan) {
                    Ok(ports) => {
                        let _ = opened.send(Ok(()));
                        ports
                    }
                    Err(e) => {
                        let _ = opened.send(Err(e));
                        return;
                    }
                };
                answer(&plan, &ports, link_node, &state, &tick, &stop);
                let end = ClockMsg::new(
                    clock_kind::END,
                    0,
                    (tick.load(Ordering::Relaxed), plan.ticks),
                );
                let _ = iox::send(&ports.to_hosts, end, "end");
                // The sample lives in this process's memory: the link needs a moment to
                // carry it before the process ends.
                std::thread::sleep(LAST_WORDS);
            })
            .map_err(|e| ClockError::Thread(e.to_string()))?;
        hosts.thread = Some(thread);
        match started.recv() {
            Ok(Ok(())) => Ok(hosts),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(ClockError::Thread("the hosts thread ended at start".into())),
        }
    }

    /// Whether vehicle `i` runs on another host.
    pub fn is_remote(&self, i: usize) -> bool {
        self.remote.contains(&(i as u32))
    }

    /// Why a command (or READY) for vehicle `i` published by node `from` is refused:
    /// only the link publishes for the remote vehicles, and it publishes for nobody else
    /// (a host cannot speak for a vehicle it does not run, nor this host's processes for
    /// another host's). One host joins a run, so the link speaks for that host alone.
    pub fn misplaced(&self, i: usize, from: UniqueNodeId) -> Option<String> {
        let link = self.link_node?;
        match (from == link, self.is_remote(i)) {
            (true, false) => Some(format!(
                "a command for vehicle {i} came from another host, which does not run it"
            )),
            (false, true) => Some(format!(
                "a command for vehicle {i} came from this host, which does not run it"
            )),
            _ => None,
        }
    }

    /// The remote vehicles whose host is gone (or never came and timed out).
    pub fn lost(&self) -> Vec<u32> {
        let state = lock(&self.state);
        let mut lost = Vec::new();
        for host in state.hosts.iter().filter(|h| h.lost) {
            lost.extend(host.vehicles.0..=host.vehicles.1);
        }
        lost
    }

    /// Moves what the thread has to say into `events`, and tells it the tick.
    pub fn drain(&self, tick: u64, events: &mut Vec<Event>) {
        self.tick.store(tick, Ordering::Relaxed);
        events.append(&mut lock(&self.state).events);
    }
}

impl Drop for Hosts {
    /// Says END to every host and stops the thread.
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The id of the link's node on this host (started before the clock agent).
fn find_link_node(run_id: &str) -> Result<UniqueNodeId, ClockError> {
    let name = names::link_node(run_id);
    let mut found = None;
    let listed = Node::<ipc::Service>::list(&iox::config(), |state| {
        if let NodeState::Alive(view) = &state {
            if view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == name)
            {
                found = Some(*view.id());
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    });
    listed.map_err(|e| ClockError::Thread(format!("listing the nodes: {e:?}")))?;
    found.ok_or_else(|| ClockError::Thread(format!("no link node {name} on this host")))
}

fn lock(state: &Mutex<State>) -> MutexGuard<'_, State> {
    state
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

struct Ports {
    from_hosts: Subscriber<ipc::Service, HostMsg, ()>,
    to_hosts: Publisher<ipc::Service, ClockMsg, ()>,
    _node: Node<ipc::Service>,
}

impl Ports {
    fn open(plan: &RemotePlan) -> Result<Self, ClockError> {
        let node = iox::node(&format!("platoon-clock-hosts-{}", plan.run_id))?;
        let services = LinkServices::open(&node, &plan.run_id, RunLimits::linked(plan.platoon))?;
        Ok(Self {
            from_hosts: iox::subscriber(&services.host_to_clock, "host subscriber")?,
            to_hosts: iox::publisher(&services.clock_to_host, "host publisher")?,
            _node: node,
        })
    }
}

/// The thread: answers hosts, beats, times them out, until `stop`.
fn answer(
    plan: &RemotePlan,
    ports: &Ports,
    link_node: UniqueNodeId,
    state: &Mutex<State>,
    tick: &AtomicU64,
    stop: &AtomicBool,
) {
    let mut beat = Instant::now() - HEARTBEAT_PERIOD;
    while !stop.load(Ordering::Relaxed) {
        while let Ok(Some(sample)) = ports.from_hosts.receive() {
            let msg = *sample.payload();
            if sample.header().node_id() != link_node {
                // A process of this host speaking as a host: it could take the run's
                // remote vehicles before their host joins, or keep a lost host alive.
                from_this_host(&mut lock(state), &msg);
                continue;
            }
            if let Some(reply) = on_message(plan, &mut lock(state), &msg) {
                let _ = iox::send(&ports.to_hosts, reply, "host reply");
            }
        }
        time_out(plan, &mut lock(state));
        if beat.elapsed() >= HEARTBEAT_PERIOD {
            beat = Instant::now();
            let now = (tick.load(Ordering::Relaxed), plan.ticks);
            let msg = ClockMsg::new(clock_kind::HEARTBEAT, 0, now);
            let _ = iox::send(&ports.to_hosts, msg, "heartbeat");
        }
        std::thread::sleep(POLL);
    }
}

/// Records a host message that did not come through the link.
fn from_this_host(state: &mut State, msg: &HostMsg) {
    let text = format!(
        "ignored a host message (kind {}) from a process of this host",
        msg.kind
    );
    tracing::warn!("{text}");
    state.events.push(Event::Note { text });
}

/// What one host message changes, and the reply it gets (HELLO only).
fn on_message(plan: &RemotePlan, state: &mut State, msg: &HostMsg) -> Option<ClockMsg> {
    if let Err(why) = msg.check(plan.platoon) {
        tracing::warn!("rejected a message from a host: {why}");
        state.events.push(Event::Note {
            text: format!("rejected a host message: {why}"),
        });
        return None;
    }
    let known = state.hosts.iter_mut().find(|h| h.id == msg.host);
    match (msg.kind, known) {
        (host_kind::HELLO, Some(host)) => {
            host.heard = Instant::now();
            Some(ClockMsg::new(
                clock_kind::WELCOME,
                msg.host,
                (0, plan.ticks),
            ))
        }
        (host_kind::HELLO, None) => Some(hello(plan, state, msg)),
        (host_kind::HEARTBEAT, Some(host)) if !host.lost => {
            host.heard = Instant::now();
            None
        }
        (host_kind::RESTART, Some(host)) if !host.lost => {
            host.heard = Instant::now();
            state.events.push(Event::Note {
                text: format!("vehicle {} restarted by its host", msg.vehicle),
            });
            None
        }
        _ => None,
    }
}

/// The answer to a new host's HELLO (and the host recorded when welcome).
fn hello(plan: &RemotePlan, state: &mut State, msg: &HostMsg) -> ClockMsg {
    let (first, last) = (msg.first_vehicle, msg.last_vehicle);
    let refuse = |reason| {
        let mut m = ClockMsg::new(clock_kind::REFUSED, msg.host, (0, plan.ticks));
        m.reason = reason;
        tracing::warn!(
            "refused a host offering vehicles {first}..={last}: {}",
            refusal::describe(reason as u8)
        );
        m
    };
    if msg.run_hash != plan.run_hash {
        return refuse(u32::from(refusal::MISMATCH));
    }
    if !(first..=last).eq(plan.vehicles.iter().copied()) {
        return refuse(u32::from(refusal::VEHICLES));
    }
    // Lost or not: a lost host's vehicles stay on the watchdog for the rest of the run.
    if !state.hosts.is_empty() {
        return refuse(u32::from(refusal::TAKEN));
    }
    tracing::info!("a host joined with vehicles {first}..={last}");
    state.events.push(Event::Note {
        text: format!("host joined: vehicles {first}..={last}"),
    });
    state.hosts.push(Host {
        id: msg.host,
        vehicles: (first, last),
        heard: Instant::now(),
        lost: false,
    });
    ClockMsg::new(clock_kind::WELCOME, msg.host, (0, plan.ticks))
}

/// Marks hosts silent for the timeout as lost.
fn time_out(plan: &RemotePlan, state: &mut State) {
    let mut notes = Vec::new();
    for host in state.hosts.iter_mut().filter(|h| !h.lost) {
        if host.heard.elapsed() >= plan.timeout {
            host.lost = true;
            let (first, last) = host.vehicles;
            let text = format!(
                "host of vehicles {first}..={last} silent for {:.1} s: its vehicles are on the watchdog",
                plan.timeout.as_secs_f64()
            );
            tracing::warn!("{text}");
            notes.push(Event::Note { text });
        }
    }
    state.events.extend(notes);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> RemotePlan {
        RemotePlan {
            run_id: "r".into(),
            vehicles: vec![5, 6, 7, 8, 9],
            platoon: 10,
            run_hash: [7; 32],
            timeout: Duration::from_millis(50),
            ticks: 100,
        }
    }

    fn hello_from(host: u64, vehicles: (u32, u32), hash: [u8; 32]) -> HostMsg {
        HostMsg::new(host_kind::HELLO, host, vehicles, hash)
    }

    #[test]
    fn one_host_is_welcomed_only_with_the_runs_hash_and_all_remote_vehicles() {
        let plan = plan();
        let mut state = State::default();
        let answer =
            |state: &mut State, msg| on_message(&plan, state, &msg).map(|m| (m.kind, m.reason));
        let refused = |reason: u8| Some((clock_kind::REFUSED, u32::from(reason)));
        assert_eq!(
            answer(&mut state, hello_from(1, (5, 9), [8; 32])),
            refused(refusal::MISMATCH)
        );
        for vehicles in [(4, 9), (5, 7), (6, 9), (5, 8)] {
            assert_eq!(
                answer(&mut state, hello_from(1, vehicles, [7; 32])),
                refused(refusal::VEHICLES),
                "{vehicles:?}"
            );
        }
        let mut forged = hello_from(1, (5, 9), [7; 32]);
        forged.format_version += 1;
        assert_eq!(answer(&mut state, forged), None);
        assert_eq!(
            answer(&mut state, hello_from(1, (5, 9), [7; 32])),
            Some((clock_kind::WELCOME, 0))
        );
        assert_eq!(
            answer(&mut state, hello_from(1, (5, 9), [7; 32])),
            Some((clock_kind::WELCOME, 0)),
            "a repeated HELLO is welcomed again"
        );
        assert_eq!(
            answer(&mut state, hello_from(2, (5, 9), [7; 32])),
            refused(refusal::TAKEN)
        );
        state.hosts[0].lost = true;
        assert_eq!(
            answer(&mut state, hello_from(3, (5, 9), [7; 32])),
            refused(refusal::TAKEN),
            "a lost host is not replaced"
        );
        assert_eq!(state.hosts.len(), 1);
    }

    #[test]
    fn a_silent_host_is_lost_and_its_vehicles_with_it() {
        let plan = plan();
        let mut state = State::default();
        on_message(&plan, &mut state, &hello_from(1, (5, 9), [7; 32]));
        time_out(&plan, &mut state);
        assert!(!state.hosts[0].lost);
        std::thread::sleep(Duration::from_millis(60));
        time_out(&plan, &mut state);
        assert!(state.hosts[0].lost);
        let mut hosts = Hosts::none();
        hosts.remote = plan.vehicles.clone();
        hosts.state = Arc::new(Mutex::new(state));
        assert_eq!(hosts.lost(), vec![5, 6, 7, 8, 9]);
    }
}
