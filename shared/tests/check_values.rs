//! The check values of the spec, computed by independent implementations.

use platoon_shared::miqp::{solve_step, SearchStatus, SolveOptions};
use platoon_shared::step::check::{verify, FEASIBILITY_TOLERANCE};
use platoon_shared::step::StepInstance;

fn example() -> StepInstance {
    serde_json::from_str(include_str!("data/interfaces_example.json")).unwrap()
}

#[test]
fn interfaces_example_matches_the_independent_solver() {
    let inst = example();
    inst.validate().unwrap();
    let out = solve_step(&inst, &SolveOptions::default());
    assert_eq!(out.status, SearchStatus::Optimal);
    let sol = out.solution.unwrap();
    assert!(
        (sol.objective - 25.352198606).abs() < 1e-8,
        "objective {}",
        sol.objective
    );
    let expected = [-1.2, -0.9, -0.6, -0.3, -0.176776, -0.084754, 0.0];
    for (u, e) in sol.u.iter().zip(expected) {
        assert!((u - e).abs() < 1e-6, "u {:?}", sol.u);
    }
    assert!(sol.xi_big_e.iter().all(|&x| x == 0));
    for k in 2..7 {
        assert_eq!(sol.level[k], 1, "middle level at step {k}");
    }
    verify(&inst, &sol, FEASIBILITY_TOLERANCE).unwrap();
    eprintln!("nodes {}", out.nodes);
}

/// Weights far outside the physical ranges make the relaxations undecidable: the search
/// says so (`NumericalError`) instead of claiming infeasibility it has not proven, and
/// the instance's own validation refuses such a weight before any solve.
#[test]
fn undecidable_relaxations_are_a_numerical_error_not_infeasibility() {
    use platoon_shared::miqp::{solve_step, SearchStatus, SolveOptions};
    let mut inst = example();
    inst.params.q_prob = 1e308;
    let err = inst.validate().unwrap_err();
    assert_eq!(err.field, "params.q_prob");
    assert_eq!(err.message, "must be in [0, 1000000]");
    let out = solve_step(&inst, &SolveOptions::default());
    assert!(out.engine_trouble > 0, "{out:?}");
    assert_eq!(out.status, SearchStatus::NumericalError);
    assert!(out.solution.is_none());
}
