//! Faults of a multi-process run: killed, hung and misbehaving agents, a dead clock
//! agent, a killed launcher. Nothing may hang, nothing recorded may be lost, no process
//! or file of the run may be left.
//!
//! Time bounds here are generous (CI machines are loaded); the measured figures are in
//! docs/reliability.md.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::*;

fn sigkill(pid: u32) {
    // SAFETY: kill(2) on a process of the run under test.
    unsafe {
        libc::kill(pid as i32, libc::SIGKILL);
    }
}

fn vehicle_pids(run_id: &str) -> Vec<(u32, usize)> {
    processes_with(run_id)
        .into_iter()
        .filter_map(|(pid, _, c)| {
            let id = c
                .split("--vehicle-id ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse()
                .ok()?;
            Some((pid, id))
        })
        .collect()
}

/// The fixture that shortens the hang timeout to 1 s.
const HANG_TIMEOUT_1S: &str = include_str!("fixtures/hang-timeout-1s.toml");

/// A copy of a paper case with extra TOML appended (e.g. a short hang timeout).
fn variant(dir: &Path, name: &str, extra: &str) -> String {
    let text = std::fs::read_to_string(config(name)).unwrap();
    let path = dir.join(format!("{name}-variant.toml"));
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    path.display().to_string()
}

fn assert_nothing_left(run_id: &str) {
    assert!(
        eventually(Duration::from_secs(5), || processes_with(run_id).is_empty()),
        "processes left: {:?}",
        processes_with(run_id)
    );
    // A later start cleans what killed processes left (stale shared memory is cleaned on
    // the next start): creating an iceoryx2 node removes the resources of dead ones.
    assert!(
        eventually(Duration::from_secs(10), || {
            if let Ok(node) = platoon_wire::iox::node("platoon-test-cleanup") {
                let _ = node.try_cleanup_dead_nodes();
            }
            files_with(run_id).is_empty()
        }),
        "files left: {:?}",
        files_with(run_id)
    );
}

#[test]
fn killed_vehicles_are_restarted_and_every_tick_is_logged() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("kill.log");
    let launched = launch(
        &config("case3-dh-dhsmpc"),
        &log,
        &["--realtime", "--duration", "14"],
    );
    let run_id = launched.run_id.clone();
    let mut kills = 0;
    for (victim, after) in [(3usize, 3.0f64), (7, 7.0)] {
        let started = Instant::now();
        assert!(eventually(Duration::from_secs(30), || {
            platoon_files::read_log(&log).is_ok_and(|l| l.ticks.len() as f64 >= after * 10.0)
        }));
        let pid = vehicle_pids(&run_id)
            .into_iter()
            .find(|(_, id)| *id == victim)
            .expect("victim running")
            .0;
        sigkill(pid);
        kills += 1;
        // Noticed and restarted: a new process for the vehicle within 5 s.
        assert!(eventually(Duration::from_secs(5), || {
            vehicle_pids(&run_id)
                .iter()
                .any(|(p, id)| *id == victim && *p != pid)
        }));
        let _ = started;
    }
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "{summary}");
    assert_eq!(summary["ticks"], 140);
    assert_eq!(summary["agent_restarts"], kills);
    assert_eq!(summary["collisions"].as_array().unwrap().len(), 0);
    let read = platoon_files::read_log(&log).unwrap();
    assert_eq!(read.ticks.len(), 140);
    assert!(
        read.ticks.windows(2).all(|w| w[1].tick == w[0].tick + 1),
        "every tick logged"
    );
    // Each killed vehicle was driven by the watchdog, then came back under control.
    for victim in [3usize, 7] {
        let statuses: Vec<_> = read
            .ticks
            .iter()
            .map(|t| t.vehicles[victim].status)
            .collect();
        let first = statuses
            .iter()
            .position(|s| *s == platoon_shared::runlog::SolveStatus::Watchdog)
            .unwrap();
        assert!(statuses[first..]
            .iter()
            .any(|s| *s != platoon_shared::runlog::SolveStatus::Watchdog));
    }
    assert_nothing_left(&run_id);
}

#[test]
fn a_hung_vehicle_is_killed_and_restarted() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let cfg = variant(dir.path(), "case3-dh-dhsmpc", HANG_TIMEOUT_1S);
    let log = dir.path().join("hang.log");
    let launched = launch(
        &cfg,
        &log,
        &[
            "--realtime",
            "--duration",
            "6",
            "--fault",
            "4:hang-after:20",
        ],
    );
    let run_id = launched.run_id.clone();
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "{summary}");
    assert_eq!(summary["agent_restarts"], 1);
    assert_eq!(summary["ticks"], 60);
    assert!(
        summary["deadline_misses"].as_u64().unwrap() >= 10,
        "about 1 s of misses"
    );
    assert_nothing_left(&run_id);
}

#[test]
fn a_hang_in_lockstep_is_reported_as_not_deterministic() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let cfg = variant(dir.path(), "case3-dh-dhsmpc", HANG_TIMEOUT_1S);
    let launched = launch(
        &cfg,
        &dir.path().join("l.log"),
        // 60 s: after the hang the lockstep run races on with the watchdog, and the
        // restarted agent must attach before it ends (with 30 s it sometimes did not).
        &["--duration", "60", "--fault", "2:hang-after:10"],
    );
    let run_id = launched.run_id.clone();
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "{summary}");
    assert_eq!(summary["deterministic"], false);
    assert_eq!(summary["agent_restarts"], 1);
    assert_nothing_left(&run_id);
}

