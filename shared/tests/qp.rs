//! Tests of the dual active-set QP solver (`platoon_shared::qp`) against clarabel, the
//! KKT conditions, warm starts in the branch-and-bound pattern, degenerate cases, the
//! cut-off, bad inputs and determinism.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use platoon_shared::qp::{
    ActiveSetSolver, QpOptions, QpProblem, QpSetupError, QpSolution, QpStatus, WarmState,
};
use proptest::prelude::*;

// ---------------------------------------------------------------------------------
// Deterministic generators
// ---------------------------------------------------------------------------------

/// SplitMix64.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Self(seed)
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unif(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unif()
    }
    fn below(&mut self, k: usize) -> usize {
        (self.next_u64() % k as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unif() < p
    }
    /// Roughly standard normal (sum of 4 uniforms, rescaled).
    fn normal(&mut self) -> f64 {
        let s: f64 = (0..4).map(|_| self.unif()).sum();
        (s - 2.0) * 3.0_f64.sqrt()
    }
}

/// One test instance: the problem, its right-hand side, and where its bound rows are.
#[derive(Clone)]
struct Instance {
    problem: QpProblem,
    b: Vec<f64>,
    /// `(variable, lower-bound row, upper-bound row)`.
    bounds: Vec<(usize, usize, usize)>,
    label: String,
}

/// Knobs of [`generate`].
#[derive(Clone, Copy)]
struct Shape {
    n: usize,
    n_eq: usize,
    n_general: usize,
    n_bounded: usize,
    /// Right-hand sides are pushed by up to this (times the row norm) past the
    /// feasible point: > 0 may make the instance infeasible.
    push: f64,
}

fn spd(rng: &mut Rng, n: usize) -> Vec<f64> {
    let mut mm = vec![0.0; n * n];
    for v in mm.iter_mut() {
        *v = rng.normal() / (n as f64).sqrt();
    }
    let delta = rng.range(0.05, 1.0);
    let mut h = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            let s: f64 = (0..n).map(|k| mm[i * n + k] * mm[j * n + k]).sum();
            h[i * n + j] = s + if i == j { delta } else { 0.0 };
        }
    }
    h
}

fn random_row(rng: &mut Rng, n: usize) -> Vec<f64> {
    let scale = 10f64.powf(rng.range(-1.5, 1.5));
    let sparse = rng.chance(0.3);
    (0..n)
        .map(|_| {
            if sparse && rng.chance(0.7) {
                0.0
            } else {
                scale * rng.normal()
            }
        })
        .collect()
}

fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm(a: &[f64]) -> f64 {
    dotv(a, a).sqrt()
}

/// A random strictly convex QP, feasible at a random point `zf` unless `push > 0`.
fn generate(rng: &mut Rng, shape: Shape, label: &str) -> Instance {
    let n = shape.n;
    let h = spd(rng, n);
    let zf: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
    // The unconstrained minimiser lies far from zf, so that constraints bind.
    let target: Vec<f64> = (0..n).map(|_| 4.0 * rng.normal()).collect();
    let g: Vec<f64> = (0..n)
        .map(|i| -(0..n).map(|j| h[i * n + j] * target[j]).sum::<f64>())
        .collect();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b = Vec::new();
    for _ in 0..shape.n_eq {
        let a = random_row(rng, n);
        b.push(dotv(&a, &zf));
        rows.push(a);
    }
    let mut bounds = Vec::new();
    let mut order: Vec<usize> = (0..n).collect();
    for k in 0..n {
        let j = k + rng.below(n - k);
        order.swap(k, j);
    }
    for &j in order.iter().take(shape.n_bounded.min(n)) {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        let lo = zf[j] - rng.range(0.0, 1.5);
        let hi = zf[j] + rng.range(0.0, 1.5);
        bounds.push((j, b.len(), b.len() + 1));
        rows.push(e.clone());
        b.push(lo);
        rows.push(e.iter().map(|v| -v).collect());
        b.push(-hi);
    }
    for _ in 0..shape.n_general {
        let a = random_row(rng, n);
        let nrm = norm(&a);
        let slack = if rng.chance(0.15) {
            0.0
        } else {
            rng.range(0.0, 1.0) * nrm
        };
        let push = if shape.push > 0.0 {
            rng.range(0.0, shape.push) * nrm
        } else {
            0.0
        };
        b.push(dotv(&a, &zf) - slack + push);
        rows.push(a);
    }
    let m = rows.len();
    Instance {
        problem: QpProblem {
            n,
            h,
            g,
            a: rows.concat(),
            m,
            n_eq: shape.n_eq,
        },
        b,
        bounds,
        label: label.to_string(),
    }
}

