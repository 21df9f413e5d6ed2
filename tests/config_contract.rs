//! The config contract as the real `platoon` binary keeps it: every wrong value of every
//! numeric field of `configs/example-full.toml` is one line on stderr naming the field
//! in the config's words (no Rust type names) with exit code 2, and `check`, `sim` and
//! `run` accept exactly the same configs (the config's bounds are the wire's).

mod common;

use std::path::Path;

use platoon_shared::config::{self, Expect};

use common::platoon_output as platoon;

/// The Rust type name in `message`, if any: a whole word (as regex `\b` delimits words)
/// among `u8 u16 u32 u64 usize i32 i64 isize f32 f64`.
fn rust_type_name(message: &str) -> Option<&str> {
    const NAMES: [&str; 10] = [
        "u8", "u16", "u32", "u64", "usize", "i32", "i64", "isize", "f32", "f64",
    ];
    message
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
        .find(|word| NAMES.contains(word))
}

/// `platoon check` of `text` (written to `dir/name.toml`): exit 2 and one line on stderr
/// naming the file and `field`, without a Rust type name. Returns the line.
fn check_rejects(dir: &Path, name: &str, text: &str, field: &str) -> String {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let path = path.to_str().unwrap();
    let (code, stdout, stderr) = platoon(&["check", path]);
    assert_eq!(code, 2, "{name}: {stdout}{stderr}");
    let line = stderr.trim();
    assert_eq!(line.lines().count(), 1, "{name}: {stderr}");
    assert!(
        line.contains(&format!("{path}: {field}: ")),
        "{name}: wanted {field} in {line}"
    );
    assert_eq!(rust_type_name(line), None, "{name}: {line}");
    assert!(!line.contains("panicked"), "{name}: {line}");
    line.to_string()
}

#[test]
fn every_numeric_field_of_the_example_rejects_wrong_types_in_the_users_words() {
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/example-full.toml");
    let text = std::fs::read_to_string(example).unwrap();
    let numbers = config::locate::numbers(example, &text).unwrap();
    assert!(numbers.len() > 40, "{} numbers", numbers.len());
    let dir = tempfile::tempdir().unwrap();
    let mut cases = 0;
    for (i, n) in numbers.iter().enumerate() {
        let integer = matches!(config::expected(&n.field), Some(Expect::Integer(_)));
        let edit = |value: &str| format!("{}{value}{}", &text[..n.span.start], &text[n.span.end..]);
        // A string anywhere; a float and a negative integer where an integer belongs.
        let mut wrong = vec![("string", "\"x\"")];
        if integer {
            wrong.push(("float", "7.5"));
            wrong.push(("negative", "-1"));
        }
        for (kind, value) in wrong {
            let line = check_rejects(dir.path(), &format!("{i}-{kind}"), &edit(value), &n.field);
            assert!(line.contains(": expected "), "{line}");
            cases += 1;
        }
        if !integer {
            // A negative integer is a number here: valid, or a range error in plain words.
            let path = dir.path().join(format!("{i}-negative.toml"));
            std::fs::write(&path, edit("-1")).unwrap();
            let (code, _, stderr) = platoon(&["check", path.to_str().unwrap()]);
            assert!(code == 0 || code == 2, "{}: {code} {stderr}", n.field);
            if code == 2 {
                assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
                assert_eq!(rust_type_name(&stderr), None, "{stderr}");
            }
        }
    }
    assert!(cases > 60, "{cases} cases");
}

#[test]
fn the_documented_type_errors_read_as_the_docs_say() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text, field, says) in [
        (
            "horizon-float",
            "horizon = 7.0\n",
            "horizon",
            "expected an integer from 1 to 32",
        ),
        (
            "tau-string",
            "tau = \"x\"\n",
            "tau",
            "expected a number in seconds",
        ),
        (
            "vehicles-negative",
            "vehicles = -1\n",
            "vehicles",
            "expected an integer from 1 to 256",
        ),
        (
            "vehicle-array",
            "vehicle = [1.0, 2.0]\n",
            "vehicle",
            "expected a table",
        ),
        (
            "comm-period",
            "comm_period = 0.15\n",
            "comm_period",
            "0.15 s is not a whole number of ticks (ts = 0.1 s)",
        ),
        (
            "drive-line",
            "[vehicle]\nf = 15.0\n",
            "vehicle.f",
            "must be at most 1 / ts = 10 per second",
        ),
        (
            "backoff",
            "[runtime]\nrestart_backoff = 1e300\n",
            "runtime.restart_backoff",
            "must be at most 3600 s",
        ),
    ] {
        let line = check_rejects(dir.path(), name, text, field);
        assert!(line.contains(says), "{name}: wanted {says:?} in {line}");
    }
}

