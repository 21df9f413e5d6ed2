//! Attaching to one run, read-only, and telling when it is over.
//!
//! A monitor opens the run's telemetry services with `open()`, never `open_or_create()`:
//! creating them would make a monitor started early (or late) the owner of a run's
//! service, with a lifetime and QoS of its own choosing. It sets no QoS requirement (on
//! open, QoS values are minimum requirements), so whatever `platoon_wire::iox` created
//! is accepted. It holds one subscriber and one listener, never a publisher or a
//! notifier: nothing the clock agent or a vehicle waits on changes when a monitor comes
//! or goes, and the telemetry service's safe overflow means a slow monitor only loses
//! its own oldest samples.
//!
//! The end of a run is seen in three ways, whichever comes first: a sample marked
//! `finished`; the clock agent's publisher gone (or, equally, no process but this
//! monitor attached to the service any more: the service then lives on only because the
//! monitor holds it); or every publisher's node dead, which is the clock agent dying
//! rather than ending the run.

use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use platoon_wire::iox::{Event, PubSub};
use platoon_wire::names::{self, Channel};
use platoon_wire::telemetry::TelemetryMsg;

use super::snapshot::{Snapshot, TickFilter};
use super::MonitorError;

/// How often a missing telemetry event service is looked for again.
const LISTEN_RETRY: Duration = Duration::from_millis(500);
/// The longest sleep between polls while there is no event service to wait on.
const POLL_WITHOUT_EVENT: Duration = Duration::from_millis(10);
/// Most samples taken in one drain (the subscriber buffer is far smaller).
const MAX_DRAIN: usize = 64;

/// What the run's telemetry service says about the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Liveness {
    /// The clock agent is (or may yet be) publishing.
    Running,
    /// The run is over: its publisher left, or nobody but this monitor is attached.
    Ended,
    /// Every publisher's process died without detaching: the clock agent died.
    ClockDied,
}

fn service_name(run_id: &str, channel: Channel) -> Result<ServiceName, MonitorError> {
    let name = names::service(run_id, channel);
    ServiceName::new(&name).map_err(|e| MonitorError::Iox(format!("service name {name}: {e:?}")))
}

fn iox_error(run_id: &str, what: &str, e: impl std::fmt::Debug) -> MonitorError {
    MonitorError::Iox(format!("run {run_id}: {what}: {e:?}"))
}

/// The telemetry event service of `run_id`, if it exists yet.
fn open_event(node: &Node<ipc::Service>, run_id: &str) -> Result<Option<Event>, MonitorError> {
    let name = service_name(run_id, Channel::TelemetryEvent)?;
    match node.service_builder(&name).event().open() {
        Ok(event) => Ok(Some(event)),
        Err(
            EventOpenError::DoesNotExist
            | EventOpenError::IsMarkedForDestruction
            | EventOpenError::Interrupt,
        ) => Ok(None),
        Err(e) => Err(iox_error(run_id, "opening the telemetry event", e)),
    }
}

/// A monitor's ports on one run: a telemetry subscriber and, once the event service
/// exists, a listener that wakes it when the clock agent publishes.
pub(crate) struct Attachment {
    // Ports first: fields drop in order, and ports must go before their services.
    subscriber: Subscriber<ipc::Service, TelemetryMsg, ()>,
    listener: Option<Listener<ipc::Service>>,
    event: Option<Event>,
    telemetry: PubSub<TelemetryMsg>,
    run_id: String,
    next_listen_try: Instant,
    saw_publisher: bool,
}

impl Attachment {
    /// Attaches to run `run_id`; `None` while (or once) its telemetry service does not exist.
    pub fn open(node: &Node<ipc::Service>, run_id: &str) -> Result<Option<Self>, MonitorError> {
        let name = service_name(run_id, Channel::Telemetry)?;
        let telemetry = match node
            .service_builder(&name)
            .publish_subscribe::<TelemetryMsg>()
            .open()
        {
            Ok(telemetry) => telemetry,
            Err(
                PublishSubscribeOpenError::DoesNotExist
                | PublishSubscribeOpenError::IsMarkedForDestruction
                | PublishSubscribeOpenError::Interrupt,
            ) => return Ok(None),
            Err(e) => return Err(iox_error(run_id, "opening the telemetry", e)),
        };
        let subscriber = telemetry
            .subscriber_builder()
            .create()
            .map_err(|e| iox_error(run_id, "subscribing to the telemetry", e))?;
        let mut attachment = Self {
            subscriber,
            listener: None,
            event: None,
            telemetry,
            run_id: run_id.to_string(),
            next_listen_try: Instant::now(),
            saw_publisher: false,
        };
        attachment.listen(node)?;
        Ok(Some(attachment))
    }

