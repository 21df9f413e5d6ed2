//! Warm starts of the QP solver in the branch-and-bound pattern: from a node's own
//! optimum, from a parent's active set or final state, from arbitrary sets; results
//! that do not depend on the solver's history, a state of another solver ignored, a
//! replaced linear term; and the cold-versus-warm timing on n = 40, m = 200.

mod support;

use platoon_shared::qp::{ActiveSetSolver, QpOptions, QpProblem, QpSolution, QpStatus, WarmState};
use support::checks::{assert_close_z, bits_of, check_kkt, options, solver};
use support::dive::{branch, dive_corpus, dive_history};
use support::generate::{corpus, generate, Instance, Shape};
use support::reference::{clarabel_solve, Reference};
use support::rng::Rng;

/// Warm start from the optimal active set of the same `b`: at most one step, same z.
#[test]
fn warm_start_from_own_optimum_is_immediate() {
    let mut count = 0;
    for inst in corpus() {
        let p = &inst.problem;
        let mut s = solver(p);
        let cold = s.solve(&inst.b, None, &options(p));
        if cold.status != QpStatus::Optimal {
            continue;
        }
        count += 1;
        let warm = s.solve(&inst.b, Some(&cold.active), &options(p));
        assert_eq!(warm.status, QpStatus::Optimal, "{}", inst.label);
        assert!(warm.warm_start_used);
        assert!(
            warm.iterations <= 1,
            "{}: {} iterations",
            inst.label,
            warm.iterations
        );
        assert_close_z(&warm.z, &cold.z, 1e-10, &inst.label);
        check_kkt(p, &inst.b, &warm, &inst.label);
    }
    assert!(count >= 200);
}

/// The branch-and-bound pattern: solve, then tighten one variable's bound past its
/// value (down branch and up branch) and warm start from the parent's active set.
/// Same result as cold, fewer iterations over the corpus.
#[test]
fn warm_start_after_branching_matches_cold_with_fewer_iterations() {
    let (mut cold_total, mut warm_total, mut children) = (0usize, 0usize, 0usize);
    for inst in corpus() {
        let p = &inst.problem;
        if inst.bounds.is_empty() {
            continue;
        }
        let mut s = solver(p);
        let root = s.solve(&inst.b, None, &options(p));
        if root.status != QpStatus::Optimal {
            continue;
        }
        // Branch on the variable most interior to its box.
        let &(j, lo_row, hi_row) = inst
            .bounds
            .iter()
            .max_by(|x, y| {
                let gap = |&(j, l, u): &(usize, usize, usize)| {
                    (root.z[j] - inst.b[l]).min(-inst.b[u] - root.z[j])
                };
                gap(x).total_cmp(&gap(y))
            })
            .unwrap();
        let (lo, hi) = (inst.b[lo_row], -inst.b[hi_row]);
        let zj = root.z[j];
        for branch in 0..2 {
            let mut b = inst.b.clone();
            if branch == 0 {
                b[hi_row] = -(lo + 0.5 * (zj - lo)); // z_j <= a point below z_j
            } else {
                b[lo_row] = zj + 0.5 * (hi - zj); // z_j >= a point above z_j
            }
            let cold = s.solve(&b, None, &options(p));
            let warm = s.solve(&b, Some(&root.active), &options(p));
            assert!(warm.warm_start_used);
            assert_eq!(cold.status, warm.status, "{} branch {branch}", inst.label);
            let what = format!("{} branch {branch}", inst.label);
            match clarabel_solve(p, &b) {
                Reference::Solved { z, objective } => {
                    assert_eq!(warm.status, QpStatus::Optimal, "{what}");
                    check_kkt(p, &b, &warm, &what);
                    let rel = (warm.objective - objective).abs() / objective.abs().max(1.0);
                    assert!(rel <= 1e-8, "{what}");
                    assert_close_z(&warm.z, &z, 1e-6, &what);
                }
                Reference::Infeasible => assert_eq!(warm.status, QpStatus::Infeasible, "{what}"),
                Reference::Unclear(_) => {}
            }
            if warm.status == QpStatus::Optimal {
                assert_close_z(&warm.z, &cold.z, 1e-8, &what);
                let rel = (warm.objective - cold.objective).abs() / cold.objective.abs().max(1.0);
                assert!(rel <= 1e-10, "{what}");
            }
            cold_total += cold.iterations;
            warm_total += warm.iterations;
            children += 1;
        }
    }
    eprintln!("branching: {children} children, iterations cold {cold_total}, warm {warm_total}");
    assert!(children >= 150, "{children}");
    assert!(
        2 * warm_total < cold_total,
        "warm {warm_total} vs cold {cold_total}"
    );
}

