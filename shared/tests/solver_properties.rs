//! Properties of the step solver on N = 7 instances: validity, determinism, the spec's
//! infeasible example, budgets and warm starts, and the fallback rules.

use platoon_shared::corpus as common;

use platoon_shared::fallback::{fallback, FallbackRule, LastPlan};
use platoon_shared::miqp::{solve_step, SearchOptions, SearchStatus, SolveOptions};
use platoon_shared::params::StepParams;
use platoon_shared::step::check::{verify, FEASIBILITY_TOLERANCE};
use platoon_shared::step::StepInstance;

/// The spec's infeasible follower: 34 m/s, still accelerating, cannot keep v <= v_max.
fn speed_limit_instance() -> StepInstance {
    let n = 7;
    StepInstance {
        params: StepParams::paper_defaults(0.7),
        emergency_enabled: true,
        gap_enabled: true,
        x0: [5.0, 0.0, 2.75],
        v0: 34.0,
        u_prev: 2.75,
        xi_e_prev: 0,
        pred_accel: vec![0.0; n],
        levels: vec![vec![0.0]; n],
        probs: vec![vec![1.0]; n],
    }
}

#[test]
fn every_solution_on_the_n7_corpus_passes_the_independent_check() {
    let corpus = common::corpus(2024, 150, 7, 3);
    let mut optimal = 0;
    let mut emergencies = 0;
    for (i, inst) in corpus.iter().enumerate() {
        inst.validate().unwrap();
        let out = solve_step(inst, &SolveOptions::default());
        assert_ne!(out.status, SearchStatus::BudgetExhausted, "instance {i}");
        if let Some(sol) = &out.solution {
            verify(inst, sol, FEASIBILITY_TOLERANCE)
                .unwrap_or_else(|v| panic!("instance {i}: {v}"));
            optimal += 1;
            emergencies += usize::from(sol.xi_big_e.iter().skip(1).any(|&x| x == 1));
        }
    }
    assert!(optimal >= 100, "{optimal} optimal");
    assert!(
        emergencies >= 10,
        "the corpus must exercise emergency switching ({emergencies})"
    );
}

#[test]
fn repeated_solves_are_bit_identical() {
    for inst in common::corpus(9, 25, 7, 3) {
        let a = solve_step(&inst, &SolveOptions::default());
        let b = solve_step(&inst, &SolveOptions::default());
        assert_eq!(a.nodes, b.nodes);
        match (a.solution, b.solution) {
            (Some(x), Some(y)) => {
                assert_eq!(x.objective.to_bits(), y.objective.to_bits());
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&x.u), bits(&y.u));
            }
            (None, None) => {}
            _ => panic!("one solve found a solution, the other did not"),
        }
    }
}

#[test]
fn the_spec_speed_limit_example_is_infeasible_and_its_fallback_is_admissible() {
    let inst = speed_limit_instance();
    inst.validate().unwrap();
    let out = solve_step(&inst, &SolveOptions::default());
    assert_eq!(out.status, SearchStatus::Infeasible);
    assert!(out.solution.is_none());
    let fb = fallback(&inst, 0, None);
    assert_eq!(fb.rule, FallbackRule::Brake);
    assert_eq!(fb.mode, 1);
    // Step-0 admissible: mode 1 caps the input at u_min and relaxes the rate bound.
    assert_eq!(fb.u, inst.params.u_min);
    assert!(!fb.adjusted);
    assert_eq!(fb.broadcast, vec![inst.params.a_min; 7]);
}

#[test]
fn a_tiny_budget_reports_budget_exhausted_and_a_warm_start_keeps_the_optimum() {
    let inst: StepInstance =
        serde_json::from_str(include_str!("data/interfaces_example.json")).unwrap();
    let exact = solve_step(&inst, &SolveOptions::default());
    let tiny = SolveOptions {
        search: SearchOptions {
            node_budget: 1,
            ..Default::default()
        },
        ..Default::default()
    };
    let out = solve_step(&inst, &tiny);
    assert_eq!(out.status, SearchStatus::BudgetExhausted);
    assert_eq!(out.nodes, 1);
    // With the optimal plan as warm start, a budget of one node is its incumbent.
    let warm = SolveOptions {
        warm_start: Some(exact.solution.as_ref().unwrap().u.clone()),
        ..tiny.clone()
    };
    let out = solve_step(&inst, &warm);
    assert_eq!(out.status, SearchStatus::BudgetExhausted);
    let sol = out.solution.expect("the warm start is an incumbent");
    verify(&inst, &sol, FEASIBILITY_TOLERANCE).unwrap();
    let best = exact.solution.unwrap().objective;
    assert!((sol.objective - best).abs() <= 1e-7 * best);
    // And with a full budget, the warm start changes nothing but the path.
    for inst in common::corpus(5, 20, 7, 3) {
        let cold = solve_step(&inst, &SolveOptions::default());
        let Some(c) = cold.solution else { continue };
        let mut shifted: Vec<f64> = c.u[1..].to_vec();
        shifted.push(*c.u.last().unwrap());
        let hot = solve_step(
            &inst,
            &SolveOptions {
                warm_start: Some(shifted),
                ..Default::default()
            },
        );
        let h = hot.solution.unwrap();
        assert!((h.objective - c.objective).abs() <= 1e-7 * c.objective.abs().max(1.0));
    }
}