    /// Creates the listener if the event service exists by now.
    fn listen(&mut self, node: &Node<ipc::Service>) -> Result<(), MonitorError> {
        if self.listener.is_some() || Instant::now() < self.next_listen_try {
            return Ok(());
        }
        self.next_listen_try = Instant::now() + LISTEN_RETRY;
        if self.event.is_none() {
            self.event = open_event(node, &self.run_id)?;
        }
        if let Some(event) = &self.event {
            let listener = event
                .listener_builder()
                .create()
                .map_err(|e| iox_error(&self.run_id, "listening to the telemetry event", e))?;
            self.listener = Some(listener);
        }
        Ok(())
    }

    /// Waits until the clock agent signals a new sample or `timeout` passes (or a signal
    /// arrives: the caller checks for termination after every wait).
    pub fn wait(
        &mut self,
        node: &Node<ipc::Service>,
        timeout: Duration,
    ) -> Result<(), MonitorError> {
        self.listen(node)?;
        match &self.listener {
            Some(listener) => {
                // An interrupted or failed wait only ends the wait early; the subscriber is
                // drained either way, so nothing is lost by ignoring the error, and a
                // short sleep keeps a persistent failure from spinning.
                if listener.timed_wait(|_| {}, timeout).is_err() {
                    std::thread::sleep(POLL_WITHOUT_EVENT.min(timeout));
                }
            }
            None => std::thread::sleep(POLL_WITHOUT_EVENT.min(timeout)),
        }
        Ok(())
    }

    /// Takes every waiting sample, copies the ones `filter` passes (and that carry
    /// vehicles) into `out`, oldest first; returns whether any sample marked the run
    /// finished.
    pub fn drain(
        &self,
        filter: &mut TickFilter,
        out: &mut Vec<Snapshot>,
    ) -> Result<bool, MonitorError> {
        let mut finished = false;
        for _ in 0..MAX_DRAIN {
            let sample = match self.subscriber.receive() {
                Ok(Some(sample)) => sample,
                Ok(None) => break,
                Err(e) => return Err(iox_error(&self.run_id, "receiving telemetry", e)),
            };
            let snap = Snapshot::from_msg(&self.run_id, &sample)?;
            drop(sample);
            finished |= snap.finished;
            if !snap.vehicles.is_empty() && filter.accept(snap.tick) {
                out.push(snap);
            }
        }
        Ok(finished)
    }

    /// Whether the run is still going, judged from the telemetry service's publishers and
    /// nodes; `me` is this monitor's node, which does not count.
    pub fn liveness(&mut self, me: &UniqueNodeId) -> Liveness {
        let mut publishers: Vec<UniqueNodeId> = Vec::new();
        self.telemetry.dynamic_config().list_publishers(|p| {
            publishers.push(p.node_id);
            CallbackProgression::Continue
        });
        self.saw_publisher |= !publishers.is_empty();
        let mut others = false;
        let mut live_publisher = false;
        let listed = self.telemetry.nodes(|state| {
            let id = *state.node_id();
            // Only a node known to be dead counts as gone (inaccessible ones may live).
            if id != *me && !matches!(state, NodeState::Dead(_)) {
                others = true;
                live_publisher |= publishers.contains(&id);
            }
            CallbackProgression::Continue
        });
        if listed.is_err() {
            return Liveness::Running;
        }
        if !publishers.is_empty() && !live_publisher {
            Liveness::ClockDied
        } else if !others || (self.saw_publisher && publishers.is_empty()) {
            Liveness::Ended
        } else {
            Liveness::Running
        }
    }
}
