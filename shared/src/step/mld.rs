//! The step problem in mixed logical dynamical form, as a solver-neutral mixed-integer QP.
//!
//! Variables: inputs u(0..N-1), states Dd, Dv, a, v at k = 1..N, the emergency binaries
//! xi_e(k), xi_v(k) and their conjunction xi_E(k) at k = 1..N-1, and the one-hot scenario
//! binaries w_j(k). Anything already decided (step-0 modes from the measurement, binaries
//! fixed by presolve, single-level steps) enters as a constant rather than as a variable,
//! so a row that mentions only constants is checked once here and never reaches a solver.
//!
//! xi_E is a *continuous* variable in [0, 1]: with xi_e and xi_v integral, the three rows
//! of the conjunction force it to their product, so it never needs to be branched on.
//!
//! Rows are `terms . x <= rhs` (inequalities) or `terms . x = rhs` (equalities). The
//! objective is `sum_i quad[i] x_i^2 + lin[i] x_i + constant`. Bounds of the branched
//! binaries ([0, 1]) are not rows: the branch and bound owns them.

use super::reach::{logic_bounds, reach, BigM, Decision, LogicBounds, Reach};
use super::StepInstance;

/// A variable slot: a decision variable (its index) or a value already decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Var {
    /// Decision variable with this index.
    Free(usize),
    /// Decided value.
    Const(f64),
}

impl Var {
    /// Its value under the assignment `x`.
    pub fn value(&self, x: &[f64]) -> f64 {
        match *self {
            Var::Free(i) => x[i],
            Var::Const(c) => c,
        }
    }
}

/// Where every quantity of the step problem lives. Index k is the step, 0..=N for states
/// (k = 0 is the measurement, a constant) and 0..N-1 for inputs and binaries.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Inputs u(k).
    pub u: Vec<Var>,
    /// Spacing error Dd(k).
    pub dd: Vec<Var>,
    /// Relative speed Dv(k).
    pub dv: Vec<Var>,
    /// Own acceleration a(k).
    pub a: Vec<Var>,
    /// Own speed v(k).
    pub v: Vec<Var>,
    /// Gap-emergency flag xi_e(k).
    pub xi_e: Vec<Var>,
    /// Speed flag xi_v(k).
    pub xi_v: Vec<Var>,
    /// Emergency-braking mode xi_E(k).
    pub xi_big_e: Vec<Var>,
    /// Scenario binaries w_j(k).
    pub w: Vec<Vec<Var>>,
}

pub use super::row_list::{Row, RowIter, RowList};

/// The mixed-integer QP of one step.
#[derive(Clone, Debug, PartialEq)]
pub struct MiqpProblem {
    /// Number of decision variables.
    pub n_vars: usize,
    /// Diagonal quadratic cost per variable.
    pub quad: Vec<f64>,
    /// Linear cost per variable.
    pub lin: Vec<f64>,
    /// Constant part of the objective.
    pub constant: f64,
    /// Equality rows.
    pub eq: RowList,
    /// Inequality rows.
    pub ineq: RowList,
    /// Indices of the variables that must be 0 or 1 (the branching candidates).
    pub binaries: Vec<usize>,
    /// Which variable is which.
    pub layout: Layout,
    /// Presolve proved the instance infeasible (an empty reachable interval, or a row on
    /// constants alone that fails); the rows are then not to be trusted.
    pub infeasible_by_presolve: bool,
    /// The reachable intervals the big-M values came from.
    pub reach: Reach,
    /// The big-M bounds and presolve decisions.
    pub logic: LogicBounds,
}

/// Tolerance for rows that presolve evaluates on constants alone.
const CONSTANT_ROW_TOLERANCE: f64 = 1e-9;

/// The MIQP as it is written: variables, cost and rows, in the order they are made.
struct Builder {
    n_vars: usize,
    quad: Vec<f64>,
    lin: Vec<f64>,
    constant: f64,
    eq: RowList,
    ineq: RowList,
    /// The branched binaries, in the order they were made.
    binaries: Vec<usize>,
    contradiction: bool,
}

impl Builder {
    /// An empty problem with room for `inst`'s variables and rows.
    fn for_instance(inst: &StepInstance) -> Self {
        let n = inst.params.horizon;
        // Inputs, states, emergency flags and scenario binaries: one per step each.
        let vars = n * (8 + inst.levels.iter().map(Vec::len).max().unwrap_or(0));
        Builder {
            n_vars: 0,
            quad: Vec::with_capacity(vars),
            lin: Vec::with_capacity(vars),
            constant: 0.0,
            // About 5 rows of 4 terms per step for the dynamics and one-hot rows, 16 of
            // 2-3 terms for the bounds and the emergency logic.
            eq: RowList::with_capacity(5 * n, 20 * n),
            ineq: RowList::with_capacity(16 * n + 4, 48 * n + 16),
            binaries: Vec::with_capacity(n * (2 + inst.levels.first().map_or(0, Vec::len))),
            contradiction: false,
        }
    }