/// Random (valid) warm sets, including equalities, dependent rows and rows that are far
/// from active, still give the cold result.
#[test]
fn arbitrary_warm_sets_give_the_cold_result() {
    let mut rng = Rng::new(77);
    let mut used = 0;
    for inst in corpus().into_iter().step_by(2) {
        let p = &inst.problem;
        if p.m == 0 {
            continue;
        }
        let mut s = solver(p);
        let cold = s.solve(&inst.b, None, &options(p));
        let mut warm: Vec<usize> = (0..p.m).filter(|_| rng.chance(0.3)).collect();
        for k in (1..warm.len()).rev() {
            let j = rng.below(k + 1);
            warm.swap(k, j);
        }
        let sol = s.solve(&inst.b, Some(&warm), &options(p));
        assert!(sol.warm_start_used);
        assert_eq!(sol.status, cold.status, "{}", inst.label);
        if cold.status == QpStatus::Optimal {
            used += 1;
            check_kkt(p, &inst.b, &sol, &inst.label);
            assert_close_z(&sol.z, &cold.z, 1e-8, &inst.label);
        }
    }
    assert!(used >= 100);
}

/// Two solvers fed the same calls give bit-identical results, and a result does not
/// depend on what the solver solved before.
#[test]
fn solves_are_bit_identical() {
    let corpus = corpus();
    let mut s1: Vec<ActiveSetSolver> = corpus.iter().take(40).map(|i| solver(&i.problem)).collect();
    let mut s2: Vec<ActiveSetSolver> = corpus.iter().take(40).map(|i| solver(&i.problem)).collect();
    let bits = |s: &QpSolution| {
        (
            s.status,
            s.z.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            s.objective.to_bits(),
            s.active.clone(),
            s.multipliers
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            s.iterations,
        )
    };
    for (k, inst) in corpus.iter().take(40).enumerate() {
        let p = &inst.problem;
        let a = s1[k].solve(&inst.b, None, &options(p));
        let b = s2[k].solve(&inst.b, None, &options(p));
        assert_eq!(bits(&a), bits(&b));
        let wa = s1[k].solve(&inst.b, Some(&a.active), &options(p));
        // s2 solves something else first, then the same warm solve.
        let shifted: Vec<f64> = inst.b.iter().map(|v| v - 0.3).collect();
        let _ = s2[k].solve(&shifted, None, &options(p));
        let wb = s2[k].solve(&inst.b, Some(&b.active), &options(p));
        assert_eq!(bits(&wa), bits(&wb));
        assert_eq!(bits(&s1[k].solve(&inst.b, None, &options(p))), bits(&a));
    }
}

#[test]
fn warm_solves_do_not_depend_on_history() {
    let mut count = 0;
    for inst in dive_corpus() {
        let p = &inst.problem;
        let mut s = solver(p);
        let root = s.solve(&inst.b, None, &options(p));
        if root.status != QpStatus::Optimal {
            continue;
        }
        dive_history(
            &mut s,
            p,
            &inst.b,
            &root.active,
            &inst.bounds[..4],
            0,
            &mut count,
        );
    }
    assert!(count >= 300, "{count}");
}

