//! Names of a run's services and of the folders and files iceoryx2 keeps them in.
//!
//! One iceoryx2 prefix and one root folder per user (a new prefix leaves a management
//! file behind for good, so prefixes are never per run; per user, so that no user's
//! process opens another user's file, see [`private`](crate::private)) and the run id
//! inside every service name: runs never collide, a monitor finds every live run of its
//! user by listing the services of the prefix, and nothing of a run outlives it.

use crate::private::euid;

/// The environment variable naming this process's iceoryx2 domain: unset (or empty)
/// for the user's one domain; a name of 1 to [`MAX_DOMAIN`] characters of [a-z0-9] for
/// another, with its own prefix and root folder. A host that joins a run through a link
/// (`platoon join --domain`) uses one, so that two "hosts" on one machine are two
/// domains whose services meet only through the link.
pub const DOMAIN_VAR: &str = "PLATOON_DOMAIN";

/// Most characters of a domain name.
pub const MAX_DOMAIN: usize = 16;

/// Whether `name` can name a domain.
pub fn valid_domain(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= MAX_DOMAIN
        && name
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit())
}

/// This process's domain ([`DOMAIN_VAR`]), `None` for the user's default one. A value
/// that is not a [`valid_domain`] counts as unset here; the command line refuses it
/// before any process starts.
pub fn domain() -> Option<String> {
    std::env::var(DOMAIN_VAR).ok().filter(|d| valid_domain(d))
}

/// The iceoryx2 prefix of every platoon file of this user: `platoon_u<uid>_`, or
/// `platoon_u<uid>_<domain>_` in a [`domain`].
pub fn iox_prefix() -> String {
    match domain() {
        Some(d) => format!("platoon_u{}_{d}_", euid()),
        None => format!("platoon_u{}_", euid()),
    }
}

/// iceoryx2's root folder for this user's runs (static service configs, node files,
/// sockets): `/dev/shm/platoon-<uid>/` (`/dev/shm/platoon-<uid>-<domain>/` in a
/// [`domain`]), mode 0700. On tmpfs, beside the segments: a run of 256 vehicles creates
/// about 3 000 files there, which on a disk file system cost an `fsync` each.
pub fn iox_root() -> String {
    match domain() {
        Some(d) => format!("/dev/shm/platoon-{}-{d}/", euid()),
        None => format!("/dev/shm/platoon-{}/", euid()),
    }
}

/// The services of one run that every vehicle shares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Clock -> vehicles: wake-up (event).
    TickEvent,
    /// Vehicles -> clock: commands (pub-sub).
    Command,
    /// Vehicles -> clock: wake-up (event).
    CommandEvent,
    /// Clock -> monitors: telemetry (pub-sub).
    Telemetry,
    /// Clock -> monitors: wake-up (event).
    TelemetryEvent,
    /// Joining hosts -> clock: handshake, heartbeats, restarts (pub-sub).
    HostToClock,
    /// Clock -> joining hosts: welcome or refusal, heartbeats, end (pub-sub).
    ClockToHost,
}

impl Channel {
    fn suffix(self) -> &'static str {
        match self {
            Channel::TickEvent => "tick-event",
            Channel::Command => "command",
            Channel::CommandEvent => "command-event",
            Channel::Telemetry => "telemetry",
            Channel::TelemetryEvent => "telemetry-event",
            Channel::HostToClock => "link/host",
            Channel::ClockToHost => "link/clock",
        }
    }
}

/// The service name of `channel` in run `run_id`.
pub fn service(run_id: &str, channel: Channel) -> String {
    format!("platoon/{run_id}/{}", channel.suffix())
}

/// The services of one run that belong to one vehicle: only it and the clock agent map
/// them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VehicleChannel {
    /// Clock -> vehicle: its part of the tick (pub-sub).
    Tick,
    /// Clock -> restarted vehicle: state hand-over (pub-sub).
    Handover,
}

impl VehicleChannel {
    fn suffix(self) -> &'static str {
        match self {
            VehicleChannel::Tick => "tick",
            VehicleChannel::Handover => "handover",
        }
    }
}

/// The service name of vehicle `id`'s `channel` in run `run_id`.
pub fn vehicle_service(run_id: &str, id: u32, channel: VehicleChannel) -> String {
    format!("platoon/{run_id}/vehicle-{id}/{}", channel.suffix())
}

/// The shared services a link carries: all but telemetry and the events.
const LINKED: [Channel; 3] = [Channel::Command, Channel::HostToClock, Channel::ClockToHost];

