//! Step-solver benchmark: solve time and node percentiles, reference path (clarabel on
//! every node) against the fast path (warm-started dual active-set nodes), over the
//! seeded corpora and the instances dumped from case 3.
//!
//! `cargo bench -p platoon-shared --bench step_solver`. Warm loop in one process: each
//! instance is solved `REPEATS` times and the median of its repeats is its time.

use std::path::Path;
use std::time::Instant;

mod support;

use platoon_shared::corpus::corpus;
use platoon_shared::miqp::{solve_step, solve_step_reference, SolveOptions, StepOutcome};
use platoon_shared::step::StepInstance;
use support::{case3_instances, print_row, HEADER};

const REPEATS: usize = 5;

fn row(
    name: &str,
    engine: &str,
    instances: &[StepInstance],
    solve: fn(&StepInstance, &SolveOptions) -> StepOutcome,
) {
    let mut times = Vec::new();
    let mut nodes = Vec::new();
    for inst in instances {
        let mut runs = Vec::new();
        let mut last = None;
        for _ in 0..REPEATS {
            let start = Instant::now();
            let out = solve(inst, &SolveOptions::default());
            runs.push(start.elapsed().as_secs_f64() * 1e3);
            last = Some(out);
        }
        runs.sort_by(f64::total_cmp);
        times.push(runs[REPEATS / 2]);
        nodes.push(last.expect("REPEATS > 0").nodes as f64);
    }
    print_row(name, engine, times, nodes);
}

fn main() {
    println!("{HEADER}");
    let corpora = [
        ("N=7, 3 levels (seed 1)", corpus(1, 300, 7, 3)),
        ("N=7, 2 levels (seed 2)", corpus(2, 150, 7, 2)),
        (
            "case 3 dumps",
            case3_instances(Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/tests/data/case3"
            ))),
        ),
    ];
    for (name, instances) in &corpora {
        row(name, "reference", instances, solve_step_reference);
        row(name, "fast", instances, solve_step);
    }
}
