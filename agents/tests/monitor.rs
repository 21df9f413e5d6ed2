//! The monitor against a fake clock agent in this process: a node that opens the run's
//! services the way every process of a run does (`RunServices::open`), publishes
//! telemetry and notifies the telemetry event. The monitor runs in a thread through
//! `run_to`, so its output can be read back.

use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::thread;
use std::time::{Duration, Instant};

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use iceoryx2_bb_container::vector::StaticVec;
use platoon_agents::monitor::{live_runs, run_to, MonitorArgs};
use platoon_wire::iox::{self, RunLimits, RunServices};
use platoon_wire::telemetry::{TelemetryEntry, TelemetryMsg};
use platoon_wire::FORMAT_VERSION;

/// A run id no other test (or process) uses.
fn run_id() -> String {
    static NEXT: AtomicU32 = AtomicU32::new(0);
    format!(
        "test-monitor-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

fn telemetry(tick: u64, vehicles: u32, finished: bool) -> TelemetryMsg {
    let entries: Vec<TelemetryEntry> = (0..vehicles)
        .map(|id| TelemetryEntry {
            gap: 8.0 + f64::from(id),
            v: 20.0,
            a: 0.1,
            u: 0.2,
            packet_age: 1,
            packets_lost: 0,
            solve_time_us: 150.0,
            vehicle: id,
            mode: 0,
            has_gap: u8::from(id > 0),
            has_packet_age: u8::from(id > 0),
            watchdog: 0,
            shield: u8::from(id > 0) * 2,
        })
        .collect();
    TelemetryMsg {
        format_version: FORMAT_VERSION,
        finished: u32::from(finished),
        tick,
        ts: 0.1,
        packets_scheduled: 9 * tick,
        packets_delivered: 8 * tick,
        entries: StaticVec::try_from(&entries[..]).unwrap(),
    }
}

/// The clock agent's side of the telemetry of one run.
struct FakeClock {
    publisher: Publisher<ipc::Service, TelemetryMsg, ()>,
    notifier: Notifier<ipc::Service>,
    services: RunServices,
    _node: Node<ipc::Service>,
}

impl FakeClock {
    fn start(run_id: &str) -> Self {
        let node = iox::node("test-fake-clock").unwrap();
        let services = RunServices::open(&node, run_id, RunLimits::new(10)).unwrap();
        let publisher = services.telemetry.publisher_builder().create().unwrap();
        let notifier = services
            .telemetry_event
            .notifier_builder()
            .create()
            .unwrap();
        Self {
            publisher,
            notifier,
            services,
            _node: node,
        }
    }

    fn publish(&self, msg: TelemetryMsg) {
        let sample = self.publisher.loan_uninit().unwrap();
        sample.write_payload(msg).send().unwrap();
        self.notifier.notify().unwrap();
    }

    /// Waits until `n` subscribers (monitors) are attached.
    fn wait_for_monitors(&self, n: usize) {
        let deadline = Instant::now() + Duration::from_secs(15);
        while self
            .services
            .telemetry
            .dynamic_config()
            .number_of_subscribers()
            < n
        {
            assert!(Instant::now() < deadline, "no monitor attached");
            thread::sleep(Duration::from_millis(10));
        }
    }
}

type Monitor = thread::JoinHandle<(i32, String)>;

fn monitor(args: MonitorArgs) -> Monitor {
    thread::spawn(move || {
        let mut out = Vec::new();
        let code = run_to(&args, &mut out);
        (code, String::from_utf8(out).unwrap())
    })
}

fn json_args(run_id: &str, count: Option<u64>) -> MonitorArgs {
    MonitorArgs {
        run: Some(run_id.to_string()),
        json: true,
        count,
        list: false,
    }
}

/// The ticks of the JSON lines, checking each line against the contract.
fn ticks(run_id: &str, out: &str, vehicles: usize) -> Vec<u64> {
    out.lines()
        .map(|line| {
            let v: serde_json::Value = serde_json::from_str(line).expect(line);
            assert_eq!(v["run_id"], run_id);
            let list = v["vehicles"].as_array().unwrap();
            assert_eq!(list.len(), vehicles);
            assert!(list[0]["gap"].is_null() && list[0]["packet_age"].is_null());
            assert_eq!(list[1]["gap"], 9.0);
            v["tick"].as_u64().unwrap()
        })
        .collect()
}

fn strictly_increasing(ticks: &[u64]) -> bool {
    ticks.windows(2).all(|w| w[0] < w[1])
}

#[test]
fn json_count_three_prints_three_increasing_ticks_and_exits_0() {
    let run = run_id();
    let clock = FakeClock::start(&run);
    let m = monitor(json_args(&run, Some(3)));
    clock.wait_for_monitors(1);
    // Every tick twice: the repeats must not show.
    let mut tick = 0;
    while !m.is_finished() && tick < 1000 {
        clock.publish(telemetry(tick, 3, false));
        clock.publish(telemetry(tick, 3, false));
        tick += 1;
        thread::sleep(Duration::from_millis(20));
    }
    let (code, out) = m.join().unwrap();
    assert_eq!(code, 0, "{out}");
    let seen = ticks(&run, &out, 3);
    assert_eq!(seen.len(), 3, "{out}");
    assert!(strictly_increasing(&seen), "{out}");
}

#[test]
fn a_finished_sample_ends_the_monitor_with_0() {
    let run = run_id();
    let clock = FakeClock::start(&run);
    let m = monitor(json_args(&run, None));
    clock.wait_for_monitors(1);
    for tick in 0..5 {
        clock.publish(telemetry(tick, 2, false));
        thread::sleep(Duration::from_millis(20));
    }
    clock.publish(telemetry(4, 2, true));
    let (code, out) = m.join().unwrap();
    assert_eq!(code, 0, "{out}");
    let seen = ticks(&run, &out, 2);
    assert!(!seen.is_empty() && seen.len() <= 5, "{out}");
    assert!(strictly_increasing(&seen), "{out}");
    assert_eq!(seen.last(), Some(&4), "{out}");
}

#[test]
fn the_clock_leaving_ends_the_monitor_with_0() {
    let run = run_id();
    let clock = FakeClock::start(&run);
    let m = monitor(json_args(&run, None));
    clock.wait_for_monitors(1);
    for tick in 0..3 {
        clock.publish(telemetry(tick, 2, false));
        thread::sleep(Duration::from_millis(20));
    }
    let started = Instant::now();
    drop(clock);
    let (code, out) = m.join().unwrap();
    assert_eq!(code, 0, "{out}");
    assert!(started.elapsed() < Duration::from_secs(5));
    assert!(strictly_increasing(&ticks(&run, &out, 2)), "{out}");
    // The monitor held the last reference: nothing of the run is left.
    assert!(!live_runs().unwrap().iter().any(|r| r.id == run));
}

#[test]
fn list_shows_a_live_run_and_forgets_it_once_it_is_gone() {
    let run = run_id();
    let clock = FakeClock::start(&run);
    assert!(live_runs().unwrap().iter().any(|r| r.id == run));
    let args = MonitorArgs {
        list: true,
        ..MonitorArgs::default()
    };
    let mut out = Vec::new();
    assert_eq!(run_to(&args, &mut out), 0);
    let out = String::from_utf8(out).unwrap();
    assert!(out.lines().any(|l| l == run), "{out}");
    drop(clock);
    assert!(!live_runs().unwrap().iter().any(|r| r.id == run));
}

#[test]
fn a_run_that_never_shows_up_exits_1_after_about_10_s() {
    let run = run_id();
    let started = Instant::now();
    let mut out = Vec::new();
    assert_eq!(run_to(&json_args(&run, Some(1)), &mut out), 1);
    let waited = started.elapsed();
    assert!(waited >= Duration::from_secs(10) && waited < Duration::from_secs(15));
    assert!(out.is_empty());
}

/// Set in the environment of the child process that plays a clock agent to be killed.
const CHILD_RUN: &str = "PLATOON_TEST_MONITOR_CHILD_RUN";
const CHILD_NODE: &str = "test-fake-clock-child";

/// Not a test by itself: in the child process started by
/// `a_killed_clock_ends_the_monitor_with_1`, a clock that publishes until it is killed
/// (or 30 s have passed, should its parent be gone).
#[test]
fn fake_clock_child() {
    let Ok(run) = std::env::var(CHILD_RUN) else {
        return;
    };
    let node = iox::node(CHILD_NODE).unwrap();
    let services = RunServices::open(&node, &run, RunLimits::new(10)).unwrap();
    let publisher = services.telemetry.publisher_builder().create().unwrap();
    let notifier = services
        .telemetry_event
        .notifier_builder()
        .create()
        .unwrap();
    for tick in 0..1500 {
        let sample = publisher.loan_uninit().unwrap();
        sample
            .write_payload(telemetry(tick, 2, false))
            .send()
            .unwrap();
        notifier.notify().unwrap();
        thread::sleep(Duration::from_millis(20));
    }
}

/// Removes what the killed child left behind (its node and, with it, the run).
fn clean_up_dead_children() {
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&iox::config(), |state| {
        if let NodeState::Dead(view) = state {
            if view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == CHILD_NODE)
            {
                dead.push(view);
            }
        }
        CallbackProgression::Continue
    })
    .unwrap();
    for view in dead {
        let _ = view.blocking_remove_stale_resources(Duration::from_secs(1));
    }
}

#[test]
fn a_killed_clock_ends_the_monitor_with_1() {
    let run = run_id();
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "fake_clock_child", "--test-threads=1"])
        .env(CHILD_RUN, &run)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(15);
    while !live_runs().unwrap().iter().any(|r| r.id == run) {
        assert!(Instant::now() < deadline, "the child clock never started");
        thread::sleep(Duration::from_millis(10));
    }
    let m = monitor(json_args(&run, None));
    thread::sleep(Duration::from_millis(500));
    child.kill().unwrap();
    child.wait().unwrap();
    let started = Instant::now();
    let (code, out) = m.join().unwrap();
    assert_eq!(code, 1, "{out}");
    assert!(started.elapsed() < Duration::from_secs(5));
    assert!(strictly_increasing(&ticks(&run, &out, 2)), "{out}");
    clean_up_dead_children();
    assert!(!live_runs().unwrap().iter().any(|r| r.id == run));
    let leftovers: Vec<_> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(&run))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}
