//! The link's thread: discovers the run's services on both hosts, moves their samples
//! across as soon as either side has any, and notifies this host's readers once the
//! other host's samples are in (events do not cross: see `names::linked_services`).
//!
//! It wakes on three things: the Zenoh carrier saying the other host sent something,
//! this host's side of the run notifying (the clock agent's tick event, or the remote
//! vehicles' command event), and a short interval (the services without events: the
//! hand-over and the heartbeats). Discovery, which lists every service of the domain,
//! runs on the interval only, and seldom once every service of the run is bridged: one
//! look lists every service with its nodes (5 to 12 ms on a 2-core VM for a platoon of
//! ten), and each look delays the tick it falls in by that much.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use iceoryx2::service::service_hash::ServiceHash;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_backend::WakeService;
use iceoryx2_link_tunnel::Tunnel;
use platoon_wire::iox::{self, RunLimits};
use platoon_wire::names::{self, Channel};

use super::endpoints::{Endpoints, LinkError, TlsFiles};

/// How often services without events are moved across, at the least.
const INTERVAL: Duration = Duration::from_millis(10);
/// Pause between two tries to open a session.
const RETRY: Duration = Duration::from_millis(200);
/// How often the link looks for services that came or went, until every service of the
/// run is bridged.
const DISCOVERY: Duration = Duration::from_millis(50);
/// How often it looks once they are (the services stay while the link holds ports on
/// them, so this only catches what should not happen).
const DISCOVERY_SETTLED: Duration = Duration::from_secs(10);

/// Which of this host's events wakes the link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wake {
    /// The clock agent's tick (the clock agent's host).
    Ticks,
    /// The vehicles' commands (a joined host).
    Commands,
}

impl Wake {
    /// The event of this host's side that wakes the link.
    fn channel(self) -> Channel {
        match self {
            Wake::Ticks => Channel::TickEvent,
            Wake::Commands => Channel::CommandEvent,
        }
    }

    /// The event the link notifies on this host after moving the other host's samples
    /// in (events do not cross: see `names::linked_services`).
    fn readers(self) -> Channel {
        match self {
            Wake::Ticks => Channel::CommandEvent,
            Wake::Commands => Channel::TickEvent,
        }
    }
}

/// What a link needs to start.
pub struct LinkSetup {
    /// This host's endpoint.
    pub endpoints: Endpoints,
    /// TLS files, for a `tls/` endpoint.
    pub tls: Option<TlsFiles>,
    /// The run's limits (linked).
    pub limits: RunLimits,
    /// Which services cross.
    pub filter: Box<dyn Fn(&str) -> bool + Send>,
    /// What wakes the link on this host.
    pub wake: Wake,
    /// The run, when known (the clock agent's host); a joined host sets it later.
    pub run_id: Option<String>,
    /// The vehicles of the joined host.
    pub remote: Vec<u32>,
    /// The link's node name.
    pub node_name: String,
    /// How long to keep trying to open the session.
    pub open_within: Duration,
}

type TheLink = Link<ipc::Service, Tunnel<ZenohCarrier>>;

/// A link running in its own thread until dropped.
pub struct LinkThread {
    stop: Arc<AtomicBool>,
    run_id: Arc<Mutex<Option<String>>>,
    thread: Option<JoinHandle<()>>,
}

impl LinkThread {
    /// Opens the Zenoh session and the link, and starts moving data; returns once the
    /// session is open (or failed to).
    pub fn start(mut setup: LinkSetup) -> Result<Self, LinkError> {
        setup.endpoints.check(setup.tls.as_ref())?;
        let stop = Arc::new(AtomicBool::new(false));
        let run_id = Arc::new(Mutex::new(setup.run_id.clone()));
        let (opened, started) = std::sync::mpsc::channel();
        let (thread_stop, thread_run) = (stop.clone(), run_id.clone());
        // iceoryx2 ports are not Send: the thread makes its node, link and listeners.
        let thread = std::thread::Builder::new()
            .name("link".into())
            .spawn(move || match open(&mut setup) {
                Ok(mut link) => {
                    let _ = opened.send(Ok(()));
                    serve(&mut link, &setup, &thread_run, &thread_stop);
                }
                Err(e) => {
                    let _ = opened.send(Err(e));
                }
            })
            .map_err(|e| LinkError::Setup(format!("cannot start the link thread: {e}")))?;
        let link = Self {
            stop,
            run_id,
            thread: Some(thread),
        };
        match started.recv() {
            Ok(Ok(())) => Ok(link),
            Ok(Err(e)) => Err(e),
            Err(_) => Err(LinkError::Setup("the link thread ended at start".into())),
        }
    }

    /// Tells the link which run it carries (so it wakes on the run's events).
    pub fn set_run(&self, run_id: &str) {
        *self
            .run_id
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(run_id.to_string());
    }
}

