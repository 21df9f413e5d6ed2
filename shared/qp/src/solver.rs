//! The solver object and the Goldfarb–Idnani iteration.

use std::sync::atomic::{AtomicU64, Ordering};

use super::factor::{cholesky_inverse, CholeskyError, Factor};
use super::rows::{dot, Rows};
use super::simd::any_non_finite;
use super::{QpOptions, QpProblem, QpSetupError, QpSolution, QpStatus};

/// `|d2| <= TOL_DEPENDENT |d|`: the row is a combination of the active rows.
pub(crate) const TOL_DEPENDENT: f64 = 1e-10;
/// A dual ratio `u_k / r_k` counts only when `r_k |a_k| > TOL_RATIO |a_p|`.
const TOL_RATIO: f64 = 1e-12;
/// Default feasibility tolerance.
const DEFAULT_TOLERANCE: f64 = 1e-10;

/// Source of [`ActiveSetSolver`]'s problem identities.
static NEXT_PROBLEM_ID: AtomicU64 = AtomicU64::new(0);

/// Scratch memory and the state of the current solve.
#[derive(Clone, Debug)]
pub(crate) struct Work {
    /// The iterate.
    pub(crate) z: Vec<f64>,
    /// `J' a_p`.
    pub(crate) d: Vec<f64>,
    /// Primal direction `J2 d2`.
    pub(crate) zstep: Vec<f64>,
    /// Dual direction `R^{-1} d1`.
    pub(crate) rdir: Vec<f64>,
    /// Multipliers of the active rows (first `q` entries).
    pub(crate) u: Vec<f64>,
    /// Triangular-solve scratch.
    pub(crate) w: Vec<f64>,
    /// Right-hand side scratch.
    pub(crate) rhs: Vec<f64>,
    /// Refinement candidates.
    pub(crate) z_ref: Vec<f64>,
    pub(crate) u_ref: Vec<f64>,
    /// Active rows in factorisation order.
    pub(crate) active: Vec<usize>,
    /// `is_active[i]` iff `i` is in `active`.
    pub(crate) is_active: Vec<bool>,
    /// The implied rows with their thresholds: inactive inequalities that are
    /// combinations of the active rows and hold (within their tolerance) wherever those
    /// are tight. Until the next drop they are no violation: their `thr` is `+inf`.
    pub(crate) implied_rows: Vec<(usize, f64)>,
    /// Residuals `a_i'z - b_i`.
    pub(crate) res: Vec<f64>,
    /// Scratch for the residuals of the dense rows.
    pub(crate) scratch: Vec<f64>,
    /// Per-row violation threshold of this solve (unscaled units: `a_i'z - b_i < -thr`).
    pub(crate) thr: Vec<f64>,
    /// Redundant equalities skipped by the factorisation (the same in every solve: the
    /// equalities are always factorised first, in index order).
    pub(crate) skipped_eq: Vec<usize>,
    /// Whether `active` describes the factorisation of this solve (false when the
    /// solve ended before building one).
    pub(crate) listed: bool,
    /// Scratch flags for validating a warm set.
    pub(crate) seen: Vec<bool>,
    /// The candidate rows of this solve's start (equalities, then the warm rows).
    pub(crate) cands: Vec<usize>,
    /// When `fresh`: the current factorisation is exactly what processing `cur_cands`
    /// row by row from `J0` gives (no row was ever dropped from it).
    pub(crate) cur_cands: Vec<usize>,
    pub(crate) fresh: bool,
    /// Factorisations of recent warm starts, before their drops.
    pub(crate) cache: Vec<Snapshot>,
    /// Counts the starts (orders the saved factorisations by last use).
    pub(crate) clock: u64,
    /// Whether the last solve was optimal (its final state is a valid [`WarmState`]).
    pub(crate) ended_optimal: bool,
}

