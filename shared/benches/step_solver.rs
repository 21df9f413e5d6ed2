//! Step-solver benchmark: solve time and node percentiles over the seeded corpus.
//!
//! `cargo bench -p platoon-shared --bench step_solver` prints one table per corpus.
//! Warm loop in one process: every instance is solved `REPEATS` times and the median of
//! its repeats is its time, so one slow scheduler hiccup does not move a percentile.

use std::time::Instant;

use platoon_shared::corpus::corpus;
use platoon_shared::miqp::{solve_step, SolveOptions};

const REPEATS: usize = 5;

fn percentile(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i]
}

fn main() {
    println!("corpus                     count   p50 ms   p99 ms   max ms   nodes p50/p99/max  infeasible");
    for (name, seed, count, horizon, levels) in [
        ("N=7, 3 levels (seed 1)", 1u64, 300usize, 7usize, 3usize),
        ("N=7, 2 levels (seed 2)", 2, 150, 7, 2),
    ] {
        let instances = corpus(seed, count, horizon, levels);
        let mut times = Vec::new();
        let mut nodes = Vec::new();
        let mut infeasible = 0;
        for inst in &instances {
            let mut runs = Vec::new();
            let mut last = None;
            for _ in 0..REPEATS {
                let start = Instant::now();
                let out = solve_step(inst, &SolveOptions::default());
                runs.push(start.elapsed().as_secs_f64() * 1e3);
                last = Some(out);
            }
            runs.sort_by(f64::total_cmp);
            times.push(runs[REPEATS / 2]);
            let out = last.expect("REPEATS > 0");
            nodes.push(out.nodes as f64);
            infeasible += usize::from(out.solution.is_none());
        }
        times.sort_by(f64::total_cmp);
        nodes.sort_by(f64::total_cmp);
        println!(
            "{name:<26} {count:>5} {:>8.3} {:>8.3} {:>8.3}   {:>5}/{:>5}/{:>6}  {infeasible:>10}",
            percentile(&times, 0.5),
            percentile(&times, 0.99),
            times[times.len() - 1],
            percentile(&nodes, 0.5),
            percentile(&nodes, 0.99),
            nodes[nodes.len() - 1],
        );
    }
}