/// Appends inequality rows `a'z >= rhs` to an instance.
fn with_rows(mut inst: Instance, extra: &[(Vec<f64>, f64)], label: &str) -> Instance {
    for (a, rhs) in extra {
        inst.problem.a.extend_from_slice(a);
        inst.b.push(*rhs);
        inst.problem.m += 1;
    }
    inst.label = label.to_string();
    inst
}

/// Inserts equality rows (before the inequalities, after the existing equalities).
fn with_equalities(mut inst: Instance, extra: &[(Vec<f64>, f64)], label: &str) -> Instance {
    let n = inst.problem.n;
    let at = inst.problem.n_eq;
    for (k, (a, rhs)) in extra.iter().enumerate() {
        let pos = at + k;
        inst.problem.a.splice(pos * n..pos * n, a.iter().copied());
        inst.b.insert(pos, *rhs);
    }
    inst.problem.m += extra.len();
    inst.problem.n_eq += extra.len();
    for bd in inst.bounds.iter_mut() {
        bd.1 += extra.len();
        bd.2 += extra.len();
    }
    inst.label = label.to_string();
    inst
}

fn unit(n: usize, j: usize, s: f64) -> Vec<f64> {
    let mut e = vec![0.0; n];
    e[j] = s;
    e
}

/// The corpus compared with clarabel: feasible, maybe-infeasible and explicitly
/// infeasible instances of many shapes.
fn corpus() -> Vec<Instance> {
    corpus_with(0x5EED_0001, 240, 40)
}

/// Duplicates, parallel copies and a fixed variable mixed into a feasible instance
/// (it stays feasible at its generating point).
fn degenerate_mix(rng: &mut Rng, mut inst: Instance, label: &str) -> Instance {
    let n = inst.problem.n;
    let m = inst.problem.m;
    let n_eq = inst.problem.n_eq;
    let mut extra = Vec::new();
    if m > n_eq {
        for _ in 0..1 + rng.below(4) {
            let i = n_eq + rng.below(m - n_eq);
            let row = inst.problem.a[i * n..(i + 1) * n].to_vec();
            let rhs = inst.b[i];
            extra.push((row.clone(), rhs));
            let c = rng.range(0.5, 3.0);
            let looser = rhs - rng.range(0.0, 0.5) * norm(&row);
            extra.push((row.iter().map(|v| c * v).collect(), c * looser));
        }
    }
    if let Some(&(_, lo_row, hi_row)) = inst.bounds.first() {
        // lo == hi: the variable is fixed by two opposite inequalities.
        let mid = 0.5 * (inst.b[lo_row] - inst.b[hi_row]);
        inst.b[lo_row] = mid;
        inst.b[hi_row] = -mid;
    }
    with_rows(inst, &extra, label)
}

