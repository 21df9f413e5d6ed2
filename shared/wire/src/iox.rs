//! iceoryx2 set-up shared by every process of a run: the config and every service with
//! every QoS value spelled out.
//!
//! The config is built in code (never looked up from the working directory), and all
//! processes open services with the same QoS through these functions, so a service can
//! be created by whichever process comes first. iceoryx2's defaults (8 subscribers,
//! 2 publishers, 20 nodes) are too small for a platoon; the limits here are sized from
//! the run's number of vehicles ([`RunLimits`]): room for each vehicle, a restart of
//! each, and [`MAX_MONITORS`] monitors.
//!
//! Why the tick and the hand-over are one service per vehicle: a publisher's data
//! segment holds, up front, a sample for every slot every subscriber may hold
//! (subscribers x (buffer + borrowed)). One tick for the whole platoon (one entry per
//! vehicle) read by every vehicle would make that segment grow with the square of the
//! platoon (20 MB at 64 vehicles, 330 MB at 256), mapped and locked by every process.
//! Per vehicle, each segment holds a few samples of one entry, mapped by two processes.

use iceoryx2::config::Config;
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe as ps_factory};

use crate::agent_to_broker::CommandMsg;
use crate::broker_to_agent::{HandoverMsg, TickMsg};
use crate::link::{ClockMsg, HostMsg};
use crate::names::{self, Channel, VehicleChannel};
use crate::private;
use crate::telemetry::TelemetryMsg;

/// Most monitors attached to one run at once.
pub const MAX_MONITORS: usize = 16;
/// Port slots per vehicle: its process and one restarted process whose predecessor's
/// slots are not cleaned up yet.
const SLOTS_PER_VEHICLE: usize = 2;
/// Nodes beyond the vehicles' and monitors' (the clock agent, the launcher, slack).
const OTHER_NODES: usize = 8;
/// Nodes on one vehicle's own services: the clock agent, the vehicle's process and one
/// restarted process, and slack.
const NODES_PER_VEHICLE_SERVICE: usize = 4;

/// Port slots on every service for links to other hosts: the link's own, and a spare.
const LINK_PORTS: usize = 2;

/// The limits of a run's shared services, from its number of vehicles. Every process
/// of a run computes the same limits from the same config.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RunLimits {
    vehicles: usize,
    linked: bool,
}

impl RunLimits {
    /// The limits of a run of `vehicles` vehicles (at least 1) on one host.
    pub fn new(vehicles: usize) -> Self {
        Self {
            vehicles: vehicles.max(1),
            linked: false,
        }
    }

    /// The limits of a run of `vehicles` vehicles spread over hosts by a link.
    ///
    /// A link mirrors a remote service with its host's default QoS (the defaults of the
    /// iceoryx2 config, [`link_defaults`]), and whichever of the link or a vehicle
    /// opens a service first creates it; the other's QoS must then be compatible. So in
    /// a linked run every service the link carries has the same QoS, those defaults:
    /// the largest each of them needs, and room for the link's own ports.
    pub fn linked(vehicles: usize) -> Self {
        Self {
            linked: true,
            ..Self::new(vehicles)
        }
    }

    /// Whether the run spans hosts.
    pub fn is_linked(self) -> bool {
        self.linked
    }

    /// The one pub-sub QoS of every linked service.
    fn linked_pub_sub(self) -> PubSubQos {
        PubSubQos {
            publishers: self.agent_ports() + LINK_PORTS,
            subscribers: SLOTS_PER_VEHICLE + LINK_PORTS,
            buffer: 8,
            history: 0,
            nodes: self.nodes() + LINK_PORTS,
        }
    }

    /// The one event QoS of every linked service: (notifiers, listeners).
    fn linked_event(self) -> (usize, usize) {
        (
            self.agent_ports() + LINK_PORTS,
            self.agent_ports() + 2 * LINK_PORTS,
        )
    }

