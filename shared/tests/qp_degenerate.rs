//! Degenerate small problems for the QP solver: duplicated, parallel and redundant
//! rows, a variable fixed by opposite inequalities, no active row, zero rows. Each is
//! compared with clarabel and re-solved warm from its own result.

mod support;

use platoon_shared::qp::{QpProblem, QpSolution, QpStatus};
use support::checks::{assert_close_z, check_kkt, options, solver};
use support::generate::unit;
use support::reference::{clarabel_solve, Reference};

fn small_problem(n: usize, rows: &[(Vec<f64>, f64)], n_eq: usize) -> (QpProblem, Vec<f64>) {
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        h[i * n + i] = 1.0 + i as f64;
        if i + 1 < n {
            h[i * n + i + 1] = 0.3;
            h[(i + 1) * n + i] = 0.3;
        }
    }
    let g: Vec<f64> = (0..n).map(|i| -1.0 - (i % 3) as f64).collect();
    let p = QpProblem {
        n,
        h,
        g,
        a: rows.iter().flat_map(|(a, _)| a.clone()).collect(),
        m: rows.len(),
        n_eq,
    };
    (p, rows.iter().map(|r| r.1).collect())
}

/// Solves a small problem, compares with clarabel and returns our solution.
fn solve_checked(p: &QpProblem, b: &[f64], what: &str) -> QpSolution {
    let mut s = solver(p);
    let sol = s.solve(b, None, &options(p));
    match clarabel_solve(p, b) {
        Reference::Solved { z, objective } => {
            check_kkt(p, b, &sol, what);
            assert!(
                (sol.objective - objective).abs() <= 1e-8 * objective.abs().max(1.0),
                "{what}"
            );
            assert_close_z(&sol.z, &z, 1e-6, what);
        }
        Reference::Infeasible => assert_eq!(sol.status, QpStatus::Infeasible, "{what}"),
        Reference::Unclear(st) => panic!("{what}: clarabel {st:?}"),
    }
    // Warm from its own result: still the same.
    if sol.status == QpStatus::Optimal {
        let again = s.solve(b, Some(&sol.active), &options(p));
        assert!(again.iterations <= 1, "{what}");
        assert_close_z(&again.z, &sol.z, 1e-10, what);
    }
    sol
}

#[test]
fn degenerate_duplicated_rows() {
    let n = 4;
    let a = vec![1.0, 1.0, 1.0, 1.0];
    let rows = vec![
        (a.clone(), 10.0),
        (a.clone(), 10.0),
        (a.clone(), 10.0),
        (unit(n, 0, 1.0), 3.0),
    ];
    let (p, b) = small_problem(n, &rows, 0);
    let sol = solve_checked(&p, &b, "duplicated rows");
    assert_eq!(sol.status, QpStatus::Optimal);
    let dup = sol.active.iter().filter(|&&i| i < 3).count();
    assert_eq!(dup, 1, "exactly one copy active: {:?}", sol.active);
}

#[test]
fn degenerate_parallel_rows_with_different_rhs() {
    let n = 3;
    let a = vec![1.0, -2.0, 0.5];
    let a2: Vec<f64> = a.iter().map(|v| 3.0 * v).collect();
    let rows = vec![(a.clone(), 4.0), (a2, 3.0 * 6.0), (a.clone(), 5.0)];
    let (p, b) = small_problem(n, &rows, 0);
    let sol = solve_checked(&p, &b, "parallel rows");
    assert_eq!(sol.status, QpStatus::Optimal);
    assert_eq!(
        sol.active,
        vec![1],
        "only the tightest parallel row is active"
    );
    // Opposite parallel rows that cannot both hold.
    let neg: Vec<f64> = a.iter().map(|v| -2.0 * v).collect();
    let rows = vec![(a.clone(), 4.0), (neg, -2.0 * 3.0)];
    let (p, b) = small_problem(n, &rows, 0);
    assert_eq!(
        solve_checked(&p, &b, "opposite").status,
        QpStatus::Infeasible
    );
}

