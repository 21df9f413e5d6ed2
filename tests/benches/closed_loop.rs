//! Closed-loop cost: the wall time of `platoon sim` on every paper config (one and two
//! threads), and the real-time factor of `platoon run` against `platoon sim` on case 3
//! (DH-DHSMPC) with 10, 64 and 256 vehicles.
//!
//! `cargo bench --bench closed_loop` runs both parts; `-- paper` or `-- scale` one of
//! them. Paper configs: five rounds, each config and thread count once per round in turn
//! (so all see the same minutes of the machine), the median of the five. Scale: 20 s of
//! simulated time per run, `sim` on every core, `run` in lockstep.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

#[path = "../common/sizes.rs"]
mod sizes;

const PAPER: [&str; 6] = [
    "case1-dhmpc",
    "case1-dhsmpc",
    "case2-dhmpc",
    "case2-dhsmpc",
    "case3-dhmpc",
    "case3-dh-dhsmpc",
];
const ROUNDS: usize = 5;

fn paper_config(name: &str) -> String {
    format!("{}/configs/paper/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

/// Runs `platoon ARGS --json`; returns its wall time (s) and its summary.
fn timed(args: &[&str], out: &Path) -> (f64, serde_json::Value) {
    let started = Instant::now();
    let output = Command::new(env!("CARGO_BIN_EXE_platoon"))
        .args(args)
        .arg("--json")
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let wall = started.elapsed().as_secs_f64();
    assert!(
        output.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    let summary = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    (wall, summary)
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn paper(dir: &Path) {
    let out = dir.join("sim.log");
    let mut walls = vec![vec![Vec::new(); 2]; PAPER.len()];
    for _ in 0..ROUNDS {
        for (c, name) in PAPER.iter().enumerate() {
            for (t, threads) in ["1", "2"].iter().enumerate() {
                let config = paper_config(name);
                let (wall, _) = timed(&["sim", &config, "--threads", threads], &out);
                walls[c][t].push(wall);
            }
        }
    }
    let m: Vec<[f64; 2]> = walls
        .into_iter()
        .map(|w| [median(w[0].clone()), median(w[1].clone())])
        .collect();
    println!("sim wall time, 60 s of each paper config, median of {ROUNDS} (s):");
    println!(
        "{:<18} {:>10} {:>10} {:>8}",
        "config", "threads 1", "threads 2", "1 / 2"
    );
    for (name, [one, two]) in PAPER.iter().zip(&m) {
        println!("{name:<18} {one:>10.3} {two:>10.3} {:>8.2}", one / two);
    }
    println!(
        "threads 1: case1 DHSMPC / DHMPC {:.2}, case2 DHSMPC / DHMPC {:.2}, \
         case3 DH-DHSMPC / DHMPC {:.2}",
        m[1][0] / m[0][0],
        m[3][0] / m[2][0],
        m[5][0] / m[4][0]
    );
}

fn scale(dir: &Path) {
    let base = std::fs::read_to_string(paper_config("case3-dh-dhsmpc")).unwrap();
    println!("case 3 DH-DHSMPC, 20 s: real-time factor (simulated s per wall s)");
    println!(
        "{:>8} {:>10} {:>10} {:>12}",
        "vehicles", "sim", "run", "run wall s"
    );
    for vehicles in [10, 64, 256] {
        let config = dir.join(format!("v{vehicles}.toml"));
        std::fs::write(&config, sizes::with_vehicles(&base, vehicles)).unwrap();
        let config = config.to_str().unwrap();
        let (_, sim) = timed(&["sim", config, "--duration", "20"], &dir.join("s.log"));
        let (wall, run) = timed(&["run", config, "--duration", "20"], &dir.join("r.log"));
        assert_eq!(sim["trajectory_digest"], run["trajectory_digest"]);
        println!(
            "{vehicles:>8} {:>10.1} {:>10.1} {wall:>12.2}",
            sim["real_time_factor"].as_f64().unwrap_or(f64::NAN),
            run["real_time_factor"].as_f64().unwrap_or(f64::NAN),
        );
    }
}

fn main() {
    let parts: Vec<String> = std::env::args().skip(1).collect();
    let wants = |part: &str| {
        !parts.iter().any(|p| p == "paper" || p == "scale") || parts.iter().any(|p| p == part)
    };
    let dir = tempfile::tempdir().unwrap();
    if wants("paper") {
        paper(dir.path());
    }
    if wants("scale") {
        scale(dir.path());
    }
}
