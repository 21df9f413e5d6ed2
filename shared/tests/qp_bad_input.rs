//! Bad input to the QP solver: malformed or non-finite problems are refused, bad
//! right-hand sides, warm sets and options never panic, and neither does arbitrary data.

mod support;

use platoon_shared::qp::{ActiveSetSolver, QpOptions, QpProblem, QpSetupError, QpStatus};
use proptest::prelude::*;
use support::checks::{options, solver};
use support::generate::corpus;

/// A non-finite entry anywhere in the rows is refused: in every lane of the scan's
/// four-entry chunks and in the remainder after them.
#[test]
fn a_non_finite_row_entry_is_refused_wherever_it_is() {
    // Three rows over two columns: six entries, one chunk of four and a remainder of two.
    for position in 0..6 {
        for bad in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN] {
            let mut a = vec![1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
            a[position] = bad;
            let p = QpProblem {
                n: 2,
                h: vec![1.0, 0.0, 0.0, 1.0],
                g: vec![1.0, 1.0],
                a,
                m: 3,
                n_eq: 0,
            };
            assert_eq!(
                ActiveSetSolver::new(p).err(),
                Some(QpSetupError::NonFinite),
                "{bad} at {position}"
            );
        }
    }
}

#[test]
fn bad_problems_are_refused() {
    let ok = |h: Vec<f64>| QpProblem {
        n: 2,
        h,
        g: vec![1.0, 1.0],
        a: vec![1.0, 0.0],
        m: 1,
        n_eq: 0,
    };
    let npd = [
        vec![1.0, 2.0, 2.0, 1.0],
        vec![0.0, 0.0, 0.0, 0.0],
        vec![-1.0, 0.0, 0.0, -1.0],
        vec![1.0, 0.0, 0.0, 0.0],
        vec![1.0, 1.0, 1.0, 1.0],
    ];
    for h in npd {
        assert_eq!(
            ActiveSetSolver::new(ok(h.clone())).err(),
            Some(QpSetupError::NotPositiveDefinite),
            "{h:?}"
        );
    }
    assert!(ActiveSetSolver::new(ok(vec![2.0, 1.0, 1.0, 2.0])).is_ok());
    assert_eq!(
        ActiveSetSolver::new(ok(vec![f64::NAN, 0.0, 0.0, 1.0])).err(),
        Some(QpSetupError::NonFinite)
    );
    let mut p = ok(vec![1.0, 0.0, 0.0, 1.0]);
    p.g = vec![f64::INFINITY, 0.0];
    assert_eq!(ActiveSetSolver::new(p).err(), Some(QpSetupError::NonFinite));
    let mut p = ok(vec![1.0, 0.0, 0.0, 1.0]);
    p.a = vec![1.0, 0.0, 3.0];
    assert_eq!(
        ActiveSetSolver::new(p).err(),
        Some(QpSetupError::Dimensions)
    );
    let mut p = ok(vec![1.0, 0.0, 0.0, 1.0]);
    p.n_eq = 2;
    assert_eq!(
        ActiveSetSolver::new(p).err(),
        Some(QpSetupError::Dimensions)
    );
    let mut p = ok(vec![1.0, 0.0, 0.0]);
    p.n = 2;
    assert_eq!(
        ActiveSetSolver::new(p).err(),
        Some(QpSetupError::Dimensions)
    );
    let p = QpProblem {
        n: 0,
        h: vec![],
        g: vec![],
        a: vec![],
        m: 0,
        n_eq: 0,
    };
    assert_eq!(
        ActiveSetSolver::new(p).err(),
        Some(QpSetupError::Dimensions)
    );
    let p = QpProblem {
        n: usize::MAX,
        h: vec![],
        g: vec![],
        a: vec![],
        m: 3,
        n_eq: 0,
    };
    assert_eq!(
        ActiveSetSolver::new(p).err(),
        Some(QpSetupError::Dimensions)
    );
}