    /// Ports on a shared service that vehicles may hold at once.
    fn agent_ports(self) -> usize {
        self.vehicles * SLOTS_PER_VEHICLE
    }

    /// Nodes that may open a shared service.
    fn nodes(self) -> usize {
        let link = if self.linked { LINK_PORTS } else { 0 };
        self.agent_ports() + MAX_MONITORS + OTHER_NODES + link
    }
}

/// Sets `config`'s service defaults to the QoS of the services of a linked run of
/// `limits`: a link creates its mirrors with these, so they equal the services the
/// vehicles open ([`RunLimits::linked`]).
pub fn link_defaults(config: &mut Config, limits: RunLimits) {
    let ps = limits.linked_pub_sub();
    let d = &mut config.defaults.publish_subscribe;
    d.max_publishers = ps.publishers;
    d.max_subscribers = ps.subscribers;
    d.max_nodes = ps.nodes;
    d.subscriber_max_buffer_size = ps.buffer;
    d.subscriber_max_borrowed_samples = BORROWED;
    d.publisher_history_size = ps.history;
    d.enable_safe_overflow = true;
    let (notifiers, listeners) = limits.linked_event();
    let e = &mut config.defaults.event;
    e.max_notifiers = notifiers;
    e.max_listeners = listeners;
    e.max_nodes = limits.nodes();
    e.event_id_max_value = limits.vehicles;
    e.deadline = None;
    e.notifier_created_event = None;
    e.notifier_dropped_event = None;
    e.notifier_dead_event = None;
}

/// Samples a subscriber may hold at once, on every service.
const BORROWED: usize = 2;

/// A failure to set up iceoryx2, with what was being set up.
#[derive(Debug, thiserror::Error)]
#[error("iceoryx2: {what}: {detail}")]
pub struct IoxError {
    /// What was being set up.
    pub what: String,
    /// iceoryx2's description.
    pub detail: String,
}

fn fail(what: impl Into<String>) -> impl FnOnce(String) -> IoxError {
    let what = what.into();
    move |detail| IoxError { what, detail }
}

/// Turns an iceoryx2 error into an [`IoxError`] naming what failed
/// (`map_err(failed("tick publisher"))`).
pub fn failed<E: std::fmt::Debug>(what: &'static str) -> impl Fn(E) -> IoxError {
    move |err| IoxError {
        what: what.to_string(),
        detail: format!("{err:?}"),
    }
}

/// The project's iceoryx2 config: this user's prefix and root folder
/// ([`names::iox_prefix`], [`names::iox_root`]), defaults otherwise.
pub fn config() -> Config {
    let mut config = Config::default();
    // Both are short ASCII (a number inside fixed text), well within iceoryx2's limits.
    config.global.prefix = FileName::new(names::iox_prefix().as_bytes()).expect("a valid prefix");
    config
        .global
        .set_root_path(&Path::new(names::iox_root().as_bytes()).expect("a valid root path"));
    config
}

/// Who removes the resources of dead nodes when a node comes and goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeadNodeCleanup {
    /// This node, when it is created, when it opens a service and when it is dropped
    /// (iceoryx2's default): the clock agent, the launcher, monitors.
    OnCreateAndDrop,
    /// Not this node, nor the services it opens. Each cleanup reads the state of every
    /// node of the machine (or of the service), a file read and parse per node, so a
    /// vehicle doing it at start, at each service it opens and at exit made a platoon's
    /// start and end quadratic in its size; the clock agent cleans up after a vehicle
    /// that died, and the launcher after the whole run.
    Never,
}

/// A node named `name` with iceoryx2's signal handling off: the launcher owns signals.
///
/// Before the node exists, this user's root folder is made (or found) private and the
/// management segment checked; after, the segment is made 0600 ([`private`]).
/// iceoryx2's own log is set to errors only (its warnings about cleaning up after a dead
/// process are expected events here); `IOX2_LOG_LEVEL` overrides that.
pub fn node(name: &str) -> Result<Node<ipc::Service>, IoxError> {
    node_with(name, DeadNodeCleanup::OnCreateAndDrop)
}

