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

/// The bound a fast node reports is a valid lower bound on the relaxation's optimum
/// (clarabel's value of the same relaxation) and, when the node is close to the cutoff,
/// tight: the regularisation's slack (up to delta / 4 per binary, about 1e-5 here) is
/// taken back by the re-centred solve, so the bound is within rounding of the optimum.
#[test]
fn node_bounds_are_valid_and_tight_near_the_cutoff() {
    use platoon_shared::miqp::{ActiveSetNode, ClarabelNode, NodeOutcome, NodeQp};
    use platoon_shared::step::mld::build;
    use platoon_shared::step::reach::BigM;
    let mut checked = 0;
    let mut loose_before = 0;
    for (i, inst) in corpus(1, 60, 7, 3).iter().enumerate() {
        let problem = build(inst, BigM::Tight);
        if problem.infeasible_by_presolve {
            continue;
        }
        let nb = problem.binaries.len();
        let mut fast = ActiveSetNode::new(&problem);
        let mut reference = ClarabelNode::new(&problem);
        // The root, and nodes with the first binaries fixed to 0 (a dive).
        for fixed in 0..nb.min(4) {
            let lower = vec![0.0; nb];
            let mut upper = vec![1.0; nb];
            upper[..fixed].fill(0.0);
            let NodeOutcome::Solved { bound: exact, .. } =
                reference.solve(&lower, &upper, None, f64::INFINITY).0
            else {
                continue;
            };
            // Without a cutoff the node reports the corrected regularised bound.
            let NodeOutcome::Solved { bound: plain, .. } =
                fast.solve(&lower, &upper, None, f64::INFINITY).0
            else {
                panic!("#{i}: fast node not solved where clarabel solved it");
            };
            // With the cutoff at the optimum the node must try to decide it.
            let (outcome, _) = fast.solve(&lower, &upper, None, exact);
            let scale = 1.0 + exact.abs();
            assert!(
                plain <= exact + 1e-8 * scale,
                "#{i}: bound {plain} above {exact}"
            );
            loose_before += usize::from(exact - plain > 1e-8 * scale);
            match outcome {
                NodeOutcome::Solved { bound, .. } => {
                    assert!(
                        bound <= exact + 1e-8 * scale,
                        "#{i}: bound {bound} above {exact}"
                    );
                    assert!(
                        exact - bound <= 1e-8 * scale,
                        "#{i}, {fixed} fixed: bound {bound} short of {exact} (plain {plain})"
                    );
                }
                NodeOutcome::CutOff => {}
                other => panic!("#{i}: {other:?}"),
            }
            checked += 1;
        }
    }
    assert!(checked >= 100, "{checked} nodes");
    // The test means something only if the plain bound is often loose.
    assert!(loose_before >= 20, "{loose_before} loose plain bounds");
    eprintln!("{checked} nodes, {loose_before} with a loose plain bound");
}
