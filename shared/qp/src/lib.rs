//! A dense dual active-set QP solver (Goldfarb–Idnani) with warm start.
//!
//! Solves
//!
//! ```text
//! minimise 0.5 z'Hz + g'z   subject to   a_i'z  = b_i   (i < n_eq)
//!                                        a_i'z >= b_i   (n_eq <= i < m)
//! ```
//!
//! for a symmetric positive definite `H`, small and dense (`n` up to about 80, `m` up to
//! about 400). It is built as the node solver of a branch and bound: `H`, `g` and `A` are
//! fixed when the [`ActiveSetSolver`] is made (the Cholesky factor of `H` is computed
//! once), every [`ActiveSetSolver::solve`] brings its own right-hand side `b`, and a node
//! is warm-started from its parent's optimal active set.
//!
//! # Method
//!
//! The dual method of Goldfarb and Idnani starts from the unconstrained minimiser
//! `-H^{-1} g` (or, warm, from the minimiser on a given set of active rows) and adds
//! violated constraints one at a time. The active normals `N` are kept in the factored
//! form `L^{-1} N = Q [R; 0]`, `J = L^{-T} Q` (`H = L L'`); `factor.rs` holds them and
//! their Givens-rotation updates. For the chosen violated row `p` with normal `a`,
//! `d = J'a` gives
//!
//! - the primal direction `s = J2 d2` (it keeps every active row tight and raises
//!   `a'z` at the rate `|d2|^2`),
//! - the dual direction `r = R^{-1} d1` (how the active multipliers must fall while the
//!   multiplier of `p` grows).
//!
//! The step is the shorter of the full step `t2 = -(a'z - b_p) / |d2|^2`, which makes `p`
//! tight (then `p` joins the active set), and the partial step `t1 = min u_k / r_k` over
//! active inequalities with `r_k > 0`, at which an active inequality's multiplier reaches
//! zero (then it leaves the active set and the same `p` is tried again). If `d2`
//! vanishes, `a = N r` is a combination of the active normals, and on every point
//! where the active rows are tight `a'z = r'b_W`: the row is decided by the gap
//! `b_p - r'b_W`, from the right-hand sides, never by its residual at the iterate
//! (see below). Within the row's tolerance the row is *implied* and set aside (not a
//! step). Beyond it, only the dual step `t1` is taken, and if no active inequality can
//! be dropped the problem is infeasible: `a = N r` with `r_k <= 0` on every active
//! inequality and `b_p > r'b_W` is a Farkas certificate (every feasible `z` has
//! `a'z <= r'b_W < b_p`).
//!
//! # Invariants
//!
//! - The iterate is always **dual feasible**: `H z + g = N u` with `u_k >= 0` on the
//!   active inequalities, and every active row is tight. Its objective is therefore a
//!   lower bound on the optimum (weak duality), and it never decreases from one step to
//!   the next. This is what makes the early cut-off valid: once the iterate's objective
//!   reaches [`QpOptions::cutoff`], the QP's optimum cannot be below it, so the solve
//!   stops with [`QpStatus::Cutoff`] and reports that objective as a lower bound.
//! - `J' H J = I`, `J1 R = L^{-T} L^{-1} N`, updated by Givens rotations only
//!   (orthogonal, hence stable); every update is `O(n^2)`.
//! - Equality rows are added first and never dropped; their multipliers are free.
//!
//! # Degeneracy and tolerances
//!
//! - The violated row is the most violated one with the violation divided by the row's
//!   norm (`(a_i'z - b_i) / |a_i|`); it counts as violated below
//!   `-tol * max(1, |b_i| / |a_i|)` with `tol = feasibility_tolerance`; ties go to the
//!   lowest index. Active rows are never added again.
//! - A row is linearly dependent on the active ones when `|d2| <= 1e-10 |d|` (both in the
//!   `H^{-1}` metric, so the test is invariant to the row's scale).
//! - A violated dependent row `a_p = N r` is implied when `b_p - r'b_W` is at most its
//!   violation threshold (plus the rounding of the sum). The iterate is tight on the
//!   active rows only up to the rounding its steps accumulated, which reaches
//!   `eps |z0|` and more when the unconstrained minimiser is far away (a tiny
//!   curvature under a large linear cost, like the fixed binaries of a
//!   branch-and-bound node): its residual on a dependent row is that drift, which
//!   neither shows a violation nor certifies infeasibility. Fixed binaries make such
//!   rows common (the two opposite bound rows of a fixed variable, one-hot equalities
//!   over fixed binaries, the conjunction rows of fixed binaries, all tight at the
//!   optimum). An implied row is left out of the violation search until the next drop
//!   (adding rows keeps it implied); setting it aside is not counted as a step. Taking
//!   it in exchange for an active row instead (a dual step of arbitrary length,
//!   between rows that hold together) is pointless and ruins the accuracy of such
//!   nodes.
//! - A dual ratio `u_k / r_k` is considered only when `r_k |a_k| > 1e-12 |a_p|`; the
//!   multipliers of active inequalities are clamped at zero after every dual update.
//! - A redundant equality `a_i = N r` (dependent on earlier equalities) is skipped when
//!   consistent, `|b_i - r'b_W|` within its threshold (decided from the right-hand
//!   sides as above), and makes the problem [`QpStatus::Infeasible`] otherwise. A zero
//!   row is checked against its right-hand side once.
//! - Zero-length steps (degenerate vertices) are allowed; cycling, which Goldfarb–Idnani
//!   does not rule out, is caught by [`QpOptions::max_iterations`].
//! - At optimality `z` and the multipliers are recomputed from the final factorisation
//!   (`z = z0 + J1 R^{-T}(b_W - N'z0)`, `u = R^{-1} R^{-T}(b_W - N'z0)`), which removes
//!   the drift accumulated by the steps, then, when `|z0|_inf > 100 |z|_inf`, improved
//!   by one step of iterative refinement on the KKT residuals (the formula cancels
//!   `|z0|` down to `|z|`, so alone it is only accurate to `eps |z0|`); the refined point is kept only if it is
//!   still primal and dual feasible (implied rows count as satisfied).
//!
//! # Warm start
//!
//! A warm set is factorised row by row (equalities first, then the given rows in order,
//! skipping dependent ones), the minimiser on that set is computed directly, and the
//! inequality with the most negative scaled multiplier is dropped until all are
//! non-negative. The result is a dual-feasible start, from which the ordinary iteration
//! continues. See `warm.rs`.
//!
//! Factorising a nearly full active set from scratch costs as much as a dozen
//! iterations, so the solver saves work across calls, but only where the saved state is
//! *exactly* what the fresh computation would give:
//!
//! - the current factorisation is reused when it was only ever grown since its reset
//!   (no drops) and its rows are a prefix of the new start's rows (a node whose parent
//!   was solved without drops starts for free);
//! - the factorisations of the last few warm starts are saved before their drops, and
//!   the longest one whose rows are a prefix of the new start's rows is copied (the
//!   pending siblings of a depth-first search start from those).
//!
//! Either way the remaining rows are processed as a fresh build would, so a solve's
//! result (every bit of it) depends on `(problem, b, warm, options)` only, never on
//! the calls before it. The tests check this against new solvers.
//!
//! A parent solved *with* drops leaves a factorisation that no row-by-row build
//! reproduces, so its children would refactorise its whole active set (about a fifth of
//! a step solve's work). [`ActiveSetSolver::solve_from`] starts instead from the
//! [`WarmState`] an optimal solve ended with (its active set and factorisation, copied):
//! the same result up to rounding, at the price of the purity above — the result then
//! depends on how the state was reached (deterministically: the same calls give the
//! same bits). The branch and bound's node engine uses it; `solve` keeps its contract.
//!
//! # Performance notes
//!
//! Rows with one non-zero (simple bounds) and other sparse rows have their own paths;
//! the residuals of the dense rows are computed from a transposed copy (sums of scaled
//! columns, no horizontal reductions); `J` keeps, per column, the last row that can be
//! non-zero (`J0 = L^{-T}` is triangular and fills in slowly), so the first
//! rotations after a reset are short. The hot loops are compiled twice, for the
//! baseline x86-64 and with AVX, and chosen at run time; both versions perform the same
//! IEEE operations in the same order, so the results are bit-identical (`simd.rs`).
//! Nothing is allocated inside the iteration; a solve allocates only its result.
//!
//! # References
//!
//! - D. Goldfarb, A. Idnani, *A numerically stable dual method for solving strictly
//!   convex quadratic programs*, Mathematical Programming 27 (1983) 1–33.
//! - M. J. D. Powell, *On the quadratic programming algorithm of Goldfarb and Idnani*,
//!   Mathematical Programming Study 25 (1985) 46–61 (implementation notes, the
//!   factored form and its updates).
//! - R. A. Bartlett, L. T. Biegler, *QPSchur: a dual, active-set, Schur-complement
//!   method for large-scale and structured convex quadratic programming*, Optimization
//!   and Engineering 7 (2006) 5–32.
//!
//! The crate knows nothing of platoons: a problem is matrices and vectors, and it depends
//! on no other crate of the workspace (`platoon-shared` re-exports it as `qp`).