fn corpus_with(seed: u64, random: usize, degenerate: usize) -> Vec<Instance> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    for k in 0..degenerate {
        let n = 2 + rng.below(40);
        let shape = Shape {
            n,
            n_eq: if k % 3 == 0 { rng.below(n / 3 + 1) } else { 0 },
            n_general: rng.below(120),
            n_bounded: 1 + rng.below(n),
            push: 0.0,
        };
        let inst = generate(&mut rng, shape, "");
        out.push(degenerate_mix(&mut rng, inst, &format!("degenerate#{k}")));
    }
    for k in 0..random {
        let n = 2 + rng.below(49);
        let n_eq = if rng.chance(0.35) {
            rng.below(n / 2 + 1)
        } else {
            0
        };
        let n_bounded = if rng.chance(0.6) { rng.below(n + 1) } else { 0 };
        let n_general = rng.below((200 - 2 * n_bounded).min(200) + 1);
        let push = if k % 5 == 4 {
            rng.range(0.05, 1.0)
        } else {
            0.0
        };
        let shape = Shape {
            n,
            n_eq,
            n_general,
            n_bounded,
            push,
        };
        out.push(generate(&mut rng, shape, &format!("random#{k}")));
    }
    // Explicitly infeasible: z_j >= 1 and z_j <= 0 mixed into other rows.
    for k in 0..30 {
        let n = 2 + rng.below(30);
        let shape = Shape {
            n,
            n_eq: rng.below(n / 3 + 1),
            n_general: rng.below(60),
            n_bounded: rng.below(n + 1),
            push: 0.0,
        };
        let inst = generate(&mut rng, shape, "");
        let j = rng.below(n);
        let s = 10f64.powf(rng.range(-1.0, 1.0));
        let rows = [(unit(n, j, s), s), (unit(n, j, -2.0 * s), 0.0)];
        out.push(with_rows(inst, &rows, &format!("box-infeasible#{k}")));
    }
    // Infeasible combination: a'z >= 1, c'z >= 1, (a + c)'z <= 1.
    for k in 0..15 {
        let n = 3 + rng.below(20);
        let shape = Shape {
            n,
            n_eq: 0,
            n_general: rng.below(40),
            n_bounded: 0,
            push: 0.0,
        };
        let inst = generate(&mut rng, shape, "");
        let a = random_row(&mut rng, n);
        let c = random_row(&mut rng, n);
        let sum: Vec<f64> = a.iter().zip(&c).map(|(x, y)| -(x + y)).collect();
        let (na, nc) = (norm(&a), norm(&c));
        let rows = [(a, na), (c, nc), (sum, -0.5 * (na + nc))];
        out.push(with_rows(
            inst,
            &rows,
            &format!("combination-infeasible#{k}"),
        ));
    }
    // Inconsistent equalities: a'z = 1 and 2a'z = 3; or a3 = a1 + a2 with a wrong rhs.
    for k in 0..20 {
        let n = 3 + rng.below(25);
        let shape = Shape {
            n,
            n_eq: rng.below(n / 3 + 1),
            n_general: rng.below(50),
            n_bounded: rng.below(n + 1),
            push: 0.0,
        };
        let inst = generate(&mut rng, shape, "");
        let a1 = random_row(&mut rng, n);
        let a2 = random_row(&mut rng, n);
        let extra = if k % 2 == 0 {
            let twice: Vec<f64> = a1.iter().map(|v| 2.0 * v).collect();
            vec![(a1, 1.0), (twice, 3.0)]
        } else {
            let sum: Vec<f64> = a1.iter().zip(&a2).map(|(x, y)| x + y).collect();
            vec![(a1, 1.0), (a2, -1.0), (sum, 0.5)]
        };
        out.push(with_equalities(
            inst,
            &extra,
            &format!("equality-infeasible#{k}"),
        ));
    }
    // Redundant but consistent equalities.
    for k in 0..15 {
        let n = 3 + rng.below(25);
        let shape = Shape {
            n,
            n_eq: rng.below(n / 3 + 1),
            n_general: rng.below(80),
            n_bounded: rng.below(n + 1),
            push: 0.0,
        };
        let inst = generate(&mut rng, shape, "");
        let a1 = random_row(&mut rng, n);
        let a2 = random_row(&mut rng, n);
        let sum: Vec<f64> = a1.iter().zip(&a2).map(|(x, y)| 0.5 * x - 3.0 * y).collect();
        let extra = vec![(a1, 0.25), (a2, -0.5), (sum, 0.125 + 1.5)];
        out.push(with_equalities(
            inst,
            &extra,
            &format!("equality-redundant#{k}"),
        ));
    }
    out
}

// ---------------------------------------------------------------------------------
// Reference and checks
// ---------------------------------------------------------------------------------

enum Reference {
    Solved { z: Vec<f64>, objective: f64 },
    Infeasible,
    Unclear(SolverStatus),
}

fn clarabel_solve(p: &QpProblem, b: &[f64]) -> Reference {
    let n = p.n;
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for j in i..n {
            let v = 0.5 * (p.h[i * n + j] + p.h[j * n + i]);
            if v != 0.0 {
                pi.push(i);
                pj.push(j);
                pv.push(v);
            }
        }
    }
    let pm = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut rhs = Vec::with_capacity(p.m);
    for i in 0..p.m {
        let sign = if i < p.n_eq { 1.0 } else { -1.0 };
        for j in 0..n {
            let v = p.a[i * n + j];
            if v != 0.0 {
                ai.push(i);
                aj.push(j);
                av.push(sign * v);
            }
        }
        rhs.push(sign * b[i]);
    }
    let am = CscMatrix::new_from_triplets(p.m, n, ai, aj, av);
    let mut cones = Vec::new();
    if p.n_eq > 0 {
        cones.push(SupportedConeT::ZeroConeT(p.n_eq));
    }
    if p.m > p.n_eq {
        cones.push(SupportedConeT::NonnegativeConeT(p.m - p.n_eq));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(500)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .tol_infeas_abs(1e-10)
        .tol_infeas_rel(1e-10)
        .tol_ktratio(1e-8)
        .build()
        .unwrap();
    let Ok(mut solver) = DefaultSolver::new(&pm, &p.g, &am, &rhs, &cones, settings) else {
        return Reference::Unclear(SolverStatus::Unsolved);
    };
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved => Reference::Solved {
            z: sol.x.clone(),
            objective: sol.obj_val,
        },
        SolverStatus::PrimalInfeasible => Reference::Infeasible,
        other => Reference::Unclear(other),
    }
}

