//! `platoon check` and `platoon report` as scripts use them: exit codes, one-line errors
//! naming file and field, truncated and garbage logs.

mod common;

use common::platoon_output as platoon;

#[test]
fn every_paper_config_checks_ok() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/configs/paper");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let (code, stdout, stderr) = platoon(&["check", path.to_str().unwrap()]);
        assert_eq!(code, 0, "{}: {stderr}", path.display());
        assert!(stdout.contains("ok"), "{stdout}");
        count += 1;
    }
    assert_eq!(count, 6);
}

#[test]
fn bad_configs_exit_2_with_one_line_naming_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("garbage", "vehicles = = 10", ""),
        ("unknown", "vehicles = 10\nspeed = 3\n", "speed"),
        (
            "unknown-nested",
            "[vehicle]\nwheels = 4\n",
            "vehicle.wheels",
        ),
        ("negative-tau", "tau = -0.7\n", "tau"),
        ("loss-one", "loss = 1.0\n", "loss"),
        ("loss-negative", "loss = -0.1\n", "loss"),
        ("zero-vehicles", "vehicles = 0\n", "vehicles"),
        ("zero-horizon", "horizon = 0\n", "horizon"),
        ("wrong-type", "tau = \"fast\"\n", "tau"),
        ("nan", "tau = nan\n", "tau"),
        (
            "levels",
            "[gp.levels]\nz = [-1.0, 1.0]\np = [0.3, 0.3]\n",
            "gp.levels.p",
        ),
        ("horizon-float", "horizon = 7.0\n", "horizon"),
        ("vehicles-negative", "vehicles = -1\n", "vehicles"),
        ("window-beyond-the-wire", "[gp]\nwindow = 20\n", "gp.window"),
        (
            "comm-period-fraction",
            "comm_period = 0.15\n",
            "comm_period",
        ),
        ("duration-fraction", "duration = 60.05\n", "duration"),
        ("drive-line", "[vehicle]\nf = 15.0\n", "vehicle.f"),
        (
            "backoff-huge",
            "[runtime]\nrestart_backoff = 1e300\n",
            "runtime.restart_backoff",
        ),
    ];
    for (name, text, field) in cases {
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let (code, stdout, stderr) = platoon(&["check", path.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {stdout}{stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.contains(&format!("{name}.toml")), "{name}: {stderr}");
        assert!(stderr.contains(field), "{name}: {field} in {stderr}");
        assert!(!stderr.contains("panicked"), "{name}");
        // In the config's words: no Rust type names (`expected usize`).
        let rust = ["usize", "u32", "u64", "i64", "f64"];
        assert!(
            !stderr
                .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .any(|w| rust.contains(&w)),
            "{name}: {stderr}"
        );
    }
}

#[test]
fn report_reads_a_log_warns_on_a_cut_one_and_rejects_garbage() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.log");
    let config = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/paper/case3-dhmpc.toml"
    );
    let (code, _, stderr) = platoon(&[
        "sim",
        config,
        "--duration",
        "3",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let svg = dir.path().join("fig.svg");
    let csv = dir.path().join("table.csv");
    let (code, stdout, stderr) = platoon(&[
        "report",
        log.to_str().unwrap(),
        "--json",
        "--svg",
        svg.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let metrics: serde_json::Value =
        serde_json::from_str(stdout.trim().lines().last().unwrap()).unwrap();
    assert_eq!(metrics["ticks"], 30);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    assert_eq!(
        std::fs::read_to_string(&csv).unwrap().lines().count(),
        (30 + 1) * 10 + 1
    );

    // Cut the log in the middle of a record: a warning with "truncated", the rest reported.
    let bytes = std::fs::read(&log).unwrap();
    let cut = dir.path().join("cut.log");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let (code, stdout, stderr) = platoon(&["report", cut.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("truncated"), "{stderr}");
    let metrics: serde_json::Value =
        serde_json::from_str(stdout.trim().lines().last().unwrap()).unwrap();
    let ticks = metrics["ticks"].as_u64().unwrap();
    assert!(ticks > 0 && ticks < 30, "{ticks}");

    // Random bytes and a flipped byte: exit 2, one line.
    let junk = dir.path().join("junk.log");
    std::fs::write(
        &junk,
        (0..4096u32)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect::<Vec<_>>(),
    )
    .unwrap();
    let mut flipped = bytes.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x40;
    let bad = dir.path().join("flipped.log");
    std::fs::write(&bad, flipped).unwrap();
    for path in [&junk, &bad] {
        let (code, _, stderr) = platoon(&["report", path.to_str().unwrap()]);
        assert_eq!(code, 2, "{}: {stderr}", path.display());
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(!stderr.contains("panicked"));
    }
}

/// A log written by the build before log format 2 (deliveries without `silent`):
/// `platoon sim configs/paper/case3-dh-dhsmpc.toml --duration 3`.
const FORMAT_1_LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/log-format-1.log"
);
/// Its trajectory digest, as that build printed it.
const FORMAT_1_DIGEST: &str = "93b3b0866707dafcab5d2203d11679665551a0a53f1b8bba493908edabd75a00";

/// A log of format 2, with radar measurements:
/// `platoon sim configs/scenarios/noisy-radar.toml --duration 3`.
const FORMAT_2_LOG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/log-format-2.log"
);
/// Its trajectory digest, as the build that wrote it printed it.
const FORMAT_2_DIGEST: &str = "9de3f37eb53864008447743439ba332c5033fd680891aa813f08431f2cb4ff87";

#[test]
fn a_log_of_format_2_reads_reports_and_matches_a_new_run() {
    let log = platoon_files::read_log(std::path::Path::new(FORMAT_2_LOG)).unwrap();
    assert_eq!(log.ticks.len(), 30);
    assert_eq!(log.footer.as_ref().unwrap().digest, FORMAT_2_DIGEST);
    let measured: Vec<f64> = log
        .ticks
        .iter()
        .filter_map(|t| t.vehicles[3].measured_gap)
        .collect();
    assert_eq!(
        measured.len(),
        30,
        "every follower record holds its radar's gap"
    );
    let (code, stdout, stderr) = platoon(&["report", FORMAT_2_LOG, "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(report["ticks"], 30, "{report}");
    // Read with today's metrics: the string gain of follower 2 is a number.
    assert!(
        report["followers"][1]["string_gain_l2"].is_f64(),
        "{report}"
    );
    let (digest, _) = rerun_3_seconds("configs/scenarios/noisy-radar.toml");
    assert_eq!(digest, FORMAT_2_DIGEST);
}

/// `platoon sim CONFIG --duration 3` of this build: its digest and its log's bytes.
fn rerun_3_seconds(config: &str) -> (String, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("new.log");
    let config = format!("{}/{config}", env!("CARGO_MANIFEST_DIR"));
    let (code, stdout, stderr) = platoon(&[
        "sim",
        &config,
        "--duration",
        "3",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    let digest = summary["trajectory_digest"].as_str().unwrap().to_string();
    (digest, std::fs::read(&out).unwrap())
}

#[test]
fn a_log_of_format_1_still_reads_reports_and_matches_a_new_run() {
    let bytes = std::fs::read(FORMAT_1_LOG).unwrap();
    assert_eq!(
        &bytes[8..12],
        &1u32.to_le_bytes(),
        "the fixture is format 1"
    );
    let log = platoon_files::read_log(std::path::Path::new(FORMAT_1_LOG)).unwrap();
    assert_eq!(log.ticks.len(), 30);
    assert!(!log.truncated);
    assert_eq!(log.footer.as_ref().unwrap().digest, FORMAT_1_DIGEST);
    let deliveries: Vec<_> = log.ticks.iter().flat_map(|t| &t.deliveries).collect();
    assert!(!deliveries.is_empty() && deliveries.iter().all(|d| !d.silent));
    let (code, stdout, stderr) = platoon(&["report", FORMAT_1_LOG, "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let report: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(report["ticks"], 30, "{report}");
    // This build writes format 3, and the same run gives the same digest: the new
    // fields are outside the digest.
    let (digest, new) = rerun_3_seconds("configs/paper/case3-dh-dhsmpc.toml");
    assert_eq!(digest, FORMAT_1_DIGEST);
    assert_eq!(&new[8..12], &3u32.to_le_bytes());
}