#[test]
fn degenerate_redundant_equalities() {
    let n = 5;
    let a1 = vec![1.0, 2.0, 0.0, -1.0, 0.5];
    let a2 = vec![0.0, 1.0, 1.0, 1.0, 0.0];
    let a3: Vec<f64> = a1.iter().zip(&a2).map(|(x, y)| 2.0 * x - y).collect();
    let ineq = (unit(n, 4, -1.0), -0.1);
    let rows = vec![
        (a1.clone(), 1.0),
        (a2.clone(), 2.0),
        (a3.clone(), 0.0),
        (a1.clone(), 1.0),
        ineq.clone(),
    ];
    let (p, b) = small_problem(n, &rows, 4);
    let sol = solve_checked(&p, &b, "redundant equalities");
    assert_eq!(sol.status, QpStatus::Optimal);
    assert_eq!(&sol.active[..2], &[0, 1]);
    assert!(!sol.active.contains(&2) && !sol.active.contains(&3));
    let mut bad = b.clone();
    bad[2] = 0.5;
    let (p2, _) = small_problem(n, &rows, 4);
    assert_eq!(
        solve_checked(&p2, &bad, "inconsistent").status,
        QpStatus::Infeasible
    );
    let mut bad = b;
    bad[3] = 1.0 + 1e-3;
    assert_eq!(
        solve_checked(&p2, &bad, "inconsistent duplicate").status,
        QpStatus::Infeasible
    );
}

#[test]
fn degenerate_fixed_variable_by_opposite_inequalities() {
    let n = 4;
    for c in [-1.0, 0.0, 0.7, 5.0] {
        let rows = vec![
            (unit(n, 2, 1.0), c),
            (unit(n, 2, -1.0), -c),
            (vec![1.0, 1.0, 1.0, 1.0], 2.0),
            (unit(n, 0, -1.0), -0.25),
        ];
        let (p, b) = small_problem(n, &rows, 0);
        let sol = solve_checked(&p, &b, "lo == hi");
        assert_eq!(sol.status, QpStatus::Optimal);
        assert!((sol.z[2] - c).abs() <= 1e-12, "z2 = {} vs {c}", sol.z[2]);
    }
}

#[test]
fn degenerate_all_inactive_and_no_rows() {
    let n = 6;
    // The unconstrained minimiser satisfies every row.
    let (p0, _) = small_problem(n, &[], 0);
    let mut s0 = solver(&p0);
    let free = s0.solve(&[], None, &options(&p0));
    assert_eq!(free.status, QpStatus::Optimal);
    assert_eq!(free.iterations, 0);
    assert!(free.active.is_empty());
    check_kkt(&p0, &[], &free, "m = 0");
    let rows: Vec<(Vec<f64>, f64)> = (0..n)
        .map(|j| (unit(n, j, 1.0), free.z[j] - 1.0))
        .chain((0..n).map(|j| (unit(n, j, -1.0), -free.z[j] - 1.0)))
        .collect();
    let (p, b) = small_problem(n, &rows, 0);
    let sol = solve_checked(&p, &b, "all inactive");
    assert_eq!(sol.iterations, 0);
    assert!(sol.active.is_empty());
    assert_close_z(&sol.z, &free.z, 1e-14, "all inactive");
    // m = 0 with a warm set that cannot apply (out of range): ignored.
    let again = s0.solve(&[], Some(&[0]), &options(&p0));
    assert!(!again.warm_start_used);
    assert_eq!(again.z, free.z);
    // A zero row: 0 >= -1 holds, 0 >= 1 does not.
    let rows = vec![(vec![0.0; n], -1.0)];
    let (p, b) = small_problem(n, &rows, 0);
    assert_eq!(solve_checked(&p, &b, "zero row").status, QpStatus::Optimal);
    let rows = vec![(vec![0.0; n], 1.0)];
    let (p, b) = small_problem(n, &rows, 0);
    assert_eq!(
        solve_checked(&p, &b, "zero row infeasible").status,
        QpStatus::Infeasible
    );
}
