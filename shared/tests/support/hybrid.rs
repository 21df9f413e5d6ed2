//! Branch-and-bound nodes of a hybrid MPC with every binary fixed: the generator.
//!
//! [`hybrid_node`] draws a node in phases (columns, fixed values, generating point,
//! cost, then the rows kind by kind); each phase is a function of its own, and they run
//! in one fixed order, so a seed gives the same node as it always has.

use platoon_shared::qp::QpProblem;

use super::generate::{dotv, norm, random_row, unit, Instance};
use super::rng::Rng;

/// How a [`hybrid_node`] is made infeasible, if at all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NodeKind {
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
pub struct Node {
    /// The node's problem (no `bounds`: its boxes are not branched on).
    pub inst: Instance,
    /// The binaries' columns, grouped by one-hot equality.
    pub groups: Vec<Vec<usize>>,
    /// `(column, lower row, upper row)` of every fixed binary: `z >= v`, `-z >= -v`.
    pub fixed: Vec<(usize, usize, usize)>,
    /// How it was made.
    pub kind: NodeKind,
}

impl Node {
    /// The same node with the binaries fixed to `value[column]` instead.
    pub fn refixed(&self, value: &dyn Fn(usize) -> f64) -> Vec<f64> {
        let mut b = self.inst.b.clone();
        for &(c, lo, hi) in &self.fixed {
            b[lo] = value(c);
            b[hi] = -value(c);
        }
        b
    }
}

/// A row `a . z >= rhs` while the node is drawn.
type DraftRow = (Vec<f64>, f64);