fn options(p: &QpProblem) -> QpOptions {
    QpOptions::for_size(p.n, p.m)
}

fn solver(p: &QpProblem) -> ActiveSetSolver {
    ActiveSetSolver::new(p.clone()).expect("valid problem")
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |s, x| s.max(x.abs()))
}

fn objective(p: &QpProblem, z: &[f64]) -> f64 {
    let n = p.n;
    let mut s = 0.0;
    for i in 0..n {
        s += p.g[i] * z[i];
        for j in 0..n {
            s += 0.5 * z[i] * p.h[i * n + j] * z[j];
        }
    }
    s
}

/// Asserts the KKT conditions of an `Optimal` solution.
fn check_kkt(p: &QpProblem, b: &[f64], sol: &QpSolution, what: &str) {
    let n = p.n;
    assert_eq!(sol.status, QpStatus::Optimal, "{what}");
    assert_eq!(sol.z.len(), n);
    assert_eq!(sol.active.len(), sol.multipliers.len(), "{what}");
    let row = |i: usize| &p.a[i * n..(i + 1) * n];
    // Primal feasibility, relative to the row's scale.
    for i in 0..p.m {
        let r = dotv(row(i), &sol.z) - b[i];
        let scale = norm(row(i)).max(b[i].abs()).max(1e-300);
        if i < p.n_eq {
            assert!(
                r.abs() <= 1e-8 * scale.max(1.0),
                "{what}: equality {i} residual {r}"
            );
        } else {
            assert!(
                r >= -1e-8 * scale.max(1.0),
                "{what}: row {i} violated by {r}"
            );
        }
    }
    // Active list: distinct, equalities first.
    let mut seen = vec![false; p.m];
    let mut past_eq = false;
    for &i in &sol.active {
        assert!(
            i < p.m && !seen[i],
            "{what}: bad active list {:?}",
            sol.active
        );
        seen[i] = true;
        if i >= p.n_eq {
            past_eq = true;
        } else {
            assert!(
                !past_eq,
                "{what}: equality after inequality in {:?}",
                sol.active
            );
        }
    }
    // Dual feasibility and complementarity.
    for (&i, &u) in sol.active.iter().zip(&sol.multipliers) {
        assert!(u.is_finite(), "{what}");
        if i >= p.n_eq {
            assert!(u >= -1e-10, "{what}: multiplier of row {i} is {u}");
        }
        let r = dotv(row(i), &sol.z) - b[i];
        let scale = 1.0_f64.max(u.abs() * norm(row(i)).max(b[i].abs()));
        assert!(
            (u * r).abs() <= 1e-8 * scale,
            "{what}: complementarity {i}: {u} * {r}"
        );
    }
    // Stationarity: H z + g = A_W' u.
    let mut resid: Vec<f64> = (0..n)
        .map(|i| dotv(&p.h[i * n..(i + 1) * n], &sol.z) + p.g[i])
        .collect();
    let scale = 1.0_f64.max(inf_norm(&resid)).max(inf_norm(&p.g));
    for (&i, &u) in sol.active.iter().zip(&sol.multipliers) {
        for (r, a) in resid.iter_mut().zip(row(i)) {
            *r -= u * a;
        }
    }
    let worst = inf_norm(&resid);
    assert!(
        worst <= 1e-8 * scale,
        "{what}: stationarity residual {worst} (scale {scale})"
    );
    // The reported objective is the objective at z.
    let f = objective(p, &sol.z);
    assert!(
        (f - sol.objective).abs() <= 1e-9 * f.abs().max(1.0),
        "{what}"
    );
}

fn assert_close_z(a: &[f64], b: &[f64], tol: f64, what: &str) {
    let scale = inf_norm(b).max(1.0);
    let diff = a
        .iter()
        .zip(b)
        .fold(0.0_f64, |s, (x, y)| s.max((x - y).abs()));
    assert!(
        diff <= tol * scale,
        "{what}: |dz| = {diff:e} (scale {scale})"
    );
}

// ---------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------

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

/// The right-hand sides of the two children of a node at `z` that branch on variable
/// `j` (bound rows `lo_row`, `hi_row`): the upper bound moved halfway down to `z_j`, and
/// the lower bound halfway up.
fn branch(b: &[f64], z: &[f64], (j, lo_row, hi_row): (usize, usize, usize)) -> [Vec<f64>; 2] {
    let (lo, hi, zj) = (b[lo_row], -b[hi_row], z[j]);
    let mut down = b.to_vec();
    down[hi_row] = -(lo + 0.5 * (zj - lo));
    let mut up = b.to_vec();
    up[lo_row] = zj + 0.5 * (hi - zj);
    [down, up]
}

