//! The command line's contract, one test per rule, each against the real binary: flags
//! are checked before a run starts and blamed by name, output paths are checked before
//! the first tick, `--json` means JSON only on stdout, a signal ends a run with what ran,
//! and collisions fail a run only when asked to.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{config, one_platoon_at_a_time, platoon};
use serde_json::Value;

fn output(args: &[&str]) -> Output {
    platoon().args(args).stdin(Stdio::null()).output().unwrap()
}

/// Exit code 2 and exactly one line on stderr, which contains every one of `words`.
fn assert_bad_input(out: &Output, words: &[&str]) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr:?}");
    for w in words {
        assert!(stderr.contains(w), "{w:?} not in {stderr:?}");
    }
    assert!(!stderr.contains("panicked"), "{stderr}");
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn bad_durations_blame_the_flag_not_the_config() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("x.log");
    let case1 = config("case1-dhmpc");
    for (value, why) in [
        ("-3", "positive"),
        ("0", "positive"),
        ("nan", "positive"),
        ("0.15", "whole number of ticks"),
    ] {
        for sub in ["sim", "run"] {
            let out = output(&[sub, &case1, "--duration", value, "--out", path_str(&log)]);
            assert_bad_input(&out, &["--duration", why]);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(!stderr.contains("case1-dhmpc.toml"), "{stderr}");
            assert!(!log.exists(), "{sub} --duration {value}: nothing may run");
        }
    }
}

#[test]
fn rate_must_be_in_range_and_needs_realtime() {
    let case1 = config("case1-dhmpc");
    for rate in ["0", "-1", "1e-300", "1e9", "inf"] {
        let out = output(&["run", &case1, "--realtime", "--rate", rate]);
        assert_bad_input(&out, &["--rate", "0.001", "1000"]);
    }
    let out = output(&["run", &case1, "--rate", "2"]);
    assert_bad_input(&out, &["--rate", "--realtime"]);
}

