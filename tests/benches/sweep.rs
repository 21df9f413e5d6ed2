//! Sweep throughput: runs per second of case 3 DH-DHSMPC (60 s each, seeds 1..40) at
//! `-j 1` and `-j 2`, three rounds each, the median printed (`cargo bench --bench
//! sweep`). The wall time of the shipped `configs/sweeps/case3-seeds.toml` (2 000 runs) is
//! measured with `platoon sweep run` itself and recorded in docs/benchmarks.md.

use std::process::Command;
use std::time::Instant;

const SEEDS: usize = 40;
const ROUNDS: usize = 3;

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("bench.toml");
    std::fs::write(
        &spec,
        format!(
            "base = \"{}/configs/paper/case3-dh-dhsmpc.toml\"\nseeds = {{ from = 1, count = {SEEDS} }}\n",
            env!("CARGO_MANIFEST_DIR")
        ),
    )
    .unwrap();
    println!("sweep of {SEEDS} runs, case 3 DH-DHSMPC, 60 s each (median of {ROUNDS})");
    for jobs in ["1", "2"] {
        let mut rates = Vec::new();
        for round in 0..ROUNDS {
            let out = dir.path().join(format!("j{jobs}-{round}"));
            let started = Instant::now();
            let status = Command::new(env!("CARGO_BIN_EXE_platoon"))
                .args([
                    "sweep",
                    "run",
                    spec.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                    "-j",
                    jobs,
                    "--json",
                ])
                .stdout(std::process::Stdio::null())
                .status()
                .unwrap();
            assert!(status.success());
            rates.push(SEEDS as f64 / started.elapsed().as_secs_f64());
        }
        rates.sort_by(f64::total_cmp);
        println!("-j {jobs}: {:.2} runs/s", rates[ROUNDS / 2]);
    }
}
