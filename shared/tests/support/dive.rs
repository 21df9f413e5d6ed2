//! Depth-first branch-and-bound dives over an instance's bounded variables, as a
//! branch and bound warm-starts its nodes.

use platoon_shared::qp::{ActiveSetSolver, QpProblem, QpStatus};

use super::checks::{assert_close_z, bits_of, check_kkt, options, solver};
use super::generate::{corpus, Instance};

/// The right-hand sides of the two children of a node at `z` that branch on variable
/// `j` (bound rows `lo_row`, `hi_row`): the upper bound moved halfway down to `z_j`, and
/// the lower bound halfway up.
pub fn branch(b: &[f64], z: &[f64], (j, lo_row, hi_row): (usize, usize, usize)) -> [Vec<f64>; 2] {
    let (lo, hi, zj) = (b[lo_row], -b[hi_row], z[j]);
    let mut down = b.to_vec();
    down[hi_row] = -(lo + 0.5 * (zj - lo));
    let mut up = b.to_vec();
    up[lo_row] = zj + 0.5 * (hi - zj);
    [down, up]
}

/// Instances with at least four bounded variables to branch on (the dives' corpus).
pub fn dive_corpus() -> impl Iterator<Item = Instance> {
    corpus()
        .into_iter()
        .filter(|i| i.bounds.len() >= 4)
        .take(40)
}

/// A depth-first branch and bound where every node is warm-started from its parent's
/// active set: each result is bit-identical to the same warm solve on a brand-new solver
/// (the saved factorisations it reuses are exact), and to the cold result up to 1e-8.
pub fn dive_history(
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
