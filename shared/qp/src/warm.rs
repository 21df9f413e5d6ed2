//! Starting points and the final refinement.
//!
//! Cold and warm starts are one procedure: factorise the equalities (skipping redundant
//! ones), then the warm rows in the given order (skipping rows dependent on earlier
//! ones), compute the minimiser on that active set directly,
//!
//! ```text
//! w = R^{-T} (b_W - N' z0),   z = z0 + J1 w,   u = R^{-1} w,
//! ```
//!
//! (`z0 = -H^{-1} g`; this is the KKT solution of the equality-constrained QP, since
//! `N' H^{-1} N = R'R` and `H^{-1} N = J1 R`), and drop the inequality with the most
//! negative scaled multiplier `u_k |a_k|` until every inequality multiplier is
//! non-negative. Each drop costs one iteration. The result is dual feasible, which is
//! all the Goldfarb–Idnani iteration needs from its start.

use super::rows::dot;
use super::simd::any_non_finite;
use super::solver::{ActiveSetSolver, Phase, Snapshot, Start, WarmState, TOL_DEPENDENT};
use super::QpStatus;

/// Number of saved warm-start factorisations.
const SNAPSHOTS: usize = 8;

/// The final point is refined iteratively when `|z0|_inf > CANCELLATION |z|_inf`: below
/// that, `z = z0 + J1 w` is already accurate to a few hundred `eps |z|`.
const CANCELLATION: f64 = 100.0;

/// A multiplier is negative when `u_k |a_k| < -TOL_NEGATIVE * max(1, max_j |u_j| |a_j|)`.
const TOL_NEGATIVE: f64 = 1e-12;

impl ActiveSetSolver {
    /// A warm set is usable when its indices are in range and distinct.
    pub(crate) fn warm_is_valid(&mut self, warm: &[usize]) -> bool {
        if warm.len() > self.m {
            return false;
        }
        let seen = &mut self.ws.seen;
        seen.fill(false);
        let mut ok = true;
        for &i in warm {
            if i >= self.m || seen[i] {
                ok = false;
                break;
            }
            seen[i] = true;
        }
        seen.fill(false);
        ok
    }

    /// Builds the starting active set (equalities, then `warm`) and its dual-feasible
    /// minimiser into `ws.z`, `ws.u`.
    pub(crate) fn start(
        &mut self,
        b: &[f64],
        start: Start<'_>,
        max_iterations: usize,
        iterations: &mut usize,
    ) -> Phase {
        match start {
            Start::Rows(warm) => self.factorise_start(warm),
            Start::State(state) => self.restore(state),
        }
        self.eqp(b, false)?;
        // A redundant equality `a_i = N r` is consistent when `r'b_W = b_i` within its
        // tolerance (decided from the right-hand sides, not from the rounding of z).
        let q = self.fac.q();
        for idx in 0..self.ws.skipped_eq.len() {
            let i = self.ws.skipped_eq[idx];
            let ws = &mut self.ws;
            self.rows.project(i, self.fac.j(), self.fac.nz(), &mut ws.d);
            self.fac.solve_r(&ws.d, &mut ws.rdir);
            let (gap, slack) = ActiveSetSolver::combination_gap(ws, q, i, b);
            if !gap.is_finite() {
                return Err(QpStatus::Numerical);
            }
            if gap.abs() > slack {
                return Err(QpStatus::Infeasible);
            }
        }
        while let Some(k) = self.most_negative_multiplier(&self.ws.u) {
            if *iterations >= max_iterations {
                return Err(QpStatus::IterationLimit);
            }
            *iterations += 1;
            self.drop_active(k);
            self.eqp(b, false)?;
        }
        self.clamp_multipliers(false);
        Ok(())
    }

    /// Factorises the start's rows: the equalities (skipping redundant ones), then the
    /// warm rows in their order (skipping equalities and rows dependent on earlier
    /// ones).
    ///
    /// Work is saved without changing a bit of the outcome: when the current
    /// factorisation (if it has only ever grown since `J0`) or one of the saved ones is
    /// exactly the result of processing a prefix of these rows, only the rest is
    /// processed. Warm-start factorisations are saved (before any drop) in a few
    /// slots, least recently used out: in a depth-first branch and bound the pending
    /// siblings of the current path start from their parents' active sets, which are
    /// the ones saved.
    fn factorise_start(&mut self, warm: Option<&[usize]>) {
        let n_eq = self.n_eq;
        let ws = &mut self.ws;
        ws.cands.clear();
        ws.cands
            .extend((0..n_eq).filter(|&i| self.rows.norm(i) > 0.0));
        if let Some(w) = warm {
            ws.cands.extend(
                w.iter()
                    .copied()
                    .filter(|&i| i >= n_eq && self.rows.norm(i) > 0.0),
            );
        }
        let from = self.resume_point();
        for idx in from..self.ws.cands.len() {
            let i = self.ws.cands[idx];
            if !self.try_add(i) && i < n_eq {
                self.ws.skipped_eq.push(i);
            }
        }
        let ws = &mut self.ws;
        std::mem::swap(&mut ws.cur_cands, &mut ws.cands);
        ws.fresh = true;
        if warm.is_some() {
            self.save_start();
        }
    }