/// A node named `name`, as [`node`], with the given dead-node `cleanup`.
pub fn node_with(name: &str, cleanup: DeadNodeCleanup) -> Result<Node<ipc::Service>, IoxError> {
    let mut config = config();
    let clean = cleanup == DeadNodeCleanup::OnCreateAndDrop;
    config.global.node.cleanup_dead_nodes_on_creation = clean;
    config.global.node.cleanup_dead_nodes_on_destruction = clean;
    config.global.service.cleanup_dead_nodes_on_open = clean;
    node_of(name, &config)
}

/// A node named `name` on `config`, signal handling off, this user's folder and
/// management segment made private around it.
fn node_of(name: &str, config: &Config) -> Result<Node<ipc::Service>, IoxError> {
    set_log_level_from_env_or(LogLevel::Error);
    private::prepare()?;
    let node_name = NodeName::new(name).map_err(|e| IoxError {
        what: format!("node name {name}"),
        detail: format!("{e:?}"),
    })?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| IoxError {
            what: format!("node {name}"),
            detail: format!("{e:?}"),
        })?;
    private::restrict_management_segment();
    Ok(node)
}

/// The node of a link between hosts for a run of `limits`, and the config it was made
/// with: this domain's config with [`link_defaults`] (the link creates its mirrors
/// with the config's defaults). Signal handling off, dead nodes cleaned up as by
/// [`node`].
pub fn link_node(name: &str, limits: RunLimits) -> Result<(Node<ipc::Service>, Config), IoxError> {
    let mut config = config();
    link_defaults(&mut config, limits);
    Ok((node_of(name, &config)?, config))
}

/// A listener on run `run_id`'s event service `channel`, opened (or created) with the
/// QoS of `limits`: how a link wakes when this host's side of the run has news.
pub fn event_listener(
    node: &Node<ipc::Service>,
    run_id: &str,
    channel: Channel,
    limits: RunLimits,
) -> Result<Listener<ipc::Service>, IoxError> {
    listener(
        &linked_event(node, run_id, channel, limits)?,
        "link wake listener",
    )
}

/// A notifier on run `run_id`'s event service `channel`, opened (or created) with the
/// QoS of `limits`.
pub fn event_notifier(
    node: &Node<ipc::Service>,
    run_id: &str,
    channel: Channel,
    limits: RunLimits,
) -> Result<Notifier<ipc::Service>, IoxError> {
    notifier(
        &linked_event(node, run_id, channel, limits)?,
        "link notifier",
    )
}

/// Takes every pending notification of `listener`; whether there was any.
///
/// Call it after every wait of a wait set, and when it returns true, call it again
/// before the next wait. A wait set waits on the listener's socket, and a look that races
/// a notification can leave the listener marked "notified" with its socket drained
/// (iceoryx2 0.10): the next notification then writes nothing the wait set could see,
/// and the waiter sleeps through it until its timeout. The next look clears the mark, and
/// a look that finds nothing cannot leave it behind.
pub fn take_notifications<S: iceoryx2::service::Service>(listener: &Listener<S>) -> bool {
    let mut any = false;
    let _ = listener.try_wait(|_| any = true);
    any
}

/// Run `run_id`'s event service `channel`, with the linked QoS of `limits`.
fn linked_event(
    node: &Node<ipc::Service>,
    run_id: &str,
    channel: Channel,
    limits: RunLimits,
) -> Result<Event, IoxError> {
    event(node, run_id, channel, limits.linked_event(), limits)
}

fn service_name(run_id: &str, channel: Channel) -> Result<ServiceName, IoxError> {
    let name = names::service(run_id, channel);
    ServiceName::new(&name).map_err(|e| IoxError {
        what: format!("service name {name}"),
        detail: format!("{e:?}"),
    })
}

