//! The condensed form of a step MIQP: states eliminated, only inputs and binaries left.
//!
//! The dynamics rows define every state as an affine function of the inputs and the
//! scenario binaries (forward substitution through the prediction matrices), and each
//! one-hot row defines its last scenario binary as one minus the others. What is left is
//! a dense QP in z = (inputs, the other binaries, continuous xi_E) with inequalities
//! only, `>=` form: `rows[i] . z >= rhs[i]`. The binaries' bounds are the last rows (an
//! eliminated binary's bounds are rows on its siblings), so a node changes only the tail
//! of the right-hand side. Eliminating the one-hot rows rather than keeping them as
//! equalities removes a variable and a row per step with free levels: every
//! factorisation and every iteration of the active-set solver is O(n^2) in the columns.
//!
//! **Positive definite Hessian.** The binaries carry no cost, so the condensed Hessian is
//! only semidefinite. Each binary (and each continuous xi_E, integral whenever the
//! binaries are) gets the term `delta (b^2 - b)`: it vanishes at b = 0 and b = 1, so every
//! integral point keeps its exact objective, and it is <= 0 on [0, 1], so a relaxation's
//! value stays a valid lower bound (weaker by at most `delta / 4` per binary). The search
//! therefore stays exact; `delta` trades conditioning against bound strength, and the
//! strength is won back where it decides a node: a tangent-plane correction
//! ([`RegularisedColumn`]) and, near the cutoff, a second solve regularised around the
//! node's own point ([`Condensed::linear_term`]). Smaller deltas (1e-6 to 1e-8) were
//! measured: fewer nodes, slower nodes, a net loss.

use super::MiqpProblem;
use crate::step::mld::{Row, Var};

/// Weight of the regularisation `delta (b^2 - b)` on every binary.
pub const BINARY_REGULARISATION: f64 = 1e-4;

/// A dense QP over z with its map back to the original variables.
#[derive(Clone, Debug)]
pub struct Condensed {
    /// Number of condensed variables.
    pub nz: usize,
    /// Hessian (row-major nz x nz) of 0.5 z'Hz + g'z.
    pub h: Vec<f64>,
    /// Linear cost, the regularisation `delta (b^2 - b)` included.
    pub g: Vec<f64>,
    /// Linear cost without the regularisation.
    pub g_cost: Vec<f64>,
    /// Constant of the objective.
    pub constant: f64,
    /// Rows (row-major, `m x nz`): equalities first, then `>=` inequalities.
    pub rows: Vec<f64>,
    /// Right-hand sides; the bound rows (the last `2 nb`) are filled per node.
    pub rhs: Vec<f64>,
    /// Number of equality rows.
    pub n_eq: usize,
    /// First bound row: binary i, `e_i . z + bound_offset[i]`, has `e_i . z >= lower -
    /// bound_offset[i]` at `bound_start + i` and `-e_i . z >= bound_offset[i] - upper` at
    /// `bound_start + nb + i` (`e_i` a unit vector and the offset zero unless the binary
    /// was eliminated through its one-hot row).
    pub bound_start: usize,
    /// The constant part of each binary (see `bound_start`).
    pub bound_offset: Vec<f64>,
    /// Every original variable as `coefficients . z + constant` (row-major, nz + 1).
    pub expand: Vec<f64>,
    /// The regularised columns (see [`RegularisedColumn`]).
    pub regularised_columns: Vec<RegularisedColumn>,
}

/// A regularised column (a binary, or a continuous xi_E), for the exact bound correction.
///
/// A relaxation's regularised value is a valid lower bound, but weaker than the
/// relaxation's own optimum by up to `delta / 4` per column. Weak duality recovers most
/// of it. With z* and lambda* the regularised optimum and its multipliers, the
/// Lagrangian `L0(z) = f(z) - lambda*'(A z - b)` of the *unregularised* relaxation is
/// convex (f's Hessian is the regularised one minus the regularisation, positive
/// semidefinite), so it lies above its tangent at z*. That tangent has slope zero in
/// every coordinate but the regularised ones, where it is `s = -delta (2 b* - 1)`.
/// Keeping each such b in its node box [lo, hi], every feasible point has
/// `f >= L0 >= f(z*) + sum min(s (lo - b*), s (hi - b*))`, where f(z*) is the
/// regularised value plus `delta b* (1 - b*)` for each column. The bound is exact at
/// b* = 1/2, 0 and 1, never weaker than the regularised value, and holds for columns
/// coupled to others through the cost as well (only convexity is used).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegularisedColumn {
    /// Its condensed column.
    pub column: usize,
    /// Its index among the branched binaries (`None` for xi_E, whose box is [0, 1]).
    pub binary: Option<usize>,
}