impl Work {
    /// Sets row `i` aside as implied (see `implied_rows`).
    fn imply(&mut self, i: usize) {
        self.implied_rows.push((i, self.thr[i]));
        self.thr[i] = f64::INFINITY;
    }

    /// Forgets the implied rows (restores their thresholds).
    pub(crate) fn clear_implied(&mut self) {
        for &(i, thr) in &self.implied_rows {
            self.thr[i] = thr;
        }
        self.implied_rows.clear();
    }
}

/// A saved factorisation: the exact result of processing `cands` from `J0`.
#[derive(Clone, Debug)]
pub(crate) struct Snapshot {
    pub(crate) cands: Vec<usize>,
    pub(crate) fac: Factor,
    pub(crate) active: Vec<usize>,
    /// `clock` at the last use.
    pub(crate) stamp: u64,
}

/// Where a solve starts: rows to factorise from `J0`, or a saved factorisation.
#[derive(Clone, Copy)]
pub(crate) enum Start<'a> {
    /// The equalities, then these rows (if any), factorised row by row.
    Rows(Option<&'a [usize]>),
    /// The final factorisation of an earlier solve.
    State(&'a WarmState),
}

/// The active set an optimal solve ended with, together with its factorisation: a
/// start for later solves of the same solver that skips factorising those rows again
/// (see [`ActiveSetSolver::solve_from`]).
///
/// A factorisation built by adds and drops differs from one built row by row from `J0`
/// in the last bits, so a solve from a state depends on how the state was reached, not
/// only on its active set (deterministically: the same calls give the same bits).
#[derive(Clone, Debug)]
pub struct WarmState {
    problem_id: u64,
    active: Vec<usize>,
    skipped_eq: Vec<usize>,
    fac: Factor,
}

impl WarmState {
    /// The active rows, in factorisation order.
    pub fn active(&self) -> &[usize] {
        &self.active
    }

    pub(crate) fn factor(&self) -> &Factor {
        &self.fac
    }

    pub(crate) fn skipped_equalities(&self) -> &[usize] {
        &self.skipped_eq
    }
}

/// Dense dual active-set (Goldfarb–Idnani) solver for one fixed `(H, g, A)`; see the
/// [module docs](super) for the method.
#[derive(Clone, Debug)]
pub struct ActiveSetSolver {
    /// Identifies `(H, A)`: shared by clones, new for every [`ActiveSetSolver::new`]
    /// (a [`WarmState`] is a factorisation of these rows and of no others).
    pub(crate) problem_id: u64,
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) n_eq: usize,
    /// Symmetric part of `H`, row-major.
    pub(crate) h: Vec<f64>,
    pub(crate) g: Vec<f64>,
    pub(crate) rows: Rows,
    /// `L^{-T}`, column-major (the initial `J`).
    pub(crate) j0: Vec<f64>,
    /// The column bounds of `j0` (see [`Factor`]).
    pub(crate) nz0: Vec<usize>,
    /// The unconstrained minimiser `-H^{-1} g`.
    pub(crate) z0: Vec<f64>,
    /// `a_i' z0` for every row.
    pub(crate) az0: Vec<f64>,
    /// `|z0|_inf`.
    pub(crate) z0_max: f64,
    pub(crate) fac: Factor,
    pub(crate) ws: Work,
}

/// Writes the unconstrained minimiser `z0 = -H^{-1} g = -J0 (J0' g)` and `a_i' z0` for
/// every row; returns `|z0|_inf`.
fn unconstrained_minimiser(
    j0: &[f64],
    n: usize,
    g: &[f64],
    rows: &Rows,
    z0: &mut [f64],
    az0: &mut [f64],
) -> Result<f64, QpSetupError> {
    z0.fill(0.0);
    for c in 0..n {
        let col = &j0[c * n..(c + 1) * n];
        let y = dot(col, g);
        for (zi, ji) in z0.iter_mut().zip(col) {
            *zi -= y * ji;
        }
    }
    if any_non_finite(z0) {
        return Err(QpSetupError::NonFinite);
    }
    rows.products(z0, az0);
    Ok(z0.iter().fold(0.0_f64, |s, v| s.max(v.abs())))
}

