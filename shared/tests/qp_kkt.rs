//! The dual active-set QP solver (`platoon_shared::qp`) against clarabel on seeded
//! corpora: status, objective and minimiser agree, and every optimal result passes the
//! KKT check.

mod support;

use platoon_shared::qp::QpStatus;
use support::checks::{assert_close_z, check_kkt, options, solver};
use support::dive::dive_history;
use support::generate::{corpus, corpus_with};
use support::reference::{clarabel_solve, Reference};

/// Status, objective and minimiser agree with clarabel on the whole corpus, and every
/// optimal result passes the KKT check.
#[test]
fn random_corpus_matches_clarabel_and_kkt() {
    let corpus = corpus();
    assert!(corpus.len() >= 300);
    let (mut optimal, mut infeasible, mut unclear) = (0, 0, 0);
    for inst in &corpus {
        let p = &inst.problem;
        let mut s = solver(p);
        let sol = s.solve(&inst.b, None, &options(p));
        match clarabel_solve(p, &inst.b) {
            Reference::Solved { z, objective } => {
                optimal += 1;
                assert_eq!(
                    sol.status,
                    QpStatus::Optimal,
                    "{} (n {} m {})",
                    inst.label,
                    p.n,
                    p.m
                );
                check_kkt(p, &inst.b, &sol, &inst.label);
                let rel = (sol.objective - objective).abs() / objective.abs().max(1.0);
                assert!(
                    rel <= 1e-8,
                    "{}: objective {} vs {}",
                    inst.label,
                    sol.objective,
                    objective
                );
                assert_close_z(&sol.z, &z, 1e-6, &inst.label);
            }
            Reference::Infeasible => {
                infeasible += 1;
                assert_eq!(sol.status, QpStatus::Infeasible, "{}", inst.label);
            }
            Reference::Unclear(status) => {
                unclear += 1;
                eprintln!(
                    "{}: clarabel {:?}, ours {:?}",
                    inst.label, status, sol.status
                );
            }
        }
    }
    eprintln!("corpus: {optimal} optimal, {infeasible} infeasible, {unclear} unclear");
    assert!(optimal >= 200, "{optimal}");
    assert!(infeasible >= 60, "{infeasible}");
    assert!(unclear * 50 <= corpus.len(), "{unclear} unclear references");
    for inst in corpus.iter().filter(|i| i.label.contains("-infeasible")) {
        let mut s = solver(&inst.problem);
        let sol = s.solve(&inst.b, None, &options(&inst.problem));
        assert_eq!(sol.status, QpStatus::Infeasible, "{}", inst.label);
    }
}

/// A larger corpus of other seeds (run with `--ignored`): status, objective and
/// minimiser against clarabel, KKT, and warm starts from the optimum.
#[test]
#[ignore]
fn extended_corpus_matches_clarabel() {
    let (mut optimal, mut infeasible, mut unclear) = (0, 0, 0);
    for seed in 1..=8u64 {
        for inst in corpus_with(seed * 0x9E37_79B9, 400, 100) {
            let p = &inst.problem;
            let mut s = solver(p);
            let sol = s.solve(&inst.b, None, &options(p));
            let what = format!("seed {seed} {}", inst.label);
            match clarabel_solve(p, &inst.b) {
                Reference::Solved { z, objective } => {
                    optimal += 1;
                    assert_eq!(sol.status, QpStatus::Optimal, "{what}");
                    check_kkt(p, &inst.b, &sol, &what);
                    let rel = (sol.objective - objective).abs() / objective.abs().max(1.0);
                    assert!(rel <= 1e-8, "{what}: {} vs {objective}", sol.objective);
                    assert_close_z(&sol.z, &z, 1e-6, &what);
                    let warm = s.solve(&inst.b, Some(&sol.active), &options(p));
                    assert!(warm.iterations <= 1, "{what}");
                    assert_close_z(&warm.z, &sol.z, 1e-10, &what);
                    if inst.bounds.len() >= 3 {
                        let mut count = 0;
                        let vars = &inst.bounds[..3];
                        dive_history(&mut s, p, &inst.b, &sol.active, vars, 0, &mut count);
                    }
                }
                Reference::Infeasible => {
                    infeasible += 1;
                    assert_eq!(sol.status, QpStatus::Infeasible, "{what}");
                }
                Reference::Unclear(_) => unclear += 1,
            }
        }
    }
    eprintln!("extended: {optimal} optimal, {infeasible} infeasible, {unclear} unclear");
}
