//! Big platoons: 128 and 256 vehicle processes in lockstep give the trajectory of
//! `platoon sim`, and leave nothing behind. Short runs (5 s, 50 ticks): the point is the
//! number of processes, ports and services, not the length.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::*;

/// Case 3 with DH-DHSMPC, every line but `vehicles` as shipped.
fn platoon_of(dir: &Path, vehicles: usize) -> PathBuf {
    let text = std::fs::read_to_string(config("case3-dh-dhsmpc")).unwrap();
    let path = dir.join(format!("case3-{vehicles}.toml"));
    std::fs::write(&path, sizes::with_vehicles(&text, vehicles)).unwrap();
    path
}

#[test]
fn platoons_of_128_and_256_processes_give_the_digest_of_sim() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let args = ["--duration", "5"];
    for vehicles in [128, 256] {
        let config = platoon_of(dir.path(), vehicles);
        let config = config.to_str().unwrap();
        let needed = platoon_wire::process::open_files_needed(vehicles);
        let hard = platoon_wire::process::open_files_limit().map_or(u64::MAX, |l| l.rlim_max);
        if hard < needed {
            // A machine that cannot hold the run: it must be refused up front, clearly.
            let out = platoon()
                .args(["run", config, "--duration", "5", "--out"])
                .arg(dir.path().join("refused.log"))
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(1), "{stderr}");
            assert!(
                stderr.contains(&format!("needs about {needed} open files")),
                "{stderr}"
            );
            eprintln!(
                "{vehicles} vehicles: hard open-files limit below {needed}: refused, as it must be"
            );
            continue;
        }
        let launched = launch(
            config,
            &dir.path().join(format!("run{vehicles}.log")),
            &args,
        );
        let run_id = launched.run_id.clone();
        let (code, summary) = launched.finish();
        assert_eq!(code, 0, "{vehicles} vehicles: {summary}");
        assert_eq!(summary["ticks"], 50);
        assert_eq!(summary["deadline_misses"], 0);
        assert_eq!(summary["agent_restarts"], 0);
        let reference = sim(
            config,
            &dir.path().join(format!("sim{vehicles}.log")),
            &args,
        );
        assert_eq!(
            summary["trajectory_digest"], reference["trajectory_digest"],
            "{vehicles} vehicles"
        );
        assert_eq!(summary["packets_delivered"], reference["packets_delivered"]);
        assert!(
            eventually(Duration::from_secs(10), || processes_with(&run_id)
                .is_empty()),
            "{vehicles} vehicles: processes left"
        );
        assert_eq!(files_with(&run_id), Vec::<PathBuf>::new());
    }
}