#![deny(missing_docs)]

// factor.rs: Cholesky of H, the (J, R) factorisation and its Givens updates.
// rows.rs: the constraint rows (dense, sparse, simple bounds), residuals, J'a.
// simd.rs: run-time AVX dispatch with bit-identical results.
// solver.rs: the solver object and the Goldfarb–Idnani iteration.
// warm.rs: cold and warm starts, saved factorisations, the final refinement.
mod factor;
mod rows;
mod simd;
mod solver;
mod warm;

pub use simd::detect_cpu_features;
pub use solver::{ActiveSetSolver, WarmState};

/// A strictly convex QP: minimise `0.5 z'Hz + g'z` subject to `a_i'z = b_i` for
/// `i < n_eq` and `a_i'z >= b_i` for `n_eq <= i < m` (the right-hand side `b` is given
/// per solve).
#[derive(Clone, Debug, PartialEq)]
pub struct QpProblem {
    /// Number of variables.
    pub n: usize,
    /// The Hessian, `n×n` row-major, symmetric positive definite (only its symmetric
    /// part `(H + H')/2` is used, which defines the same objective).
    pub h: Vec<f64>,
    /// The linear term, length `n`.
    pub g: Vec<f64>,
    /// The constraint rows, `m×n` row-major.
    pub a: Vec<f64>,
    /// Number of rows.
    pub m: usize,
    /// The first `n_eq` rows are equalities, the rest `>=` inequalities.
    pub n_eq: usize,
}