fn plan() -> LastPlan {
    LastPlan {
        tick: 10,
        u: vec![-1.0, -1.2, -1.4, -1.6, -1.8, -2.0, -2.2],
        xi_big_e: vec![0, 0, 0, 0, 0, 0, 0],
        accel: vec![-1.0, -1.2, -1.4, -1.6, -1.8, -2.0, -2.2],
    }
}

fn follower(x0: [f64; 3], v0: f64, u_prev: f64) -> StepInstance {
    StepInstance {
        x0,
        v0,
        u_prev,
        ..speed_limit_instance()
    }
}

#[test]
fn fallback_brakes_at_u_min_on_a_measured_emergency() {
    let inst = follower([-1.5, -2.0, -1.0], 20.0, -1.0);
    let fb = fallback(&inst, 12, Some(&plan()));
    assert_eq!(
        (fb.rule, fb.u, fb.mode),
        (FallbackRule::MeasuredEmergency, -4.0, 1)
    );
    // The rest of the plan is still what it broadcasts: a(t - t_f + 1 .. N), padded.
    assert_eq!(fb.broadcast, vec![-1.4, -1.6, -1.8, -2.0, -2.2, -4.0, -4.0]);
}

#[test]
fn fallback_follows_the_rest_of_the_last_plan() {
    let inst = follower([0.5, 0.0, -1.2], 20.0, -1.2);
    let fb = fallback(&inst, 12, Some(&plan()));
    assert_eq!((fb.rule, fb.u, fb.mode), (FallbackRule::LastPlan, -1.4, 0));
    assert!(!fb.adjusted);
    // Its last input: t - t_f = N - 1.
    let fb = fallback(&follower([0.5, 0.0, -2.0], 20.0, -2.0), 16, Some(&plan()));
    assert_eq!((fb.rule, fb.u), (FallbackRule::LastPlan, -2.2));
    assert_eq!(fb.broadcast, vec![-2.2, -4.0, -4.0, -4.0, -4.0, -4.0, -4.0]);
}

#[test]
fn fallback_brakes_when_the_plan_has_run_out_and_holds_at_standstill() {
    let inst = follower([0.5, 0.0, -2.0], 20.0, -2.0);
    let fb = fallback(&inst, 17, Some(&plan()));
    assert_eq!((fb.rule, fb.u, fb.mode), (FallbackRule::Brake, -4.0, 1));
    let fb = fallback(&follower([0.5, 0.0, 0.0], 0.0, 0.0), 17, Some(&plan()));
    assert_eq!((fb.rule, fb.u, fb.mode), (FallbackRule::Standstill, 0.0, 0));
    let fb = fallback(&follower([0.5, 0.0, 0.0], 0.0, 0.0), 0, None);
    assert_eq!(fb.rule, FallbackRule::Standstill);
}

#[test]
fn a_fallback_input_outside_the_step0_rate_bound_is_moved_into_it() {
    // The plan says -1.4 but the previous input was +1.0: the comfort bound allows
    // u >= 1.0 + 0.1 * (-4) = 0.6 in free following.
    let inst = follower([0.5, 0.0, 1.0], 20.0, 1.0);
    let fb = fallback(&inst, 12, Some(&plan()));
    assert_eq!(fb.rule, FallbackRule::LastPlan);
    assert!(fb.adjusted);
    assert!((fb.u - 0.6).abs() < 1e-12, "{}", fb.u);
}

/// Found in the closed loop (case 1 DHMPC, tick 337, follower 1): the previous plan put
/// Dd(1) + d_min exactly on eps, so this tick's Dd(1) — decided by the measurement alone —
/// lands a rounding error inside the epsilon band. Within the feasibility tolerance it is
/// on the xi_e = 0 side, and the problem is feasible.
#[test]
fn a_measured_margin_a_rounding_error_inside_the_epsilon_band_is_feasible() {
    let inst: StepInstance =
        serde_json::from_str(include_str!("data/epsilon_band_at_step1.json")).unwrap();
    let p = &inst.params;
    let dd1 = inst.x0[0] + p.ts * inst.x0[1] - p.tau * p.ts * inst.x0[2];
    let margin = dd1 + p.d_min;
    assert!(
        margin > 0.0 && margin < p.eps,
        "the instance sits in the band: {margin:e}"
    );
    let out = solve_step(&inst, &SolveOptions::default());
    assert_eq!(out.status, SearchStatus::Optimal);
    let sol = out.solution.unwrap();
    assert_eq!(sol.xi_e[1], 0);
    verify(&inst, &sol, FEASIBILITY_TOLERANCE).unwrap();
}
