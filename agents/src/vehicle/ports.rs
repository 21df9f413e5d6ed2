//! The vehicle agent's ends of the run's services.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use platoon_wire::agent_to_broker::CommandMsg;
use platoon_wire::broker_to_agent::{HandoverMsg, TickMsg};
use platoon_wire::iox::{self, DeadNodeCleanup, RunLimits, RunServices, VehicleServices};
use platoon_wire::names;

use super::error::AgentError;

/// Every port a vehicle agent holds.
pub struct VehiclePorts {
    /// The vehicle's node, held for the run: the clock watches it in the node registry.
    _node: Node<ipc::Service>,
    ticks: Subscriber<ipc::Service, TickMsg, ()>,
    /// Wake-ups from the clock.
    pub tick_listener: Listener<ipc::Service>,
    handovers: Subscriber<ipc::Service, HandoverMsg, ()>,
    commands: Publisher<ipc::Service, CommandMsg, ()>,
    wake_clock: Notifier<ipc::Service>,
    id: u32,
}

impl VehiclePorts {
    /// Creates vehicle `id`'s node and opens its ports on run `run_id`'s services (its
    /// own, and the shared ones of a run of `vehicles` vehicles).
    pub fn open(run_id: &str, id: u32, limits: RunLimits) -> Result<Self, AgentError> {
        let node = iox::node_with(&names::vehicle_node(run_id, id), DeadNodeCleanup::Never)?;
        let s = RunServices::open(&node, run_id, limits)?;
        let own = VehicleServices::open(&node, run_id, id, limits)?;
        Ok(Self {
            ticks: iox::subscriber(&own.tick, "tick subscriber")?,
            tick_listener: iox::listener(&s.tick_event, "tick listener")?,
            handovers: iox::subscriber(&own.handover, "hand-over subscriber")?,
            commands: iox::publisher(&s.command, "command publisher")?,
            wake_clock: iox::notifier(&s.command_event, "clock notifier")?,
            _node: node,
            id,
        })
    }

    /// Sends `msg` to the clock and wakes it.
    pub fn send(&self, msg: CommandMsg) -> Result<(), AgentError> {
        iox::send(&self.commands, msg, "command publisher")?;
        self.wake_clock
            .notify_with_custom_event_id(EventId::new(self.id as usize))
            .map_err(iox::failed("clock notifier"))?;
        Ok(())
    }

    /// The newest tick waiting (older ones are stale and dropped).
    pub fn newest_tick(&self) -> Result<Option<Sample<ipc::Service, TickMsg, ()>>, AgentError> {
        let mut newest: Option<Sample<ipc::Service, TickMsg, ()>> = None;
        while let Some(sample) = self
            .ticks
            .receive()
            .map_err(iox::failed("tick subscriber"))?
        {
            if newest.as_ref().is_none_or(|n| sample.tick >= n.tick) {
                newest = Some(sample);
            }
        }
        Ok(newest)
    }

    /// Whether a shutdown tick is waiting.
    pub fn shutdown_waiting(&self) -> Result<bool, AgentError> {
        while let Some(sample) = self
            .ticks
            .receive()
            .map_err(iox::failed("tick subscriber"))?
        {
            if sample.shutdown != 0 {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// The hand-over addressed to this vehicle's `incarnation`, if one is waiting.
    pub fn handover(&self, incarnation: u64) -> Result<Option<HandoverMsg>, AgentError> {
        while let Some(sample) = self
            .handovers
            .receive()
            .map_err(iox::failed("hand-over subscriber"))?
        {
            // Lengths first: cloning a vector with a forged length would panic.
            if sample.vehicle == self.id
                && sample.incarnation == incarnation
                && sample.state.check_lengths().is_ok()
            {
                return Ok(Some(sample.payload().clone()));
            }
        }
        Ok(None)
    }
}