/// The QoS of a service the link carries in a run of `limits`: `own` on one host, the
/// one linked QoS across hosts.
fn linked_or(limits: RunLimits, own: PubSubQos) -> PubSubQos {
    if limits.linked {
        limits.linked_pub_sub()
    } else {
        own
    }
}

/// Pub-sub port factory of payload `T`.
pub type PubSub<T> = ps_factory::PortFactory<ipc::Service, T, ()>;
/// Event port factory.
pub type Event = event_factory::PortFactory<ipc::Service>;

/// Limits of one pub-sub service.
struct PubSubQos {
    publishers: usize,
    subscribers: usize,
    buffer: usize,
    history: usize,

    nodes: usize,
}

fn pub_sub<T: std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
    qos: &PubSubQos,
) -> Result<PubSub<T>, IoxError> {
    let service = ServiceName::new(name).map_err(|e| IoxError {
        what: format!("service name {name}"),
        detail: format!("{e:?}"),
    })?;
    node.service_builder(&service)
        .publish_subscribe::<T>()
        .max_publishers(qos.publishers)
        .max_subscribers(qos.subscribers)
        .max_nodes(qos.nodes)
        .subscriber_max_buffer_size(qos.buffer)
        .subscriber_max_borrowed_samples(BORROWED)
        .history_size(qos.history)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| format!("{e:?}"))
        .map_err(fail(name))
}

fn event(
    node: &Node<ipc::Service>,
    run_id: &str,
    channel: Channel,
    (notifiers, listeners): (usize, usize),
    limits: RunLimits,
) -> Result<Event, IoxError> {
    let name = service_name(run_id, channel)?;
    let (notifiers, listeners) = if limits.linked && channel != Channel::TelemetryEvent {
        limits.linked_event()
    } else {
        (notifiers, listeners)
    };
    node.service_builder(&name)
        .event()
        .max_notifiers(notifiers)
        .max_listeners(listeners)
        .max_nodes(limits.nodes())
        .event_id_max_value(limits.vehicles)
        .disable_deadline()
        .disable_notifier_created_event()
        .disable_notifier_dropped_event()
        .disable_notifier_dead_event()
        .open_or_create()
        .map_err(|e| format!("{e:?}"))
        .map_err(fail(names::service(run_id, channel)))
}

/// A publisher on `service`; `what` names it in errors.
pub fn publisher<T: std::fmt::Debug + ZeroCopySend>(
    service: &PubSub<T>,
    what: &'static str,
) -> Result<Publisher<ipc::Service, T, ()>, IoxError> {
    service.publisher_builder().create().map_err(failed(what))
}

/// A subscriber on `service`; `what` names it in errors.
pub fn subscriber<T: std::fmt::Debug + ZeroCopySend>(
    service: &PubSub<T>,
    what: &'static str,
) -> Result<Subscriber<ipc::Service, T, ()>, IoxError> {
    service.subscriber_builder().create().map_err(failed(what))
}

/// A notifier on `service`; `what` names it in errors.
pub fn notifier(service: &Event, what: &'static str) -> Result<Notifier<ipc::Service>, IoxError> {
    service.notifier_builder().create().map_err(failed(what))
}

/// A listener on `service`; `what` names it in errors.
pub fn listener(service: &Event, what: &'static str) -> Result<Listener<ipc::Service>, IoxError> {
    service.listener_builder().create().map_err(failed(what))
}

/// Sends `msg` on `publisher` (a loan, a copy into shared memory, a send); `what` names
/// the port in errors.
pub fn send<T: std::fmt::Debug + ZeroCopySend>(
    publisher: &Publisher<ipc::Service, T, ()>,
    msg: T,
    what: &'static str,
) -> Result<(), IoxError> {
    let sample = publisher.loan_uninit().map_err(failed(what))?;
    sample.write_payload(msg).send().map_err(failed(what))?;
    Ok(())
}

