//! Defects an adversarial probe of the runtime found, each reproduced from outside: a
//! clock agent that would not stop, a stalled real-time clock that caught up blind, run
//! ids the monitor could not see, flags that ran zero ticks, outputs that overwrote their
//! inputs, and an unbounded GP window.

mod common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{
    config, eventually, launch, one_platoon_at_a_time, platoon, platoon_output, processes_with,
};

fn signal(pid: u32, sig: i32) {
    // SAFETY: kill(2) on a process of the run under test.
    unsafe {
        libc::kill(pid as i32, sig);
    }
}

fn clock_pid(run_id: &str) -> Option<u32> {
    processes_with(run_id)
        .into_iter()
        .find(|(_, _, c)| c.contains(" clock "))
        .map(|(pid, _, _)| pid)
}

#[test]
fn sigterm_stops_a_slow_real_time_run_at_once_and_leaves_nothing() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    // One tick per 100 s of wall time: before, the clock slept through SIGTERM.
    let launched = launch(
        &config("case1-dhmpc"),
        &dir.path().join("slow.log"),
        &["--realtime", "--rate", "0.001", "--duration", "1"],
    );
    let run_id = launched.run_id.clone();
    assert!(eventually(Duration::from_secs(10), || clock_pid(&run_id).is_some()));
    std::thread::sleep(Duration::from_millis(500));
    let asked = Instant::now();
    signal(launched.child.id(), libc::SIGTERM);
    let (code, summary) = launched.finish();
    assert_eq!(code, 130, "{summary}");
    assert!(
        asked.elapsed() < Duration::from_secs(5),
        "{:?}",
        asked.elapsed()
    );
    assert!(
        eventually(Duration::from_secs(3), || processes_with(&run_id)
            .is_empty()),
        "{:?}",
        processes_with(&run_id)
    );
}

#[test]
fn a_stalled_real_time_clock_reanchors_instead_of_missing_every_deadline() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let launched = launch(
        &config("case1-dhmpc"),
        &dir.path().join("stall.log"),
        &["--realtime", "--duration", "6"],
    );
    let run_id = launched.run_id.clone();
    let ticking = eventually(Duration::from_secs(10), || {
        platoon_files::read_log(&dir.path().join("stall.log")).is_ok_and(|l| l.ticks.len() >= 10)
    });
    assert!(ticking);
    let clock = clock_pid(&run_id).expect("a clock agent");
    signal(clock, libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(3));
    signal(clock, libc::SIGCONT);
    let (code, summary) = launched.finish();
    assert_eq!(code, 0, "{summary}");
    assert_eq!(summary["ticks"], 60);
    assert!(summary["stalls"].as_u64().unwrap() >= 1, "{summary}");
    // Before: about 290 misses (every vehicle on the watchdog for some 30 ticks). Now at
    // most one tick's worth.
    let misses = summary["deadline_misses"].as_u64().unwrap();
    assert!(misses <= 10, "{misses} deadline misses: {summary}");
}

#[test]
fn odd_config_names_give_valid_run_ids_that_run() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(config("case1-dhmpc")).unwrap();
    let long = format!("{}.toml", "Long".repeat(50));
    for name in [
        "Case3.toml",
        "my run (copy).toml",
        "Ünïcödé Läuf.toml",
        long.as_str(),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, &text).unwrap();
        let log = dir.path().join("odd.log");
        let args = [path.to_str().unwrap(), "--duration", "1", "--json", "--out"];
        for sub in ["sim", "run"] {
            let out = platoon()
                .arg(sub)
                .args(args)
                .arg(&log)
                .stdin(Stdio::null())
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(0), "{sub} {name}: {stderr}");
            let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
            let id = summary["run_id"].as_str().unwrap();
            assert!(platoon_wire::names::valid_run_id(id), "{name}: {id}");
        }
    }
}

#[test]
fn a_duration_shorter_than_one_tick_is_refused() {
    for value in ["1e-12", "0.04"] {
        let (code, _, stderr) =
            platoon_output(&["sim", &config("case1-dhmpc"), "--duration", value]);
        assert_eq!(code, 2, "{value}: {stderr}");
        assert!(stderr.contains("--duration"), "{stderr}");
    }
}

