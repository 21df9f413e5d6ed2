//! The condensed form of a step MIQP: states eliminated, only inputs and binaries left.
//!
//! The dynamics rows define every state as an affine function of the inputs and the
//! scenario binaries (forward substitution through the prediction matrices). What is
//! left is a dense QP in z = (inputs, binaries, continuous xi_E) with the one-hot rows as
//! equalities and everything else as inequalities, `>=` form:
//! `rows[i] . z >= rhs[i]`. The binaries' bounds are the last rows, so a node changes
//! only the tail of the right-hand side.
//!
//! **Positive definite Hessian.** The binaries carry no cost, so the condensed Hessian is
//! only semidefinite. Each binary (and each continuous xi_E, integral whenever the
//! binaries are) gets the term `delta (b^2 - b)`: it vanishes at b = 0 and b = 1, so every
//! integral point keeps its exact objective, and it is <= 0 on [0, 1], so a relaxation's
//! value stays a valid lower bound (weaker by at most `delta / 4` per binary). The search
//! therefore stays exact; `delta` trades conditioning against bound strength.

use super::MiqpProblem;
use crate::step::mld::Var;

/// Weight of the regularisation `delta (b^2 - b)` on every binary.
pub const BINARY_REGULARISATION: f64 = 1e-4;

/// A dense QP over z with its map back to the original variables.
#[derive(Clone, Debug)]
pub struct Condensed {
    /// Number of condensed variables.
    pub nz: usize,
    /// Hessian (row-major nz x nz) of 0.5 z'Hz + g'z.
    pub h: Vec<f64>,
    /// Linear cost.
    pub g: Vec<f64>,
    /// Constant of the objective.
    pub constant: f64,
    /// Rows (row-major, `m x nz`): equalities first, then `>=` inequalities.
    pub rows: Vec<f64>,
    /// Right-hand sides; the bound rows (the last `2 nb`) are filled per node.
    pub rhs: Vec<f64>,
    /// Number of equality rows.
    pub n_eq: usize,
    /// First bound row: binary i has `z >= lower` at `bound_start + i` and
    /// `-z >= -upper` at `bound_start + nb + i`.
    pub bound_start: usize,
    /// Every original variable as `coefficients . z + constant` (row-major, nz + 1).
    pub expand: Vec<f64>,
    /// Regularised columns whose cost is zero apart from the regularisation.
    pub separable: Vec<Separable>,
}

/// A regularised column that carries no cost of its own (a flag, xi_E, a zero-noise
/// level).
///
/// For such a column the bound of a relaxation need not pay the whole regularisation.
/// With z* and lambda* the regularised optimum and its multipliers, the Lagrangian of
/// the *unregularised* relaxation is minimised by z* in every other coordinate and is
/// linear in this one, with slope s = -delta (2 b* - 1); keeping b in its node box
/// [lo, hi], weak duality gives the valid lower bound
/// `f(z*) + sum min(s (lo - b*), s (hi - b*))`, where f(z*) is the regularised value
/// plus delta b* (1 - b*) for each such column: exact at b* = 1/2, 0 and 1, and never
/// weaker than the regularised value itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Separable {
    /// Its condensed column.
    pub column: usize,
    /// Its index among the branched binaries (`None` for xi_E, whose box is [0, 1]).
    pub binary: Option<usize>,
}

impl Condensed {
    /// The lower bound of a relaxation whose regularised optimum is `z` with value
    /// `value` (constant included), in the node box `lower`/`upper` (see [`Separable`]).
    pub fn lower_bound(&self, z: &[f64], value: f64, lower: &[f64], upper: &[f64]) -> f64 {
        let delta = BINARY_REGULARISATION;
        let mut bound = value;
        for s in &self.separable {
            let b = z[s.column];
            let (lo, hi) = s.binary.map_or((0.0, 1.0), |i| (lower[i], upper[i]));
            let slope = -delta * (2.0 * b - 1.0);
            bound += delta * b * (1.0 - b) + (slope * (lo - b)).min(slope * (hi - b));
        }
        // The correction is exact only up to rounding of the multipliers.
        bound - 1e-12 * (1.0 + bound.abs())
    }
}

impl Condensed {
    /// Number of rows.
    pub fn m(&self) -> usize {
        self.rhs.len()
    }

    /// The original variables of the condensed point `z`.
    pub fn expand(&self, z: &[f64]) -> Vec<f64> {
        self.expand
            .chunks_exact(self.nz + 1)
            .map(|e| e[..self.nz].iter().zip(z).map(|(c, x)| c * x).sum::<f64>() + e[self.nz])
            .collect()
    }

    /// Writes the binaries' bounds into the right-hand side.
    pub fn set_bounds(&mut self, lower: &[f64], upper: &[f64]) {
        let nb = lower.len();
        let s = self.bound_start;
        self.rhs[s..s + nb].copy_from_slice(lower);
        for (slot, hi) in self.rhs[s + nb..s + 2 * nb].iter_mut().zip(upper) {
            *slot = -hi;
        }
    }
}