    /// Makes the longest factorisation that processed a prefix of `ws.cands` the current
    /// one (the current one itself, a saved one, or `J0`) and returns how many of the
    /// candidates it processed.
    fn resume_point(&mut self) -> usize {
        let ws = &mut self.ws;
        let current = if ws.fresh && ws.cands.starts_with(&ws.cur_cands) {
            Some(ws.cur_cands.len())
        } else {
            None
        };
        let saved = ws
            .cache
            .iter()
            .enumerate()
            .filter(|(_, c)| ws.cands.starts_with(&c.cands))
            .max_by_key(|(k, c)| (c.cands.len(), usize::MAX - k))
            .map(|(k, c)| (k, c.cands.len()));
        ws.clock += 1;
        match (current, saved) {
            (Some(len), None) => len,
            (Some(len), Some((_, slen))) if len >= slen => len,
            (_, Some((k, slen))) => {
                let snap = &mut ws.cache[k];
                snap.stamp = ws.clock;
                self.fac.copy_from(&snap.fac);
                set_active(&mut ws.active, &mut ws.is_active, &snap.active);
                slen
            }
            (None, None) => {
                self.fac.reset(&self.j0, &self.nz0);
                ws.is_active.fill(false);
                ws.active.clear();
                ws.skipped_eq.clear();
                0
            }
        }
    }

    /// Saves the factorisation of a warm start (`ws.cur_cands`) unless it is saved
    /// already: in a free slot, or over the least recently used one.
    fn save_start(&mut self) {
        let ws = &mut self.ws;
        if let Some(snap) = ws.cache.iter_mut().find(|c| c.cands == ws.cur_cands) {
            snap.stamp = ws.clock;
            return;
        }
        let slot = if ws.cache.len() < SNAPSHOTS {
            ws.cache.push(Snapshot {
                cands: Vec::new(),
                fac: self.fac.clone(),
                active: Vec::new(),
                stamp: 0,
            });
            ws.cache.len() - 1
        } else {
            (0..ws.cache.len())
                .min_by_key(|&k| ws.cache[k].stamp)
                .unwrap_or(0)
        };
        let snap = &mut ws.cache[slot];
        snap.cands.clear();
        snap.cands.extend_from_slice(&ws.cur_cands);
        snap.fac.copy_from(&self.fac);
        snap.active.clear();
        snap.active.extend_from_slice(&ws.active);
        snap.stamp = ws.clock;
    }

    /// Makes `state` the current factorisation and active set. It is not what
    /// processing rows from `J0` gives, so it never serves a row-by-row start.
    fn restore(&mut self, state: &WarmState) {
        self.fac.copy_from(state.factor());
        let ws = &mut self.ws;
        set_active(&mut ws.active, &mut ws.is_active, state.active());
        ws.skipped_eq.clear();
        ws.skipped_eq.extend_from_slice(state.skipped_equalities());
        ws.fresh = false;
        ws.cur_cands.clear();
    }

    /// Adds row `i` to the factorisation unless it depends on the active rows.
    fn try_add(&mut self, i: usize) -> bool {
        let ws = &mut self.ws;
        self.rows.project(i, self.fac.j(), self.fac.nz(), &mut ws.d);
        let (dsq, d2sq) = self.fac.split_norms(&ws.d);
        if !(d2sq > TOL_DEPENDENT * TOL_DEPENDENT * dsq) || !dsq.is_finite() {
            return false;
        }
        if !self.fac.add(&mut ws.d) {
            return false;
        }
        ws.active.push(i);
        ws.is_active[i] = true;
        true
    }

    /// The minimiser on the active set (all rows tight) and its multipliers, into
    /// `(z, u)` or, with `refined`, into `(z_ref, u_ref)`.
    fn eqp(&mut self, b: &[f64], refined: bool) -> Phase {
        let q = self.fac.q();
        let ws = &mut self.ws;
        for k in 0..q {
            let i = ws.active[k];
            ws.rhs[k] = b[i] - self.az0[i];
        }
        self.fac.solve_rt(&ws.rhs, &mut ws.w);
        let (z, u) = if refined {
            (&mut ws.z_ref, &mut ws.u_ref)
        } else {
            (&mut ws.z, &mut ws.u)
        };
        z.copy_from_slice(&self.z0);
        self.fac.add_j1_times(&ws.w, z);
        self.fac.solve_r(&ws.w, u);
        if any_non_finite(z) || any_non_finite(&u[..q]) {
            return Err(QpStatus::Numerical);
        }
        Ok(())
    }

