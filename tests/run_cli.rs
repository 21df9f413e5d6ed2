//! `platoon run` end to end: the multi-process platoon against the simulator, process
//! structure, isolation of concurrent runs, and what a run leaves behind.

mod common;

use std::time::Duration;

use common::*;

#[test]
fn run_gives_the_digest_of_sim_with_one_process_per_vehicle() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let case3 = config("case3-dh-dhsmpc");
    let args = ["--duration", "25", "--seed", "4"];
    let launched = launch(&case3, &dir.path().join("run.log"), &args);
    let launcher_pid = launched.child.id();
    let run_id = launched.run_id.clone();
    // While it runs: one process per vehicle, each a child of the launcher, each with
    // --vehicle-id on its command line; and a clock agent without one.
    let mut seen = Vec::new();
    eventually(Duration::from_secs(20), || {
        seen = processes_with(&run_id);
        seen.iter()
            .filter(|(_, _, c)| c.contains("--vehicle-id"))
            .count()
            == 10
    });
    let vehicles: Vec<_> = seen
        .iter()
        .filter(|(_, _, c)| c.contains("--vehicle-id"))
        .collect();
    assert_eq!(vehicles.len(), 10, "{seen:?}");
    assert!(
        vehicles.iter().all(|(_, ppid, _)| *ppid == launcher_pid),
        "{seen:?}"
    );
    let ids: std::collections::BTreeSet<String> = vehicles
        .iter()
        .map(|(_, _, c)| {
            c.split("--vehicle-id ")
                .nth(1)
                .unwrap()
                .split(' ')
                .next()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(ids.len(), 10);
    assert!(seen
        .iter()
        .any(|(_, ppid, c)| c.contains(" clock ") && *ppid == launcher_pid));
    let (code, summary) = launched.finish();
    assert_eq!(code, 0);
    assert_eq!(summary["ticks"], 250);
    assert_eq!(summary["run_id"], run_id.as_str());
    let reference = sim(&case3, &dir.path().join("sim.log"), &args);
    assert_eq!(summary["trajectory_digest"], reference["trajectory_digest"]);
    for key in [
        "min_gap",
        "emergency_ticks",
        "packets_delivered",
        "fallbacks",
        "collisions",
    ] {
        assert_eq!(summary[key], reference[key], "{key}");
    }
    assert_eq!(summary["deadline_misses"], 0);
    // Nothing of the run is left.
    assert!(eventually(Duration::from_secs(5), || processes_with(
        &run_id
    )
    .is_empty()));
    assert_eq!(files_with(&run_id), Vec::<std::path::PathBuf>::new());
}

#[test]
fn every_scenario_model_gives_the_digest_of_sim() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    // The overrides of --set reach every process of the run: a time gap and a comfort
    // bound that only the vehicle processes' controllers read.
    let set = ["--set", "tau=0.6", "--set", "vehicle.jerk_min=-3.5"];
    for (name, extra) in [
        ("bursty", &[][..]),
        ("delayed", &[]),
        ("noisy-radar", &[]),
        ("truck", &[]),
        ("mismatch", &[]),
        ("no-v2x", &set[..]),
        ("stop-and-go", &[]),
    ] {
        let args: Vec<&str> = ["--duration", "20"].iter().chain(extra).copied().collect();
        let args = args.as_slice();
        let config = format!(
            "{}/configs/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let launched = launch(&config, &dir.path().join(format!("{name}-run.log")), args);
        let (code, summary) = launched.finish();
        assert_eq!(code, 0, "{name}");
        let reference = sim(&config, &dir.path().join(format!("{name}-sim.log")), args);
        assert_eq!(
            summary["trajectory_digest"], reference["trajectory_digest"],
            "{name}"
        );
        assert_eq!(
            summary["packets_stale"], reference["packets_stale"],
            "{name}"
        );
        assert_eq!(summary["deadline_misses"], 0, "{name}");
    }
}

#[test]
fn two_platoons_at_once_do_not_interfere() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let case3 = config("case3-dh-dhsmpc");
    let a = launch(
        &case3,
        &dir.path().join("a.log"),
        &["--duration", "6", "--seed", "1"],
    );
    let b = launch(
        &case3,
        &dir.path().join("b.log"),
        &["--duration", "6", "--seed", "2"],
    );
    assert_ne!(a.run_id, b.run_id);
    let (ids, ((ca, sa), (cb, sb))) = (
        (a.run_id.clone(), b.run_id.clone()),
        (a.finish(), b.finish()),
    );
    assert_eq!((ca, cb), (0, 0));
    let ra = sim(
        &case3,
        &dir.path().join("ra.log"),
        &["--duration", "6", "--seed", "1"],
    );
    let rb = sim(
        &case3,
        &dir.path().join("rb.log"),
        &["--duration", "6", "--seed", "2"],
    );
    assert_eq!(sa["trajectory_digest"], ra["trajectory_digest"]);
    assert_eq!(sb["trajectory_digest"], rb["trajectory_digest"]);
    assert_ne!(sa["trajectory_digest"], sb["trajectory_digest"]);
    for id in [ids.0, ids.1] {
        assert!(eventually(Duration::from_secs(5), || processes_with(&id).is_empty()));
        assert!(files_with(&id).is_empty());
    }
}

