//! One platoon across two hosts, on one machine: the clock agent and vehicles 0..4 in
//! this user's iceoryx2 domain (`platoon run --listen`), vehicles 5..9 in a second
//! domain (`platoon join --domain`), the two joined by iceoryx2's Zenoh link on
//! loopback. Built and run with `cargo test --release --features zenoh --test
//! multi_host`.

mod common;

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use common::certs::certificates;
use common::{
    config, eventually, files_with, launch, one_platoon_at_a_time, platoon, processes_with, sim,
    Launched,
};
use platoon_shared::runlog::Event;
use serde_json::Value;

/// The joining host's domain.
const DOMAIN: &str = "mhtest";

/// A loopback endpoint on a port of its own per test (tests run one at a time, but a
/// port just closed may linger).
fn endpoint(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

/// Starts `platoon run` of case 3 for `seconds`, listening on `port` for vehicles 5..9,
/// logging to `log`, with `extra` flags; and its endpoint.
fn run_linked(port: u16, seconds: &str, log: &Path, extra: &[&str]) -> (Launched, String) {
    let ep = endpoint(port);
    let linked = [
        "--duration",
        seconds,
        "--listen",
        &ep,
        "--remote-vehicles",
        "5..9",
    ];
    let run = launch(
        &config("case3-dh-dhsmpc"),
        log,
        &[&linked[..], extra].concat(),
    );
    (run, ep)
}

/// Five times real time: long enough to act on a live run, short enough for CI.
const PACED: [&str; 3] = ["--realtime", "--rate", "5"];

/// Starts `platoon join` for vehicles 5..9 of case 3 at `endpoint`.
fn join(endpoint: &str, extra: &[&str]) -> Child {
    join_with(endpoint, "5..9", extra)
}

/// `platoon join` of `vehicles` in the second domain.
fn join_with(endpoint: &str, vehicles: &str, extra: &[&str]) -> Child {
    platoon()
        .args([
            "join",
            &config("case3-dh-dhsmpc"),
            "--connect",
            endpoint,
            "--vehicles",
            vehicles,
        ])
        .args(["--domain", DOMAIN])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn stderr_of(child: Child) -> (i32, String) {
    let Output { status, stderr, .. } = child.wait_with_output().unwrap();
    (
        status.code().unwrap_or(-1),
        String::from_utf8_lossy(&stderr).into_owned(),
    )
}

/// The run's files in this (the clock agent's) domain: the joining host's are its own.
fn clock_side_files(run_id: &str) -> Vec<std::path::PathBuf> {
    files_with(run_id)
        .into_iter()
        .filter(|p| !p.to_string_lossy().contains(DOMAIN))
        .collect()
}

/// The pid of `join`'s process for vehicle `id`.
fn remote_vehicle(join: &Child, id: u32) -> Option<u32> {
    let needle = format!("--vehicle-id {id} ");
    processes_with(&needle)
        .into_iter()
        .find(|(_, ppid, cmdline)| *ppid == join.id() && cmdline.contains("--linked"))
        .map(|(pid, _, _)| pid)
}

fn kill(pid: u32) {
    Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .unwrap();
}

/// Whether an event of the run log at `log` is `what`.
fn logged(log: &Path, what: impl Fn(&Event) -> bool) -> bool {
    let recorded = platoon_files::read_log(log).unwrap();
    recorded
        .ticks
        .iter()
        .flat_map(|t| t.events.iter())
        .any(what)
}

fn log_ticks(log: &Path) -> usize {
    platoon_broker::launcher::log_ticks(log)
}

#[test]
fn case3_across_two_domains_gives_sims_digest_and_logs_every_tick() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let case3 = config("case3-dh-dhsmpc");
    let reference = sim(&case3, &dir.path().join("sim.log"), &["--duration", "20"]);
    let log = dir.path().join("run.log");
    let (run, ep) = run_linked(17611, "20", &log, &[]);
    let joined = join(&ep, &[]);
    let run_id = run.run_id.clone();
    let (code, summary) = run.finish();
    let (join_code, join_err) = stderr_of(joined);
    assert_eq!(code, 0, "{summary}");
    assert_eq!(join_code, 0, "{join_err}");
    assert_eq!(summary["trajectory_digest"], reference["trajectory_digest"]);
    assert_eq!(summary["ticks"], 200);
    assert_eq!(log_ticks(&log), 200, "every tick is logged");
    assert_eq!(summary["agent_restarts"], 0);
    assert!(join_err.contains("welcomed"), "{join_err}");
    assert!(
        eventually(Duration::from_secs(5), || clock_side_files(&run_id)
            .is_empty()),
        "{:?}",
        clock_side_files(&run_id)
    );
}

#[test]
fn a_killed_remote_vehicle_is_restarted_by_its_host_and_counted() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let (run, ep) = run_linked(17612, "30", &log, &PACED);
    let joined = join(&ep, &[]);
    assert!(
        eventually(Duration::from_secs(20), || log_ticks(&log) >= 30),
        "the run goes on"
    );
    let victim = remote_vehicle(&joined, 7).expect("vehicle 7 runs under join");
    kill(victim);
    let (code, summary) = run.finish();
    let (join_code, join_err) = stderr_of(joined);
    assert_eq!(code, 0, "{summary}");
    assert_eq!(join_code, 0, "{join_err}");
    assert!(summary["agent_restarts"].as_u64() >= Some(1), "{summary}");
    assert_eq!(summary["collisions"], Value::Array(vec![]), "{summary}");
    assert_eq!(summary["ticks"], 300);
    assert!(join_err.contains("vehicle 7 exited"), "{join_err}");
}

