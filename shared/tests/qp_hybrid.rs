//! Branch-and-bound nodes of a hybrid MPC with every binary fixed (see
//! `support::hybrid`): a stored node once declared falsely infeasible, and a seeded
//! corpus of nodes and their siblings against clarabel, cold and warm.

mod support;

use platoon_shared::qp::{QpOptions, QpProblem, QpSolution, QpStatus};
use support::checks::{assert_close_z, bits_of, check_kkt, options, solver};
use support::generate::{dotv, norm};
use support::hybrid::{hybrid_corpus, Node, NodeKind};
use support::reference::{clarabel_solve, Reference};

/// Reads a problem stored as `{"n", "m", "n_eq", "h", "g", "a", "b", ...}` (row-major
/// `h` and `a`); returns it with its right-hand side and the stored `extra` number.
fn load_problem(json: &str, extra: &str) -> (QpProblem, Vec<f64>, f64) {
    let v: serde_json::Value = serde_json::from_str(json).expect("valid json");
    let vec = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap_or_else(|| panic!("{k}"))
            .iter()
            .map(|x| x.as_f64().expect("number"))
            .collect()
    };
    let int = |k: &str| v[k].as_u64().unwrap_or_else(|| panic!("{k}")) as usize;
    let p = QpProblem {
        n: int("n"),
        h: vec("h"),
        g: vec("g"),
        a: vec("a"),
        m: int("m"),
        n_eq: int("n_eq"),
    };
    (p, vec("b"), v[extra].as_f64().expect("extra"))
}