/// Instances with at least four bounded variables to branch on (the dives' corpus).
fn dive_corpus() -> impl Iterator<Item = Instance> {
    corpus()
        .into_iter()
        .filter(|i| i.bounds.len() >= 4)
        .take(40)
}

/// A depth-first branch and bound where every node is warm-started from its parent's
/// active set: each result is bit-identical to the same warm solve on a brand-new solver
/// (the saved factorisations it reuses are exact), and to the cold result up to 1e-8.
fn dive_history(
    s: &mut ActiveSetSolver,
    p: &QpProblem,
    b: &[f64],
    parent: &[usize],
    vars: &[(usize, usize, usize)],
    depth: usize,
    count: &mut usize,
) {
    let o = options(p);
    let w = s.solve(b, Some(parent), &o);
    let fresh = solver(p).solve(b, Some(parent), &o);
    assert_eq!(bits_of(&w), bits_of(&fresh), "depth {depth}");
    let cold = solver(p).solve(b, None, &o);
    assert_eq!(w.status, cold.status);
    *count += 1;
    if w.status != QpStatus::Optimal {
        return;
    }
    check_kkt(p, b, &w, "dive");
    assert_close_z(&w.z, &cold.z, 1e-8, "dive");
    if depth == vars.len() {
        return;
    }
    for child in branch(b, &w.z, vars[depth]) {
        dive_history(s, p, &child, &w.active, vars, depth + 1, count);
    }
}

type Bits = (QpStatus, Vec<u64>, u64, Vec<usize>, Vec<u64>, usize, bool);

fn bits_of(s: &QpSolution) -> Bits {
    (
        s.status,
        s.z.iter().map(|v| v.to_bits()).collect(),
        s.objective.to_bits(),
        s.active.clone(),
        s.multipliers.iter().map(|v| v.to_bits()).collect(),
        s.iterations,
        s.warm_start_used,
    )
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
            let mut vars = inst.bounds.clone();
            vars.sort_by(|x, y| {
                let gap = |&(j, l, u): &(usize, usize, usize)| {
                    (root.z[j] - inst.b[l]).min(-inst.b[u] - root.z[j])
                };
                gap(y).total_cmp(&gap(x))
            });
            vars.truncate(5);
            let (j, lo_row, hi_row) = vars[0];
            let (lo, hi, zj) = (inst.b[lo_row], -inst.b[hi_row], root.z[j]);
            let mut down = inst.b.clone();
            down[hi_row] = -(lo + 0.5 * (zj - lo));
            let mut up = inst.b.clone();
            up[lo_row] = zj + 0.5 * (hi - zj);
            // A warm start from the root's own optimum on a solver with no history: a
            // full factorisation of the active set and no iteration.
            let fresh = solver(p);
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let mut copy = fresh.clone();
                let t = std::time::Instant::now();
                let sol = copy.solve(&inst.b, Some(&root.active), &o);
                best = best.min(t.elapsed().as_secs_f64());
                assert!(sol.iterations <= 1);
            }
            tally.own_time += best;
            for b in [down, up] {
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
    let k = tally.solves as f64;
    eprintln!("mean active-set growth {:.2}", tally.delta as f64 / k);
    eprintln!(
        "n=40 m=200: root active {:.1} rows; {} node solves: cold {:.1} us ({:.1} it), warm {:.1} us ({:.1} it)",
        root_active as f64 / (reps * instances.len()) as f64,
        tally.solves,
        1e6 * tally.cold_time / k,
        tally.cold_it as f64 / k,
        1e6 * tally.warm_time / k,
        tally.warm_it as f64 / k,
    );
    eprintln!(
        "warm start from the root's own optimum on a new solver (factorisation from scratch): {:.1} us",
        1e6 * tally.own_time / (reps * instances.len()) as f64
    );
}

// ---------------------------------------------------------------------------------
// Branch-and-bound nodes of a hybrid MPC: every binary fixed
// ---------------------------------------------------------------------------------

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
    let n = p.n;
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
    // Plausible warm sets: the optimum's; the active set the false certificate was
    // issued on; every row tight at the optimum (mostly dependent), in two orders;
    // the bound rows of the binaries (a parent that fixed them); a parent's optimum
    // with one of the fixed binaries' bound rows left out.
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
    let warm_sets: [(&str, Vec<usize>); 6] = [
        ("own optimum", cold.active.clone()),
        ("false certificate's set", at_certificate),
        ("all tight rows", tight.clone()),
        ("all tight rows reversed", reversed),
        ("binary bound rows", bound_rows),
        ("optimum without 127, 108", partial),
    ];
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