impl Condensed {
    /// The box of a regularised column at a node: its binary's bounds, [0, 1] for xi_E.
    fn column_box(column: &RegularisedColumn, lower: &[f64], upper: &[f64]) -> (f64, f64) {
        column.binary.map_or((0.0, 1.0), |i| (lower[i], upper[i]))
    }

    /// The centre of each regularised column, one per [`Condensed::regularised_columns`]:
    /// `None` means 1/2 for every column (the regularisation `delta (b^2 - b)`).
    fn centre(centres: Option<&[f64]>, k: usize) -> f64 {
        centres.map_or(0.5, |c| c[k])
    }

    /// The unregularised objective at `z`, whose regularised value (constant included)
    /// is `value`, for the regularisation `delta (b^2 - 2 c b)` around `centres`.
    pub fn unregularised_value(&self, z: &[f64], value: f64, centres: Option<&[f64]>) -> f64 {
        let mut f = value;
        for (k, s) in self.regularised_columns.iter().enumerate() {
            let (b, c) = (z[s.column], Self::centre(centres, k));
            f -= BINARY_REGULARISATION * (b * b - 2.0 * c * b);
        }
        f
    }

    /// The lower bound of a relaxation whose optimum, regularised by
    /// `delta (b^2 - 2 c b)` around `centres` (see [`Condensed::linear_term`]), is `z`
    /// with value `value` (constant included), in the node box `lower`/`upper` (see
    /// [`RegularisedColumn`]).
    pub fn lower_bound(
        &self,
        z: &[f64],
        value: f64,
        lower: &[f64],
        upper: &[f64],
        centres: Option<&[f64]>,
    ) -> f64 {
        let mut bound = self.unregularised_value(z, value, centres);
        for (k, s) in self.regularised_columns.iter().enumerate() {
            let (b, c) = (z[s.column], Self::centre(centres, k));
            let (lo, hi) = Self::column_box(s, lower, upper);
            let slope = -2.0 * BINARY_REGULARISATION * (b - c);
            bound += (slope * (lo - b)).min(slope * (hi - b));
        }
        // The correction is exact only up to rounding of the multipliers.
        bound - 1e-12 * (1.0 + bound.abs())
    }

    /// The linear term of the QP regularised by `delta (b^2 - 2 c b)` around `centres`
    /// (`None`: 1/2, which is [`Condensed::g`]). Regularised around a relaxation's own
    /// optimum, the slopes of the bound correction vanish there: a second solve from
    /// the first one's active set gives a bound within rounding of the unregularised
    /// relaxation's value (a proximal-point step).
    pub fn linear_term(&self, centres: Option<&[f64]>) -> Vec<f64> {
        let mut g = self.g_cost.clone();
        for (k, s) in self.regularised_columns.iter().enumerate() {
            g[s.column] -= 2.0 * BINARY_REGULARISATION * Self::centre(centres, k);
        }
        g
    }

    /// Centres for [`Condensed::linear_term`] at the point `z`: each regularised column's
    /// value, clamped to its node box.
    pub fn centres_at(&self, z: &[f64], lower: &[f64], upper: &[f64]) -> Vec<f64> {
        self.regularised_columns
            .iter()
            .map(|s| {
                let (lo, hi) = Self::column_box(s, lower, upper);
                z[s.column].clamp(lo, hi)
            })
            .collect()
    }
}

impl Condensed {
    /// Number of rows.
    pub fn m(&self) -> usize {
        self.rhs.len()
    }

    /// The original variables of the condensed point `z`.
    pub fn expand(&self, z: &[f64]) -> Vec<f64> {
        let width = self.nz + 1;
        // Column by column: each variable's sum runs over k in order (the same bits as
        // one dot product per variable, which starts from -0.0 like `Iterator::sum`), but
        // the sums of different variables are independent, so they do not wait on each
        // other's additions.
        let mut x = vec![-0.0; self.expand.len() / width];
        for (k, &zk) in z.iter().enumerate().take(self.nz) {
            for (xj, e) in x.iter_mut().zip(self.expand.chunks_exact(width)) {
                *xj += e[k] * zk;
            }
        }
        for (xj, e) in x.iter_mut().zip(self.expand.chunks_exact(width)) {
            *xj += e[self.nz];
        }
        x
    }

    /// Writes the binaries' bounds into the right-hand side.
    pub fn set_bounds(&mut self, lower: &[f64], upper: &[f64]) {
        let nb = lower.len();
        let s = self.bound_start;
        let (low_rows, high_rows) = self.rhs[s..s + 2 * nb].split_at_mut(nb);
        for (((lo_slot, hi_slot), (lo, hi)), c) in low_rows
            .iter_mut()
            .zip(high_rows)
            .zip(lower.iter().zip(upper))
            .zip(&self.bound_offset)
        {
            *lo_slot = lo - c;
            *hi_slot = c - hi;
        }
    }
}

