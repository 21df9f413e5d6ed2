//! Fresh-process step-solver benchmark: one `platoon solve FILE` per instance, as an
//! outside checker runs it, reading each run's own `solve_time_us` (interfaces.md: from
//! the parsed instance to the solution, process start and JSON excluded).
//!
//! `cargo bench --bench solve_fresh`. Corpora: the seeded N = 7 corpora of the control
//! core and the instances dumped from case 3; both node engines (`SOLVE_FRESH_ENGINES=fast`
//! or `=reference` for one).

use std::path::Path;
use std::process::Command;

#[path = "../../shared/benches/support/mod.rs"]
mod support;

use platoon_shared::corpus::corpus;
use support::{case3_instances, print_row, HEADER};

fn main() {
    let dir = tempfile::tempdir().unwrap();
    println!("{HEADER}");
    for (name, instances) in [
        ("N=7, 3 levels (seed 1)", corpus(1, 300, 7, 3)),
        ("N=7, 2 levels (seed 2)", corpus(2, 150, 7, 2)),
        (
            "case 3 dumps",
            case3_instances(Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/shared/tests/data/case3"
            ))),
        ),
    ] {
        let files: Vec<_> = instances
            .iter()
            .enumerate()
            .map(|(i, inst)| {
                let path = dir.path().join(format!("{i}.json"));
                std::fs::write(&path, serde_json::to_string(inst).unwrap()).unwrap();
                path
            })
            .collect();
        // SOLVE_FRESH_ENGINES=fast (or reference) measures one engine only.
        let only = std::env::var("SOLVE_FRESH_ENGINES").ok();
        for (engine, extra) in [("reference", vec!["--reference"]), ("fast", vec![])] {
            if only.as_deref().is_some_and(|o| o != engine) {
                continue;
            }
            let mut times = Vec::new();
            let mut nodes = Vec::new();
            for file in &files {
                let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
                    .arg("solve")
                    .arg(file)
                    .args(&extra)
                    .output()
                    .unwrap();
                let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
                times.push(v["solve_time_us"].as_f64().unwrap() / 1e3);
                nodes.push(v["nodes"].as_f64().unwrap());
            }
            print_row(name, engine, times, nodes);
        }
    }
}