/// How a [`hybrid_node`] is made infeasible, if at all.
#[derive(Clone, Copy, Debug, PartialEq)]
enum NodeKind {
    /// Feasible at its generating point.
    Feasible,
    /// A one-hot group fixed with two ones or none: the equality contradicts the bound
    /// rows it depends on (certainly infeasible).
    OneHotBroken,
    /// A big-M row that, with its binary fixed, asks a variable to leave its box
    /// (certainly infeasible).
    BigMConflict,
    /// General rows pushed past the generating point (maybe infeasible).
    Pushed,
}

/// A hybrid-MPC node, with the data needed to make its siblings.
struct Node {
    inst: Instance,
    /// The binaries' columns, grouped by one-hot equality.
    groups: Vec<Vec<usize>>,
    /// `(column, lower row, upper row)` of every fixed binary: `z >= v`, `-z >= -v`.
    fixed: Vec<(usize, usize, usize)>,
    kind: NodeKind,
}

impl Node {
    /// The same node with the binaries fixed to `value[column]` instead.
    fn refixed(&self, value: &dyn Fn(usize) -> f64) -> Vec<f64> {
        let mut b = self.inst.b.clone();
        for &(c, lo, hi) in &self.fixed {
            b[lo] = value(c);
            b[hi] = -value(c);
        }
        b
    }
}