/// A depth-first dive where every node starts from its parent's final state
/// (`solve_from`): each result satisfies the KKT conditions and matches the cold solve
/// (status, and z to 1e-8); a second solver fed the same calls gives the same bits.
fn dive_from_states(
    solvers: &mut [ActiveSetSolver; 2],
    p: &QpProblem,
    b: &[f64],
    parent: &[WarmState; 2],
    vars: &[(usize, usize, usize)],
    depth: usize,
    count: &mut usize,
) {
    let o = options(p);
    let w = solvers[0].solve_from(b, &parent[0], &o);
    let again = solvers[1].solve_from(b, &parent[1], &o);
    assert_eq!(bits_of(&w), bits_of(&again), "depth {depth}");
    assert!(w.warm_start_used);
    let cold = solver(p).solve(b, None, &o);
    assert_eq!(w.status, cold.status, "depth {depth}");
    *count += 1;
    if w.status != QpStatus::Optimal {
        assert!(solvers[0].warm_state().is_none());
        return;
    }
    check_kkt(p, b, &w, "dive from states");
    assert_close_z(&w.z, &cold.z, 1e-8, "dive from states");
    if depth == vars.len() {
        return;
    }
    let states = [
        solvers[0]
            .warm_state()
            .expect("an optimal solve leaves a state"),
        solvers[1]
            .warm_state()
            .expect("an optimal solve leaves a state"),
    ];
    assert_eq!(states[0].active(), &w.active[..]);
    for child in branch(b, &w.z, vars[depth]) {
        dive_from_states(solvers, p, &child, &states, vars, depth + 1, count);
    }
}

#[test]
fn solves_from_a_parents_state_match_cold_solves() {
    let mut count = 0;
    for inst in dive_corpus() {
        let p = &inst.problem;
        let mut solvers = [solver(p), solver(p)];
        let root = solvers[0].solve(&inst.b, None, &options(p));
        let _ = solvers[1].solve(&inst.b, None, &options(p));
        if root.status != QpStatus::Optimal {
            continue;
        }
        let states = [
            solvers[0].warm_state().expect("optimal root"),
            solvers[1].warm_state().expect("optimal root"),
        ];
        dive_from_states(
            &mut solvers,
            p,
            &inst.b,
            &states,
            &inst.bounds[..4],
            0,
            &mut count,
        );
    }
    assert!(count >= 300, "{count}");
}

/// A state left by another solver starts nothing, even one of a problem of the same
/// size: the solve is a cold one. A clone's state does start it.
#[test]
fn a_state_of_another_solver_is_ignored() {
    let corpus = corpus();
    let a = &corpus[0];
    // The same shape and rows, twice the curvature: a factorisation of `a`'s active
    // rows would be a wrong start for it.
    let mut same_size = a.clone();
    same_size.problem.h.iter_mut().for_each(|v| *v *= 2.0);
    same_size.label = format!("{} with 2 H", a.label);
    let same_size = &same_size;
    let other_size = corpus
        .iter()
        .find(|i| i.problem.n != a.problem.n)
        .expect("two shapes");
    let mut sa = solver(&a.problem);
    assert!(sa.warm_state().is_none(), "no state before a solve");
    let root = sa.solve(&a.b, None, &options(&a.problem));
    assert_eq!(root.status, QpStatus::Optimal);
    let state = sa.warm_state().expect("optimal");
    for other in [same_size, other_size] {
        let p = &other.problem;
        let from = solver(p).solve_from(&other.b, &state, &options(p));
        let cold = solver(p).solve(&other.b, None, &options(p));
        assert!(!from.warm_start_used, "{}", other.label);
        assert_eq!(bits_of(&from), bits_of(&cold), "{}", other.label);
    }
    let mut clone = sa.clone();
    let again = clone.solve_from(&a.b, &state, &options(&a.problem));
    assert!(again.warm_start_used);
    assert_close_z(&again.z, &root.z, 1e-10, "own state");
}