/// The services of a run that every vehicle shares, opened (or created) with the
/// project's QoS.
pub struct RunServices {
    /// Wakes vehicles.
    pub tick_event: Event,
    /// Vehicles -> clock commands.
    pub command: PubSub<CommandMsg>,
    /// Wakes the clock.
    pub command_event: Event,
    /// Clock -> monitors.
    pub telemetry: PubSub<TelemetryMsg>,
    /// Wakes monitors.
    pub telemetry_event: Event,
}

impl RunServices {
    /// Opens the shared services of run `run_id` on `node`, with the QoS of `limits`.
    pub fn open(
        node: &Node<ipc::Service>,
        run_id: &str,
        limits: RunLimits,
    ) -> Result<Self, IoxError> {
        let agent_ports = limits.agent_ports();
        let command_qos = PubSubQos {
            publishers: agent_ports,
            subscribers: 2,
            buffer: 8,
            history: 0,
            nodes: limits.nodes(),
        };
        let telemetry_qos = PubSubQos {
            publishers: 2,
            subscribers: MAX_MONITORS,
            buffer: 2,
            history: 1,
            nodes: limits.nodes(),
        };
        // Telemetry never crosses a link: monitors attach on the clock agent's host.
        let command_qos = linked_or(limits, command_qos);
        let name = |channel| names::service(run_id, channel);
        Ok(Self {
            tick_event: event(node, run_id, Channel::TickEvent, (2, agent_ports), limits)?,
            command: pub_sub(node, &name(Channel::Command), &command_qos)?,
            command_event: event(
                node,
                run_id,
                Channel::CommandEvent,
                (agent_ports, 2),
                limits,
            )?,
            telemetry: pub_sub(node, &name(Channel::Telemetry), &telemetry_qos)?,
            telemetry_event: event(
                node,
                run_id,
                Channel::TelemetryEvent,
                (2, MAX_MONITORS),
                limits,
            )?,
        })
    }
}

/// The services of one vehicle of a run: its tick and its hand-over. The clock agent
/// opens every vehicle's, a vehicle only its own.
pub struct VehicleServices {
    /// Clock -> vehicle: its part of each tick.
    pub tick: PubSub<TickMsg>,
    /// Clock -> restarted vehicle: the state it resumes from.
    pub handover: PubSub<HandoverMsg>,
}

impl VehicleServices {
    /// Opens vehicle `id`'s services of run `run_id` of `limits` on `node`.
    pub fn open(
        node: &Node<ipc::Service>,
        run_id: &str,
        id: u32,
        limits: RunLimits,
    ) -> Result<Self, IoxError> {
        let qos = |buffer| {
            linked_or(
                limits,
                PubSubQos {
                    publishers: 1,
                    subscribers: SLOTS_PER_VEHICLE,
                    buffer,
                    history: 0,
                    nodes: NODES_PER_VEHICLE_SERVICE,
                },
            )
        };
        let name = |channel| names::vehicle_service(run_id, id, channel);
        Ok(Self {
            tick: pub_sub(node, &name(VehicleChannel::Tick), &qos(2))?,
            handover: pub_sub(node, &name(VehicleChannel::Handover), &qos(4))?,
        })
    }
}

/// The services through which joining hosts and the clock agent of a linked run speak
/// ([`crate::link`]).
pub struct LinkServices {
    /// Hosts -> clock.
    pub host_to_clock: PubSub<HostMsg>,
    /// Clock -> hosts.
    pub clock_to_host: PubSub<ClockMsg>,
}

impl LinkServices {
    /// Opens the link services of run `run_id` of `limits` (a linked run) on `node`.
    pub fn open(
        node: &Node<ipc::Service>,
        run_id: &str,
        limits: RunLimits,
    ) -> Result<Self, IoxError> {
        let qos = || limits.linked_pub_sub();
        let name = |channel| names::service(run_id, channel);
        Ok(Self {
            host_to_clock: pub_sub(node, &name(Channel::HostToClock), &qos())?,
            clock_to_host: pub_sub(node, &name(Channel::ClockToHost), &qos())?,
        })
    }
}