/// One step of [`ActiveSetSolver::add_violated`] toward making row `p` active.
#[derive(Clone, Copy)]
struct Step {
    /// The violated row.
    p: usize,
    /// Active rows before the step.
    q: usize,
    /// Partial step length (`+inf` if no active row blocks).
    t1: f64,
    /// Position of the blocking active row.
    drop_at: Option<usize>,
    /// `|J2' a_p|^2`, the curvature along the primal direction.
    d2sq: f64,
}

/// What a phase of the solve ended with, when it ended the solve.
pub(crate) type Phase = Result<(), QpStatus>;

impl ActiveSetSolver {
    /// Checks the problem, factors `H` and precomputes the unconstrained minimiser.
    pub fn new(problem: QpProblem) -> Result<Self, QpSetupError> {
        let QpProblem {
            n,
            h,
            g,
            a,
            m,
            n_eq,
        } = problem;
        let nn = n.checked_mul(n).ok_or(QpSetupError::Dimensions)?;
        let mn = m.checked_mul(n).ok_or(QpSetupError::Dimensions)?;
        if n == 0 || h.len() != nn || g.len() != n || a.len() != mn || n_eq > m {
            return Err(QpSetupError::Dimensions);
        }
        if any_non_finite(&h) | any_non_finite(&g) | any_non_finite(&a) {
            return Err(QpSetupError::NonFinite);
        }
        let mut hs = vec![0.0; nn];
        for i in 0..n {
            for j in 0..n {
                hs[i * n + j] = 0.5 * (h[i * n + j] + h[j * n + i]);
            }
        }
        let j0 = cholesky_inverse(&hs, n).map_err(|e| match e {
            CholeskyError::NotPositiveDefinite => QpSetupError::NotPositiveDefinite,
            CholeskyError::NonFinite => QpSetupError::NonFinite,
        })?;
        let rows = Rows::new(a, m, n);
        let mut z0 = vec![0.0; n];
        let mut az0 = vec![0.0; m];
        let z0_max = unconstrained_minimiser(&j0, n, &g, &rows, &mut z0, &mut az0)?;
        let fac = Factor::new(&j0, n);
        let nz0 = fac.nz().to_vec();
        let ws = Work {
            z: z0.clone(),
            d: vec![0.0; n],
            zstep: vec![0.0; n],
            rdir: vec![0.0; n],
            u: vec![0.0; n],
            w: vec![0.0; n],
            rhs: vec![0.0; n],
            z_ref: vec![0.0; n],
            u_ref: vec![0.0; n],
            active: Vec::with_capacity(n),
            is_active: vec![false; m],
            implied_rows: Vec::new(),
            thr: vec![0.0; m],
            res: vec![0.0; m],
            scratch: vec![0.0; m],
            skipped_eq: Vec::new(),
            listed: false,
            seen: vec![false; m],
            cands: Vec::with_capacity(m),
            cur_cands: Vec::with_capacity(m),
            fresh: false,
            cache: Vec::new(),
            clock: 0,
            ended_optimal: false,
        };
        Ok(Self {
            problem_id: NEXT_PROBLEM_ID.fetch_add(1, Ordering::Relaxed),
            n,
            m,
            n_eq,
            h: hs,
            g,
            rows,
            j0,
            nz0,
            z0,
            az0,
            z0_max,
            fac,
            ws,
        })
    }