/// `set_linear` changes the cost and nothing else: a solver whose linear term was
/// replaced (after solving with the old one, so that it holds saved factorisations)
/// gives, bit for bit, what a new solver built with the new linear term gives, cold and
/// warm; and a malformed linear term is refused without touching the solver.
#[test]
fn a_replaced_linear_term_solves_like_a_new_solver() {
    let mut rng = Rng::new(77);
    let mut count = 0;
    for inst in corpus().iter().take(40) {
        let p = &inst.problem;
        let g2: Vec<f64> = p.g.iter().map(|v| v + rng.range(-1.0, 1.0)).collect();
        let mut changed = solver(p);
        let first = changed.solve(&inst.b, None, &options(p));
        let _ = changed.solve(&inst.b, Some(&first.active), &options(p));
        changed
            .set_linear(&g2)
            .expect("a finite linear term of the right length");
        let mut fresh = solver(&QpProblem {
            g: g2.clone(),
            ..p.clone()
        });
        let a = changed.solve(&inst.b, None, &options(p));
        let b = fresh.solve(&inst.b, None, &options(p));
        assert_eq!(bits_of(&a), bits_of(&b), "{}", inst.label);
        let wa = changed.solve(&inst.b, Some(&first.active), &options(p));
        let wb = fresh.solve(&inst.b, Some(&first.active), &options(p));
        assert_eq!(bits_of(&wa), bits_of(&wb), "{}", inst.label);
        // Refused: wrong length, a NaN. The solver still solves the g2 problem.
        assert!(changed.set_linear(&g2[1..]).is_err());
        let mut bad = g2.clone();
        bad[0] = f64::NAN;
        assert!(changed.set_linear(&bad).is_err());
        assert_eq!(
            bits_of(&changed.solve(&inst.b, None, &options(p))),
            bits_of(&b)
        );
        count += 1;
    }
    assert_eq!(count, 40);
}

#[derive(Default)]
struct Tally {
    cold_time: f64,
    warm_time: f64,
    cold_it: usize,
    warm_it: usize,
    solves: usize,
    delta: isize,
    own_time: f64,
}

/// One node of a depth-first branch and bound: solved warm (from the parent's active
/// set) and cold (by a second solver), then branched on `vars[depth]` both ways.
#[allow(clippy::too_many_arguments)]
fn dive(
    warm_solver: &mut ActiveSetSolver,
    cold_solver: &mut ActiveSetSolver,
    b: &[f64],
    parent: &[usize],
    vars: &[(usize, usize, usize)],
    depth: usize,
    o: &QpOptions,
    tally: &mut Tally,
) {
    // Each solve is timed as the fastest of a few runs from copies of the same state
    // (the machine is shared; the minimum is the least disturbed).
    let timed = |s: &mut ActiveSetSolver, warm: Option<&[usize]>| {
        let mut best = f64::INFINITY;
        let mut out = None;
        for _ in 0..5 {
            let mut copy = s.clone();
            let t = std::time::Instant::now();
            let sol = copy.solve(b, warm, o);
            best = best.min(t.elapsed().as_secs_f64());
            out = Some((copy, sol));
        }
        let (copy, sol) = out.unwrap();
        *s = copy;
        (sol, best)
    };
    let (w, tw) = timed(warm_solver, Some(parent));
    let (c, tc) = timed(cold_solver, None);
    tally.warm_time += tw;
    tally.cold_time += tc;
    assert_eq!(w.status, c.status);
    if w.status == QpStatus::Optimal {
        assert_close_z(&w.z, &c.z, 1e-8, "dive");
    }
    tally.warm_it += w.iterations;
    tally.delta += w.active.len() as isize - parent.len() as isize;
    tally.cold_it += c.iterations;
    tally.solves += 1;
    if w.status != QpStatus::Optimal || depth == vars.len() {
        return;
    }
    for child in branch(b, &w.z, vars[depth]) {
        dive(
            warm_solver,
            cold_solver,
            &child,
            &w.active,
            vars,
            depth + 1,
            o,
            tally,
        );
    }
}