#[test]
fn a_dead_clock_agent_ends_the_run_with_exit_1_and_a_readable_log() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("clock.log");
    let launched = launch(&config("case3-dh-dhsmpc"), &log, &["--realtime"]);
    let run_id = launched.run_id.clone();
    assert!(eventually(Duration::from_secs(30), || {
        platoon_files::read_log(&log).is_ok_and(|l| l.ticks.len() >= 15)
    }));
    let clock = processes_with(&run_id)
        .into_iter()
        .find(|(_, _, c)| c.contains(" clock "))
        .unwrap()
        .0;
    let killed = Instant::now();
    sigkill(clock);
    let (code, _) = launched.finish();
    assert_eq!(code, 1);
    assert!(killed.elapsed() < Duration::from_secs(10));
    let read = platoon_files::read_log(&log).unwrap();
    assert!(
        read.truncated && read.ticks.len() >= 15,
        "readable up to the last complete tick"
    );
    assert_nothing_left(&run_id);
}

#[test]
fn a_killed_launcher_takes_its_run_with_it() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("launcher.log");
    let mut launched = launch(&config("case3-dh-dhsmpc"), &log, &["--realtime"]);
    let run_id = launched.run_id.clone();
    assert!(eventually(Duration::from_secs(30), || {
        platoon_files::read_log(&log).is_ok_and(|l| l.ticks.len() >= 10)
    }));
    sigkill(launched.child.id());
    let _ = launched.child.wait();
    assert_nothing_left(&run_id);
    let read = platoon_files::read_log(&log).unwrap();
    assert!(read.ticks.len() >= 10);
}

#[test]
fn malformed_packets_are_rejected_counted_and_survived() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let case1 = config("case1-dhsmpc");
    let launched = launch(
        &case1,
        &dir.path().join("g.log"),
        &["--duration", "3", "--fault", "2:garbage-packets"],
    );
    let run_id = launched.run_id.clone();
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "{summary}");
    // Vehicle 2 sends every tick (case 1); vehicle 3 rejects every one of them.
    let rejected = summary["packets_rejected"].as_u64().unwrap();
    assert!(rejected >= 25, "{rejected}");
    assert_eq!(summary["agent_restarts"], 0);
    assert_nothing_left(&run_id);
}

/// A vehicle process that sends NaN, infinite and out-of-bounds inputs: the tick drives
/// it with the watchdog on exactly those ticks, logs each rejection, and the run
/// completes with a world that stays finite.
#[test]
fn non_finite_and_out_of_bounds_commands_are_driven_by_the_watchdog_and_logged() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log_path = dir.path().join("bad.log");
    let launched = launch(
        &config("case2-dhmpc"),
        &log_path,
        &["--duration", "3", "--fault", "3:bad-commands"],
    );
    let run_id = launched.run_id.clone();
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "{summary}");
    assert_eq!(summary["ticks"], 30);
    assert_eq!(summary["complete"], true);
    // Ticks 0, 2 and 4 of every 6 carry a bad input: 15 of 30.
    assert_eq!(summary["commands_rejected"], 15, "{summary}");
    assert_eq!(summary["agent_restarts"], 0);
    let log = platoon_files::read_log(&log_path).unwrap();
    for record in &log.ticks {
        let v3 = &record.vehicles[3];
        let bad = record.tick % 6 % 2 == 0;
        let rejected = record.events.iter().any(|e| {
            matches!(
                e,
                platoon_shared::runlog::Event::CommandRejected { vehicle: 3, .. }
            )
        });
        assert_eq!(rejected, bad, "tick {}", record.tick);
        assert_eq!(
            v3.status == platoon_shared::runlog::SolveStatus::Watchdog,
            bad,
            "tick {}",
            record.tick
        );
        assert!(v3.input.is_finite() && (-4.0..=3.0).contains(&v3.input));
        assert!(record
            .vehicles
            .iter()
            .all(|v| v.position.is_finite() && v.speed.is_finite() && v.accel.is_finite()));
    }
    assert_nothing_left(&run_id);
}

/// A vehicle killed and its new process killed again at once (before it could say
/// READY): two restarts, and the summary counts both.
#[test]
fn a_restart_killed_before_it_attached_is_counted_too() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("twice.log");
    let launched = launch(
        &config("case1-dhmpc"),
        &log,
        &["--realtime", "--duration", "6"],
    );
    let run_id = launched.run_id.clone();
    assert!(eventually(Duration::from_secs(10), || {
        platoon_files::read_log(&log).is_ok_and(|l| l.ticks.len() >= 10)
    }));
    let first = vehicle_pids(&run_id)
        .into_iter()
        .find(|(_, id)| *id == 3)
        .expect("vehicle 3")
        .0;
    sigkill(first);
    let mut second = None;
    assert!(eventually(Duration::from_secs(5), || {
        second = vehicle_pids(&run_id)
            .into_iter()
            .find(|(p, id)| *id == 3 && *p != first)
            .map(|(p, _)| p);
        second.is_some()
    }));
    sigkill(second.unwrap());
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "{summary}");
    assert_eq!(summary["agent_restarts"], 2, "{summary}");
    assert_eq!(summary["ticks"], 60);
    assert_nothing_left(&run_id);
}