/// Where a node's variables are: `nx` continuous ones, then `nb` binaries from `bin0`,
/// then `n_xi` conjunctions from `xi0`; `n` in all.
struct Columns {
    nx: usize,
    nb: usize,
    n: usize,
    bin0: usize,
    xi0: usize,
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
pub fn hybrid_node(rng: &mut Rng, kind: NodeKind, label: &str) -> Node {
    let (cols, groups, n_xi) = columns(rng);
    let v = fixed_values(rng, kind, &groups, cols.n);
    let pairs = conjunction_pairs(rng, &cols, n_xi);
    let zf = generating_point(rng, &cols, &v, &pairs);
    let h = hessian(rng, &cols, &groups);
    let g = linear_cost(rng, &cols);
    let eq = equality_rows(rng, &cols, &groups, &zf);
    let mut ineq: Vec<DraftRow> = Vec::new();
    let fixed_cols = fixed_binary_rows(rng, &cols, &v, &mut ineq);
    conjunction_rows(rng, &cols, &pairs, &mut ineq);
    let boxes = box_rows(rng, &cols, &zf, &mut ineq);
    big_m_rows(rng, &cols, &zf, &mut ineq);
    general_rows(rng, kind, &cols, &zf, &mut ineq);
    copied_rows(rng, &zf, &mut ineq);
    zero_rows(rng, cols.n, &mut ineq);
    if kind == NodeKind::BigMConflict {
        big_m_conflict(rng, &cols, &boxes, &zf, &v, &mut ineq);
    }
    let (rows, n_eq) = shuffled(rng, eq, &ineq);
    let fixed = fixed_row_pairs(&rows, n_eq, &fixed_cols, &v, cols.n);
    let m = rows.len();
    let inst = Instance {
        problem: QpProblem {
            n: cols.n,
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

/// The node's columns, its one-hot groups of binaries and its number of conjunctions.
fn columns(rng: &mut Rng) -> (Columns, Vec<Vec<usize>>, usize) {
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
    let cols = Columns {
        nx,
        nb,
        n,
        bin0,
        xi0,
    };
    (cols, groups, n_xi)
}

/// The fixed values: one hot per group (a broken group for OneHotBroken).
fn fixed_values(rng: &mut Rng, kind: NodeKind, groups: &[Vec<usize>], n: usize) -> Vec<f64> {
    let mut v = vec![0.0; n];
    let broken = rng.below(groups.len());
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
    v
}

/// The pairs of distinct binaries each conjunction combines.
fn conjunction_pairs(rng: &mut Rng, cols: &Columns, n_xi: usize) -> Vec<(usize, usize)> {
    let (bin0, nb) = (cols.bin0, cols.nb);
    (0..n_xi)
        .map(|_| {
            let e = bin0 + rng.below(nb);
            let mut w = bin0 + rng.below(nb);
            if w == e {
                w = bin0 + (e - bin0 + 1) % nb;
            }
            (e, w)
        })
        .collect()
}

/// The generating point: random `x`, the fixed binaries, their conjunctions.
fn generating_point(
    rng: &mut Rng,
    cols: &Columns,
    v: &[f64],
    pairs: &[(usize, usize)],
) -> Vec<f64> {
    let mut zf = vec![0.0; cols.n];
    for x in zf.iter_mut().take(cols.nx) {
        *x = rng.range(-2.0, 2.0);
    }
    zf[cols.bin0..cols.xi0].copy_from_slice(&v[cols.bin0..cols.xi0]);
    for (k, &(e, w)) in pairs.iter().enumerate() {
        zf[cols.xi0 + k] = v[e] * v[w];
    }
    zf
}

/// H = B'B + D: D large on x, tiny on the binaries and conjunctions; B couples x
/// with differences of binaries (as a mode-dependent model does).
fn hessian(rng: &mut Rng, cols: &Columns, groups: &[Vec<usize>]) -> Vec<f64> {
    let (n, nx) = (cols.n, cols.nx);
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
        for grp in groups {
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
    h
}

/// Moderate costs on x, large ones (mostly positive) on the modes, tiny negative ones
/// on the conjunctions.
fn linear_cost(rng: &mut Rng, cols: &Columns) -> Vec<f64> {
    (0..cols.n)
        .map(|j| {
            if j < cols.nx {
                2.0 * rng.normal()
            } else if j < cols.xi0 {
                rng.range(0.5, 20.0) * if rng.chance(0.8) { 1.0 } else { -1.0 }
            } else {
                -1e-4 * rng.unif()
            }
        })
        .collect()
}

/// The one-hot equalities, then dynamics-like equalities tight at `zf`.
fn equality_rows(
    rng: &mut Rng,
    cols: &Columns,
    groups: &[Vec<usize>],
    zf: &[f64],
) -> Vec<DraftRow> {
    let (n, nx) = (cols.n, cols.nx);
    let mut eq: Vec<DraftRow> = Vec::new();
    for grp in groups {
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
            a[cols.bin0 + rng.below(cols.nb)] = rng.normal();
        }
        let rhs = dotv(&a, zf);
        eq.push((a, rhs));
    }
    eq
}

/// The bound rows fixing every binary (sometimes with its relaxation bounds too);
/// returns the fixed columns.
fn fixed_binary_rows(
    rng: &mut Rng,
    cols: &Columns,
    v: &[f64],
    ineq: &mut Vec<DraftRow>,
) -> Vec<usize> {
    let n = cols.n;
    let mut fixed_cols = Vec::new();
    for j in cols.bin0..cols.xi0 {
        fixed_cols.push(j);
        ineq.push((unit(n, j, 1.0), v[j]));
        ineq.push((unit(n, j, -1.0), -v[j]));
        if rng.chance(0.5) {
            ineq.push((unit(n, j, 1.0), 0.0));
            ineq.push((unit(n, j, -1.0), -1.0));
        }
    }
    fixed_cols
}

/// The rows of `xi = e AND w` for every conjunction.
fn conjunction_rows(
    rng: &mut Rng,
    cols: &Columns,
    pairs: &[(usize, usize)],
    ineq: &mut Vec<DraftRow>,
) {
    let n = cols.n;
    for (k, &(e, w)) in pairs.iter().enumerate() {
        let x = cols.xi0 + k;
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
}

/// Boxes on most continuous variables, some tight at `zf`; returns `(column, upper)`
/// of each.
fn box_rows(
    rng: &mut Rng,
    cols: &Columns,
    zf: &[f64],
    ineq: &mut Vec<DraftRow>,
) -> Vec<(usize, f64)> {
    let n = cols.n;
    let mut boxes = Vec::new();
    for j in 0..cols.nx {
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
    boxes
}

/// How far below `zf` a row's right-hand side goes: none with probability 0.3.
fn slack(rng: &mut Rng, a: &[f64]) -> f64 {
    if rng.chance(0.3) {
        0.0
    } else {
        rng.range(0.0, 1.0) * norm(a)
    }
}

/// Big-M rows: a'x + M z_b >= c (a'x >= c - M when z_b = 1, ... ).
fn big_m_rows(rng: &mut Rng, cols: &Columns, zf: &[f64], ineq: &mut Vec<DraftRow>) {
    let nx = cols.nx;
    for _ in 0..rng.below(8) {
        let mut a = vec![0.0; cols.n];
        for x in a.iter_mut().take(nx) {
            if rng.chance(0.4) {
                *x = rng.normal();
            }
        }
        a[rng.below(nx)] = 1.0;
        let bj = cols.bin0 + rng.below(cols.nb);
        a[bj] = rng.range(5.0, 50.0) * if rng.chance(0.5) { 1.0 } else { -1.0 };
        let rhs = dotv(&a, zf) - slack(rng, &a[..nx]);
        ineq.push((a, rhs));
    }
}

/// General rows over everything (pushed past `zf` for [`NodeKind::Pushed`]).
fn general_rows(
    rng: &mut Rng,
    kind: NodeKind,
    cols: &Columns,
    zf: &[f64],
    ineq: &mut Vec<DraftRow>,
) {
    let n_general = rng.below(25);
    for _ in 0..n_general {
        let a: Vec<f64> = random_row(rng, cols.n)
            .into_iter()
            .enumerate()
            .map(|(j, x)| {
                if j >= cols.nx && rng.chance(0.6) {
                    0.0
                } else {
                    x
                }
            })
            .collect();
        let mut rhs = dotv(&a, zf) - slack(rng, &a);
        if kind == NodeKind::Pushed {
            rhs += rng.range(0.0, 0.6) * norm(&a);
        }
        ineq.push((a, rhs));
    }
}

/// Scaled duplicates, opposite copies of tight rows, scaled looser copies.
fn copied_rows(rng: &mut Rng, zf: &[f64], ineq: &mut Vec<DraftRow>) {
    for _ in 0..rng.below(10) {
        if ineq.is_empty() {
            break;
        }
        let (a, rhs) = ineq[rng.below(ineq.len())].clone();
        let c = 10f64.powf(rng.range(-1.0, 1.0));
        let tight = (dotv(&a, zf) - rhs).abs() <= 1e-12 * (1.0 + rhs.abs());
        match rng.below(3) {
            0 => ineq.push((a.iter().map(|x| c * x).collect(), c * rhs)),
            1 if tight => ineq.push((a.iter().map(|x| -c * x).collect(), -c * rhs)),
            _ => {
                let looser = rhs - rng.range(0.0, 0.5) * norm(&a);
                ineq.push((a.iter().map(|x| c * x).collect(), c * looser));
            }
        }
    }
}

/// Zero rows that hold (`0 >= -r`, r >= 0).
fn zero_rows(rng: &mut Rng, n: usize, ineq: &mut Vec<DraftRow>) {
    for _ in 0..rng.below(3) {
        let rhs = if rng.chance(0.5) {
            0.0
        } else {
            -rng.range(0.0, 20.0)
        };
        ineq.push((vec![0.0; n], rhs));
    }
}

/// x_j + M z_b >= hi + gap + M v_b: with z_b fixed at v_b, x_j >= hi + gap.
fn big_m_conflict(
    rng: &mut Rng,
    cols: &Columns,
    boxes: &[(usize, f64)],
    zf: &[f64],
    v: &[f64],
    ineq: &mut Vec<DraftRow>,
) {
    let n = cols.n;
    let &(j, hi) = boxes.first().unwrap_or(&(0, f64::NAN));
    let (j, hi) = if hi.is_nan() {
        ineq.push((unit(n, 0, -1.0), -zf[0]));
        (0, zf[0])
    } else {
        (j, hi)
    };
    let bj = cols.bin0 + rng.below(cols.nb);
    let big_m = rng.range(5.0, 50.0);
    let mut a = unit(n, j, 1.0);
    a[bj] = big_m;
    ineq.push((a, hi + rng.range(0.01, 1.0) + big_m * v[bj]));
}

/// The equalities, then the inequalities shuffled; and the number of equalities.
fn shuffled(rng: &mut Rng, eq: Vec<DraftRow>, ineq: &[DraftRow]) -> (Vec<DraftRow>, usize) {
    let mut order: Vec<usize> = (0..ineq.len()).collect();
    for k in (1..order.len()).rev() {
        let j = rng.below(k + 1);
        order.swap(k, j);
    }
    let n_eq = eq.len();
    let mut rows: Vec<DraftRow> = eq;
    rows.extend(order.iter().map(|&k| ineq[k].clone()));
    (rows, n_eq)
}

/// Recovers the fixed-binary row pairs: `z_j >= v_j` and `-z_j >= -v_j` (the first
/// such pair of each binary; the relaxation bounds may duplicate one of them).
fn fixed_row_pairs(
    rows: &[DraftRow],
    n_eq: usize,
    fixed_cols: &[usize],
    v: &[f64],
    n: usize,
) -> Vec<(usize, usize, usize)> {
    let mut fixed = Vec::new();
    for &j in fixed_cols {
        let find = |s: f64, rhs: f64| {
            (n_eq..rows.len()).find(|&i| rows[i].0 == unit(n, j, s) && rows[i].1 == rhs)
        };
        let lo = find(1.0, v[j]).expect("lower bound row");
        let hi = find(-1.0, -v[j]).expect("upper bound row");
        fixed.push((j, lo, hi));
    }
    fixed
}

/// `count` nodes of every kind (two in ten with a broken one-hot group, one with a
/// big-M conflict, two pushed, the rest feasible).
pub fn hybrid_corpus(seed: u64, count: usize) -> Vec<Node> {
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