    /// One step of iterative refinement of `(z_ref, u_ref)` on the active set.
    ///
    /// `z = z0 + J1 w` cancels when the unconstrained minimiser is far from the
    /// optimum (a tiny curvature under a large linear cost, as on the fixed binaries of
    /// a branch-and-bound node): the result carries an absolute error of order
    /// `eps |z0|`. The residuals of the KKT system at the computed point,
    /// `r_d = H z + g - N u` and `r_p = b_W - N' z`, are small numbers computed from
    /// `O(|z|)` quantities, and the correction solves the same system with the same
    /// factorisation (`N = H J1 R`, `J' H J = I`):
    ///
    /// ```text
    /// a = R^{-T} r_p,   dz = J1 a - J2 J2' r_d,   du = R^{-1} (a + J1' r_d).
    /// ```
    fn correct_eqp(&mut self, b: &[f64]) -> Phase {
        let (n, q) = (self.n, self.fac.q());
        let ws = &mut self.ws;
        // r_d into zstep, r_p into rhs.
        for i in 0..n {
            ws.zstep[i] = dot(&self.h[i * n..(i + 1) * n], &ws.z_ref) + self.g[i];
        }
        for k in 0..q {
            let row = ws.active[k];
            self.rows.add_scaled(row, -ws.u_ref[k], &mut ws.zstep);
            ws.rhs[k] = b[row] - self.rows.dot(row, &ws.z_ref);
        }
        self.fac.jt_times(&ws.zstep, &mut ws.d);
        self.fac.solve_rt(&ws.rhs, &mut ws.w);
        for k in 0..q {
            ws.rhs[k] = ws.w[k] + ws.d[k];
        }
        self.fac.solve_r(&ws.rhs, &mut ws.rdir);
        self.fac.primal_direction(&ws.d, &mut ws.zstep);
        for (zi, si) in ws.z_ref.iter_mut().zip(&ws.zstep) {
            *zi -= si;
        }
        self.fac.add_j1_times(&ws.w, &mut ws.z_ref);
        for k in 0..q {
            ws.u_ref[k] += ws.rdir[k];
        }
        if any_non_finite(&ws.z_ref) || any_non_finite(&ws.u_ref[..q]) {
            return Err(QpStatus::Numerical);
        }
        Ok(())
    }

    /// Position of the active inequality with the most negative scaled multiplier, if
    /// one is negative beyond the tolerance.
    fn most_negative_multiplier(&self, u: &[f64]) -> Option<usize> {
        let q = self.fac.q();
        let active = &self.ws.active;
        let scale = (0..q)
            .map(|k| u[k].abs() * self.rows.norm(active[k]))
            .fold(1.0_f64, f64::max);
        let mut best = -TOL_NEGATIVE * scale;
        let mut pick = None;
        for k in 0..q {
            if active[k] < self.n_eq {
                continue;
            }
            let v = u[k] * self.rows.norm(active[k]);
            if v < best {
                best = v;
                pick = Some(k);
            }
        }
        pick
    }

    /// Clamps the inequality multipliers of `u` (or `u_ref`) at zero.
    fn clamp_multipliers(&mut self, refined: bool) {
        let q = self.fac.q();
        let ws = &mut self.ws;
        let u = if refined { &mut ws.u_ref } else { &mut ws.u };
        for k in 0..q {
            if ws.active[k] >= self.n_eq && u[k] < 0.0 {
                u[k] = 0.0;
            }
        }
    }

    /// At optimality: recomputes `z` and `u` from the final factorisation, improves them
    /// by one step of iterative refinement, and keeps them if they are still primal
    /// feasible (within the tolerance) and dual feasible.
    pub(crate) fn refine(&mut self, b: &[f64]) {
        if self.eqp(b, true).is_err() {
            return;
        }
        let z_max = self.ws.z_ref.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        if self.z0_max > CANCELLATION * z_max && self.correct_eqp(b).is_err() {
            return;
        }
        if self.most_negative_multiplier(&self.ws.u_ref).is_some() {
            return;
        }
        let ws = &mut self.ws;
        self.rows
            .residuals(&ws.z_ref, b, &mut ws.res, &mut ws.scratch);
        for i in self.n_eq..self.m {
            // (An implied row's threshold is infinite: it counts as satisfied.)
            if !ws.is_active[i] && ws.res[i] < -ws.thr[i] {
                return;
            }
        }
        self.clamp_multipliers(true);
        let q = self.fac.q();
        let ws = &mut self.ws;
        ws.z.copy_from_slice(&ws.z_ref);
        ws.u[..q].copy_from_slice(&ws.u_ref[..q]);
    }
}

/// Makes `rows` (in factorisation order) the active set of a restored factorisation.
fn set_active(active: &mut Vec<usize>, is_active: &mut [bool], rows: &[usize]) {
    is_active.fill(false);
    active.clear();
    active.extend_from_slice(rows);
    for &i in rows {
        is_active[i] = true;
    }
}