/// Condenses `problem`, or `None` if its equality rows do not define the states
/// one by one (never the case for problems built by [`crate::step::mld::build`]).
pub fn condense(problem: &MiqpProblem) -> Option<Condensed> {
    let l = &problem.layout;
    let nv = problem.n_vars;
    // Step of every state variable (k >= 1); None for the independent variables.
    let mut state_step: Vec<Option<usize>> = vec![None; nv];
    for states in [&l.dd, &l.dv, &l.a, &l.v] {
        for (k, var) in states.iter().enumerate().skip(1) {
            if let Var::Free(j) = var {
                state_step[*j] = Some(k);
            }
        }
    }
    // Independent variables get the condensed columns, in index order.
    let mut column: Vec<Option<usize>> = vec![None; nv];
    let mut nz = 0;
    for j in 0..nv {
        if state_step[j].is_none() {
            column[j] = Some(nz);
            nz += 1;
        }
    }
    let width = nz + 1;
    let mut expand = vec![0.0; nv * width];
    let mut known = vec![false; nv];
    for j in 0..nv {
        if let Some(c) = column[j] {
            expand[j * width + c] = 1.0;
            known[j] = true;
        }
    }
    // Each dynamics row defines its newest state; rows are taken in step order.
    let mut defining: Vec<(usize, usize)> = Vec::new(); // (step, row)
    let mut other_eq: Vec<usize> = Vec::new();
    for (r, row) in problem.eq.iter().enumerate() {
        let newest = row
            .terms
            .iter()
            .filter_map(|&(j, _)| state_step[j].map(|k| (k, j)))
            .max();
        match newest {
            Some((k, _)) => defining.push((k, r)),
            None => other_eq.push(r),
        }
    }
    defining.sort();
    for &(k, r) in &defining {
        let row = &problem.eq[r];
        let (target, coef) = row
            .terms
            .iter()
            .copied()
            .find(|&(j, _)| state_step[j] == Some(k))?;
        if known[target] || coef == 0.0 {
            return None;
        }
        // coef x_target + sum others = rhs  =>  x_target = (rhs - sum others) / coef
        let mut e = vec![0.0; width];
        e[nz] = row.rhs / coef;
        for &(j, c) in &row.terms {
            if j == target {
                continue;
            }
            if !known[j] {
                return None;
            }
            for (slot, x) in e.iter_mut().zip(&expand[j * width..(j + 1) * width]) {
                *slot -= c / coef * x;
            }
        }
        expand[target * width..(target + 1) * width].copy_from_slice(&e);
        known[target] = true;
    }
    if known.iter().any(|k| !k) {
        return None;
    }
    let expr = |j: usize| &expand[j * width..(j + 1) * width];

    // Objective: sum_j quad_j x_j^2 + lin_j x_j, x_j = e_j . z + c_j.
    let mut h = vec![0.0; nz * nz];
    let mut g = vec![0.0; nz];
    let mut constant = problem.constant;
    for j in 0..nv {
        let (q, lin) = (problem.quad[j], problem.lin[j]);
        if q == 0.0 && lin == 0.0 {
            continue;
        }
        let e = expr(j);
        let c = e[nz];
        for a in 0..nz {
            if e[a] == 0.0 {
                continue;
            }
            g[a] += 2.0 * q * c * e[a] + lin * e[a];
            for b in 0..nz {
                h[a * nz + b] += 2.0 * q * e[a] * e[b];
            }
        }
        constant += q * c * c + lin * c;
    }
    // delta (b^2 - b) on every binary and on every continuous xi_E.
    let mut regularised: Vec<usize> = problem.binaries.clone();
    regularised.extend(l.xi_big_e.iter().filter_map(|v| match v {
        Var::Free(j) if !problem.binaries.contains(j) => Some(*j),
        _ => None,
    }));
    // Regularised columns that the objective does not touch at all (flags, xi_E, a
    // zero-noise level): for them the bound can be tightened exactly (see `Separable`).
    let mut separable = Vec::new();
    for j in regularised {
        let c = column[j]?;
        if (0..nz).all(|r| h[r * nz + c] == 0.0) {
            separable.push(Separable {
                column: c,
                binary: problem.binaries.iter().position(|&b| b == j),
            });
        }
        h[c * nz + c] += 2.0 * BINARY_REGULARISATION;
        g[c] -= BINARY_REGULARISATION;
    }

    // Rows, `>=` form.
    let mut rows = Vec::new();
    let mut rhs = Vec::new();
    let push =
        |terms: &[(usize, f64)], b: f64, sign: f64, rows: &mut Vec<f64>, rhs: &mut Vec<f64>| {
            let mut dense = vec![0.0; width];
            for &(j, c) in terms {
                for (slot, x) in dense.iter_mut().zip(expr(j)) {
                    *slot += sign * c * x;
                }
            }
            rows.extend_from_slice(&dense[..nz]);
            rhs.push(sign * b - dense[nz]);
        };
    for &r in &other_eq {
        push(
            &problem.eq[r].terms,
            problem.eq[r].rhs,
            1.0,
            &mut rows,
            &mut rhs,
        );
    }
    let n_eq = other_eq.len();
    // terms . x <= rhs  <=>  -terms . x >= -rhs
    for row in &problem.ineq {
        push(&row.terms, row.rhs, -1.0, &mut rows, &mut rhs);
    }
    let bound_start = rhs.len();
    let nb = problem.binaries.len();
    for sign in [1.0, -1.0] {
        for &j in &problem.binaries {
            let mut dense = vec![0.0; nz];
            dense[column[j]?] = sign;
            rows.extend_from_slice(&dense);
            rhs.push(0.0);
        }
    }
    debug_assert_eq!(rhs.len(), bound_start + 2 * nb);
    Some(Condensed {
        nz,
        h,
        g,
        constant,
        rows,
        rhs,
        n_eq,
        bound_start,
        expand,
        separable,
    })
}
