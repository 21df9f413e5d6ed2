//! Finding live runs: a run is live while its telemetry service exists and some process
//! is still attached to it.
//!
//! Every service name carries its run id (`platoon/<run>/telemetry`, see
//! `platoon_wire::names`), so listing the services of the project's iceoryx2 prefix is
//! all a monitor needs: there is no registry to keep up to date, and a monitor started
//! from another terminal finds runs it knows nothing about. Listing reads only the
//! services' static and dynamic configs; it opens nothing and so cannot disturb a run.
//! A telemetry service whose every node is dead (a run killed without clean-up) is not
//! live: attaching to it would only wait for ticks that never come.

use iceoryx2::prelude::*;
use platoon_wire::{iox, names};

use super::MonitorError;

/// The run ids among `services`, each given as its name and whether a node attached
/// to it is still alive: sorted, each once, runs without a live node left out.
pub(crate) fn runs_of<'a>(services: impl IntoIterator<Item = (&'a str, bool)>) -> Vec<String> {
    let mut runs: Vec<String> = services
        .into_iter()
        .filter(|&(_, alive)| alive)
        .filter_map(|(name, _)| names::run_of_telemetry(name))
        .map(str::to_string)
        .collect();
    runs.sort();
    runs.dedup();
    runs
}

/// Whether a service's nodes include one that is not known to be dead.
fn has_live_node(details: &ServiceDetails<ipc::Service>) -> bool {
    details.dynamic_details.as_ref().is_some_and(|d| {
        d.nodes
            .iter()
            .any(|node| !matches!(node, NodeState::Dead(_)))
    })
}

/// The ids of the live runs, sorted: every run with a telemetry service that a live
/// process is attached to.
pub fn live_runs() -> Result<Vec<String>, MonitorError> {
    let mut found: Vec<(String, bool)> = Vec::new();
    ipc::Service::list(&iox::config(), |details| {
        let name = details.static_details.name().as_str().to_string();
        if names::run_of_telemetry(&name).is_some() {
            let alive = has_live_node(&details);
            found.push((name, alive));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| MonitorError::Iox(format!("listing the services: {e:?}")))?;
    Ok(runs_of(found.iter().map(|(n, a)| (n.as_str(), *a))))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_the_live_telemetry_services_sorted_and_once_each() {
        let services = [
            ("platoon/c3-b/telemetry", true),
            ("platoon/c3-b/tick", true),
            ("platoon/c3-b/telemetry-event", true),
            ("platoon/a-1/telemetry", true),
            ("platoon/a-1/telemetry", true),
            ("platoon/dead-run/telemetry", false),
            ("platoon/Upper/telemetry", true),
            ("platoon/x/y/telemetry", true),
            ("other/c9/telemetry", true),
            ("platoon/telemetry", true),
            ("", true),
        ];
        assert_eq!(runs_of(services), ["a-1", "c3-b"]);
    }

    #[test]
    fn no_services_no_runs() {
        assert!(runs_of([]).is_empty());
        assert!(runs_of([("platoon/r/command", true)]).is_empty());
    }
}