/// Why an [`ActiveSetSolver`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpSetupError {
    /// `n == 0`, or a length does not match `n`, `m` (`h: n*n`, `g: n`, `a: m*n`), or
    /// `n_eq > m`.
    #[error("QP dimensions do not match")]
    Dimensions,
    /// `H` is not (numerically) positive definite.
    #[error("QP Hessian is not positive definite")]
    NotPositiveDefinite,
    /// `H`, `g` or `A` holds a NaN or an infinity.
    #[error("QP data holds a non-finite number")]
    NonFinite,
}

/// Options of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QpOptions {
    /// A row counts as violated when `(a_i'z - b_i) / |a_i| < -tol * max(1, |b_i|/|a_i|)`.
    /// Negative or non-finite values mean the default `1e-10`.
    pub feasibility_tolerance: f64,
    /// Maximum number of steps (adds, drops and warm-start drops together) before
    /// [`QpStatus::IterationLimit`]. Setting an implied row aside is not a step.
    pub max_iterations: usize,
    /// Stop with [`QpStatus::Cutoff`] as soon as the (dual-feasible) iterate's objective
    /// reaches this value; `+inf` (the default) or NaN never cuts off.
    pub cutoff: f64,
}

impl QpOptions {
    /// The defaults for a problem with `n` variables and `m` rows: tolerance `1e-10`,
    /// `10 (n + m)` iterations, no cut-off.
    pub fn for_size(n: usize, m: usize) -> Self {
        Self {
            feasibility_tolerance: 1e-10,
            max_iterations: n.saturating_add(m).max(1).saturating_mul(10),
            cutoff: f64::INFINITY,
        }
    }
}

impl Default for QpOptions {
    /// [`QpOptions::for_size`] of the largest intended problem (`n = 80`, `m = 400`).
    fn default() -> Self {
        Self::for_size(80, 400)
    }
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// `z` is optimal (primal feasible within the tolerance, dual feasible).
    Optimal,
    /// No feasible point: a violated row is a non-positive combination of the active
    /// rows whose right-hand sides it exceeds beyond its tolerance (or an equality is
    /// inconsistent, or a zero row has a positive right-hand side).
    Infeasible,
    /// The dual-feasible iterate's objective reached [`QpOptions::cutoff`] before
    /// optimality; `objective` is a lower bound on the optimum (or the QP is infeasible).
    Cutoff,
    /// [`QpOptions::max_iterations`] steps were taken.
    IterationLimit,
    /// A NaN or an infinity appeared (including in `b`, or `b` of the wrong length).
    Numerical,
}

/// The result of [`ActiveSetSolver::solve`]. For statuses other than
/// [`QpStatus::Optimal`] the fields describe the last dual-feasible iterate.
#[derive(Clone, Debug, PartialEq)]
pub struct QpSolution {
    /// How the solve ended.
    pub status: QpStatus,
    /// The iterate (the minimiser when `Optimal`), length `n`.
    pub z: Vec<f64>,
    /// `0.5 z'Hz + g'z` at `z` (a lower bound on the optimum when `Cutoff`).
    pub objective: f64,
    /// Active row indices, equalities first, in factorisation order (redundant
    /// equalities that were skipped are not listed). Pass it as the warm set of a child.
    pub active: Vec<usize>,
    /// One multiplier per entry of `active`: `H z + g = sum_k multipliers[k] a_{active[k]}`
    /// (non-negative for inequalities).
    pub multipliers: Vec<f64>,
    /// Steps taken (adds, drops, warm-start drops).
    pub iterations: usize,
    /// Whether a warm set was given and accepted (not ignored as malformed).
    pub warm_start_used: bool,
}