/// The services a link between hosts carries for run `run_id` whose `remote` vehicles
/// run on the other side: the shared ones but telemetry (monitors attach on the clock
/// agent's host), and the remote vehicles' own. Nothing else of the machine crosses.
///
/// Events do not cross either: a notification carried across can arrive before the
/// samples it is about, and would wake a reader too early. Each host's link notifies
/// its readers itself once it has moved the other host's samples in.
pub fn linked_services(run_id: &str, remote: impl IntoIterator<Item = u32>) -> Vec<String> {
    let mut names: Vec<String> = LINKED.iter().map(|&c| service(run_id, c)).collect();
    for id in remote {
        for channel in [VehicleChannel::Tick, VehicleChannel::Handover] {
            names.push(vehicle_service(run_id, id, channel));
        }
    }
    names
}

/// The run id of `service_name` when it is one of the services a link carries for a run
/// whose vehicles `remote` admits ([`linked_services`]).
pub fn linked_service_run(service_name: &str, remote: impl Fn(u32) -> bool) -> Option<&str> {
    let rest = service_name.strip_prefix("platoon/")?;
    let (run, what) = rest.split_once('/')?;
    if !valid_run_id(run) {
        return None;
    }
    if LINKED.iter().any(|c| c.suffix() == what) {
        return Some(run);
    }
    let (vehicle, channel) = what.strip_prefix("vehicle-")?.split_once('/')?;
    let id: u32 = vehicle.parse().ok()?;
    let own = [VehicleChannel::Tick, VehicleChannel::Handover];
    (id.to_string() == vehicle && remote(id) && own.iter().any(|c| c.suffix() == channel))
        .then_some(run)
}

/// The run id of a link's clock-to-host service name (how a joining host finds the run
/// its link reached).
pub fn run_of_clock_to_host(service_name: &str) -> Option<&str> {
    let rest = service_name.strip_prefix("platoon/")?;
    let (run, what) = rest.split_once('/')?;
    (what == Channel::ClockToHost.suffix() && valid_run_id(run)).then_some(run)
}

/// The run id of a telemetry service name (how monitors discover runs).
pub fn run_of_telemetry(service_name: &str) -> Option<&str> {
    let rest = service_name.strip_prefix("platoon/")?;
    let (run, what) = rest.split_once('/')?;
    (what == Channel::Telemetry.suffix() && valid_run_id(run)).then_some(run)
}

/// Whether `id` can be a run id: 1 to 64 characters of [a-z0-9-].
pub fn valid_run_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= MAX_RUN_ID
        && id
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
}

/// Most characters of a run id.
pub const MAX_RUN_ID: usize = 64;

/// Characters of the unique part of an ad-hoc run id: a ULID (48 bits of milliseconds
/// since 1970, 80 random bits) in lower-case Crockford base32.
pub const UNIQUE_LEN: usize = 26;

/// Most characters of a run's name, so that its id keeps the `-` and the
/// [`UNIQUE_LEN`] characters of its unique part within [`MAX_RUN_ID`].
pub const MAX_NAME: usize = MAX_RUN_ID - 1 - UNIQUE_LEN;

/// The name of runs of a config named `stem` (its file name without extension, or
/// `--name`): the stem in lower case with every other character than [a-z0-9-] replaced
/// by `-` (runs of them folded into one), cut to [`MAX_NAME`]; `run` when nothing of the
/// stem is left.
pub fn name_for(stem: &str) -> String {
    let mut clean = String::new();
    for c in stem.chars().flat_map(char::to_lowercase) {
        let c = if c.is_ascii_lowercase() || c.is_ascii_digit() {
            c
        } else {
            '-'
        };
        if !(c == '-' && (clean.is_empty() || clean.ends_with('-'))) {
            clean.push(c);
        }
    }
    clean.truncate(MAX_NAME);
    let name = clean.trim_end_matches('-');
    if name.is_empty() { "run" } else { name }.to_string()
}

/// The run id of an ad-hoc run named `stem`, made unique by `unique`: [`name_for`]
/// `stem`, `-` and `unique` in lower case. Always a [`valid_run_id`]. A ULID makes ids
/// unique across hosts (a run spanning hosts, or logs merged from several) and sorts
/// them by start time.
pub fn run_id_for(stem: &str, unique: ulid::Ulid) -> String {
    let unique = unique.to_string().to_ascii_lowercase();
    format!("{}-{unique}", name_for(stem))
}

/// A fresh ad-hoc run id for `stem` ([`run_id_for`] with a new ULID).
pub fn new_run_id(stem: &str) -> String {
    run_id_for(stem, ulid::Ulid::generate())
}

/// A run's name: its id without the last `-` and the unique part after it (the id itself
/// when it has none): the config's cleaned stem, or `platoon run --name NAME`. The
/// unique part is a ULID ([`UNIQUE_LEN`] characters), or 8 hex digits in the ids of
/// logs written before ULIDs.
pub fn run_name(id: &str) -> &str {
    match id.rsplit_once('-') {
        Some((name, unique)) if !name.is_empty() && is_unique_part(unique) => name,
        _ => id,
    }
}