#[test]
fn outputs_never_overwrite_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("s.toml");
    let text = std::fs::read_to_string(config("case1-dhmpc")).unwrap();
    std::fs::write(&cfg, &text).unwrap();
    let cfg_str = cfg.to_str().unwrap();
    for flag in ["--out", "--svg", "--csv"] {
        let mut args = vec!["sim", cfg_str, "--duration", "1"];
        let same = dir.path().join(".").join("s.toml");
        let same = same.to_str().unwrap().to_string();
        args.extend([flag, same.as_str()]);
        if flag == "--svg" {
            // An SVG name that is the config through a link.
            let link = dir.path().join("s.svg");
            std::os::unix::fs::symlink(&cfg, &link).unwrap();
            args.pop();
            args.push(link.to_str().unwrap());
            let (code, _, stderr) = platoon_output(&args);
            assert_eq!(code, 2, "{flag}: {stderr}");
            std::fs::remove_file(&link).unwrap();
        } else {
            let (code, _, stderr) = platoon_output(&args);
            assert_eq!(code, 2, "{flag}: {stderr}");
            assert!(
                stderr.contains(flag) && stderr.contains("overwritten"),
                "{stderr}"
            );
        }
        assert_eq!(
            std::fs::read_to_string(&cfg).unwrap(),
            text,
            "{flag}: the config is intact"
        );
    }
    let log = dir.path().join("run.log");
    let (code, _, _) = platoon_output(&[
        "sim",
        cfg_str,
        "--duration",
        "1",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let before = std::fs::read(&log).unwrap();
    for flag in ["--svg", "--csv"] {
        let (code, _, stderr) =
            platoon_output(&["report", log.to_str().unwrap(), flag, log.to_str().unwrap()]);
        assert_eq!(code, 2, "{flag}: {stderr}");
        assert!(stderr.contains(flag), "{stderr}");
    }
    assert_eq!(std::fs::read(&log).unwrap(), before, "the log is intact");
}

#[test]
fn the_gp_window_is_bounded_like_the_config_and_the_wire() {
    let dir = tempfile::tempdir().unwrap();
    let write = |n: usize| {
        let times: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let speeds: Vec<f64> = (0..n).map(|i| 20.0 - 0.01 * i as f64).collect();
        let file = dir.path().join(format!("w{n}.json"));
        let text = serde_json::json!({"times": times, "speeds": speeds, "query": [0.5]});
        std::fs::write(&file, text.to_string()).unwrap();
        file
    };
    let ok = write(platoon_shared::config::MAX_GP_WINDOW);
    let (code, _, stderr) = platoon_output(&["gp", ok.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let big = write(300);
    let started = Instant::now();
    let (code, _, stderr) = platoon_output(&["gp", big.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("times") && stderr.contains("16"),
        "{stderr}"
    );
    assert!(
        started.elapsed() < Duration::from_secs(2),
        "refused, not fitted"
    );
}

#[test]
fn json_errors_name_a_field_once_and_never_echo_a_huge_value() {
    let dir = tempfile::tempdir().unwrap();
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/shared/tests/data/interfaces_example.json"
    );
    let text = std::fs::read_to_string(example).unwrap();
    let body = text.trim_end().trim_end_matches('}');
    let huge_key = "k".repeat(100_000);
    let huge_value = "v".repeat(1 << 20);
    let cases = [
        ("unknown", format!("{body}, \"bogus\": 1}}"), "bogus"),
        ("cut", text[..text.find("\"v0\"").unwrap()].to_string(), ""),
        ("huge-key", format!("{body}, \"{huge_key}\": 1}}"), "kkkk"),
        (
            "huge-value",
            text.replacen("\"v0\": 21.4", &format!("\"v0\": \"{huge_value}\""), 1),
            "v0",
        ),
    ];
    for (name, input, field) in cases {
        let file = dir.path().join(format!("{name}.json"));
        std::fs::write(&file, input).unwrap();
        let (code, stdout, stderr) = platoon_output(&["solve", file.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(stdout.is_empty());
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}");
        assert!(stderr.len() < 400, "{name}: {} bytes", stderr.len());
        assert!(stderr.contains(field), "{name}: {stderr}");
        assert!(
            !stderr.contains("bogus.bogus") && !stderr.contains(".?"),
            "{name}: {stderr}"
        );
    }
}

/// An edit of a JSON instance.
type Edit<'a> = &'a dyn Fn(&mut serde_json::Value);

/// Values with no physical meaning are refused by name before any solve (1e308 used to
/// overflow the solver and be reported as infeasible); values at the ends of the
/// physical ranges still solve, with a status the search proved.
#[test]
fn step_instances_are_bounded_as_configs_are() {
    let dir = tempfile::tempdir().unwrap();
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/shared/tests/data/interfaces_example.json"
    );
    let base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(example).unwrap()).unwrap();
    let solve = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        let mut inst = base.clone();
        edit(&mut inst);
        let file = dir.path().join(format!("{name}.json"));
        std::fs::write(&file, inst.to_string()).unwrap();
        platoon_output(&["solve", file.to_str().unwrap()])
    };
    let refused: [(&str, Edit, &str); 5] = [
        (
            "q-prob",
            &|i| i["params"]["q_prob"] = 1e308.into(),
            "params.q_prob: must be in [0, 1000000]",
        ),
        (
            "level",
            &|i| i["levels"][3][0] = (-1e308).into(),
            "levels[3][0]: must be in [-100, 100]",
        ),
        (
            "length",
            &|i| i["params"]["d_standstill"] = 1e308.into(),
            "params.d_standstill: must be in [0, 100]",
        ),
        (
            "accel",
            &|i| i["pred_accel"][0] = 1e6.into(),
            "pred_accel[0]: must be in [-20, 20]",
        ),
        (
            "tau",
            &|i| i["params"]["tau"] = 1e308.into(),
            "params.tau: must be in [0, 10]",
        ),
    ];
    for (name, edit, message) in refused {
        let (code, stdout, stderr) = solve(name, edit);
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(stdout.is_empty(), "{name}");
        assert!(stderr.trim_end().ends_with(message), "{name}: {stderr}");
    }
    let at_the_limits: [(&str, Edit); 3] = [
        ("weights", &|i| {
            i["params"]["q_prob"] = 1e6.into();
            i["params"]["q_diag"] = serde_json::json!([1e6, 1e6, 1e6]);
        }),
        ("levels", &|i| {
            i["levels"][6] = serde_json::json!([-100.0, 0.0, 100.0]);
        }),
        ("accel", &|i| {
            i["pred_accel"] = serde_json::json!(vec![20.0; 7]);
        }),
    ];
    for (name, edit) in at_the_limits {
        let (code, stdout, stderr) = solve(name, edit);
        assert_eq!(code, 0, "{name}: {stderr}");
        let out: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
        assert_eq!(out["status"], "optimal", "{name}: {out}");
    }
}

#[test]
fn a_damaged_length_field_is_corruption_not_truncation() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("flip.log");
    let (code, _, stderr) = platoon_output(&[
        "sim",
        &config("case1-dhmpc"),
        "--duration",
        "5",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let mut bytes = std::fs::read(&log).unwrap();
    // Frames after the 12-byte preamble: kind (1), length (4, LE), CRC (4), payload.
    let mut frames = Vec::new();
    let mut pos = 12;
    while pos < bytes.len() {
        frames.push(pos);
        let len = u32::from_le_bytes(bytes[pos + 1..pos + 5].try_into().unwrap()) as usize;
        pos += 9 + len;
    }
    assert!(frames.len() > 30, "header, 50 ticks, footer");
    // One flipped bit in the length of the second tick frame: 49 intact frames behind it.
    let at = frames[2];
    bytes[at + 3] ^= 0x10;
    std::fs::write(&log, &bytes).unwrap();
    let (code, stdout, stderr) = platoon_output(&["report", log.to_str().unwrap()]);
    assert_eq!(code, 2, "{stdout}{stderr}");
    assert!(
        stderr.contains(&at.to_string()),
        "names the byte offset {at}: {stderr}"
    );
    assert!(!stderr.contains("truncated"), "{stderr}");
}