#[test]
fn killing_the_joined_host_hands_its_vehicles_to_the_watchdog_and_leaves_nothing() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let (run, ep) = run_linked(17613, "30", &log, &PACED);
    let mut joined = join(&ep, &[]);
    assert!(
        eventually(Duration::from_secs(20), || log_ticks(&log) >= 30),
        "the run goes on"
    );
    let remote: Vec<u32> = (5..=9)
        .filter_map(|id| remote_vehicle(&joined, id))
        .collect();
    assert_eq!(remote.len(), 5);
    joined.kill().unwrap();
    joined.wait().unwrap();
    // The vehicles die with their host (parent-death signal): no orphan on its side.
    let gone = |pid: &u32| !Path::new(&format!("/proc/{pid}")).exists();
    assert!(
        eventually(Duration::from_secs(5), || remote.iter().all(gone)),
        "{remote:?}"
    );
    let run_id = run.run_id.clone();
    let (code, summary) = run.finish();
    assert!(
        eventually(Duration::from_secs(5), || clock_side_files(&run_id)
            .is_empty()),
        "{:?}",
        clock_side_files(&run_id)
    );
    assert_eq!(code, 0, "{summary}");
    assert_eq!(summary["ticks"], 300, "the run completes on the watchdog");
    let said = |e: &Event| matches!(e, Event::Note { text } if text.contains("silent for 1.0 s"));
    assert!(logged(&log, said), "the log says the host was lost");
    assert!(processes_with(&format!("--domain {DOMAIN}")).is_empty());
    // The next join in the domain (here one that finds no run) cleans what the killed
    // one left there.
    let left = || {
        files_with(&run_id)
            .into_iter()
            .filter(|p| p.to_string_lossy().contains(DOMAIN))
            .count()
    };
    let before = left();
    eprintln!("files of the run the killed host left in its domain: {before}");
    let (code, err) = stderr_of(join(
        &endpoint(17618),
        &["--set", "runtime.start_timeout=1"],
    ));
    assert_eq!(code, 1, "{err}");
    assert_eq!(
        left(),
        0,
        "{before} files of the run were left by the killed host"
    );
}

#[test]
fn forged_packets_through_the_link_are_rejected_and_counted() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let (run, ep) = run_linked(17614, "10", &log, &[]);
    let joined = join(&ep, &["--fault", "6:garbage-packets"]);
    let (code, summary) = run.finish();
    let (join_code, join_err) = stderr_of(joined);
    assert_eq!(code, 0, "{summary}");
    assert_eq!(join_code, 0, "{join_err}");
    assert!(summary["packets_rejected"].as_u64() > Some(0), "{summary}");
    assert_eq!(summary["ticks"], 100);
}

#[test]
fn commands_for_a_remote_vehicle_from_this_host_are_refused() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let case3 = config("case3-dh-dhsmpc");
    let (run, ep) = run_linked(17615, "20", &log, &PACED);
    let joined = join(&ep, &[]);
    assert!(
        eventually(Duration::from_secs(20), || log_ticks(&log) >= 10),
        "the run goes on"
    );
    // A process on the clock agent's host that claims to be the remote vehicle 7.
    let mut rogue = platoon()
        .args([
            "vehicle",
            "--run-id",
            &run.run_id,
            "--vehicle-id",
            "7",
            "--config",
            &case3,
            "--linked",
        ])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (code, summary) = run.finish();
    let _ = rogue.kill();
    let _ = rogue.wait();
    let (join_code, join_err) = stderr_of(joined);
    assert_eq!((code, join_code), (0, 0), "{summary} {join_err}");
    assert!(summary["commands_rejected"].as_u64() > Some(0), "{summary}");
    assert_eq!(summary["agent_restarts"], 0, "{summary}");
    let refused = |e: &Event| matches!(e, Event::CommandRejected { vehicle: 7, reason } if reason.contains("came from this host"));
    assert!(logged(&log, refused), "the log names the refused command");
}