/// A branch-and-bound node of a hybrid MPC with every binary fixed:
///
/// - continuous states/inputs `x` with boxes (some tight), dynamics-like equalities;
/// - binaries in one-hot groups (`sum = 1` equalities), each fixed by the bound rows
///   `z_b >= v`, `-z_b >= -v` (opposite rows that meet), sometimes also their
///   relaxation bounds `0 <= z_b <= 1` (duplicates of one of the two);
/// - conjunction variables `xi = e AND v` of pairs of binaries, with
///   `xi >= e + v - 1`, `xi <= e`, `xi <= v`, `xi >= 0`, which become duplicates or
///   opposites of each other once `e`, `v` are fixed;
/// - big-M rows coupling `x` and the binaries, general rows, scaled duplicates and
///   opposite copies of tight rows, zero rows;
/// - a Hessian with a tiny regularisation (1e-5..1e-3) on the binaries and the
///   conjunctions and large linear costs on the modes, so that the unconstrained
///   minimiser is far (|z| up to ~1e6) from the optimum, like a real MPC node.
///
/// Rows are generated tight at the generating point with probability ~0.3, so many
/// linearly dependent rows are active together at the optimum.
fn hybrid_node(rng: &mut Rng, kind: NodeKind, label: &str) -> Node {
    let nx = 2 + rng.below(10);
    let n_groups = 1 + rng.below(4);
    let sizes: Vec<usize> = (0..n_groups).map(|_| 2 + rng.below(3)).collect();
    let nb: usize = sizes.iter().sum();
    let n_xi = rng.below(2 * n_groups + 1);
    let n = nx + nb + n_xi;
    let bin0 = nx;
    let xi0 = nx + nb;
    let mut groups = Vec::new();
    let mut c = bin0;
    for &k in &sizes {
        groups.push((c..c + k).collect::<Vec<_>>());
        c += k;
    }
    // The fixed values: one hot per group (a broken group for OneHotBroken).
    let mut v = vec![0.0; n];
    let broken = rng.below(n_groups);
    for (gi, grp) in groups.iter().enumerate() {
        if kind == NodeKind::OneHotBroken && gi == broken {
            if rng.chance(0.5) {
                v[grp[0]] = 1.0;
                v[grp[1]] = 1.0;
            }
        } else {
            v[grp[rng.below(grp.len())]] = 1.0;
        }
    }
    let pairs: Vec<(usize, usize)> = (0..n_xi)
        .map(|_| {
            let e = bin0 + rng.below(nb);
            let mut w = bin0 + rng.below(nb);
            if w == e {
                w = bin0 + (e - bin0 + 1) % nb;
            }
            (e, w)
        })
        .collect();
    // The generating point.
    let mut zf = vec![0.0; n];
    for x in zf.iter_mut().take(nx) {
        *x = rng.range(-2.0, 2.0);
    }
    for j in bin0..xi0 {
        zf[j] = v[j];
    }
    for (k, &(e, w)) in pairs.iter().enumerate() {
        zf[xi0 + k] = v[e] * v[w];
    }
    // H = B'B + D: D large on x, tiny on the binaries and conjunctions; B couples x
    // with differences of binaries (as a mode-dependent model does).
    let mut h = vec![0.0; n * n];
    for j in 0..n {
        h[j * n + j] = if j < nx {
            rng.range(0.5, 3.0)
        } else {
            10f64.powf(rng.range(-5.0, -3.0))
        };
    }
    for _ in 0..1 + rng.below(nx) {
        let mut brow = vec![0.0; n];
        for x in brow.iter_mut().take(nx) {
            *x = 0.7 * rng.normal();
        }
        for grp in &groups {
            if rng.chance(0.6) {
                let (i, j) = (grp[0], grp[grp.len() - 1]);
                let c = 0.3 * rng.normal();
                brow[i] += c;
                brow[j] -= c;
            }
        }
        for i in 0..n {
            for j in 0..n {
                h[i * n + j] += brow[i] * brow[j];
            }
        }
    }
    let g: Vec<f64> = (0..n)
        .map(|j| {
            if j < nx {
                2.0 * rng.normal()
            } else if j < xi0 {
                rng.range(0.5, 20.0) * if rng.chance(0.8) { 1.0 } else { -1.0 }
            } else {
                -1e-4 * rng.unif()
            }
        })
        .collect();
    let mut eq: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut ineq: Vec<(Vec<f64>, f64)> = Vec::new();
    for grp in &groups {
        let mut a = vec![0.0; n];
        for &j in grp {
            a[j] = 1.0;
        }
        eq.push((a, 1.0));
    }
    for _ in 0..rng.below(nx / 2 + 1) {
        let mut a = vec![0.0; n];
        for x in a.iter_mut().take(nx) {
            if rng.chance(0.5) {
                *x = rng.normal();
            }
        }
        a[rng.below(nx)] = 1.0;
        if rng.chance(0.5) {
            a[bin0 + rng.below(nb)] = rng.normal();
        }
        let rhs = dotv(&a, &zf);
        eq.push((a, rhs));
    }
    let mut fixed_cols = Vec::new();
    for j in bin0..xi0 {
        fixed_cols.push(j);
        ineq.push((unit(n, j, 1.0), v[j]));
        ineq.push((unit(n, j, -1.0), -v[j]));
        if rng.chance(0.5) {
            ineq.push((unit(n, j, 1.0), 0.0));
            ineq.push((unit(n, j, -1.0), -1.0));
        }
    }
    for (k, &(e, w)) in pairs.iter().enumerate() {
        let x = xi0 + k;
        let mut r1 = unit(n, x, 1.0);
        r1[e] = -1.0;
        r1[w] = -1.0;
        ineq.push((r1, -1.0));
        let mut r2 = unit(n, x, -1.0);
        r2[e] = 1.0;
        ineq.push((r2, 0.0));
        let mut r3 = unit(n, x, -1.0);
        r3[w] = 1.0;
        ineq.push((r3, 0.0));
        ineq.push((unit(n, x, 1.0), 0.0));
        if rng.chance(0.3) {
            ineq.push((unit(n, x, -1.0), -1.0));
        }
    }
    let mut boxes = Vec::new();
    for j in 0..nx {
        if rng.chance(0.8) {
            let lo = zf[j]
                - if rng.chance(0.3) {
                    0.0
                } else {
                    rng.range(0.0, 1.5)
                };
            let hi = zf[j]
                + if rng.chance(0.3) {
                    0.0
                } else {
                    rng.range(0.0, 1.5)
                };
            ineq.push((unit(n, j, 1.0), lo));
            ineq.push((unit(n, j, -1.0), -hi));
            boxes.push((j, hi));
        }
    }
    let slack = |rng: &mut Rng, a: &[f64]| {
        if rng.chance(0.3) {
            0.0
        } else {
            rng.range(0.0, 1.0) * norm(a)
        }
    };
    // Big-M rows: a'x + M z_b >= c (a'x >= c - M when z_b = 1, ... ).
    for _ in 0..rng.below(8) {
        let mut a = vec![0.0; n];
        for x in a.iter_mut().take(nx) {
            if rng.chance(0.4) {
                *x = rng.normal();
            }
        }
        a[rng.below(nx)] = 1.0;
        let bj = bin0 + rng.below(nb);
        a[bj] = rng.range(5.0, 50.0) * if rng.chance(0.5) { 1.0 } else { -1.0 };
        let rhs = dotv(&a, &zf) - slack(rng, &a[..nx]);
        ineq.push((a, rhs));
    }
    // General rows over everything.
    let n_general = rng.below(25);
    let first_general = ineq.len();
    for _ in 0..n_general {
        let a: Vec<f64> = random_row(rng, n)
            .into_iter()
            .enumerate()
            .map(|(j, x)| if j >= nx && rng.chance(0.6) { 0.0 } else { x })
            .collect();
        let mut rhs = dotv(&a, &zf) - slack(rng, &a);
        if kind == NodeKind::Pushed {
            rhs += rng.range(0.0, 0.6) * norm(&a);
        }
        ineq.push((a, rhs));
    }
    let _ = first_general;
    // Scaled duplicates, opposite copies of tight rows, scaled looser copies.
    for _ in 0..rng.below(10) {
        if ineq.is_empty() {
            break;
        }
        let (a, rhs) = ineq[rng.below(ineq.len())].clone();
        let c = 10f64.powf(rng.range(-1.0, 1.0));
        let tight = (dotv(&a, &zf) - rhs).abs() <= 1e-12 * (1.0 + rhs.abs());
        match rng.below(3) {
            0 => ineq.push((a.iter().map(|x| c * x).collect(), c * rhs)),
            1 if tight => ineq.push((a.iter().map(|x| -c * x).collect(), -c * rhs)),
            _ => {
                let looser = rhs - rng.range(0.0, 0.5) * norm(&a);
                ineq.push((a.iter().map(|x| c * x).collect(), c * looser));
            }
        }
    }
    for _ in 0..rng.below(3) {
        let rhs = if rng.chance(0.5) {
            0.0
        } else {
            -rng.range(0.0, 20.0)
        };
        ineq.push((vec![0.0; n], rhs));
    }
    if kind == NodeKind::BigMConflict {
        // x_j + M z_b >= hi + gap + M v_b: with z_b fixed at v_b, x_j >= hi + gap.
        let &(j, hi) = boxes.first().unwrap_or(&(0, f64::NAN));
        let (j, hi) = if hi.is_nan() {
            ineq.push((unit(n, 0, -1.0), -zf[0]));
            (0, zf[0])
        } else {
            (j, hi)
        };
        let bj = bin0 + rng.below(nb);
        let big_m = rng.range(5.0, 50.0);
        let mut a = unit(n, j, 1.0);
        a[bj] = big_m;
        ineq.push((a, hi + rng.range(0.01, 1.0) + big_m * v[bj]));
    }
    // Shuffle the inequalities (the fixed-binary rows keep their indices recorded).
    let mut order: Vec<usize> = (0..ineq.len()).collect();
    for k in (1..order.len()).rev() {
        let j = rng.below(k + 1);
        order.swap(k, j);
    }
    let n_eq = eq.len();
    let mut rows: Vec<(Vec<f64>, f64)> = eq;
    rows.extend(order.iter().map(|&k| ineq[k].clone()));
    // Recover the fixed-binary row pairs: `z_j >= v_j` and `-z_j >= -v_j` (the first
    // such pair of each binary; the relaxation bounds may duplicate one of them).
    let mut fixed = Vec::new();
    for &j in &fixed_cols {
        let find = |s: f64, rhs: f64| {
            (n_eq..rows.len()).find(|&i| rows[i].0 == unit(n, j, s) && rows[i].1 == rhs)
        };
        let lo = find(1.0, v[j]).expect("lower bound row");
        let hi = find(-1.0, -v[j]).expect("upper bound row");
        fixed.push((j, lo, hi));
    }
    let m = rows.len();
    let inst = Instance {
        problem: QpProblem {
            n,
            h,
            g,
            a: rows.iter().flat_map(|r| r.0.clone()).collect(),
            m,
            n_eq,
        },
        b: rows.iter().map(|r| r.1).collect(),
        bounds: Vec::new(),
        label: label.to_string(),
    };
    Node {
        inst,
        groups,
        fixed,
        kind,
    }
}

fn hybrid_corpus(seed: u64, count: usize) -> Vec<Node> {
    let mut rng = Rng::new(seed);
    (0..count)
        .map(|k| {
            let kind = match k % 10 {
                0 | 1 => NodeKind::OneHotBroken,
                2 => NodeKind::BigMConflict,
                3 | 4 => NodeKind::Pushed,
                _ => NodeKind::Feasible,
            };
            hybrid_node(&mut rng, kind, &format!("hybrid-{kind:?}#{k}"))
        })
        .collect()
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

/// Hybrid-MPC nodes with every binary fixed (see [`hybrid_node`]): status, objective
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
        for (k, b) in [moved, zeros].iter().enumerate() {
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
