//! The QP solver's limits: a cutoff ends a solve with a valid lower bound, and an
//! iteration limit is reported as such.

mod support;

use platoon_shared::qp::{QpOptions, QpStatus};
use support::checks::{options, solver};
use support::generate::corpus;

/// Cutoff below the optimum: status Cutoff, cutoff <= reported objective <= optimum.
#[test]
fn cutoff_reports_a_valid_lower_bound() {
    let mut checked = 0;
    for inst in corpus() {
        let p = &inst.problem;
        let mut s = solver(p);
        let opt = s.solve(&inst.b, None, &options(p));
        if opt.status != QpStatus::Optimal {
            continue;
        }
        let free = s.solve(&vec![-1e30; p.m], None, &options(p));
        if p.n_eq > 0 || free.status != QpStatus::Optimal {
            continue;
        }
        let (lo, hi) = (free.objective, opt.objective);
        if hi - lo < 1e-6 * hi.abs().max(1.0) {
            continue;
        }
        for frac in [0.1, 0.5, 0.9, 0.999] {
            let cutoff = lo + frac * (hi - lo);
            let o = QpOptions {
                cutoff,
                ..options(p)
            };
            let sol = s.solve(&inst.b, None, &o);
            assert_eq!(sol.status, QpStatus::Cutoff, "{} frac {frac}", inst.label);
            assert!(sol.objective >= cutoff, "{}", inst.label);
            assert!(
                sol.objective <= hi + 1e-10 * hi.abs().max(1.0),
                "{}",
                inst.label
            );
            assert!(sol.iterations <= opt.iterations, "{}", inst.label);
            // Warm-started solves cut off just the same.
            let w = s.solve(&inst.b, Some(&opt.active), &o);
            assert_eq!(w.status, QpStatus::Cutoff, "{}", inst.label);
            assert!(w.objective >= cutoff && w.objective <= hi + 1e-10 * hi.abs().max(1.0));
            checked += 1;
        }
        // Below the unconstrained minimum: immediate.
        let o = QpOptions {
            cutoff: lo - 1.0,
            ..options(p)
        };
        let sol = s.solve(&inst.b, None, &o);
        assert_eq!((sol.status, sol.iterations), (QpStatus::Cutoff, 0));
        // Above the optimum: no effect.
        let o = QpOptions {
            cutoff: hi + 1e-3 * hi.abs().max(1.0),
            ..options(p)
        };
        let sol = s.solve(&inst.b, None, &o);
        assert_eq!(sol.status, QpStatus::Optimal);
        assert_eq!(sol.z, opt.z);
    }
    assert!(checked >= 400, "{checked}");
}

#[test]
fn iteration_limit_is_reported() {
    let mut seen = 0;
    for inst in corpus().into_iter().take(60) {
        let p = &inst.problem;
        let mut s = solver(p);
        let full = s.solve(&inst.b, None, &options(p));
        if full.status != QpStatus::Optimal || full.iterations < 2 {
            continue;
        }
        let o = QpOptions {
            max_iterations: full.iterations - 1,
            ..options(p)
        };
        let sol = s.solve(&inst.b, None, &o);
        assert_eq!(sol.status, QpStatus::IterationLimit, "{}", inst.label);
        assert_eq!(sol.iterations, full.iterations - 1);
        let o = QpOptions {
            max_iterations: full.iterations,
            ..options(p)
        };
        assert_eq!(s.solve(&inst.b, None, &o).status, QpStatus::Optimal);
        seen += 1;
    }
    assert!(seen >= 30);
}
