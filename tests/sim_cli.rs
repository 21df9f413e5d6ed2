//! `platoon sim` end to end: determinism, seeds, the run log, and the summary contract.

use std::path::{Path, PathBuf};
use std::process::Command;

use platoon_shared::runlog::RunLogWriter;
use serde_json::Value;

const CASE3: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/configs/paper/case3-dh-dhsmpc.toml"
);

fn sim(config: &str, out: &Path, extra: &[&str]) -> Value {
    let output = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["sim", config, "--json", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    let stdout = String::from_utf8(output.stdout).unwrap();
    serde_json::from_str(stdout.lines().last().expect("a summary line")).unwrap()
}

/// The log re-encoded with what can never repeat (run id, wall-clock solve times)
/// masked: two runs of the same config and seed must give these same bytes.
fn canonical_bytes(path: &Path) -> Vec<u8> {
    let mut log = platoon_files::read_log(path).unwrap();
    assert!(!log.truncated);
    log.header.run_id.clear();
    let mut out = Vec::new();
    let mut writer = RunLogWriter::new(&mut out, &log.header).unwrap();
    for mut tick in log.ticks {
        for v in &mut tick.vehicles {
            v.solve_time_us = 0.0;
        }
        writer.write_tick(&tick).unwrap();
    }
    let footer = writer.finish().unwrap();
    assert_eq!(
        Some(footer),
        log.footer,
        "the footer is recomputed identically"
    );
    out
}

fn tmp(dir: &tempfile::TempDir, name: &str) -> PathBuf {
    dir.path().join(name)
}

#[test]
fn the_same_config_and_seed_give_the_same_log_bytes_and_digest() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (tmp(&dir, "a.log"), tmp(&dir, "b.log"));
    let sa = sim(CASE3, &a, &["--duration", "12", "--seed", "3"]);
    let sb = sim(CASE3, &b, &["--duration", "12", "--seed", "3"]);
    assert_eq!(sa["trajectory_digest"], sb["trajectory_digest"]);
    assert_ne!(sa["run_id"], sb["run_id"], "run ids are unique");
    assert_eq!(canonical_bytes(&a), canonical_bytes(&b));
    // The summary's digest is the log's footer digest.
    let log = platoon_files::read_log(&a).unwrap();
    assert_eq!(sa["trajectory_digest"], log.footer.unwrap().digest.as_str());
    assert_eq!(sa["ticks"], 120);
    assert_eq!(log.ticks.len(), 120);
}

/// The vehicles of a tick are solved in parallel: the log bytes (solve times masked) do
/// not depend on the number of threads.
#[test]
fn the_thread_count_changes_nothing_but_the_wall_time() {
    let dir = tempfile::tempdir().unwrap();
    let logs: Vec<PathBuf> = ["1", "2", "3"]
        .iter()
        .map(|n| {
            let log = tmp(&dir, &format!("threads{n}.log"));
            let s = sim(
                CASE3,
                &log,
                &["--duration", "12", "--seed", "8", "--threads", n],
            );
            assert_eq!(s["ticks"], 120);
            log
        })
        .collect();
    let one = canonical_bytes(&logs[0]);
    for log in &logs[1..] {
        assert!(canonical_bytes(log) == one, "{}", log.display());
    }
    let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["sim", CASE3, "--threads", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--threads"));
}

#[test]
fn other_seeds_give_other_delivery_patterns() {
    let dir = tempfile::tempdir().unwrap();
    let runs: Vec<(Value, Vec<bool>)> = [1u64, 2]
        .iter()
        .map(|seed| {
            let out = tmp(&dir, &format!("s{seed}.log"));
            let s = sim(
                CASE3,
                &out,
                &["--duration", "6", "--seed", &seed.to_string()],
            );
            let pattern = platoon_files::read_log(&out)
                .unwrap()
                .ticks
                .iter()
                .flat_map(|t| t.deliveries.iter().map(|d| d.delivered).collect::<Vec<_>>())
                .collect();
            (s, pattern)
        })
        .collect();
    assert_eq!(runs[0].1.len(), runs[1].1.len(), "the same schedule");
    assert_ne!(runs[0].1, runs[1].1, "different drops");
    assert_ne!(
        runs[0].0["trajectory_digest"],
        runs[1].0["trajectory_digest"]
    );
}

#[test]
fn the_summary_has_every_field_of_the_contract() {
    let dir = tempfile::tempdir().unwrap();
    let out = tmp(&dir, "c.log");
    let s = sim(CASE3, &out, &["--duration", "3"]);
    for key in [
        "run_id",
        "vehicles",
        "ticks",
        "collisions",
        "min_gap",
        "emergency_ticks",
        "fallbacks",
        "deadline_misses",
        "agent_restarts",
        "packets_scheduled",
        "packets_delivered",
        "packets_rejected",
        "solve_time_us",
        "trajectory_digest",
    ] {
        assert!(s.get(key).is_some(), "missing {key}");
    }
    assert_eq!(s["vehicles"], 10);
    assert_eq!(s["ticks"], 30);
    assert_eq!(s["min_gap"].as_array().unwrap().len(), 9);
    assert_eq!(s["emergency_ticks"].as_array().unwrap().len(), 9);
    // Period 10 ticks, packets sent at 0, 10, 20 reach 9 receivers at 1, 11, 21.
    assert_eq!(s["packets_scheduled"], 27);
    let delivered = s["packets_delivered"].as_u64().unwrap();
    assert!(delivered > 0 && delivered < 27, "25 % loss: {delivered}");
    assert_eq!(s["trajectory_digest"].as_str().unwrap().len(), 64);
    for q in ["p50", "p99", "max"] {
        assert!(s["solve_time_us"][q].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn dump_instances_writes_every_step_problem_solvable_by_platoon_solve() {
    let dir = tempfile::tempdir().unwrap();
    let dump = dir.path().join("instances");
    sim(
        CASE3,
        &tmp(&dir, "d.log"),
        &[
            "--duration",
            "0.3",
            "--dump-instances",
            dump.to_str().unwrap(),
        ],
    );
    let mut names: Vec<String> = std::fs::read_dir(&dump)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names.len(), 30, "3 ticks x 10 vehicles");
    assert!(names.contains(&"t2-v9.json".to_string()));
    let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["solve"])
        .arg(dump.join("t1-v3.json"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "optimal");
}

#[test]
fn bad_configs_and_overrides_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "vehicles = 10\ntau = -1.0\n").unwrap();
    for args in [
        vec!["sim", bad.to_str().unwrap()],
        vec!["sim", CASE3, "--duration", "-5"],
        vec!["sim", "/nonexistent.toml"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"));
    }
    let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(["sim", bad.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("tau") && stderr.contains("bad.toml"),
        "{stderr}"
    );
}
