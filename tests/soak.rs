//! A CI-sized soak: one minute of real time with a vehicle killed every few seconds.
//! The hour-long soak is `platoon soak` by hand (docs/reliability.md).

use std::process::Command;

#[test]
fn a_minute_of_random_kills_no_collision_every_kill_restarted_nothing_left() {
    let dir = tempfile::tempdir().unwrap();
    let config = format!(
        "{}/configs/paper/case3-dh-dhsmpc.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args([
            "soak",
            &config,
            "--duration",
            "60",
            "--kill-every",
            "5",
            "--seed",
            "11",
            "--json",
            "--out",
        ])
        .arg(dir.path().join("soak.log"))
        .output()
        .unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    let summary: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(out.status.code(), Some(0), "{summary}");
    let kills = summary["kills"].as_u64().unwrap();
    assert!(kills >= 6, "about one kill per 5 s: {kills}");
    assert_eq!(summary["agent_restarts"].as_u64().unwrap(), kills);
    assert_eq!(summary["collisions"].as_array().unwrap().len(), 0);
    assert_eq!(summary["ticks"], 600);
    // Memory bounded: final <= 1.2 x warm + 5 MiB for every kind of process.
    assert_eq!(summary["rss_bounded"], true, "{}", summary["rss_kib"]);
    for kind in ["clock", "vehicle", "launcher"] {
        assert!(
            summary["rss_kib"][kind]["peak"].as_u64().unwrap() > 0,
            "{kind}"
        );
    }
    assert!(summary["shm_files_before"].as_u64().unwrap() > 0);
    assert_eq!(summary["shm_files_after"], 0);
}