impl Drop for LinkThread {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

fn open(setup: &mut LinkSetup) -> Result<TheLink, LinkError> {
    let (node, config) = iox::link_node(&setup.node_name, setup.limits)?;
    // A joining host may start before the run listens: it tries again until its start
    // timeout (a Zenoh client's session fails at once when nobody answers).
    let deadline = Instant::now() + setup.open_within;
    let carrier = loop {
        let zenoh_config = setup.endpoints.zenoh_config(setup.tls.as_ref())?;
        match ZenohCarrier::create(zenoh_config) {
            Ok(carrier) => break carrier,
            Err(_) if Instant::now() < deadline => std::thread::sleep(RETRY),
            Err(e) => {
                return Err(LinkError::Setup(format!(
                    "cannot open a Zenoh session on {} within {:.0} s: {e}",
                    setup.endpoints.endpoint(),
                    setup.open_within.as_secs_f64()
                )))
            }
        }
    };
    let filter = std::mem::replace(&mut setup.filter, Box::new(|_| false));
    Ok(Link::new(node, Tunnel::new(carrier, &config))
        .with_filter(move |name: &ServiceName| filter(name.as_str())))
}

/// Moves data until `stop`: first without this host's event of the run (a joined host
/// does not know the run yet), then with it.
fn serve(link: &mut TheLink, setup: &LinkSetup, run_id: &Mutex<Option<String>>, stop: &AtomicBool) {
    let reactive = match link.listener() {
        Ok(l) => l,
        Err(e) => {
            tracing::error!("link: cannot listen to the carrier: {e}");
            return;
        }
    };
    let known = || {
        run_id
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    };
    let stopped = || stop.load(Ordering::Relaxed);
    let mut local = None;
    while !stopped() && local.is_none() {
        move_data(link, &reactive, None, &|| stopped() || known().is_some());
        if let Some(id) = known() {
            let node = link.node();
            let listener = iox::event_listener(node, &id, setup.wake.channel(), setup.limits);
            let readers = iox::event_notifier(node, &id, setup.wake.readers(), setup.limits);
            match (listener, readers) {
                (Ok(l), Ok(e)) => {
                    local = Some(Local {
                        wake: l,
                        readers: e,
                        services: run_services(&id, &setup.remote),
                    });
                }
                (Err(e), _) | (_, Err(e)) => tracing::debug!("link: no wake listener yet: {e}"),
            }
        }
    }
    if let Some(local) = &local {
        move_data(link, &reactive, Some(local), &stopped);
    }
}

/// This host's side of the run: the event that wakes the link, the one that wakes this
/// host's readers, and the run's services the link carries.
struct Local {
    wake: Listener<ipc::Service>,
    readers: Notifier<ipc::Service>,
    services: Vec<ServiceHash>,
}

/// The hashes of the services a link carries for `run_id` with `remote` vehicles (all
/// publish-subscribe).
fn run_services(run_id: &str, remote: &[u32]) -> Vec<ServiceHash> {
    type Hasher = <ipc::Service as iceoryx2::service::Service>::ServiceNameHasher;
    names::linked_services(run_id, remote.iter().copied())
        .into_iter()
        .filter_map(|name| {
            let name = ServiceName::new(&name).ok()?;
            Some(ServiceHash::new::<Hasher>(
                &name,
                MessagingPattern::PublishSubscribe,
            ))
        })
        .collect()
}

/// Discovers and propagates, woken by the carrier, by `local` or by the interval,
/// until `until`.
fn move_data(
    link: &mut TheLink,
    reactive: &Listener<WakeService>,
    local: Option<&Local>,
    until: &dyn Fn() -> bool,
) {
    let waitset = match WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
    {
        Ok(w) => w,
        Err(e) => {
            tracing::error!("link: cannot create its wait set: {e:?}");
            std::thread::sleep(INTERVAL);
            return;
        }
    };
    let _carrier = waitset.attach_notification(reactive);
    let _local = local.map(|l| waitset.attach_notification(&l.wake));
    let mut discovered = Instant::now() - DISCOVERY;
    let mut woken = false;
    while !until() {
        // A woken pass looks once more before it waits (iox::take_notifications).
        if !woken {
            let _ =
                waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, INTERVAL);
        }
        let carried = iox::take_notifications(reactive);
        let wanted = local.is_some_and(|l| iox::take_notifications(&l.wake));
        woken = carried || wanted;
        // Whether the run's services are all bridged is asked only when a look is due.
        let since = discovered.elapsed();
        let settled =
            || local.is_some_and(|l| l.services.iter().all(|hash| link.bridges().contains(hash)));
        if since >= DISCOVERY_SETTLED || (since >= DISCOVERY && !settled()) {
            discovered = Instant::now();
            if let Err(e) = link.discover() {
                tracing::debug!("link: discovery: {e}");
            }
        }
        if let Err(e) = link.propagate() {
            tracing::debug!("link: propagation: {e}");
        }
        if let Some(l) = local.filter(|_| carried) {
            let _ = l.readers.notify();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::service::port_factory::PortFactory;

    #[test]
    fn the_run_services_hash_as_iceoryx2_hashes_the_services_it_opens() {
        let run = "hashes-01kd2ta0000000000003favfqf";
        let node = iox::node("platoon-link-hash-test").unwrap();
        let names = names::linked_services(run, [5, 6]);
        let hashes = run_services(run, &[5, 6]);
        assert_eq!(hashes.len(), names.len());
        for (name, hash) in names.iter().zip(&hashes) {
            let builder = node.service_builder(&ServiceName::new(name).unwrap());
            let opened = *builder
                .publish_subscribe::<u64>()
                .open_or_create()
                .unwrap()
                .service_hash();
            assert_eq!(&opened, hash, "{name}");
        }
    }
}