#[test]
fn the_wire_carries_exactly_what_the_config_allows() {
    assert_eq!(platoon_wire::MAX_WINDOW, config::MAX_GP_WINDOW);
    assert_eq!(platoon_wire::MAX_VEHICLES, config::MAX_VEHICLES);
    assert_eq!(
        platoon_wire::MAX_HORIZON,
        platoon_shared::params::MAX_HORIZON
    );
}

#[test]
fn check_sim_and_run_accept_exactly_the_same_configs() {
    let dir = tempfile::tempdir().unwrap();
    // Rejected by all three, with the same line: beyond the wire's bounds, fractional
    // ticks, an overshooting drive line, times no Duration holds.
    for (name, text, field) in [
        ("window-17", "[gp]\nwindow = 17\n", "gp.window"),
        ("window-64", "[gp]\nwindow = 64\n", "gp.window"),
        ("vehicles-257", "vehicles = 257\n", "vehicles"),
        ("horizon-33", "horizon = 33\n", "horizon"),
        ("comm-period", "comm_period = 0.15\n", "comm_period"),
        ("duration", "duration = 60.05\n", "duration"),
        ("drive-line", "[vehicle]\nf = 15.0\n", "vehicle.f"),
        (
            "backoff",
            "[runtime]\nrestart_backoff = 1e300\n",
            "runtime.restart_backoff",
        ),
        (
            "window-time",
            "[runtime]\nrestart_window = 1e300\n",
            "runtime.restart_window",
        ),
        (
            "start-timeout",
            "[runtime]\nstart_timeout = 1e300\n",
            "runtime.start_timeout",
        ),
        (
            "hang-timeout",
            "[runtime]\nhang_timeout = 1e300\n",
            "runtime.hang_timeout",
        ),
    ] {
        let line = check_rejects(dir.path(), name, text, field);
        let path = dir.path().join(format!("{name}.toml"));
        let path = path.to_str().unwrap();
        let out = dir.path().join(format!("{name}.log"));
        let out = out.to_str().unwrap();
        for command in ["sim", "run"] {
            let (code, stdout, stderr) = platoon(&[command, path, "--out", out]);
            assert_eq!(code, 2, "{command} {name}: {stdout}{stderr}");
            assert_eq!(stderr.trim(), line, "{command} {name}");
        }
    }

    // Accepted by all three at the wire's bound on the window: sim and run agree.
    let path = dir.path().join("window-16.toml");
    let text = format!(
        "vehicles = 2\nduration = 1.0\n[gp]\nwindow = {}\n",
        config::MAX_GP_WINDOW
    );
    std::fs::write(&path, text).unwrap();
    let path = path.to_str().unwrap();
    let (code, _, stderr) = platoon(&["check", path]);
    assert_eq!(code, 0, "check: {stderr}");
    let mut digests = Vec::new();
    for command in ["sim", "run"] {
        let out = dir.path().join(format!("window-16-{command}.log"));
        let (code, stdout, stderr) =
            platoon(&[command, path, "--json", "--out", out.to_str().unwrap()]);
        assert_eq!(code, 0, "{command}: {stderr}");
        let summary: serde_json::Value =
            serde_json::from_str(stdout.trim().lines().last().unwrap()).unwrap();
        assert_eq!(summary["ticks"], 10, "{command}");
        digests.push(summary["trajectory_digest"].clone());
    }
    assert_eq!(
        digests[0], digests[1],
        "sim and run give the same trajectory"
    );
}