#[test]
fn run_names_are_checked_and_ids_end_in_a_ulid() {
    let case1 = config("case1-dhmpc");
    let too_long = "n".repeat(38);
    for name in ["Trial", "a--b", "-a", "a-", "", "a b", too_long.as_str()] {
        for sub in ["sim", "run"] {
            let flag = format!("--name={name}");
            let out = output(&[sub, &case1, "--duration", "1", &flag]);
            assert_bad_input(&out, &["--name", "37"]);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let mut ids = Vec::new();
    for _ in 0..2 {
        let log = dir.path().join("n.log");
        let out = output(&[
            "sim",
            &case1,
            "--duration",
            "1",
            "--name",
            &"n".repeat(37),
            "--json",
            "--out",
            path_str(&log),
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
        let id = summary["run_id"].as_str().unwrap().to_string();
        let (name, unique) = id.rsplit_once('-').unwrap();
        assert_eq!(name, "n".repeat(37));
        assert_eq!(unique.len(), 26, "{id}");
        let crockford =
            |c: char| c.is_ascii_digit() || (c.is_ascii_lowercase() && !"ilou".contains(c));
        assert!(unique.chars().all(crockford), "{id}");
        assert_eq!(id.len(), 64);
        ids.push(id);
    }
    assert_ne!(ids[0], ids[1]);
}

#[test]
fn output_paths_are_checked_before_the_run_starts() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("x.log");
    let a_file = dir.path().join("a-file");
    std::fs::write(&a_file, "").unwrap();
    let case2 = config("case2-dhsmpc");
    let under_a_file = a_file.join("fig.svg");
    let cases: [(&str, String, &str); 4] = [
        (
            "--svg",
            path_str(&dir.path().join("fig.pdf")).to_string(),
            ".svg or .png",
        ),
        ("--svg", path_str(&under_a_file).to_string(), "--svg"),
        (
            "--csv",
            path_str(&a_file.join("t.csv")).to_string(),
            "--csv",
        ),
        ("--out", path_str(dir.path()).to_string(), "folder"),
    ];
    for sub in ["sim", "run"] {
        for (flag, value, word) in &cases {
            let started = Instant::now();
            let mut args = vec![sub, case2.as_str(), flag, value.as_str()];
            if *flag != "--out" {
                args.extend(["--out", path_str(&log)]);
            }
            let out = output(&args);
            assert_bad_input(&out, &[flag, word]);
            // DHSMPC takes seconds; the refusal comes before any of it.
            assert!(
                started.elapsed() < Duration::from_secs(2),
                "{sub} {flag} {value}"
            );
            assert!(!log.exists(), "{sub} {flag} {value}: no run");
        }
    }
}

#[test]
fn with_json_stdout_holds_only_the_summary() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let case1 = config("case1-dhmpc");
    for sub in ["sim", "run"] {
        let log = dir.path().join(format!("{sub}.log"));
        let out = output(&[
            sub,
            &case1,
            "--duration",
            "2",
            "--json",
            "--out",
            path_str(&log),
        ]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8(out.stdout).unwrap();
        assert_eq!(stdout.lines().count(), 1, "{sub}: {stdout:?}");
        let summary: Value = serde_json::from_str(&stdout).unwrap();
        assert_eq!(summary["ticks"], 20);
        assert_eq!(summary["complete"], true);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("run "),
            "the banner is on stderr: {stderr:?}"
        );
    }
}

/// SIGTERM mid-run: exit 130, the summary of what ran with `"complete": false`, and a
/// log that holds every tick the summary counts.
fn stopped_by_sigterm(sub: &str) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("stopped.log");
    let child = platoon()
        .args([
            sub,
            &config("case1-dhsmpc"),
            "--json",
            "--out",
            path_str(&log),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let ticking = common::eventually(Duration::from_secs(30), || {
        platoon_files::read_log(&log).is_ok_and(|l| l.ticks.len() >= 5)
    });
    assert!(ticking, "{sub} never logged 5 ticks");
    // SAFETY: kill(2) on our own child.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["complete"], false);
    let ticks = summary["ticks"].as_u64().unwrap();
    assert!((5..600).contains(&ticks), "{ticks}");
    let recorded = platoon_files::read_log(&log).unwrap();
    assert_eq!(
        recorded.ticks.len() as u64,
        ticks,
        "every counted tick is in the log"
    );
}

#[test]
fn sigterm_during_sim_keeps_the_log_prints_the_summary_and_exits_130() {
    stopped_by_sigterm("sim");
}

#[test]
fn sigterm_during_run_keeps_the_log_prints_the_summary_and_exits_130() {
    let _one = one_platoon_at_a_time();
    stopped_by_sigterm("run");
}

#[test]
fn a_collision_is_a_result_unless_fail_on_collision_is_given() {
    let dir = tempfile::tempdir().unwrap();
    let case3 = config("case3-dhmpc");
    let log = dir.path().join("c.log");
    let plain = output(&["sim", &case3, "--json", "--out", path_str(&log)]);
    assert_eq!(plain.status.code(), Some(0));
    let summary: Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert!(
        !summary["collisions"].as_array().unwrap().is_empty(),
        "case 3 DHMPC collides"
    );
    let strict = output(&[
        "sim",
        &case3,
        "--json",
        "--fail-on-collision",
        "--out",
        path_str(&log),
    ]);
    assert_eq!(strict.status.code(), Some(1));
    let again: Value = serde_json::from_slice(&strict.stdout).unwrap();
    assert_eq!(
        again["trajectory_digest"], summary["trajectory_digest"],
        "same run, same summary"
    );
    assert!(String::from_utf8_lossy(&strict.stderr).contains("collision"));
    let safe = output(&[
        "sim",
        &config("case1-dhmpc"),
        "--duration",
        "5",
        "--fail-on-collision",
        "--out",
        path_str(&log),
    ]);
    assert_eq!(safe.status.code(), Some(0), "no collision, no failure");
}

#[test]
fn soak_without_json_prints_a_human_summary() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "soak",
            &config("case1-dhmpc"),
            "--duration",
            "3",
            "--kill-every",
            "100",
        ])
        .arg("--out")
        .arg(dir.path().join("soak.log"))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.starts_with("soak pass: 30 ticks, 0 kills, 0 restarts, 0 collisions"),
        "{stdout}"
    );
    assert!(
        stdout.contains("memory [KiB]:") && stdout.contains("digest "),
        "{stdout}"
    );
    assert!(
        serde_json::from_str::<Value>(stdout.lines().last().unwrap()).is_err(),
        "not JSON"
    );
}