#[test]
fn ctrl_c_stops_everything_prints_what_ran_and_exits_130() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("int.log");
    let launched = launch(&config("case3-dh-dhsmpc"), &log, &["--realtime"]);
    let run_id = launched.run_id.clone();
    assert!(eventually(Duration::from_secs(20), || {
        platoon_files::read_log(&log).is_ok_and(|l| l.ticks.len() >= 10)
    }));
    // SAFETY: kill(2) on our own child.
    unsafe {
        libc::kill(launched.child.id() as i32, libc::SIGINT);
    }
    let (code, summary) = launched.finish();
    assert_eq!(code, 130);
    let ticks = summary["ticks"].as_u64().unwrap();
    assert!((10..600).contains(&ticks), "{ticks}");
    let read = platoon_files::read_log(&log).unwrap();
    assert!(!read.truncated, "the clock closes the log on a signal");
    assert_eq!(read.ticks.len() as u64, ticks);
    assert!(eventually(Duration::from_secs(5), || processes_with(
        &run_id
    )
    .is_empty()));
    assert!(
        eventually(Duration::from_secs(5), || files_with(&run_id).is_empty()),
        "files left: {:?}",
        files_with(&run_id)
    );
}

#[test]
fn a_monitor_attached_mid_run_sees_every_vehicle_and_changes_nothing() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let case3 = config("case3-dh-dhsmpc");
    let args = ["--duration", "30", "--seed", "2"];
    let launched = launch(&case3, &dir.path().join("m.log"), &args);
    let run_id = launched.run_id.clone();
    let output = platoon()
        .args(["monitor", "--run", &run_id, "--json", "--count", "15"])
        .output()
        .unwrap();
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 15);
    let ticks: Vec<u64> = lines.iter().map(|l| l["tick"].as_u64().unwrap()).collect();
    assert!(
        ticks.windows(2).all(|w| w[1] > w[0]),
        "strictly increasing: {ticks:?}"
    );
    for line in &lines {
        assert_eq!(line["run_id"], run_id.as_str());
        let vehicles = line["vehicles"].as_array().unwrap();
        assert_eq!(vehicles.len(), 10);
        assert!(vehicles[0]["gap"].is_null() && vehicles[0]["packet_age"].is_null());
        assert!(vehicles[5]["gap"].as_f64().unwrap() > 0.0);
        for key in ["v", "a", "u", "mode", "packets_lost", "solve_time_us"] {
            assert!(!vehicles[3][key].is_null(), "{key}");
        }
    }
    let (code, summary) = launched.finish();
    assert_eq!(code, 0);
    let reference = sim(&case3, &dir.path().join("ms.log"), &args);
    assert_eq!(
        summary["trajectory_digest"], reference["trajectory_digest"],
        "monitors change nothing"
    );
    assert!(eventually(Duration::from_secs(5), || processes_with(
        &run_id
    )
    .is_empty()));
    assert!(
        eventually(Duration::from_secs(5), || files_with(&run_id).is_empty()),
        "files left: {:?}",
        files_with(&run_id)
    );
}

/// Two runs at once never confuse the monitor: by name it attaches to the one named,
/// without `--run` to the newest, and off a terminal its lines stay within 80 columns.
#[test]
fn with_two_named_runs_the_monitor_attaches_by_name_or_to_the_newest() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let case3 = config("case3-dh-dhsmpc");
    let paced = ["--duration", "20", "--realtime", "--rate", "4"];
    let first = launch(
        &case3,
        &dir.path().join("a.log"),
        &[&paced[..], &["--name", "trial-a"]].concat(),
    );
    // Start times in /proc have a 10 ms resolution: keep the runs apart.
    std::thread::sleep(Duration::from_millis(500));
    let second = launch(
        &case3,
        &dir.path().join("b.log"),
        &[&paced[..], &["--name", "trial-b"]].concat(),
    );
    assert!(first.run_id.starts_with("trial-a-") && second.run_id.starts_with("trial-b-"));
    let watched = |args: &[&str]| -> (i32, String) {
        let out = platoon().arg("monitor").args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(!stderr.contains("panicked"), "{stderr}");
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8(out.stdout).unwrap(),
        )
    };
    let run_of = |stdout: &str| -> String {
        let line: serde_json::Value = serde_json::from_str(stdout.lines().next().unwrap()).unwrap();
        line["run_id"].as_str().unwrap().to_string()
    };
    let (code, out) = watched(&["--run", "trial-a", "--json", "--count", "2"]);
    assert_eq!(code, 0);
    assert_eq!(run_of(&out), first.run_id);
    let (code, out) = watched(&["--json", "--count", "2"]);
    assert_eq!(code, 0);
    assert_eq!(run_of(&out), second.run_id, "the newest run");
    let (code, out) = watched(&["--run", &first.run_id, "--count", "12"]);
    assert_eq!(code, 0);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], format!("run {}: 10 vehicles", first.run_id));
    assert!(lines.len() >= 2, "{out}");
    assert!(lines.iter().all(|l| l.len() <= 80), "{out}");
    assert!(
        lines[1].starts_with("tick ") && lines[1].contains("gap"),
        "{out}"
    );
    let (code, out) = watched(&["--list"]);
    assert_eq!(code, 0);
    assert!(
        out.contains(&first.run_id) && out.contains(&second.run_id),
        "{out}"
    );
    for launched in [first, second] {
        assert_eq!(launched.finish().0, 0);
    }
}
