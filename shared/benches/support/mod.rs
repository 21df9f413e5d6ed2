//! What the step-solver benchmarks share: the case-3 instance loader, the percentile
//! rule and the table they print. Included by `step_solver.rs` here and, by path, by the root package's
//! `solve_fresh.rs`, so both measure the same instances the same way.

use std::path::Path;

use platoon_shared::step::StepInstance;

/// The instances dumped from case 3 in `dir` (`shared/tests/data/case3`), in file-name
/// order.
pub fn case3_instances(dir: &Path) -> Vec<StepInstance> {
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap())
        .collect()
}

/// The `q` quantile of the ascending, non-empty `sorted`, by the project's one rule
/// (nearest rank, [`platoon_shared::metrics::nearest_rank`]).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    platoon_shared::metrics::nearest_rank(sorted, q).unwrap_or(f64::NAN)
}

/// The header of the step-solver benchmarks' table ([`print_row`]).
pub const HEADER: &str =
    "corpus                   engine     count   p50 ms   p99 ms   max ms   nodes p50/p99/max";

/// Prints one row of that table: the percentiles of `times` (ms) and `nodes`, one per
/// instance, of corpus `name` solved by `engine`.
pub fn print_row(name: &str, engine: &str, mut times: Vec<f64>, mut nodes: Vec<f64>) {
    times.sort_by(f64::total_cmp);
    nodes.sort_by(f64::total_cmp);
    println!(
        "{name:<24} {engine:<10} {:>5} {:>8.3} {:>8.3} {:>8.3}   {:>5}/{:>5}/{:>6}",
        times.len(),
        percentile(&times, 0.5),
        percentile(&times, 0.99),
        times[times.len() - 1],
        percentile(&nodes, 0.5),
        percentile(&nodes, 0.99),
        nodes[nodes.len() - 1],
    );
}