/// Whether `s` is the unique part of an ad-hoc run id.
fn is_unique_part(s: &str) -> bool {
    let ulid = s.len() == UNIQUE_LEN && ulid::Ulid::from_string(s).is_ok();
    let legacy = s.len() == 8 && s.bytes().all(|b| b.is_ascii_hexdigit());
    ulid || legacy
}

/// iceoryx2 node name of a run's clock agent (vehicles watch it to notice its death).
pub fn clock_node(run_id: &str) -> String {
    format!("platoon-clock-{run_id}")
}

/// iceoryx2 node name of the link to other hosts on the clock agent's host (the clock
/// agent tells samples that came across the link by it).
pub fn link_node(run_id: &str) -> String {
    format!("platoon-link-{run_id}")
}

/// iceoryx2 node name of vehicle `id` of a run.
pub fn vehicle_node(run_id: &str, id: u32) -> String {
    format!("platoon-vehicle-{run_id}-{id}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_config_name_gives_a_valid_run_id_with_its_suffix() {
        let long = "x".repeat(200);
        let odd = [
            "Case3",
            "case3-dh-dhsmpc",
            "my run (copy)",
            "Ünïcödé-Läuf",
            "a__b..c",
            "---",
            "",
            "日本語",
            &long,
            "UPPER-CASE-60-CHARACTERS-UPPER-CASE-60-CHARACTERS-UPPER-CASE",
        ];
        let unique = ulid::Ulid::from_parts(1_766_400_000_000, 0xdead_beef);
        let suffix = format!("-{}", unique.to_string().to_ascii_lowercase());
        for stem in odd {
            let id = run_id_for(stem, unique);
            assert!(valid_run_id(&id), "{stem:?} -> {id:?}");
            assert!(id.ends_with(&suffix), "{id}");
            assert!(!id.contains("--"), "{id}");
            assert_eq!(run_name(&id).len() + suffix.len(), id.len(), "{id}");
        }
        assert_eq!(
            run_id_for("Case3", unique),
            "case3-01kd2ta0000000000003favfqf",
            "the ULID of (ms, random) by Crockford base32"
        );
        assert_eq!(
            run_id_for("my run (copy)", unique),
            format!("my-run-copy{suffix}")
        );
        assert_eq!(run_id_for("日本語", unique), format!("run{suffix}"));
        assert_eq!(run_id_for(&long, unique).len(), MAX_RUN_ID);
    }

    #[test]
    fn a_name_is_the_id_without_its_unique_part() {
        let id = new_run_id("trial-a");
        assert_eq!(run_name(&id), "trial-a");
        assert_eq!(run_name("case3-0123abcd"), "case3", "ids of older logs");
        assert_eq!(
            run_name("0123456789abcdef"),
            "0123456789abcdef",
            "sweep ids"
        );
        assert_eq!(run_name("plain"), "plain");
        assert_eq!(
            run_name("a-notaulidnotaulidnotaulidx"),
            "a-notaulidnotaulidnotaulidx"
        );
        assert_ne!(new_run_id("x"), new_run_id("x"));
    }

    #[test]
    fn a_link_carries_exactly_the_runs_shared_services_and_its_remote_vehicles() {
        let listed = linked_services("r-1", [5, 6]);
        let remote = |v| (5..=6).contains(&v);
        for name in &listed {
            assert_eq!(linked_service_run(name, remote), Some("r-1"), "{name}");
        }
        assert_eq!(listed.len(), 3 + 2 * 2);
        for other in [
            service("r-1", Channel::Telemetry),
            service("r-1", Channel::TelemetryEvent),
            service("r-1", Channel::TickEvent),
            service("r-1", Channel::CommandEvent),
            vehicle_service("r-1", 4, VehicleChannel::Tick),
            "platoon/r-1/vehicle-05/tick".to_string(),
            "platoon/BAD/command".to_string(),
            "other/r-1/command".to_string(),
        ] {
            assert_eq!(linked_service_run(&other, remote), None, "{other}");
        }
    }

    #[test]
    fn telemetry_names_round_trip_and_others_are_not_runs() {
        let name = service("case3-1a2b3c4d", Channel::Telemetry);
        assert_eq!(name, "platoon/case3-1a2b3c4d/telemetry");
        assert_eq!(run_of_telemetry(&name), Some("case3-1a2b3c4d"));
        assert_eq!(run_of_telemetry(&service("x", Channel::TickEvent)), None);
        let tick = vehicle_service("x", 3, VehicleChannel::Tick);
        assert_eq!(tick, "platoon/x/vehicle-3/tick");
        assert_eq!(run_of_telemetry(&tick), None);
        assert_eq!(run_of_telemetry("platoon/BAD ID/telemetry"), None);
        assert!(!valid_run_id(""));
        assert!(!valid_run_id(&"a".repeat(65)));
    }
}