/// Plausible warm sets for the stored node whose optimum is `cold`: the optimum's; the
/// active set the false certificate was issued on; every row tight at the optimum
/// (mostly dependent), in two orders; the bound rows of the binaries (a parent that
/// fixed them); a parent's optimum with one of the fixed binaries' bound rows left out.
fn plausible_warm_sets(
    p: &QpProblem,
    b: &[f64],
    cold: &QpSolution,
) -> [(&'static str, Vec<usize>); 6] {
    let n = p.n;
    let tight: Vec<usize> = (p.n_eq..p.m)
        .filter(|&i| {
            let row = &p.a[i * n..(i + 1) * n];
            norm(row) > 0.0 && (dotv(row, &cold.z) - b[i]).abs() <= 1e-7 * norm(row).max(1.0)
        })
        .collect();
    let bound_rows: Vec<usize> = (p.n_eq..p.m)
        .filter(|&i| {
            let row = &p.a[i * n..(i + 1) * n];
            row.iter().filter(|&&v| v != 0.0).count() == 1
                && (dotv(row, &cold.z) - b[i]).abs() <= 1e-9
                && tight.contains(&i)
        })
        .collect();
    let at_certificate = vec![
        0, 1, 2, 3, 4, 130, 124, 121, 133, 102, 105, 108, 131, 134, 74, 117, 118, 119, 46, 50, 54,
        110,
    ];
    let mut reversed = tight.clone();
    reversed.reverse();
    let mut partial = cold.active.clone();
    partial.retain(|&i| i != 127 && i != 108);
    [
        ("own optimum", cold.active.clone()),
        ("false certificate's set", at_certificate),
        ("all tight rows", tight.clone()),
        ("all tight rows reversed", reversed),
        ("binary bound rows", bound_rows),
        ("optimum without 127, 108", partial),
    ]
}

/// A node where every binary is fixed by two opposite bound rows, one-hot equalities
/// over the fixed binaries are each a combination of bound rows, and the conjunction
/// rows of the fixed binaries are duplicates and opposites: all of them are tight at
/// the optimum. The binaries' tiny regularisation puts the unconstrained minimiser
/// near |z| = 1e5, so the iterate carries rounding of order 1e-10 when it gets to the
/// optimum. It used to be declared infeasible: a dependent row that looked violated by
/// that rounding, with no active inequality to drop, was taken for a Farkas
/// certificate although its combination of the active rows' right-hand sides meets it
/// exactly.
#[test]
fn fixed_binaries_node_is_not_falsely_infeasible() {
    let (p, b, reference) = load_problem(
        include_str!("data/gi_false_infeasible.json"),
        "clarabel_objective",
    );
    let close = |sol: &QpSolution, what: &str| {
        assert_eq!(sol.status, QpStatus::Optimal, "{what}");
        check_kkt(&p, &b, sol, what);
        let rel = (sol.objective - reference).abs() / reference.abs().max(1.0);
        assert!(rel <= 1e-8, "{what}: {} vs {reference}", sol.objective);
    };
    let mut s = solver(&p);
    let cold = s.solve(&b, None, &QpOptions::default());
    close(&cold, "cold");
    let cold_own = s.solve(&b, None, &options(&p));
    close(&cold_own, "cold, own options");
    let warm_sets = plausible_warm_sets(&p, &b, &cold);
    for (what, warm) in &warm_sets {
        // On this solver (with its saved factorisations) and on a new one.
        let sol = s.solve(&b, Some(warm), &QpOptions::default());
        assert!(sol.warm_start_used, "{what}");
        close(&sol, what);
        let fresh = solver(&p).solve(&b, Some(warm), &QpOptions::default());
        assert_eq!(bits_of(&sol), bits_of(&fresh), "{what}");
    }
    let again = s.solve(&b, Some(&cold.active), &QpOptions::default());
    assert!(again.iterations <= 1, "{} iterations", again.iterations);
    assert_close_z(&again.z, &cold.z, 1e-10, "own optimum");
    match clarabel_solve(&p, &b) {
        Reference::Solved { z, objective } => {
            assert!((objective - reference).abs() <= 1e-8 * reference.abs().max(1.0));
            assert_close_z(&cold.z, &z, 1e-6, "clarabel");
        }
        _ => panic!("clarabel does not solve the stored node"),
    }
}

/// Compares one solve of a hybrid node with clarabel; returns which reference it had.
fn check_node(p: &QpProblem, b: &[f64], sol: &QpSolution, what: &str) -> Reference {
    let reference = clarabel_solve(p, b);
    match &reference {
        Reference::Solved { z, objective } => {
            assert_eq!(
                sol.status,
                QpStatus::Optimal,
                "{what} (n {} m {})",
                p.n,
                p.m
            );
            check_kkt(p, b, sol, what);
            let rel = (sol.objective - objective).abs() / objective.abs().max(1.0);
            assert!(
                rel <= 1e-8,
                "{what}: objective {} vs {objective}",
                sol.objective
            );
            assert_close_z(&sol.z, z, 1e-6, what);
        }
        Reference::Infeasible => assert_eq!(sol.status, QpStatus::Infeasible, "{what}"),
        Reference::Unclear(st) => eprintln!("{what}: clarabel {st:?}, ours {:?}", sol.status),
    }
    reference
}

/// Two siblings of `node` (right-hand sides): another one-hot choice in its first
/// group (which also repairs a broken group), and every binary at zero.
fn siblings_of(node: &Node) -> [Vec<f64>; 2] {
    let inst = &node.inst;
    let g0 = &node.groups[0];
    let hot = g0
        .iter()
        .position(|&c| inst.b[node.fixed.iter().find(|f| f.0 == c).unwrap().1] == 1.0)
        .unwrap_or(0);
    let other = g0[(hot + 1) % g0.len()];
    let in_g0 = |c: usize| g0.contains(&c);
    let value_of = |c: usize| {
        let &(_, lo, _) = node.fixed.iter().find(|f| f.0 == c).unwrap();
        inst.b[lo]
    };
    let moved = node.refixed(&|c| {
        if in_g0(c) {
            (c == other) as u8 as f64
        } else {
            value_of(c)
        }
    });
    let zeros = node.refixed(&|_| 0.0);
    [moved, zeros]
}

/// Hybrid-MPC nodes with every binary fixed (see [`support::hybrid::hybrid_node`]): status, objective
/// and minimiser against clarabel, cold; warm from the node's own optimum (at most one
/// step, same point); and the siblings (another one-hot choice in one group, the
/// broken group repaired, every binary at zero) warm-started from the node's active
/// set, against clarabel and against their cold solves.
#[test]
fn hybrid_nodes_with_fixed_binaries_match_clarabel() {
    let nodes = hybrid_corpus(0x4859_4252, 400);
    let (mut optimal, mut infeasible, mut unclear, mut siblings) = (0, 0, 0, 0);
    let (mut cold_it, mut warm_it) = (0usize, 0usize);
    for node in &nodes {
        let inst = &node.inst;
        let p = &inst.problem;
        let o = options(p);
        let mut s = solver(p);
        let cold = s.solve(&inst.b, None, &o);
        if matches!(node.kind, NodeKind::OneHotBroken | NodeKind::BigMConflict) {
            assert_eq!(cold.status, QpStatus::Infeasible, "{}", inst.label);
        }
        match check_node(p, &inst.b, &cold, &inst.label) {
            Reference::Solved { .. } => optimal += 1,
            Reference::Infeasible => infeasible += 1,
            Reference::Unclear(_) => unclear += 1,
        }
        if cold.status == QpStatus::Optimal {
            let warm = s.solve(&inst.b, Some(&cold.active), &o);
            assert!(warm.iterations <= 1, "{}: {}", inst.label, warm.iterations);
            assert_close_z(&warm.z, &cold.z, 1e-10, &inst.label);
        }
        // Siblings, warm-started from this node's final active set (the parent's).
        for (k, b) in siblings_of(node).iter().enumerate() {
            let what = format!("{} sibling {k}", inst.label);
            let w = s.solve(b, Some(&cold.active), &o);
            let c = solver(p).solve(b, None, &o);
            assert_eq!(w.status, c.status, "{what}");
            check_node(p, b, &w, &what);
            if w.status == QpStatus::Optimal {
                let rel = (w.objective - c.objective).abs() / c.objective.abs().max(1.0);
                assert!(
                    rel <= 1e-10,
                    "{what}: warm {} cold {}",
                    w.objective,
                    c.objective
                );
                assert_close_z(&w.z, &c.z, 1e-8, &what);
                cold_it += c.iterations;
                warm_it += w.iterations;
            }
            siblings += 1;
        }
    }
    eprintln!(
        "hybrid nodes: {optimal} optimal, {infeasible} infeasible, {unclear} unclear; \
         {siblings} siblings, iterations cold {cold_it}, warm {warm_it}"
    );
    assert!(optimal >= 150, "{optimal}");
    assert!(infeasible >= 120, "{infeasible}");
    assert!(unclear * 50 <= nodes.len(), "{unclear} unclear references");
}
