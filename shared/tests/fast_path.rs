//! The fast path (warm-started dual active-set nodes) against the reference path
//! (clarabel on every node): same status and objective on the seeded corpora —
//! near-switching and infeasible instances included — and on instances dumped from the
//! paper's case 3.

use platoon_shared::corpus::corpus;
use platoon_shared::miqp::{solve_step, solve_step_reference, SearchStatus, SolveOptions};
use platoon_shared::step::check::{verify, FEASIBILITY_TOLERANCE};
use platoon_shared::step::StepInstance;

fn agree(name: &str, inst: &StepInstance) -> (bool, u64, u64) {
    inst.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
    let fast = solve_step(inst, &SolveOptions::default());
    let reference = solve_step_reference(inst, &SolveOptions::default());
    assert_ne!(reference.status, SearchStatus::BudgetExhausted, "{name}");
    assert_eq!(fast.status, reference.status, "{name}");
    if let (Some(f), Some(r)) = (&fast.solution, &reference.solution) {
        verify(inst, f, FEASIBILITY_TOLERANCE).unwrap_or_else(|v| panic!("{name}: {v}"));
        let rel = (f.objective - r.objective).abs() / r.objective.abs().max(1.0);
        assert!(
            rel <= 1e-6,
            "{name}: fast {} reference {}",
            f.objective,
            r.objective
        );
    }
    (fast.solution.is_some(), fast.nodes, fast.engine_fallbacks)
}

#[test]
fn fast_and_reference_paths_agree_on_the_seeded_corpora() {
    let mut infeasible = 0;
    let mut fallbacks = 0;
    for (seed, count, levels) in [(1u64, 150usize, 3usize), (2, 80, 2), (2024, 80, 3)] {
        for (i, inst) in corpus(seed, count, 7, levels).iter().enumerate() {
            let (feasible, _, fb) = agree(&format!("corpus {seed} #{i}"), inst);
            infeasible += usize::from(!feasible);
            fallbacks += fb;
        }
    }
    assert!(
        infeasible >= 10,
        "infeasible instances are part of the comparison ({infeasible})"
    );
    eprintln!("{infeasible} infeasible, {fallbacks} nodes handed to clarabel");
}

#[test]
fn fast_and_reference_paths_agree_on_case3_instances() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/case3");
    let mut count = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let inst: StepInstance =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        agree(&path.display().to_string(), &inst);
        count += 1;
    }
    assert!(count >= 150, "{count} instances");
}

#[test]
fn the_degenerate_node_that_fooled_the_active_set_solver_is_solved_exactly() {
    let inst: StepInstance =
        serde_json::from_str(include_str!("data/interfaces_example.json")).unwrap();
    let out = solve_step(&inst, &SolveOptions::default());
    assert_eq!(out.status, SearchStatus::Optimal);
    assert!((out.solution.unwrap().objective - 25.352198606).abs() < 1e-8);
}