/// The `count` bounded variables of `inst` most interior to their boxes at `z`, most
/// interior first.
fn most_interior_bounds(inst: &Instance, z: &[f64], count: usize) -> Vec<(usize, usize, usize)> {
    let mut vars = inst.bounds.clone();
    vars.sort_by(|x, y| {
        let gap = |&(j, l, u): &(usize, usize, usize)| (z[j] - inst.b[l]).min(-inst.b[u] - z[j]);
        gap(y).total_cmp(&gap(x))
    });
    vars.truncate(count);
    vars
}

/// The fastest of five warm starts from `active` (an optimum's active set of `b`) on
/// copies of a solver with no history: a full factorisation of the active set and no
/// iteration.
fn own_optimum_time(p: &QpProblem, b: &[f64], active: &[usize], o: &QpOptions) -> f64 {
    let fresh = solver(p);
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let mut copy = fresh.clone();
        let t = std::time::Instant::now();
        let sol = copy.solve(b, Some(active), o);
        best = best.min(t.elapsed().as_secs_f64());
        assert!(sol.iterations <= 1);
    }
    best
}

/// Prints the means of `tally` over its node solves (`roots` root solves, with
/// `root_active` active rows in all).
fn print_timing(tally: &Tally, root_active: usize, roots: usize) {
    let k = tally.solves as f64;
    eprintln!("mean active-set growth {:.2}", tally.delta as f64 / k);
    eprintln!(
        "n=40 m=200: root active {:.1} rows; {} node solves: cold {:.1} us ({:.1} it), warm {:.1} us ({:.1} it)",
        root_active as f64 / roots as f64,
        tally.solves,
        1e6 * tally.cold_time / k,
        tally.cold_it as f64 / k,
        1e6 * tally.warm_time / k,
        tally.warm_it as f64 / k,
    );
    eprintln!(
        "warm start from the root's own optimum on a new solver (factorisation from scratch): {:.1} us",
        1e6 * tally.own_time / roots as f64
    );
}

/// Not a benchmark with assertions: prints the mean cold and warm solve times and
/// iteration counts on n = 40, m = 200 instances (80 bound rows, 120 general rows),
/// in a depth-first branch and bound of depth 5 (every node warm-started from its
/// parent's active set; the same nodes solved cold by a second solver).
#[test]
fn timing_cold_vs_warm_n40_m200() {
    let mut rng = Rng::new(4040);
    let shape = Shape {
        n: 40,
        n_eq: 0,
        n_general: 120,
        n_bounded: 40,
        push: 0.0,
    };
    let instances: Vec<Instance> = (0..20)
        .map(|k| generate(&mut rng, shape, &format!("t{k}")))
        .collect();
    let mut tally = Tally::default();
    let mut root_active = 0;
    let reps = 1;
    for inst in &instances {
        let p = &inst.problem;
        let o = options(p);
        for _ in 0..reps {
            let mut warm_solver = solver(p);
            let mut cold_solver = solver(p);
            let root = cold_solver.solve(&inst.b, None, &o);
            assert_eq!(root.status, QpStatus::Optimal);
            root_active += root.active.len();
            // Branch on the variables most interior to their boxes at the root.
            let vars = most_interior_bounds(inst, &root.z, 5);
            tally.own_time += own_optimum_time(p, &inst.b, &root.active, &o);
            for b in branch(&inst.b, &root.z, vars[0]) {
                dive(
                    &mut warm_solver,
                    &mut cold_solver,
                    &b,
                    &root.active,
                    &vars,
                    1,
                    &o,
                    &mut tally,
                );
            }
        }
    }
    print_timing(&tally, root_active, reps * instances.len());
}