/// Completion scripts and man pages come from the command-line definition itself: every
/// public subcommand is in them, the internal ones are not.
#[test]
fn completions_and_man_pages_cover_every_public_subcommand() {
    let public = [
        "run",
        "sim",
        "sweep",
        "monitor",
        "report",
        "verify",
        "completions",
    ];
    for shell in ["bash", "zsh", "fish"] {
        let out = output(&["completions", shell]);
        assert_eq!(out.status.code(), Some(0), "{shell}");
        let script = String::from_utf8(out.stdout).unwrap();
        for sub in public {
            assert!(script.contains(sub), "{shell} completes {sub}");
        }
        assert!(!script.contains("vehicle-id"), "{shell}: no internal flag");
    }
    let tcsh = output(&["completions", "tcsh"]);
    assert_eq!(tcsh.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&tcsh.stderr).contains("possible values: bash"));

    let page = String::from_utf8(output(&["man"]).stdout).unwrap();
    assert!(page.contains(".TH platoon 1"), "{page}");
    for sub in public {
        assert!(page.contains(sub), "man page names {sub}");
    }
    let dir = tempfile::tempdir().unwrap();
    let out = output(&["man", "--dir", path_str(dir.path())]);
    assert_eq!(out.status.code(), Some(0));
    let run_page = std::fs::read_to_string(dir.path().join("platoon-run.1")).unwrap();
    assert!(
        run_page.contains("realtime"),
        "platoon-run.1 documents --realtime"
    );
    assert!(
        !dir.path().join("platoon-vehicle.1").exists(),
        "internal: no page"
    );
    let missing = dir.path().join("missing");
    assert_bad_input(&output(&["man", "--dir", path_str(&missing)]), &["--dir"]);
}

/// Logging of every process of a run: `-q` leaves stderr empty for a clean run, `-v`
/// adds the clock agent's per-tick lines, a vehicle's own warnings carry its id, and
/// none of it reaches stdout (`--json` stays one JSON object).
#[test]
fn quiet_verbose_and_prefixed_logs_never_touch_stdout() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("x.log");
    let case3 = config("case3-dh-dhsmpc");
    let run = |extra: &[&str]| {
        let mut args = vec!["run", &case3, "--out", path_str(&log)];
        args.extend_from_slice(extra);
        let out = output(&args);
        assert_eq!(out.status.code(), Some(0), "{out:?}");
        out
    };
    let quiet = run(&["-q", "--json", "--duration", "1"]);
    assert_eq!(
        String::from_utf8_lossy(&quiet.stderr),
        "",
        "-q: nothing on stderr"
    );
    let verbose = run(&["-v", "--json", "--duration", "1"]);
    let stderr = String::from_utf8_lossy(&verbose.stderr);
    for tick in 0..10 {
        assert!(
            stderr.contains(&format!("clock: debug: tick {tick}: ")),
            "{stderr}"
        );
    }
    assert!(
        stderr.starts_with("platoon run: run case3-dh-dhsmpc-"),
        "{stderr}"
    );
    for out in [&quiet, &verbose] {
        let summary: Value = serde_json::from_slice(&out.stdout).expect("exactly JSON");
        assert_eq!(summary["ticks"], 10);
    }
    // Vehicle 2 sends garbage: vehicle 3's process warns, prefixed with its id.
    let faulty = run(&["--fault", "2:garbage-packets", "--duration", "2"]);
    let stderr = String::from_utf8_lossy(&faulty.stderr);
    assert!(
        stderr.contains("vehicle 3: warning: tick 1: rejected a packet"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("clock: debug"),
        "no debug lines without -v"
    );
}