/// Condenses `problem`, or `None` if its equality rows do not define the states
/// one by one (never the case for problems built by [`crate::step::mld::build`]).
pub fn condense(problem: &MiqpProblem) -> Option<Condensed> {
    let state_step = state_steps(problem);
    // Equality rows over independent variables only (the one-hot rows of the scenario
    // binaries) are solved for their last variable, which is substituted like a state.
    let (eliminated_by, eliminated) = equalities_to_eliminate(problem, &state_step);
    let (column, nz) = columns(&state_step, &eliminated);
    if nz == 0 {
        return None;
    }
    let (expand, other_eq) = expansion(problem, &state_step, &eliminated_by, &column, nz)?;
    let (mut h, mut g, constant) = objective(problem, &expand, nz);
    let g_cost = g.clone();
    let regularised_columns = regularise(problem, &eliminated, &column, nz, &mut h, &mut g)?;
    let rows = condensed_rows(problem, &expand, nz, &other_eq);
    let (rows, rhs, bound_start) = drop_redundant_rows(
        rows.rows,
        rows.rhs,
        nz,
        rows.n_eq,
        rows.bound_start,
        &regularised_columns,
    );
    Some(Condensed {
        nz,
        h,
        g,
        g_cost,
        constant,
        rows,
        rhs,
        n_eq: other_eq.len(),
        bound_start,
        bound_offset: bound_offsets(problem, &expand, nz),
        expand,
        regularised_columns,
    })
}

/// Step of every state variable (k >= 1); None for the independent variables.
fn state_steps(problem: &MiqpProblem) -> Vec<Option<usize>> {
    let l = &problem.layout;
    let mut state_step: Vec<Option<usize>> = vec![None; problem.n_vars];
    for states in [&l.dd, &l.dv, &l.a, &l.v] {
        for (k, var) in states.iter().enumerate().skip(1) {
            if let Var::Free(j) = var {
                state_step[*j] = Some(k);
            }
        }
    }
    state_step
}

/// The condensed column of every variable that is neither a state nor eliminated, in
/// index order; and their number.
fn columns(state_step: &[Option<usize>], eliminated: &[bool]) -> (Vec<Option<usize>>, usize) {
    let nv = state_step.len();
    let mut column: Vec<Option<usize>> = vec![None; nv];
    let mut nz = 0;
    for j in 0..nv {
        if state_step[j].is_none() && !eliminated[j] {
            column[j] = Some(nz);
            nz += 1;
        }
    }
    (column, nz)
}

/// Every variable as an affine function of the columns (row-major, `nz + 1` wide:
/// see [`Condensed::expand`]), and the equality rows that define no variable (to be
/// kept as rows); `None` if the equalities do not define the states one by one.
fn expansion(
    problem: &MiqpProblem,
    state_step: &[Option<usize>],
    eliminated_by: &[(usize, usize)],
    column: &[Option<usize>],
    nz: usize,
) -> Option<(Vec<f64>, Vec<usize>)> {
    let nv = problem.n_vars;
    let width = nz + 1;
    let mut expand = vec![0.0; nv * width];
    let mut known = vec![false; nv];
    for j in 0..nv {
        if let Some(c) = column[j] {
            expand[j * width + c] = 1.0;
            known[j] = true;
        }
    }
    // The eliminated variables first: every other variable of their rows is a column.
    for &(r, target) in eliminated_by {
        let row = problem.eq.row(r);
        let coef = row.terms.iter().find(|t| t.0 == target)?.1;
        substitute(&mut expand, width, row, target, coef);
        known[target] = true;
    }
    let (defining, other_eq) = defining_rows(problem, state_step, eliminated_by);
    for &(k, r) in &defining {
        let row = problem.eq.row(r);
        let (target, coef) = row
            .terms
            .iter()
            .copied()
            .find(|&(j, _)| state_step[j] == Some(k))?;
        if known[target] || coef == 0.0 {
            return None;
        }
        if row.terms.iter().any(|&(j, _)| j != target && !known[j]) {
            return None;
        }
        substitute(&mut expand, width, row, target, coef);
        known[target] = true;
    }
    if known.iter().any(|k| !k) {
        return None;
    }
    Some((expand, other_eq))
}

