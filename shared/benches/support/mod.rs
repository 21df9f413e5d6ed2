//! What the step-solver benchmarks share: the case-3 instance loader and the percentile
//! rule. Included by `step_solver.rs` here and, by path, by the root package's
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