    fn var(&mut self) -> Var {
        self.n_vars += 1;
        self.quad.push(0.0);
        self.lin.push(0.0);
        Var::Free(self.n_vars - 1)
    }

    /// A binary as presolve decided it: a constant, or a new branched variable.
    fn flag(&mut self, d: Decision) -> Var {
        match d {
            Decision::Fixed(x) => Var::Const(f64::from(u8::from(x))),
            Decision::Free => {
                let v = self.var();
                if let Var::Free(i) = v {
                    self.binaries.push(i);
                }
                v
            }
        }
    }

    /// terms . x <= rhs
    fn le(&mut self, terms: &[(Var, f64)], rhs: f64) {
        self.inequality(terms, rhs, 1.0);
    }

    /// terms . x >= rhs, kept as -terms . x <= -rhs
    fn ge(&mut self, terms: &[(Var, f64)], rhs: f64) {
        self.inequality(terms, rhs, -1.0);
    }

    /// sign (terms . x) <= sign rhs; a row on constants alone is checked here.
    fn inequality(&mut self, terms: &[(Var, f64)], rhs: f64, sign: f64) {
        if let Err(rhs) = self.ineq.push(terms, rhs, sign) {
            self.contradiction |= rhs < -CONSTANT_ROW_TOLERANCE;
        }
    }

    /// terms . x = rhs
    fn eq(&mut self, terms: &[(Var, f64)], rhs: f64) {
        if let Err(rhs) = self.eq.push(terms, rhs, 1.0) {
            self.contradiction |= rhs.abs() > CONSTANT_ROW_TOLERANCE;
        }
    }

    fn cost(&mut self, v: Var, quad: f64, lin: f64) {
        match v {
            Var::Free(i) => {
                self.quad[i] += quad;
                self.lin[i] += lin;
            }
            Var::Const(x) => self.constant += quad * x * x + lin * x,
        }
    }
}

/// Levels of step k that presolve may drop: a level equal to another one of higher
/// probability (or equal probability and lower index) is dominated, since both give the
/// same dynamics and the other costs less and weighs more in the chance constraint.
fn dominated(levels: &[f64], probs: &[f64], j: usize) -> bool {
    (0..levels.len()).any(|i| {
        i != j && levels[i] == levels[j] && (probs[i] > probs[j] || (probs[i] == probs[j] && i < j))
    })
}

/// Builds the MIQP of `inst` with big-M values and presolve from `policy`.
///
/// The instance must have passed [`StepInstance::validate`].
pub fn build(inst: &StepInstance, policy: BigM) -> MiqpProblem {
    let reach = reach(inst);
    let logic = logic_bounds(inst, &reach, policy);
    let mut b = Builder::for_instance(inst);
    // The variables in index order: inputs, states, emergency flags, scenario binaries.
    let u: Vec<Var> = (0..inst.params.horizon).map(|_| b.var()).collect();
    let [dd, dv, a, v] = state_variables(inst, &mut b);
    let [xi_e, xi_v, xi_big_e] = emergency_flags(inst, &logic, &mut b);
    let w = scenario_binaries(inst, &mut b);
    let layout = Layout {
        u,
        dd,
        dv,
        a,
        v,
        xi_e,
        xi_v,
        xi_big_e,
        w,
    };
    // The rows, in this order: the file format and the solvers see them so.
    let mut row = Vec::with_capacity(8);
    dynamics(inst, &layout, &mut b, &mut row);
    state_bounds(inst, &layout, &mut b);
    input_rows(inst, &layout, &mut b);
    if inst.emergency_enabled {
        emergency_logic(inst, &layout, &logic, &mut b);
    }
    scenario_rows(inst, &layout, &mut b, &mut row);
    objective(inst, &layout, &mut b);

    let infeasible_by_presolve = b.contradiction || reach.is_empty() || logic.contradiction;
    MiqpProblem {
        n_vars: b.n_vars,
        quad: b.quad,
        lin: b.lin,
        constant: b.constant,
        eq: b.eq,
        ineq: b.ineq,
        binaries: b.binaries,
        layout,
        infeasible_by_presolve,
        reach,
        logic,
    }
}

/// The states Dd, Dv, a, v at k = 0..=N: the measurement, then a variable per step
/// (the four of a step made together).
fn state_variables(inst: &StepInstance, b: &mut Builder) -> [Vec<Var>; 4] {
    let n = inst.params.horizon;
    let start = |first: Var| super::trajectory(first, n);
    let mut dd = start(Var::Const(inst.x0[0]));
    let mut dv = start(Var::Const(inst.x0[1]));
    let mut a = start(Var::Const(inst.x0[2]));
    let mut v = start(Var::Const(inst.v0));
    for _ in 0..n {
        dd.push(b.var());
        dv.push(b.var());
        a.push(b.var());
        v.push(b.var());
    }
    [dd, dv, a, v]
}

