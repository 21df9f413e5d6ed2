//! Deterministic generators of strictly convex QPs: random instances of many shapes,
//! degenerate mixes, and instances infeasible by construction.

use platoon_shared::qp::QpProblem;

use super::rng::Rng;

/// One test instance: the problem, its right-hand side, and where its bound rows are.
#[derive(Clone)]
pub struct Instance {
    /// The problem.
    pub problem: QpProblem,
    /// Its right-hand side.
    pub b: Vec<f64>,
    /// `(variable, lower-bound row, upper-bound row)`.
    pub bounds: Vec<(usize, usize, usize)>,
    /// What the instance is, for failure messages.
    pub label: String,
}

/// Knobs of [`generate`].
#[derive(Clone, Copy)]
pub struct Shape {
    /// Variables.
    pub n: usize,
    /// Equality rows.
    pub n_eq: usize,
    /// General inequality rows.
    pub n_general: usize,
    /// Variables with a box (two bound rows each).
    pub n_bounded: usize,
    /// Right-hand sides are pushed by up to this (times the row norm) past the
    /// feasible point: > 0 may make the instance infeasible.
    pub push: f64,
}

/// A random symmetric positive definite `n x n` matrix (row-major).
pub fn spd(rng: &mut Rng, n: usize) -> Vec<f64> {
    let mut mm = vec![0.0; n * n];
    for v in &mut mm {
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

/// A random row of scale 10^[-1.5, 1.5], sparse with probability 0.3.
pub fn random_row(rng: &mut Rng, n: usize) -> Vec<f64> {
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

/// `a . b`.
pub fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `|a|_2`.
pub fn norm(a: &[f64]) -> f64 {
    dotv(a, a).sqrt()
}

/// `s e_j` in dimension `n`.
pub fn unit(n: usize, j: usize, s: f64) -> Vec<f64> {
    let mut e = vec![0.0; n];
    e[j] = s;
    e
}

/// A random strictly convex QP, feasible at a random point `zf` unless `push > 0`.
pub fn generate(rng: &mut Rng, shape: Shape, label: &str) -> Instance {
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
pub fn with_rows(mut inst: Instance, extra: &[(Vec<f64>, f64)], label: &str) -> Instance {
    for (a, rhs) in extra {
        inst.problem.a.extend_from_slice(a);
        inst.b.push(*rhs);
        inst.problem.m += 1;
    }
    inst.label = label.to_string();
    inst
}

/// Inserts equality rows (before the inequalities, after the existing equalities).
pub fn with_equalities(mut inst: Instance, extra: &[(Vec<f64>, f64)], label: &str) -> Instance {
    let n = inst.problem.n;
    let at = inst.problem.n_eq;
    for (k, (a, rhs)) in extra.iter().enumerate() {
        let pos = at + k;
        inst.problem.a.splice(pos * n..pos * n, a.iter().copied());
        inst.b.insert(pos, *rhs);
    }
    inst.problem.m += extra.len();
    inst.problem.n_eq += extra.len();
    for bd in &mut inst.bounds {
        bd.1 += extra.len();
        bd.2 += extra.len();
    }
    inst.label = label.to_string();
    inst
}

/// The corpus compared with clarabel: feasible, maybe-infeasible and explicitly
/// infeasible instances of many shapes.
pub fn corpus() -> Vec<Instance> {
    corpus_with(0x5EED_0001, 240, 40)
}

/// Duplicates, parallel copies and a fixed variable mixed into a feasible instance
/// (it stays feasible at its generating point).
pub fn degenerate_mix(rng: &mut Rng, mut inst: Instance, label: &str) -> Instance {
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

/// A seeded corpus: `degenerate` degenerate mixes, `random` random instances (every
/// fifth one pushed, maybe infeasible), then instances infeasible by construction (box,
/// combination, inconsistent equalities) and instances with redundant equalities.
pub fn corpus_with(seed: u64, random: usize, degenerate: usize) -> Vec<Instance> {
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    degenerate_instances(&mut rng, degenerate, &mut out);
    random_instances(&mut rng, random, &mut out);
    box_infeasible_instances(&mut rng, &mut out);
    combination_infeasible_instances(&mut rng, &mut out);
    equality_infeasible_instances(&mut rng, &mut out);
    equality_redundant_instances(&mut rng, &mut out);
    out
}

/// `count` feasible instances with [`degenerate_mix`] rows.
fn degenerate_instances(rng: &mut Rng, count: usize, out: &mut Vec<Instance>) {
    for k in 0..count {
        let n = 2 + rng.below(40);
        let shape = Shape {
            n,
            n_eq: if k % 3 == 0 { rng.below(n / 3 + 1) } else { 0 },
            n_general: rng.below(120),
            n_bounded: 1 + rng.below(n),
            push: 0.0,
        };
        let inst = generate(rng, shape, "");
        out.push(degenerate_mix(rng, inst, &format!("degenerate#{k}")));
    }
}

/// `count` random instances of random shapes; every fifth one is pushed.
fn random_instances(rng: &mut Rng, count: usize, out: &mut Vec<Instance>) {
    for k in 0..count {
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
        out.push(generate(rng, shape, &format!("random#{k}")));
    }
}

/// Explicitly infeasible: z_j >= 1 and z_j <= 0 mixed into other rows.
fn box_infeasible_instances(rng: &mut Rng, out: &mut Vec<Instance>) {
    for k in 0..30 {
        let n = 2 + rng.below(30);
        let shape = Shape {
            n,
            n_eq: rng.below(n / 3 + 1),
            n_general: rng.below(60),
            n_bounded: rng.below(n + 1),
            push: 0.0,
        };
        let inst = generate(rng, shape, "");
        let j = rng.below(n);
        let s = 10f64.powf(rng.range(-1.0, 1.0));
        let rows = [(unit(n, j, s), s), (unit(n, j, -2.0 * s), 0.0)];
        out.push(with_rows(inst, &rows, &format!("box-infeasible#{k}")));
    }
}

/// Infeasible combination: a'z >= 1, c'z >= 1, (a + c)'z <= 1.
fn combination_infeasible_instances(rng: &mut Rng, out: &mut Vec<Instance>) {
    for k in 0..15 {
        let n = 3 + rng.below(20);
        let shape = Shape {
            n,
            n_eq: 0,
            n_general: rng.below(40),
            n_bounded: 0,
            push: 0.0,
        };
        let inst = generate(rng, shape, "");
        let a = random_row(rng, n);
        let c = random_row(rng, n);
        let sum: Vec<f64> = a.iter().zip(&c).map(|(x, y)| -(x + y)).collect();
        let (na, nc) = (norm(&a), norm(&c));
        let rows = [(a, na), (c, nc), (sum, -0.5 * (na + nc))];
        out.push(with_rows(
            inst,
            &rows,
            &format!("combination-infeasible#{k}"),
        ));
    }
}

/// Inconsistent equalities: a'z = 1 and 2a'z = 3; or a3 = a1 + a2 with a wrong rhs.
fn equality_infeasible_instances(rng: &mut Rng, out: &mut Vec<Instance>) {
    for k in 0..20 {
        let n = 3 + rng.below(25);
        let shape = Shape {
            n,
            n_eq: rng.below(n / 3 + 1),
            n_general: rng.below(50),
            n_bounded: rng.below(n + 1),
            push: 0.0,
        };
        let inst = generate(rng, shape, "");
        let a1 = random_row(rng, n);
        let a2 = random_row(rng, n);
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
}

/// Redundant but consistent equalities.
fn equality_redundant_instances(rng: &mut Rng, out: &mut Vec<Instance>) {
    for k in 0..15 {
        let n = 3 + rng.below(25);
        let shape = Shape {
            n,
            n_eq: rng.below(n / 3 + 1),
            n_general: rng.below(80),
            n_bounded: rng.below(n + 1),
            push: 0.0,
        };
        let inst = generate(rng, shape, "");
        let a1 = random_row(rng, n);
        let a2 = random_row(rng, n);
        let sum: Vec<f64> = a1.iter().zip(&a2).map(|(x, y)| 0.5 * x - 3.0 * y).collect();
        let extra = vec![(a1, 0.25), (a2, -0.5), (sum, 0.125 + 1.5)];
        out.push(with_equalities(
            inst,
            &extra,
            &format!("equality-redundant#{k}"),
        ));
    }
}