#[test]
fn bad_right_hand_sides_and_warm_sets_do_not_panic() {
    let corpus = corpus();
    for inst in corpus.iter().take(80) {
        let p = &inst.problem;
        let mut s = solver(p);
        let cold = s.solve(&inst.b, None, &options(p));
        if p.m > 0 {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut b = inst.b.clone();
                b[p.m / 2] = bad;
                let sol = s.solve(&b, Some(&cold.active), &options(p));
                assert!(
                    matches!(sol.status, QpStatus::Numerical | QpStatus::Infeasible),
                    "{}: {:?}",
                    inst.label,
                    sol.status
                );
                assert_eq!(sol.z.len(), p.n);
            }
        }
        assert_eq!(
            s.solve(&inst.b[..p.m.saturating_sub(1)], None, &options(p))
                .status,
            if p.m == 0 {
                QpStatus::Optimal
            } else {
                QpStatus::Numerical
            }
        );
        let mut long = inst.b.clone();
        long.push(0.0);
        assert_eq!(
            s.solve(&long, None, &options(p)).status,
            QpStatus::Numerical
        );
        // Garbage warm sets are ignored.
        let garbage: [Vec<usize>; 4] = [
            vec![p.m, p.m + 7, usize::MAX],
            vec![0, 0],
            (0..p.m).chain(0..1).collect(),
            cold.active.iter().copied().chain([usize::MAX]).collect(),
        ];
        for w in &garbage {
            let sol = s.solve(&inst.b, Some(w), &options(p));
            assert!(!sol.warm_start_used || (p.m == 0 && w.is_empty()));
            assert_eq!(sol.status, cold.status, "{}", inst.label);
            assert_eq!(sol.z, cold.z, "{}", inst.label);
        }
        // Odd options.
        for o in [
            QpOptions {
                feasibility_tolerance: f64::NAN,
                max_iterations: 0,
                cutoff: f64::NAN,
            },
            QpOptions {
                feasibility_tolerance: -1.0,
                max_iterations: usize::MAX,
                cutoff: f64::NEG_INFINITY,
            },
            QpOptions {
                feasibility_tolerance: f64::INFINITY,
                max_iterations: 3,
                cutoff: f64::INFINITY,
            },
        ] {
            let sol = s.solve(&inst.b, Some(&cold.active), &o);
            assert_eq!(sol.z.len(), p.n);
        }
        let sol = s.solve(&inst.b, None, &options(p));
        assert_eq!(sol, cold, "state does not leak between solves");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Arbitrary (also non-finite, huge or tiny) data never panics.
    #[test]
    fn arbitrary_data_never_panics(
        n in 1usize..5,
        m in 0usize..7,
        eq in 0usize..3,
        data in proptest::collection::vec(
            prop_oneof![
                4 => -10.0f64..10.0,
                1 => Just(0.0),
                1 => Just(f64::NAN),
                1 => Just(f64::INFINITY),
                1 => Just(1e300),
                1 => Just(-1e-300),
            ],
            80,
        ),
        warm in proptest::collection::vec(0usize..9, 0..6),
    ) {
        let n_eq = eq.min(m);
        let mut it = data.iter().copied().cycle();
        let mut h: Vec<f64> = (0..n * n).map(|_| it.next().unwrap()).collect();
        // Mostly PD: dominant diagonal unless the data says otherwise.
        for i in 0..n {
            h[i * n + i] = h[i * n + i].abs() * 10.0 + 1.0;
        }
        let g: Vec<f64> = (0..n).map(|_| it.next().unwrap()).collect();
        let a: Vec<f64> = (0..m * n).map(|_| it.next().unwrap()).collect();
        let b: Vec<f64> = (0..m).map(|_| it.next().unwrap()).collect();
        let p = QpProblem { n, h, g, a, m, n_eq };
        if let Ok(mut s) = ActiveSetSolver::new(p) {
            let o = s.default_options();
            let sol = s.solve(&b, Some(&warm), &o);
            prop_assert_eq!(sol.z.len(), n);
            prop_assert_eq!(sol.active.len(), sol.multipliers.len());
            let sol2 = s.solve(&b, None, &o);
            prop_assert_eq!(sol2.z.len(), n);
        }
    }
}