/// The emergency binaries xi_e, xi_v and their conjunction xi_E: step 0 from the
/// measurement, later steps free unless decided.
fn emergency_flags(inst: &StepInstance, logic: &LogicBounds, b: &mut Builder) -> [Vec<Var>; 3] {
    let n = inst.params.horizon;
    let start = |first: Var| super::trajectory(first, n);
    let (e0, v0, big_e0) = inst.measured_modes();
    let bit = |x: bool| Var::Const(f64::from(u8::from(x)));
    let mut xi_e = start(bit(e0));
    let mut xi_v = start(bit(v0));
    let mut xi_big_e = start(bit(big_e0));
    for k in 1..n {
        if !inst.emergency_enabled {
            xi_e.push(Var::Const(0.0));
            xi_v.push(Var::Const(0.0));
            xi_big_e.push(Var::Const(0.0));
            continue;
        }
        let e = b.flag(logic.xi_e[k]);
        let s = b.flag(logic.xi_v[k]);
        let is_zero = |x: Var| x == Var::Const(0.0);
        let conj = if is_zero(e) || is_zero(s) {
            Var::Const(0.0)
        } else {
            match (e, s) {
                // Both decided (and neither is 0): both are 1.
                (Var::Const(_), Var::Const(_)) => Var::Const(1.0),
                // One is decided to 1: the conjunction is the other one.
                (Var::Const(_), other) | (other, Var::Const(_)) => other,
                _ => b.var(),
            }
        };
        xi_e.push(e);
        xi_v.push(s);
        xi_big_e.push(conj);
    }
    [xi_e, xi_v, xi_big_e]
}

/// The scenario binaries w_j(k): 0 for a dominated level, 1 for the only one left,
/// else a branched binary.
fn scenario_binaries(inst: &StepInstance, b: &mut Builder) -> Vec<Vec<Var>> {
    let n = inst.params.horizon;
    let mut w: Vec<Vec<Var>> = Vec::with_capacity(n);
    for k in 0..n {
        let (levels, probs) = (&inst.levels[k], &inst.probs[k]);
        let alive = (0..levels.len())
            .filter(|&j| !dominated(levels, probs, j))
            .count();
        let step: Vec<Var> = (0..levels.len())
            .map(|j| {
                if dominated(levels, probs, j) {
                    Var::Const(0.0)
                } else if alive == 1 {
                    Var::Const(1.0)
                } else {
                    b.flag(Decision::Free)
                }
            })
            .collect();
        w.push(step);
    }
    w
}

/// The dynamics, four equalities per step; `row` is scratch.
fn dynamics(inst: &StepInstance, l: &Layout, b: &mut Builder, row: &mut Vec<(Var, f64)>) {
    let p = &inst.params;
    let (dd, dv, a, v, u) = (&l.dd, &l.dv, &l.a, &l.v, &l.u);
    for k in 0..p.horizon {
        b.eq(
            &[
                (dd[k + 1], 1.0),
                (dd[k], -1.0),
                (dv[k], -p.ts),
                (a[k], p.tau * p.ts),
            ],
            0.0,
        );
        row.clear();
        row.extend_from_slice(&[(dv[k + 1], 1.0), (dv[k], -1.0), (a[k], p.ts)]);
        row.extend(
            l.w[k]
                .iter()
                .zip(&inst.levels[k])
                .map(|(&wj, &nj)| (wj, -nj)),
        );
        b.eq(row, p.ts * inst.pred_accel[k]);
        b.eq(
            &[
                (a[k + 1], 1.0),
                (a[k], -(1.0 - p.ts * p.f)),
                (u[k], -p.ts * p.f),
            ],
            0.0,
        );
        b.eq(&[(v[k + 1], 1.0), (v[k], -1.0), (a[k], -p.ts)], 0.0);
    }
}

/// State bounds, k = 1..N.
fn state_bounds(inst: &StepInstance, l: &Layout, b: &mut Builder) {
    let p = &inst.params;
    for k in 1..=p.horizon {
        b.le(&[(l.a[k], 1.0)], p.a_max);
        b.ge(&[(l.a[k], 1.0)], p.a_min);
        b.le(&[(l.v[k], 1.0)], p.v_max);
        b.ge(&[(l.v[k], 1.0)], 0.0);
        if inst.gap_enabled {
            b.ge(&[(l.dd[k], 1.0), (l.v[k], p.tau)], -p.d_standstill);
        }
    }
}

