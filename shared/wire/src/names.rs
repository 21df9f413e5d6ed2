//! Names of a run's services and of the folders and files iceoryx2 keeps them in.
//!
//! One iceoryx2 prefix and one root folder per user (a new prefix leaves a management
//! file behind for good, so prefixes are never per run; per user, so that no user's
//! process opens another user's file, see [`private`](crate::private)) and the run id
//! inside every service name: runs never collide, a monitor finds every live run of its
//! user by listing the services of the prefix, and nothing of a run outlives it.

use crate::private::euid;

/// The iceoryx2 prefix of every platoon file of this user: `platoon_u<uid>_`.
pub fn iox_prefix() -> String {
    format!("platoon_u{}_", euid())
}

/// iceoryx2's root folder for this user's runs (static service configs, node files,
/// sockets): `/dev/shm/platoon-<uid>/`, mode 0700. On tmpfs, beside the segments: a
/// run of 256 vehicles creates about 3 000 files there, which on a disk file system
/// cost an `fsync` each.
pub fn iox_root() -> String {
    format!("/dev/shm/platoon-{}/", euid())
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
}

impl Channel {
    fn suffix(self) -> &'static str {
        match self {
            Channel::TickEvent => "tick-event",
            Channel::Command => "command",
            Channel::CommandEvent => "command-event",
            Channel::Telemetry => "telemetry",
            Channel::TelemetryEvent => "telemetry-event",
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

/// The run id of a run of the config named `stem` (its file name without extension),
/// made unique by `nonce`: the stem in lower case with every other character than
/// [a-z0-9-] replaced by `-` (runs of them folded into one), cut so that the id keeps
/// its 8-digit hex suffix within [`MAX_RUN_ID`]; `run` when nothing of the stem is left.
/// Always a [`valid_run_id`].
pub fn run_id_for(stem: &str, nonce: u32) -> String {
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
    clean.truncate(MAX_RUN_ID - 9);
    let stem = clean.trim_end_matches('-');
    let stem = if stem.is_empty() { "run" } else { stem };
    format!("{stem}-{nonce:08x}")
}

/// A run's name: its id without the last `-` and the 8 characters after it (the id
/// itself when it has none): the config's cleaned stem, or `platoon run --name NAME`.
pub fn run_name(id: &str) -> &str {
    match id.rsplit_once('-') {
        Some((name, nonce)) if nonce.len() == 8 && !name.is_empty() => name,
        _ => id,
    }
}

/// iceoryx2 node name of a run's clock agent (vehicles watch it to notice its death).
pub fn clock_node(run_id: &str) -> String {
    format!("platoon-clock-{run_id}")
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
        for stem in odd {
            let id = run_id_for(stem, 0xdead_beef);
            assert!(valid_run_id(&id), "{stem:?} -> {id:?}");
            assert!(id.ends_with("-deadbeef"), "{id}");
            assert!(!id.contains("--"), "{id}");
        }
        assert_eq!(run_id_for("Case3", 1), "case3-00000001");
        assert_eq!(run_id_for("my run (copy)", 2), "my-run-copy-00000002");
        assert_eq!(run_id_for("日本語", 3), "run-00000003");
        assert_eq!(run_id_for(&long, 4).len(), MAX_RUN_ID);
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
