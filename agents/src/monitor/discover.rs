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
//!
//! Several runs may be live at once (two terminals, two users). Each run's clock agent
//! is a node of its telemetry service, and iceoryx2 records the node's process id; the
//! process's entry in `/proc` gives its owner and start time. A monitor without `--run`
//! takes the newest run of its own user; `--run` takes a run id or a run's name (the id
//! without its last `-xxxxxxxx`, as `platoon run --name NAME` makes it), the newest of
//! that name when there are several.

use iceoryx2::node::NodeView;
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

/// A live run and what `/proc` says of its clock agent's process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LiveRun {
    /// The run id.
    pub id: String,
    /// The clock agent's user id, when its process could be read.
    pub uid: Option<u32>,
    /// The clock agent's start, in clock ticks since boot (`/proc/PID/stat`), when known.
    pub started: Option<u64>,
}

impl LiveRun {
    /// The run's name ([`names::run_name`]).
    pub fn name(&self) -> &str {
        names::run_name(&self.id)
    }
}

/// The run a monitor takes among `runs`: `wanted` as an id, else the newest of that
/// name; without `wanted`, the newest of user `uid` (of anyone when no owner is known).
pub(crate) fn choose<'a>(
    runs: &'a [LiveRun],
    wanted: Option<&str>,
    uid: u32,
) -> Option<&'a LiveRun> {
    let newest = |it: &mut dyn Iterator<Item = &'a LiveRun>| it.max_by_key(|r| (r.started, &r.id));
    match wanted {
        Some(w) => runs
            .iter()
            .find(|r| r.id == w)
            .or_else(|| newest(&mut runs.iter().filter(|r| r.name() == w))),
        None => newest(&mut runs.iter().filter(|r| r.uid == Some(uid)))
            .or_else(|| newest(&mut runs.iter().filter(|r| r.uid.is_none()))),
    }
}

/// The owner and start time of process `pid` from `/proc`.
fn process_facts(pid: i32) -> (Option<u32>, Option<u64>) {
    use std::os::unix::fs::MetadataExt;
    let uid = std::fs::metadata(format!("/proc/{pid}"))
        .ok()
        .map(|m| m.uid());
    // Field 22 of stat; the command name (field 2) may hold spaces, so count after ')'.
    let started = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|stat| {
            let rest = stat.rsplit_once(')')?.1;
            rest.split_whitespace().nth(19)?.parse().ok()
        });
    (uid, started)
}

/// The clock agent's process id among the live nodes of run `run`'s telemetry service.
fn clock_pid(details: &ServiceDetails<ipc::Service>, run: &str) -> Option<i32> {
    let clock = names::clock_node(run);
    details
        .dynamic_details
        .as_ref()?
        .nodes
        .iter()
        .find_map(|node| match node {
            NodeState::Alive(view) => view
                .details()
                .as_ref()
                .filter(|d| d.name().as_str() == clock)
                .map(|d| d.process_id().value()),
            _ => None,
        })
}

/// The live runs, sorted by id: every run with a telemetry service that a live process
/// is attached to, with its clock agent's owner and start when `/proc` tells them.
pub fn live_runs() -> Result<Vec<LiveRun>, MonitorError> {
    let mut found: Vec<(String, bool, Option<i32>)> = Vec::new();
    ipc::Service::list(&iox::config(), |details| {
        let name = details.static_details.name().as_str().to_string();
        if let Some(run) = names::run_of_telemetry(&name) {
            let pid = clock_pid(&details, run);
            found.push((name.clone(), has_live_node(&details), pid));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| MonitorError::Iox(format!("listing the services: {e:?}")))?;
    let ids = runs_of(found.iter().map(|(n, a, _)| (n.as_str(), *a)));
    Ok(ids
        .into_iter()
        .map(|id| {
            let pid = found
                .iter()
                .find(|(n, _, _)| names::run_of_telemetry(n) == Some(id.as_str()))
                .and_then(|f| f.2);
            let (uid, started) = pid.map_or((None, None), process_facts);
            LiveRun { id, uid, started }
        })
        .collect())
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

    fn run(id: &str, uid: Option<u32>, started: Option<u64>) -> LiveRun {
        LiveRun {
            id: id.into(),
            uid,
            started,
        }
    }

    #[test]
    fn a_monitor_takes_the_newest_run_of_its_user_or_the_one_named() {
        let [a1, a2, c3, other] =
            ["trial-a", "trial-a", "case3", "other-user"].map(names::new_run_id);
        let runs = [
            run(&a1, Some(1000), Some(50)),
            run(&a2, Some(1000), Some(70)),
            run(&c3, Some(1000), Some(60)),
            run(&other, Some(0), Some(90)),
        ];
        let id = |r: Option<&LiveRun>| r.map(|r| r.id.clone());
        assert_eq!(id(choose(&runs, None, 1000)), Some(a2.clone()));
        assert_eq!(id(choose(&runs, None, 0)), Some(other));
        assert_eq!(id(choose(&runs, None, 7)), None, "nobody's runs are ours");
        assert_eq!(id(choose(&runs, Some("trial-a"), 0)), Some(a2));
        assert_eq!(id(choose(&runs, Some(&a1), 0)), Some(a1));
        assert_eq!(id(choose(&runs, Some("case3"), 1000)), Some(c3));
        assert_eq!(id(choose(&runs, Some("nope"), 1000)), None);
        let legacy = [run("case3-0123abcd", Some(1000), Some(1))];
        assert_eq!(
            id(choose(&legacy, Some("case3"), 1000)),
            Some("case3-0123abcd".into())
        );
    }

    #[test]
    fn this_process_reads_as_its_own_user_and_started() {
        let (uid, started) = process_facts(std::process::id() as i32);
        // SAFETY: geteuid has no preconditions and touches no memory.
        assert_eq!(uid, Some(unsafe { libc::geteuid() }));
        assert!(started.is_some());
    }
}