/// Inputs: bounds, emergency bound, relaxed rate constraint.
fn input_rows(inst: &StepInstance, l: &Layout, b: &mut Builder) {
    let p = &inst.params;
    let (u, xi_big_e) = (&l.u, &l.xi_big_e);
    let span = p.u_span();
    let u_prev = Var::Const(inst.u_prev);
    let xi_prev = Var::Const(f64::from(inst.xi_e_prev));
    for k in 0..p.horizon {
        let (u_before, xi_before) = if k == 0 {
            (u_prev, xi_prev)
        } else {
            (u[k - 1], xi_big_e[k - 1])
        };
        b.ge(&[(u[k], 1.0)], p.u_min);
        // u <= xi_E u_min + (1 - xi_E) u_max
        b.le(&[(u[k], 1.0), (xi_big_e[k], span)], p.u_max);
        // u(k) - u(k-1) <= ts jerk_max + span (xi_E(k) + xi_E(k-1))
        b.le(
            &[
                (u[k], 1.0),
                (u_before, -1.0),
                (xi_big_e[k], -span),
                (xi_before, -span),
            ],
            p.ts * p.jerk_max(),
        );
        // u(k) - u(k-1) >= ts jerk_min - span (xi_E(k) + xi_E(k-1))
        b.ge(
            &[
                (u[k], 1.0),
                (u_before, -1.0),
                (xi_big_e[k], span),
                (xi_before, span),
            ],
            p.ts * p.jerk_min(),
        );
    }
}

/// Emergency logic, k = 1..N-1, big-M from reachability.
fn emergency_logic(inst: &StepInstance, l: &Layout, logic: &LogicBounds, b: &mut Builder) {
    let p = &inst.params;
    let (dd, v, xi_e, xi_v, xi_big_e) = (&l.dd, &l.v, &l.xi_e, &l.xi_v, &l.xi_big_e);
    for k in 1..p.horizon {
        let g = logic.gap_margin[k];
        let s = logic.speed_margin[k];
        // Dd + d_min <= g.hi (1 - xi_e)
        b.le(&[(dd[k], 1.0), (xi_e[k], g.hi)], g.hi - p.d_min);
        // Dd + d_min >= eps + xi_e (g.lo - eps)
        b.ge(&[(dd[k], 1.0), (xi_e[k], -(g.lo - p.eps))], p.eps - p.d_min);
        // v - v_low <= s.hi xi_v
        b.le(&[(v[k], 1.0), (xi_v[k], -s.hi)], p.v_low);
        // v - v_low >= eps + (1 - xi_v)(s.lo - eps)
        b.ge(&[(v[k], 1.0), (xi_v[k], s.lo - p.eps)], p.v_low + s.lo);
        // xi_E = xi_e AND xi_v
        b.le(&[(xi_e[k], 1.0), (xi_v[k], 1.0), (xi_big_e[k], -1.0)], 1.0);
        b.le(&[(xi_big_e[k], 1.0), (xi_e[k], -1.0)], 0.0);
        b.le(&[(xi_big_e[k], 1.0), (xi_v[k], -1.0)], 0.0);
        b.ge(&[(xi_big_e[k], 1.0)], 0.0);
    }
}

/// One-hot scenarios and the chance constraint; `row` is scratch.
fn scenario_rows(inst: &StepInstance, l: &Layout, b: &mut Builder, row: &mut Vec<(Var, f64)>) {
    let n = inst.params.horizon;
    let mut chance = Vec::with_capacity(n * inst.levels.first().map_or(0, Vec::len));
    for k in 0..n {
        row.clear();
        row.extend(l.w[k].iter().map(|&wj| (wj, 1.0)));
        b.eq(row, 1.0);
        for (&wj, &pj) in l.w[k].iter().zip(&inst.probs[k]) {
            chance.push((wj, pj.ln()));
        }
    }
    b.ge(&chance, inst.params.ln_p_hat);
}

/// Objective: sum_{k=1..N} x' Q x - q sum w ln p.
fn objective(inst: &StepInstance, l: &Layout, b: &mut Builder) {
    let p = &inst.params;
    for k in 1..=p.horizon {
        b.cost(l.dd[k], p.q_diag[0], 0.0);
        b.cost(l.dv[k], p.q_diag[1], 0.0);
        b.cost(l.a[k], p.q_diag[2], 0.0);
    }
    for k in 0..p.horizon {
        for (&wj, &pj) in l.w[k].iter().zip(&inst.probs[k]) {
            b.cost(wj, 0.0, -p.q_prob * pj.ln());
        }
    }
}

impl MiqpProblem {
    /// Objective value of the assignment `x` (constants included).
    pub fn objective(&self, x: &[f64]) -> f64 {
        self.constant
            + x.iter()
                .zip(self.quad.iter().zip(&self.lin))
                .map(|(xi, (q, l))| q * xi * xi + l * xi)
                .sum::<f64>()
    }
}