    /// Replaces the linear term `g` (length `n`, finite) and keeps everything else: the
    /// factorisations of `H` and of earlier active sets stay valid, so changing the cost
    /// costs one `O(n^2 + nnz(A))` update. A `g` of the wrong length or with non-finite
    /// entries is refused and the solver is left as it was.
    pub fn set_linear(&mut self, g: &[f64]) -> Result<(), QpSetupError> {
        if g.len() != self.n {
            return Err(QpSetupError::Dimensions);
        }
        if any_non_finite(g) {
            return Err(QpSetupError::NonFinite);
        }
        let (mut z0, mut az0) = (vec![0.0; self.n], vec![0.0; self.m]);
        self.z0_max = unconstrained_minimiser(&self.j0, self.n, g, &self.rows, &mut z0, &mut az0)?;
        self.z0 = z0;
        self.az0 = az0;
        self.g.copy_from_slice(g);
        Ok(())
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of rows.
    pub fn m(&self) -> usize {
        self.m
    }

    /// Number of equality rows (the first ones).
    pub fn n_eq(&self) -> usize {
        self.n_eq
    }

    /// [`QpOptions::for_size`] of this problem.
    pub fn default_options(&self) -> QpOptions {
        QpOptions::for_size(self.n, self.m)
    }

    /// `0.5 z'Hz + g'z`.
    pub fn objective(&self, z: &[f64]) -> f64 {
        let n = self.n;
        if z.len() != n {
            return f64::NAN;
        }
        let mut s = 0.0;
        for i in 0..n {
            s += z[i] * (0.5 * dot(&self.h[i * n..(i + 1) * n], z) + self.g[i]);
        }
        s
    }

    /// Solves with right-hand side `b` (length `m`). `warm`: an active set to start
    /// from (e.g. a parent's `active`); rows that are linearly dependent on earlier ones
    /// are skipped, inequality rows with negative multipliers are dropped until the start
    /// is dual feasible; equality rows are always active. A bad warm set (out of range
    /// indices, duplicates) is ignored (cold start), never a panic.
    ///
    /// Never panics: a `b` of the wrong length or with non-finite entries gives
    /// [`QpStatus::Numerical`] (with the unconstrained minimiser and no active rows).
    ///
    /// The result depends on the arguments only, bit for bit: the factorisations this
    /// solver saves from earlier calls are reused only where they are exactly what this
    /// call would compute (see the [module docs](super#warm-start)).
    pub fn solve(&mut self, b: &[f64], warm: Option<&[usize]>, options: &QpOptions) -> QpSolution {
        let warm = warm.filter(|w| self.warm_is_valid(w));
        self.solve_with(b, Start::Rows(warm), options)
    }

    /// Like [`ActiveSetSolver::solve`] warm-started from `state.active()`, but the start
    /// copies the state's factorisation instead of factorising those rows again (a
    /// dozen iterations' worth of work for a nearly full active set). The result is the
    /// same up to rounding and depends on the state, not only on its active set (see
    /// [`WarmState`]). A state left by another solver (not a clone of this one) is
    /// ignored: the solve is a cold one.
    pub fn solve_from(&mut self, b: &[f64], state: &WarmState, options: &QpOptions) -> QpSolution {
        if !self.fits(state) {
            return self.solve_with(b, Start::Rows(None), options);
        }
        self.solve_with(b, Start::State(state), options)
    }

    /// The active set and factorisation the last solve ended with, if it was optimal.
    pub fn warm_state(&self) -> Option<WarmState> {
        if !self.ws.ended_optimal {
            return None;
        }
        let q = self.fac.q();
        Some(WarmState {
            problem_id: self.problem_id,
            active: self.ws.active[..q].to_vec(),
            skipped_eq: self.ws.skipped_eq.clone(),
            fac: self.fac.clone(),
        })
    }

    /// Whether `state` can start a solve of this solver: left by it (or a clone) and
    /// consistent in size.
    fn fits(&self, state: &WarmState) -> bool {
        state.problem_id == self.problem_id
            && state.fac.n() == self.n
            && state.active.len() == state.fac.q()
            && state
                .active
                .iter()
                .chain(&state.skipped_eq)
                .all(|&i| i < self.m)
    }

    fn solve_with(&mut self, b: &[f64], start: Start<'_>, options: &QpOptions) -> QpSolution {
        let tol =
            if options.feasibility_tolerance >= 0.0 && options.feasibility_tolerance.is_finite() {
                options.feasibility_tolerance
            } else {
                DEFAULT_TOLERANCE
            };
        let cutoff = if options.cutoff.is_nan() {
            f64::INFINITY
        } else {
            options.cutoff
        };
        let mut iterations = 0;
        let warm_start_used = !matches!(start, Start::Rows(None));
        let status = match self.run(
            b,
            start,
            tol,
            options.max_iterations,
            cutoff,
            &mut iterations,
        ) {
            Ok(()) => QpStatus::Optimal,
            Err(status) => status,
        };
        let q = if self.ws.listed {
            self.fac.q().min(self.ws.active.len())
        } else {
            0
        };
        self.ws.ended_optimal = status == QpStatus::Optimal && self.ws.listed && q == self.fac.q();
        QpSolution {
            status,
            z: self.ws.z.clone(),
            objective: self.objective(&self.ws.z),
            active: self.ws.active[..q].to_vec(),
            multipliers: self.ws.u[..q].to_vec(),
            iterations,
            warm_start_used,
        }
    }

    /// The whole solve; `Ok` is optimality.
    fn run(
        &mut self,
        b: &[f64],
        start: Start<'_>,
        tol: f64,
        max_iterations: usize,
        cutoff: f64,
        iterations: &mut usize,
    ) -> Phase {
        self.ws.z.copy_from_slice(&self.z0);
        self.ws.listed = false;
        self.ws.clear_implied();
        if b.len() != self.m || any_non_finite(b) {
            return Err(QpStatus::Numerical);
        }
        for i in 0..self.m {
            let nrm = self.rows.norm(i);
            self.ws.thr[i] = if nrm > 0.0 {
                tol * nrm * (b[i].abs() / nrm).max(1.0)
            } else {
                tol * b[i].abs().max(1.0)
            };
            // A zero row is `0 = b_i` or `0 >= b_i`.
            if nrm == 0.0 {
                let violated = if i < self.n_eq {
                    b[i].abs() > self.ws.thr[i]
                } else {
                    b[i] > self.ws.thr[i]
                };
                if violated {
                    return Err(QpStatus::Infeasible);
                }
            }
        }
        self.ws.listed = true;
        self.start(b, start, max_iterations, iterations)?;
        let mut f = self.objective(&self.ws.z);
        if !f.is_finite() {
            return Err(QpStatus::Numerical);
        }
        if f >= cutoff {
            return Err(QpStatus::Cutoff);
        }
        loop {
            let Some(p) = self.most_violated(b) else {
                self.refine(b);
                return Ok(());
            };
            self.add_violated(p, b, max_iterations, cutoff, iterations, &mut f)?;
        }
    }

    /// The most violated inactive inequality (scaled by its norm; lowest index on ties).
    fn most_violated(&mut self, b: &[f64]) -> Option<usize> {
        let ws = &mut self.ws;
        self.rows.residuals(&ws.z, b, &mut ws.res, &mut ws.scratch);
        let mut best = 0.0;
        let mut pick = usize::MAX;
        let (res, thr, act) = (
            &ws.res[..self.m],
            &ws.thr[..self.m],
            &ws.is_active[..self.m],
        );
        for i in self.n_eq..self.m {
            let s = res[i];
            // Branch-free masking: only the (rare) improvements branch.
            let violated = (s < -thr[i]) & !act[i];
            let v = if violated {
                s * self.rows.inv_norm(i)
            } else {
                0.0
            };
            if v < best {
                best = v;
                pick = i;
            }
        }
        (pick < self.m).then_some(pick)
    }

    /// Steps of the dual method until the violated row `p` is active (full step) or the
    /// solve ends. `f` tracks the objective.
    fn add_violated(
        &mut self,
        p: usize,
        b: &[f64],
        max_iterations: usize,
        cutoff: f64,
        iterations: &mut usize,
        f: &mut f64,
    ) -> Phase {
        let n_eq = self.n_eq;
        let norm_p = self.rows.norm(p);
        let mut u_plus = 0.0;
        loop {
            let q = self.fac.q();
            let ws = &mut self.ws;
            self.rows.project(p, self.fac.j(), self.fac.nz(), &mut ws.d);
            let (dsq, d2sq) = self.fac.split_norms(&ws.d);
            if !dsq.is_finite() {
                return Err(QpStatus::Numerical);
            }
            self.fac.solve_r(&ws.d, &mut ws.rdir);
            let dependent = d2sq <= TOL_DEPENDENT * TOL_DEPENDENT * dsq;
            // A dependent row `a_p = N r` is violated only if the combination says so:
            // on every point where the active rows are tight, `a_p'z = r'b_W`. Its
            // residual at the iterate also holds the iterate's drift off the active
            // rows (rounding accumulated by the steps), which is no evidence of
            // anything, so the decision is made from the right-hand sides alone.
            let mut certified_gap = 0.0;
            if dependent {
                let (gap, slack) = Self::combination_gap(ws, q, p, b);
                if !gap.is_finite() {
                    return Err(QpStatus::Numerical);
                }
                if gap <= slack {
                    // Consistent: `p` holds (within its tolerance) wherever the active
                    // rows are tight. Not a step: `z` does not move; a multiplier
                    // already given to `p` is handed back to the rows it combines.
                    if u_plus != 0.0 {
                        Self::dual_update(ws, q, n_eq, -u_plus);
                    }
                    ws.imply(p);
                    return Ok(());
                }
                certified_gap = gap;
            }
            if *iterations >= max_iterations {
                return Err(QpStatus::IterationLimit);
            }
            *iterations += 1;
            let (t1, drop_at) = Self::partial_step(ws, &self.rows, q, n_eq, norm_p);
            if dependent {
                self.dual_step_only(q, t1, drop_at, certified_gap, &mut u_plus)?;
                continue;
            }
            let step = Step {
                p,
                q,
                t1,
                drop_at,
                d2sq,
            };
            if self.primal_dual_step(&step, b, cutoff, &mut u_plus, f)? {
                return Ok(());
            }
        }
    }

    /// The partial step length: the first active inequality whose multiplier reaches
    /// zero along the dual direction, as `(t1, its position)` (`+inf`, `None` if none).
    fn partial_step(
        ws: &Work,
        rows: &Rows,
        q: usize,
        n_eq: usize,
        norm_p: f64,
    ) -> (f64, Option<usize>) {
        let mut t1 = f64::INFINITY;
        let mut drop_at = None;
        for k in 0..q {
            let row = ws.active[k];
            if row < n_eq {
                continue;
            }
            let rk = ws.rdir[k];
            if rk * rows.norm(row) > TOL_RATIO * norm_p {
                let ratio = ws.u[k] / rk;
                if ratio < t1 {
                    t1 = ratio;
                    drop_at = Some(k);
                }
            }
        }
        (t1, drop_at)
    }

    /// For a dependent violated row: the dual step `t1` alone (`z` does not move) and the
    /// drop of the active row at `drop_at`; infeasible if no active row can be dropped.
    fn dual_step_only(
        &mut self,
        q: usize,
        t1: f64,
        drop_at: Option<usize>,
        certified_gap: f64,
        u_plus: &mut f64,
    ) -> Phase {
        let Some(k) = drop_at else {
            // `a_p = N r` with `r_k <= 0` on the active inequalities and
            // `b_p > r'b_W`: every feasible z has `a_p'z <= r'b_W < b_p`.
            debug_assert!(certified_gap > 0.0);
            return Err(QpStatus::Infeasible);
        };
        Self::dual_update(&mut self.ws, q, self.n_eq, t1);
        *u_plus += t1;
        if !u_plus.is_finite() {
            return Err(QpStatus::Numerical);
        }
        self.drop_active(k);
        Ok(())
    }

    /// The primal and dual step for an independent violated row: the shorter of the
    /// partial step and the full step that makes `p` tight. A full step adds `p` to the
    /// active set; a partial one drops the blocking row. Returns whether it was full
    /// (after checking the cutoff).
    fn primal_dual_step(
        &mut self,
        step: &Step,
        b: &[f64],
        cutoff: f64,
        u_plus: &mut f64,
        f: &mut f64,
    ) -> Result<bool, QpStatus> {
        let Step {
            p,
            q,
            t1,
            drop_at,
            d2sq,
        } = *step;
        let n_eq = self.n_eq;
        let ws = &mut self.ws;
        let s_p = self.rows.dot(p, &ws.z) - b[p];
        let t2 = (-s_p / d2sq).max(0.0);
        let t = t1.min(t2);
        self.fac.primal_direction(&ws.d, &mut ws.zstep);
        for (zi, si) in ws.z.iter_mut().zip(&ws.zstep) {
            *zi += t * si;
        }
        Self::dual_update(ws, q, n_eq, t);
        *f += t * d2sq * (0.5 * t + *u_plus);
        *u_plus += t;
        if !t.is_finite() || !f.is_finite() || any_non_finite(&ws.z) {
            return Err(QpStatus::Numerical);
        }
        let full = t2 <= t1;
        if full {
            if !self.fac.add(&mut ws.d) {
                return Err(QpStatus::Numerical);
            }
            ws.active.push(p);
            ws.is_active[p] = true;
            ws.u[q] = *u_plus;
            if ws.fresh {
                ws.cur_cands.push(p);
            }
        } else if let Some(k) = drop_at {
            self.drop_active(k);
        }
        if cutoff.is_finite() && *f >= cutoff - 1e-9 * (1.0 + cutoff.abs()) {
            *f = self.objective(&self.ws.z);
            if *f >= cutoff {
                return Err(QpStatus::Cutoff);
            }
        }
        Ok(full)
    }

    /// For a row `a_p = N r` (`r` in `ws.rdir`): the gap `b_p - r'b_W` by which the
    /// combination of the active rows misses `b_p`, and the slack up to which that
    /// counts as consistent: the row's own threshold plus the rounding of the sum.
    pub(crate) fn combination_gap(ws: &Work, q: usize, p: usize, b: &[f64]) -> (f64, f64) {
        let mut comb = 0.0;
        let mut mag = b[p].abs();
        for k in 0..q {
            let v = ws.rdir[k] * b[ws.active[k]];
            comb += v;
            mag += v.abs();
        }
        let rounding = 4.0 * (q as f64 + 1.0) * f64::EPSILON * mag;
        (b[p] - comb, ws.thr[p] + rounding)
    }

    /// `u -= t r` on the first `q` multipliers, inequality multipliers clamped at zero.
    fn dual_update(ws: &mut Work, q: usize, n_eq: usize, t: f64) {
        if t == 0.0 {
            return;
        }
        for k in 0..q {
            let v = ws.u[k] - t * ws.rdir[k];
            ws.u[k] = if ws.active[k] >= n_eq { v.max(0.0) } else { v };
        }
    }

    /// Removes the active row in position `k` (factorisation, lists and multipliers).
    pub(crate) fn drop_active(&mut self, k: usize) {
        let q = self.fac.q();
        if k >= q {
            return;
        }
        self.fac.drop(k);
        let ws = &mut self.ws;
        ws.fresh = false;
        // With fewer active rows, an implied row may be violated again.
        ws.clear_implied();
        let row = ws.active.remove(k);
        ws.is_active[row] = false;
        ws.u.copy_within(k + 1..q, k);
    }
}