/// The equality rows not eliminated: those that define a state, as `(step of their
/// newest state, row)` in step order, and the others.
fn defining_rows(
    problem: &MiqpProblem,
    state_step: &[Option<usize>],
    eliminated_by: &[(usize, usize)],
) -> (Vec<(usize, usize)>, Vec<usize>) {
    // Each dynamics row defines its newest state; rows are taken in step order.
    let mut defining: Vec<(usize, usize)> = Vec::with_capacity(problem.eq.len()); // (step, row)
    let mut other_eq: Vec<usize> = Vec::with_capacity(problem.eq.len());
    for (r, row) in problem.eq.iter().enumerate() {
        if eliminated_by.iter().any(|&(e, _)| e == r) {
            continue;
        }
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
    // The build writes the dynamics rows in step order: checked, not sorted (a sort's
    // code is a kilobyte a fresh process would fetch for nothing).
    if !defining.is_sorted() {
        defining.sort();
    }
    (defining, other_eq)
}

/// The objective `sum_j quad_j x_j^2 + lin_j x_j` with `x_j = e_j . z + c_j`: the
/// Hessian (row-major `nz x nz`, of `0.5 z'Hz`), the linear term and the constant.
fn objective(problem: &MiqpProblem, expand: &[f64], nz: usize) -> (Vec<f64>, Vec<f64>, f64) {
    let width = nz + 1;
    let mut h = vec![0.0; nz * nz];
    let mut g = vec![0.0; nz];
    let mut constant = problem.constant;
    // Only the non-zero coefficients of each expression take part (they are few for
    // most variables); the sums run in the same order as a dense loop would.
    // Gathered without a branch per entry: every index is written at the cursor, which
    // advances past the non-zeros only (one slot beyond them is enough).
    let mut support = vec![0; nz + 1];
    for j in 0..problem.n_vars {
        let (q, lin) = (problem.quad[j], problem.lin[j]);
        if q == 0.0 && lin == 0.0 {
            continue;
        }
        let e = &expand[j * width..(j + 1) * width];
        let c = e[nz];
        let mut count = 0;
        for (a, &x) in e[..nz].iter().enumerate() {
            support[count] = a;
            count += usize::from(x != 0.0);
        }
        let support = &support[..count];
        for &a in support {
            g[a] += 2.0 * q * c * e[a] + lin * e[a];
            if q != 0.0 {
                // The whole row in one vectorised pass: off the support the term is a
                // zero, which changes at most the sign of a zero entry.
                let scale = 2.0 * q * e[a];
                let row = &mut h[a * nz..(a + 1) * nz];
                for (slot, &eb) in row.iter_mut().zip(&e[..nz]) {
                    *slot += scale * eb;
                }
            }
        }
        constant += q * c * c + lin * c;
    }
    (h, g, constant)
}

/// Adds `delta (b^2 - b)` on every binary and on every continuous xi_E to `h` and `g`;
/// returns the regularised columns (`None` if one of them is not a column).
fn regularise(
    problem: &MiqpProblem,
    eliminated: &[bool],
    column: &[Option<usize>],
    nz: usize,
    h: &mut [f64],
    g: &mut [f64],
) -> Option<Vec<RegularisedColumn>> {
    let l = &problem.layout;
    // An eliminated binary is an affine function of regularised columns: its own
    // regularisation is not needed for a positive definite Hessian.
    let mut regularised = Vec::with_capacity(problem.binaries.len() + l.xi_big_e.len());
    regularised.extend(problem.binaries.iter().copied().filter(|&j| !eliminated[j]));
    regularised.extend(l.xi_big_e.iter().filter_map(|v| match v {
        Var::Free(j) if !problem.binaries.contains(j) && !eliminated[*j] => Some(*j),
        _ => None,
    }));
    // Every regularised column takes part in the bound correction (see `RegularisedColumn`).
    let mut regularised_columns = Vec::with_capacity(regularised.len());
    for j in regularised {
        let c = column[j]?;
        regularised_columns.push(RegularisedColumn {
            column: c,
            binary: problem.binaries.iter().position(|&b| b == j),
        });
        h[c * nz + c] += 2.0 * BINARY_REGULARISATION;
        g[c] -= BINARY_REGULARISATION;
    }
    Some(regularised_columns)
}

/// The condensed rows before the redundant ones are dropped.
struct CondensedRows {
    /// Row-major, `m x nz`.
    rows: Vec<f64>,
    /// Right-hand sides (zero for the bound rows: they are filled per node).
    rhs: Vec<f64>,
    /// Number of equality rows (the first ones).
    n_eq: usize,
    /// First bound row (see [`Condensed::bound_start`]).
    bound_start: usize,
}

/// The rows in `>=` form, written straight into the row matrix: the equalities kept,
/// the inequalities, then the binaries' lower and upper bound rows.
fn condensed_rows(
    problem: &MiqpProblem,
    expand: &[f64],
    nz: usize,
    other_eq: &[usize],
) -> CondensedRows {
    let width = nz + 1;
    let expr = |j: usize| &expand[j * width..(j + 1) * width];
    let nb = problem.binaries.len();
    let m = other_eq.len() + problem.ineq.len() + 2 * nb;
    let mut rows = vec![0.0; m * nz];
    let mut rhs = Vec::with_capacity(m);
    let mut offset = 0.0;
    let mut push = |terms: &[(usize, f64)], b: f64, sign: f64, out: &mut [f64]| {
        offset = 0.0;
        for &(j, c) in terms {
            let e = expr(j);
            let factor = sign * c;
            for (slot, x) in out.iter_mut().zip(&e[..nz]) {
                *slot += factor * x;
            }
            offset += factor * e[nz];
        }
        sign * b - offset
    };
    let mut chunks = rows.chunks_exact_mut(nz);
    for &r in other_eq {
        let out = chunks.next().expect("one chunk per row");
        let row = problem.eq.row(r);
        rhs.push(push(row.terms, row.rhs, 1.0, out));
    }
    let n_eq = other_eq.len();
    // terms . x <= rhs  <=>  -terms . x >= -rhs
    for row in &problem.ineq {
        let out = chunks.next().expect("one chunk per row");
        rhs.push(push(row.terms, row.rhs, -1.0, out));
    }
    let bound_start = rhs.len();
    // Binary i is `e_i . z + c_i`: `b >= lo` is `e_i . z >= lo - c_i` (a unit row unless
    // the binary was eliminated), `-b >= -hi` is `-e_i . z >= c_i - hi`.
    for sign in [1.0, -1.0] {
        for &j in &problem.binaries {
            let out = chunks.next().expect("one chunk per row");
            for (slot, x) in out.iter_mut().zip(&expr(j)[..nz]) {
                *slot = sign * x;
            }
            rhs.push(0.0);
        }
    }
    debug_assert_eq!(rhs.len(), bound_start + 2 * nb);
    CondensedRows {
        rows,
        rhs,
        n_eq,
        bound_start,
    }
}

/// The constant part of each binary's expression (see [`Condensed::bound_start`]).
fn bound_offsets(problem: &MiqpProblem, expand: &[f64], nz: usize) -> Vec<f64> {
    let width = nz + 1;
    problem
        .binaries
        .iter()
        .map(|&j| expand[j * width + nz])
        .collect()
}

/// Writes `target`'s expression from its defining row, `coef x_target + sum others =
/// rhs`, as `x_target = (rhs - sum others) / coef` over the others' expressions (all
/// known). The target's own row of `expand` is still all zero (it is not known yet), so
/// it is accumulated in place.
fn substitute(expand: &mut [f64], width: usize, row: Row<'_>, target: usize, coef: f64) {
    let (before, rest) = expand.split_at_mut(target * width);
    let (e, after) = rest.split_at_mut(width);
    e[width - 1] = row.rhs / coef;
    for &(j, c) in row.terms {
        if j == target {
            continue;
        }
        let source = if j < target {
            &before[j * width..(j + 1) * width]
        } else {
            let o = (j - target - 1) * width;
            &after[o..o + width]
        };
        let factor = c / coef;
        for (slot, x) in e.iter_mut().zip(source) {
            *slot -= factor * x;
        }
    }
}

/// The equality rows `condense` substitutes away, as `(row, variable it defines)`, and
/// a flag per variable: whether some row defines it. A row qualifies when none of its
/// variables is a state, none is defined by an earlier row, and its last variable is not
/// another qualifying row's variable (so every other variable of a defining row stays a
/// column). Substitution is exact: it removes one variable and the row, and the
/// variable's bounds become rows on the others.
fn equalities_to_eliminate(
    problem: &MiqpProblem,
    state_step: &[Option<usize>],
) -> (Vec<(usize, usize)>, Vec<bool>) {
    let mut eliminated = vec![false; problem.n_vars];
    // Variables some defining row depends on: they must stay columns.
    let mut kept = vec![false; problem.n_vars];
    let mut by = Vec::with_capacity(problem.eq.len());
    for (r, row) in problem.eq.iter().enumerate() {
        let Some(&(target, coef)) = row.terms.last() else {
            continue;
        };
        let independent = row
            .terms
            .iter()
            .all(|&(j, _)| state_step[j].is_none() && !eliminated[j]);
        if !independent || coef == 0.0 || kept[target] {
            continue;
        }
        for &(j, _) in row.terms {
            if j != target {
                kept[j] = true;
            }
        }
        eliminated[target] = true;
        by.push((r, target));
    }
    (by, eliminated)
}

/// Removes the inequality rows that hold on the whole box of the variables.
///
/// About half of the condensed rows with several non-zeros cannot be violated by any
/// point whose inputs lie within their bounds and whose binaries and xi_E lie in
/// [0, 1] (a speed limit far out of reach within the horizon, a big-M row whose M
/// covers everything): `min over the box of a'z >= rhs`. Every node's feasible set lies
/// in that box (the input bounds are rows of their own, the binaries' bounds are the
/// node's, xi_E <= xi_e <= 1), so dropping such a row changes no node's relaxation. It
/// halves the dense rows, whose residuals the active-set solver evaluates at every
/// iteration. The box is read off the rows with one non-zero (before the binaries'
/// bound rows); equality rows and the binaries' bound rows are kept as they are.
///
/// Of the rows with one non-zero only the tightest per column and direction is kept
/// (the first of equal ones); the others, and those on a binary that [0, 1] already
/// implies, are the box's weaker copies. After condensation most of them act on one
/// column (every limit of the first step's state is a limit on the first input), so
/// this drops about a fifth of all rows.
fn drop_redundant_rows(
    rows: Vec<f64>,
    rhs: Vec<f64>,
    nz: usize,
    n_eq: usize,
    bound_start: usize,
    regularised: &[RegularisedColumn],
) -> (Vec<f64>, Vec<f64>, usize) {
    let (mut lo, mut hi) = (vec![f64::NEG_INFINITY; nz], vec![f64::INFINITY; nz]);
    for c in regularised {
        lo[c.column] = 0.0;
        hi[c.column] = 1.0;
    }
    // Counted without a branch per entry (the zero pattern is irregular).
    let nonzeros: Vec<usize> = (n_eq..bound_start)
        .map(|i| {
            let row = &rows[i * nz..(i + 1) * nz];
            row.iter().map(|v| usize::from(*v != 0.0)).sum()
        })
        .collect();
    let unit = UnitRows::read(&rows, &rhs, nz, n_eq, &nonzeros, &mut lo, &mut hi);
    let mut redundant = vec![false; bound_start];
    for &i in &unit.rows {
        redundant[i] = true;
    }
    for &i in unit.lo_row.iter().chain(&unit.hi_row).flatten() {
        redundant[i] = false;
    }
    // A row with no non-zero left (a limit on a state the measurement already decides,
    // such as the first step's speed) holds everywhere or nowhere; only the first kind
    // goes (the solver reports the second as infeasible at every node).
    for (i, &count) in (n_eq..bound_start).zip(&nonzeros) {
        if count == 0 {
            redundant[i] = rhs[i] <= 0.0;
        }
    }
    // Infinite bounds are clamped to the largest finite value, so a zero entry adds a
    // zero (never 0 * inf) and selects need no test for zero; a row with a non-zero
    // entry on such a bound still gets a sum far below any right-hand side, and is kept.
    for (l, h) in lo.iter_mut().zip(hi.iter_mut()) {
        (*l, *h) = (l.max(-f64::MAX), h.min(f64::MAX));
    }
    let mut several = Vec::with_capacity(bound_start - n_eq);
    several.extend(
        (n_eq..bound_start)
            .zip(&nonzeros)
            .filter_map(|(i, &count)| (count > 1).then_some(i)),
    );
    mark_rows_holding_on_box(&rows, &rhs, nz, &several, &lo, &hi, &mut redundant);
    compact(rows, rhs, nz, bound_start, &redundant)
}

/// The rows with one non-zero among the inequalities (before the bound rows), and the
/// tightest of them per column and direction.
struct UnitRows {
    /// Every row with one non-zero.
    rows: Vec<usize>,
    /// The row that sets each column's lower bound (None: a binary's box, or none).
    lo_row: Vec<Option<usize>>,
    /// The row that sets each column's upper bound (None: a binary's box, or none).
    hi_row: Vec<Option<usize>>,
}

impl UnitRows {
    /// Reads the rows with one non-zero (`nonzeros` counts them from row `n_eq`) into
    /// the box `lo`/`hi`: each tightens a bound if it is tighter than the box (the
    /// first of equal ones sets it).
    fn read(
        rows: &[f64],
        rhs: &[f64],
        nz: usize,
        n_eq: usize,
        nonzeros: &[usize],
        lo: &mut [f64],
        hi: &mut [f64],
    ) -> Self {
        let (mut lo_row, mut hi_row) = (vec![None; nz], vec![None; nz]);
        let mut unit_rows = Vec::with_capacity(nonzeros.len());
        for (i, &count) in (n_eq..).zip(nonzeros) {
            if count != 1 {
                continue;
            }
            unit_rows.push(i);
            let row = &rows[i * nz..(i + 1) * nz];
            let k = row.iter().position(|v| *v != 0.0).expect("one non-zero");
            // a z_k >= r
            let (a, r) = (row[k], rhs[i]);
            let limit = r / a;
            if a > 0.0 {
                if limit > lo[k] {
                    (lo[k], lo_row[k]) = (limit, Some(i));
                }
            } else if limit < hi[k] {
                (hi[k], hi_row[k]) = (limit, Some(i));
            }
        }
        Self {
            rows: unit_rows,
            lo_row,
            hi_row,
        }
    }
}

/// Marks each of the rows `several` redundant when the minimum of `a'z` over the box
/// `lo`/`hi` (finite) meets its right-hand side; the sum runs over k in order from 0.
///
/// Four rows at a time: four independent chains of additions instead of one. Each
/// term is `a l` for a > 0 and `a h` otherwise, which (l <= h) is the smaller of the
/// two: a select without a branch. A last group of fewer than four reads the first
/// row in the missing places; those sums are not used.
fn mark_rows_holding_on_box(
    rows: &[f64],
    rhs: &[f64],
    nz: usize,
    several: &[usize],
    lo: &[f64],
    hi: &[f64],
    redundant: &mut [bool],
) {
    for group in several.chunks(4) {
        let mut least = [0.0; 4];
        let row = |r: usize| {
            group
                .get(r)
                .map_or(&rows[..nz], |&i| &rows[i * nz..(i + 1) * nz])
        };
        let (r0, r1, r2, r3) = (row(0), row(1), row(2), row(3));
        for k in 0..nz {
            let (l, h) = (lo[k], hi[k]);
            for (sum, a) in least.iter_mut().zip([r0[k], r1[k], r2[k], r3[k]]) {
                *sum += (a * l).min(a * h);
            }
        }
        for (sum, &i) in least.iter().zip(group) {
            redundant[i] = *sum >= rhs[i];
        }
    }
}

/// Drops the rows before `bound_start` marked `redundant`, compacted in place: row `i`
/// moves to slot `kept` (never after it). Returns the rows, the right-hand sides and
/// the new first bound row.
fn compact(
    mut rows: Vec<f64>,
    mut rhs: Vec<f64>,
    nz: usize,
    bound_start: usize,
    redundant: &[bool],
) -> (Vec<f64>, Vec<f64>, usize) {
    let mut kept = 0;
    for i in 0..rhs.len() {
        let r = rhs[i];
        if i < bound_start && redundant[i] {
            continue;
        }
        rows.copy_within(i * nz..(i + 1) * nz, kept * nz);
        rhs[kept] = r;
        kept += 1;
    }
    let dropped = rhs.len() - kept;
    rows.truncate(kept * nz);
    rhs.truncate(kept);
    (rows, rhs, bound_start - dropped)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two columns: x in [0, 2] (rows of one non-zero), b a regularised column in [0, 1].
    /// `x + b >= -1` holds on the whole box and goes; `x + b >= 1` does not and stays;
    /// so do the equality, the unit rows and the bound rows, whatever they say. Of two
    /// rows without a non-zero, `0 >= -1` goes and `0 >= 2` stays.
    #[test]
    fn only_rows_that_hold_on_the_box_are_dropped() {
        let rows = vec![
            1.0, 1.0, // equality 0
            1.0, 0.0, // x >= 0
            -1.0, 0.0, // -x >= -2
            1.0, 1.0, // x + b >= -1: redundant
            1.0, 1.0, // x + b >= 1: kept
            -1.0, -1.0, // -x - b >= -3: redundant (x + b <= 3)
            0.0, 0.0, // 0 >= -1: redundant
            0.0, 0.0, // 0 >= 2: kept (it holds nowhere)
            0.0, 1.0, // bound row b >= 0
            0.0, -1.0, // bound row -b >= -1
        ];
        let rhs = vec![5.0, 0.0, -2.0, -1.0, 1.0, -3.0, -1.0, 2.0, 0.0, -1.0];
        let regularised = [RegularisedColumn {
            column: 1,
            binary: Some(0),
        }];
        let (kept, kept_rhs, bound_start) = drop_redundant_rows(rows, rhs, 2, 1, 8, &regularised);
        assert_eq!(kept_rhs, vec![5.0, 0.0, -2.0, 1.0, 2.0, 0.0, -1.0]);
        assert_eq!(bound_start, 5);
        assert_eq!(&kept[6..10], &[1.0, 1.0, 0.0, 0.0]);
    }

    /// Of the rows with one non-zero, only the tightest per column and direction stays
    /// (the first of equal ones), and none that the box of a binary implies.
    #[test]
    fn weaker_copies_of_a_bound_are_dropped() {
        let rows = vec![
            1.0, 0.0, // x >= 0: weaker than the next, goes
            2.0, 0.0, // x >= 0.5: kept
            1.0, 0.0, // x >= 0.5 again: goes (the first of equal ones stays)
            -1.0, 0.0, // x <= 2: kept
            -0.5, 0.0, // x <= 3: goes
            0.0, 1.0, // b >= -1: implied by b in [0, 1], goes
            0.0, -2.0, // b <= 0.5: kept
            1.0, 1.0, // x + b >= 1: kept (x + b >= 0.5 on the box)
            0.0, 1.0, // bound row b >= 0
            0.0, -1.0, // bound row -b >= -1
        ];
        let rhs = vec![0.0, 1.0, 0.5, -2.0, -1.5, -1.0, -1.0, 1.0, 0.0, -1.0];
        let regularised = [RegularisedColumn {
            column: 1,
            binary: Some(0),
        }];
        let (kept, kept_rhs, bound_start) = drop_redundant_rows(rows, rhs, 2, 0, 8, &regularised);
        assert_eq!(kept_rhs, vec![1.0, -2.0, -1.0, 1.0, 0.0, -1.0]);
        assert_eq!(bound_start, 4);
        assert_eq!(
            kept,
            vec![2.0, 0.0, -1.0, 0.0, 0.0, -2.0, 1.0, 1.0, 0.0, 1.0, 0.0, -1.0]
        );
    }

    /// The one-hot rows are substituted away: no equality row is left, and for any
    /// condensed point the expanded variables satisfy every equality row of the problem
    /// and the bound rows measure each binary's distance to its node bounds.
    #[test]
    fn one_hot_rows_are_eliminated_exactly() {
        let mut eliminated_somewhere = false;
        for (seed, levels) in [(1, 3), (2, 2)] {
            for inst in crate::corpus::corpus(seed, 12, 7, levels) {
                let problem = crate::step::mld::build(&inst, crate::step::reach::BigM::Tight);
                let c = condense(&problem).expect("a built problem condenses");
                assert_eq!(c.n_eq, 0);
                let nb = problem.binaries.len();
                eliminated_somewhere |= c.bound_offset.iter().any(|&o| o != 0.0);
                // A point with every coordinate off zero, and node bounds inside [0, 1].
                let z: Vec<f64> = (0..c.nz).map(|k| 0.3 + 0.05 * k as f64).collect();
                let lower: Vec<f64> = (0..nb)
                    .map(|i| if i % 3 == 0 { 1.0 } else { 0.0 })
                    .collect();
                let upper: Vec<f64> = (0..nb)
                    .map(|i| if i % 5 == 0 { 0.0 } else { 1.0 })
                    .collect();
                let x = c.expand(&z);
                for row in &problem.eq {
                    let lhs: f64 = row.terms.iter().map(|&(j, a)| a * x[j]).sum();
                    assert!((lhs - row.rhs).abs() <= 1e-9 * (1.0 + row.rhs.abs()));
                }
                let mut c = c;
                c.set_bounds(&lower, &upper);
                for (i, &j) in problem.binaries.iter().enumerate() {
                    let row = |r: usize| {
                        let a = &c.rows[r * c.nz..(r + 1) * c.nz];
                        a.iter().zip(&z).map(|(a, z)| a * z).sum::<f64>() - c.rhs[r]
                    };
                    let (low, high) = (row(c.bound_start + i), row(c.bound_start + nb + i));
                    assert!((low - (x[j] - lower[i])).abs() <= 1e-12);
                    assert!((high - (upper[i] - x[j])).abs() <= 1e-12);
                }
            }
        }
        assert!(
            eliminated_somewhere,
            "some binary is eliminated in the corpus"
        );
    }

    /// The expansion gives the bits of one dot product per variable.
    #[test]
    fn expansion_is_one_dot_product_per_variable() {
        let inst = &crate::corpus::corpus(3, 4, 7, 3)[3];
        let c = condense(&crate::step::mld::build(
            inst,
            crate::step::reach::BigM::Tight,
        ))
        .expect("a built problem condenses");
        let z: Vec<f64> = (0..c.nz).map(|k| (k as f64 * 0.37).sin()).collect();
        let by_dot: Vec<u64> = c
            .expand
            .chunks_exact(c.nz + 1)
            .map(|e| e[..c.nz].iter().zip(&z).map(|(a, x)| a * x).sum::<f64>() + e[c.nz])
            .map(f64::to_bits)
            .collect();
        let got: Vec<u64> = c.expand(&z).into_iter().map(f64::to_bits).collect();
        assert_eq!(got, by_dot);
    }

    /// A row over a column without bounds is never dropped.
    #[test]
    fn an_unbounded_column_keeps_its_rows() {
        let rows = vec![1.0, 1.0, 1.0, 0.0];
        let rhs = vec![-1e300, 0.0];
        // Column 0 bounded below only, column 1 unbounded: nothing is known.
        let (_, kept_rhs, _) = drop_redundant_rows(rows, rhs, 2, 0, 2, &[]);
        assert_eq!(kept_rhs.len(), 2);
    }
}
