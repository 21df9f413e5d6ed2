//! Mixed fleets, model mismatch, vehicles without V2X, drive cycles and `--set`, checked
//! on what `platoon sim` writes (scenarios.md sections 3, 5 and 6).

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::sim;
use platoon_shared::runlog::{RunLog, SolveStatus};

fn scenario(name: &str) -> String {
    format!(
        "{}/configs/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn read(path: &Path) -> RunLog {
    platoon_files::read_log(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn tmp(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

#[test]
fn a_vehicle_override_changes_that_vehicles_bounds_only() {
    let dir = tempfile::tempdir().unwrap();
    let log_path = tmp(&dir, "truck.log");
    sim(&scenario("truck"), &log_path, &["--duration", "30"]);
    let log = read(&log_path);
    let (mut truck_min, mut cars_min) = (f64::INFINITY, f64::INFINITY);
    for record in &log.ticks {
        for (i, v) in record.vehicles.iter().enumerate() {
            if i == 4 {
                truck_min = truck_min.min(v.input);
                assert!(v.accel >= -3.0 - 1e-6, "tick {}: {}", record.tick, v.accel);
            } else {
                cars_min = cars_min.min(v.input);
            }
        }
    }
    // The leader's stop at 15 s drives the cars to their emergency brake, -4; the truck
    // brakes with all it has, which is -3.
    assert!((truck_min - -3.0).abs() < 1e-6, "truck {truck_min}");
    assert!((cars_min - -4.0).abs() < 1e-6, "cars {cars_min}");
    // Its length is the plant's: the gap behind it is measured to its 16.5 m.
    let start = &log.ticks[0].vehicles;
    let spacing = start[3].position - start[4].position;
    assert!(
        (spacing - (16.5 + 0.7 * 27.0 + 2.0)).abs() < 0.1,
        "{spacing}"
    );
}

#[test]
fn a_plant_override_leaves_the_controllers_model_alone() {
    let dir = tempfile::tempdir().unwrap();
    let dump = tmp(&dir, "instances");
    let log_path = tmp(&dir, "mismatch.log");
    sim(
        &scenario("mismatch"),
        &log_path,
        &[
            "--duration",
            "2",
            "--dump-instances",
            dump.to_str().unwrap(),
        ],
    );
    // The step problem of vehicle 3 plans with the [vehicle] model, f = 10 ...
    for vehicle in [2, 3, 6] {
        let text = std::fs::read_to_string(dump.join(format!("t5-v{vehicle}.json"))).unwrap();
        let instance: serde_json::Value = serde_json::from_str(&text).unwrap();
        let params = &instance["params"];
        assert_eq!(params["f"], 10.0, "vehicle {vehicle}");
        assert_eq!(
            (params["u_min"].as_f64(), params["a_min"].as_f64()),
            (Some(-4.0), Some(-4.0))
        );
    }
    // ... while its plant responds with f = 4: a+ = (1 - 0.4) a + 0.4 u, and vehicle 2's
    // with f = 10 (a+ = u).
    let log = read(&log_path);
    for pair in log.ticks.windows(2) {
        let (before, after) = (&pair[0].vehicles, &pair[1].vehicles);
        let slow = 0.6 * before[3].accel + 0.4 * after[3].input;
        assert!(
            (after[3].accel - slow).abs() < 1e-12,
            "tick {}",
            pair[1].tick
        );
        assert!((after[2].accel - after[2].input).abs() < 1e-12);
    }
}

#[test]
fn an_acc_vehicle_neither_sends_nor_uses_packets() {
    let dir = tempfile::tempdir().unwrap();
    let log_path = tmp(&dir, "no-v2x.log");
    let summary = sim(&scenario("no-v2x"), &log_path, &["--duration", "20"]);
    let log = read(&log_path);
    let mut delivered_to = [0u32; 10];
    for record in &log.ticks {
        for d in &record.deliveries {
            assert_ne!(d.sender, 3, "vehicle 3 has no radio");
            if d.delivered {
                delivered_to[d.receiver as usize] += 1;
            }
        }
        for i in [3, 4] {
            let v = &record.vehicles[i];
            // Vehicle 3 has no radio, vehicle 4 nobody to listen to: neither ever holds
            // a packet, and nothing counts as lost on a link that does not exist.
            assert_ne!(v.status, SolveStatus::Watchdog);
            assert_eq!(v.packet_age, None, "tick {}", record.tick);
            assert_eq!(v.packets_lost, 0);
        }
    }
    assert_eq!(delivered_to[3], 0);
    assert_eq!(delivered_to[4], 0);
    assert!(delivered_to[2] > 0);
    assert!(delivered_to[5] > 0);
    assert!(summary["trajectory_digest"].is_string());
}

#[test]
fn a_drive_cycle_leads_the_platoon_and_the_log_holds_its_content() {
    let dir = tempfile::tempdir().unwrap();
    let log_path = tmp(&dir, "cycle.log");
    sim(&scenario("stop-and-go"), &log_path, &["--duration", "30"]);
    let log = read(&log_path);
    let csv = std::fs::read_to_string(format!(
        "{}/configs/profiles/stop-and-go.csv",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let text = &log.header.config_text;
    let config = platoon_shared::config::parse(Path::new("x.toml"), text).unwrap();
    assert_eq!(config.leader.profile_csv, None, "{text}");
    assert_eq!(
        config.leader.profile_csv_text.as_deref(),
        Some(csv.as_str())
    );
    // The cycle stops the leader from 18 s to 24 s.
    let leader_at = |t: f64| log.ticks[(t / 0.1) as usize - 1].vehicles[0].speed;
    assert!(leader_at(23.0) < 0.5, "{}", leader_at(23.0));
    assert!((leader_at(6.0) - 15.0).abs() < 0.5);
}

#[test]
fn set_overrides_reach_the_run_and_the_log_records_them() {
    let dir = tempfile::tempdir().unwrap();
    let case3 = format!(
        "{}/configs/paper/case3-dhmpc.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let plain = sim(&case3, &tmp(&dir, "a.log"), &["--duration", "3"]);
    let log_path = tmp(&dir, "b.log");
    let set = sim(
        &case3,
        &log_path,
        &["--duration", "3", "--set", "tau=1.2", "--set", "vehicles=4"],
    );
    assert_ne!(plain["trajectory_digest"], set["trajectory_digest"]);
    assert_eq!(set["min_gap"].as_array().unwrap().len(), 3);
    let log = read(&log_path);
    assert!(log.header.config_text.contains("tau = 1.2"));
    assert_eq!(log.header.vehicles, 4);
    // The same run written as a file gives the same digest.
    let file = tmp(&dir, "written.toml");
    std::fs::write(&file, &log.header.config_text).unwrap();
    let written = sim(
        file.to_str().unwrap(),
        &tmp(&dir, "c.log"),
        &["--duration", "3"],
    );
    assert_eq!(written["trajectory_digest"], set["trajectory_digest"]);
    // `report` computes from the resolved config (tau = 1.2 here), not the file's text.
    let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["report", "--json"])
        .arg(&log_path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let from_written = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["report", "--json"])
        .arg(tmp(&dir, "c.log"))
        .output()
        .unwrap();
    let expected: serde_json::Value = serde_json::from_slice(&from_written.stdout).unwrap();
    assert_eq!(report["tau"], 1.2);
    assert_eq!(report["followers"], expected["followers"]);
}

#[test]
fn bad_set_flags_exit_2_naming_the_flag_on_every_command() {
    let case3 = format!(
        "{}/configs/paper/case3-dhmpc.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    for command in ["check", "sim", "run"] {
        for (set, expected) in [
            ("taux=1", "platoon: --set taux: unknown key `taux`"),
            (
                "tau=fast",
                "platoon: --set tau: expected a number in seconds",
            ),
            ("novalue", "platoon: --set novalue: expected KEY=VALUE"),
            ("vehicle_override=3", "platoon: --set vehicle_override: "),
        ] {
            let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
                .args([command, &case3, "--set", set])
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{command} {set}: {stderr}");
            assert_eq!(stderr.lines().count(), 1, "{stderr}");
            assert!(stderr.starts_with(expected), "{command} {set}: {stderr}");
        }
    }
}