#[test]
fn a_host_with_another_config_or_part_of_the_vehicles_is_refused_and_the_right_one_joins() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let (run, ep) = run_linked(17616, "5", &log, &[]);
    let (code, err) = stderr_of(join(&ep, &["--set", "tau=0.8"]));
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("refused: its program version or config differs"),
        "{err}"
    );
    assert_eq!(
        err.trim_end().lines().last().map(|l| l.contains("refused")),
        Some(true),
        "{err}"
    );
    let (code, err) = stderr_of(join(&ep, &["--vehicles", "4..9"]));
    assert_eq!(code, 2, "a flag given twice is a usage error: {err}");
    let (code, err) = stderr_of(join_with(&ep, "5..7", &[]));
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("refused: the run expects all its remote vehicles, and only those"),
        "{err}"
    );
    let joined = join(&ep, &[]);
    let (code, summary) = run.finish();
    let (join_code, join_err) = stderr_of(joined);
    assert_eq!((code, join_code), (0, 0), "{summary} {join_err}");
    assert_eq!(summary["ticks"], 50);
}

#[test]
fn a_tls_link_gives_sims_digest_and_lets_in_no_plain_tcp_peer_nor_foreign_certificate() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let [ca, cert, key] = certificates(dir.path());
    let tls = ["--tls-ca", &ca, "--tls-cert", &cert, "--tls-key", &key];
    let case3 = config("case3-dh-dhsmpc");
    let reference = sim(&case3, &dir.path().join("sim.log"), &["--duration", "10"]);
    let ep = "tls/127.0.0.1:17617";
    let log = dir.path().join("run.log");
    let run = launch(
        &case3,
        &log,
        &[
            &[
                "--duration",
                "10",
                "--listen",
                ep,
                "--remote-vehicles",
                "5..9",
            ][..],
            &tls,
        ]
        .concat(),
    );
    // Plain TCP to the TLS endpoint: no session within its start timeout.
    let (code, err) = stderr_of(join(
        "tcp/127.0.0.1:17617",
        &["--set", "runtime.start_timeout=2"],
    ));
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("cannot open a Zenoh session on tcp/127.0.0.1:17617 within 2 s"),
        "{err}"
    );
    // A host that trusts the run's CA but holds a certificate of another CA: the
    // listening side asks for the client's certificate and refuses it.
    let stranger = tempfile::tempdir().unwrap();
    let [_, other_cert, other_key] = certificates(stranger.path());
    let (code, err) = stderr_of(join(
        ep,
        &[
            &["--set", "runtime.start_timeout=2"][..],
            &[
                "--tls-ca",
                &ca,
                "--tls-cert",
                &other_cert,
                "--tls-key",
                &other_key,
            ],
        ]
        .concat(),
    ));
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("cannot open a Zenoh session on tls/127.0.0.1:17617 within 2 s"),
        "{err}"
    );
    let joined = join(ep, &tls);
    let (code, summary) = run.finish();
    let (join_code, join_err) = stderr_of(joined);
    assert_eq!((code, join_code), (0, 0), "{summary} {join_err}");
    // A session that drops, even once, loses commands: the watchdog then moves the digest.
    assert_eq!(summary["trajectory_digest"], reference["trajectory_digest"]);
    assert_eq!(log_ticks(&log), 100, "every tick is logged");
    assert!(!join_err.contains("silent"), "{join_err}");
}

#[test]
fn link_flags_are_checked_before_anything_starts() {
    let case3 = config("case3-dh-dhsmpc");
    for (args, words) in [
        (
            vec![
                "run",
                &case3,
                "--listen",
                "127.0.0.1:7447",
                "--remote-vehicles",
                "5..9",
            ],
            "--listen",
        ),
        (
            vec![
                "run",
                &case3,
                "--listen",
                "tcp/127.0.0.1:7447",
                "--remote-vehicles",
                "5..10",
            ],
            "--remote-vehicles",
        ),
        (
            vec![
                "run",
                &case3,
                "--listen",
                "tls/127.0.0.1:7447",
                "--remote-vehicles",
                "5..9",
            ],
            "--listen",
        ),
        (
            vec![
                "join",
                &case3,
                "--connect",
                "tcp/127.0.0.1:7447",
                "--vehicles",
                "9..5",
            ],
            "--vehicles",
        ),
        (
            vec![
                "join",
                &case3,
                "--connect",
                "tcp/127.0.0.1:7447",
                "--vehicles",
                "5..9",
                "--domain",
                "A_B",
            ],
            "--domain",
        ),
        (
            vec![
                "join",
                &case3,
                "--connect",
                "udp/127.0.0.1:5",
                "--vehicles",
                "5..9",
            ],
            "--connect",
        ),
    ] {
        let out = platoon().args(&args).stdin(Stdio::null()).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(words), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
