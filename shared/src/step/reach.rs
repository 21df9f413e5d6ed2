//! Interval reachability over the horizon: the presolve of the step problem.
//!
//! Every state of the horizon is an affine function of the inputs u(0..N-1) and of the
//! uncertainty levels chosen at each step. Bounding that function over the box of inputs
//! and levels gives an interval per state and step that contains every feasible
//! trajectory. The intervals are then intersected with the state bounds of the problem
//! (a feasible point satisfies them anyway). Two things come out of it:
//!
//! - big-M values for the iff rows of the emergency logic, tight per instance and step
//!   (any valid bound gives the same optimum; tighter ones make relaxations stronger);
//! - binaries whose condition is already decided on the whole reachable interval, which
//!   are fixed instead of branched on.
//!
//! The affine form is exact for the box (no interval-arithmetic blow-up), so the bounds
//! are the tightest possible ones that ignore the coupling constraints.

use super::check::FEASIBILITY_TOLERANCE;
use super::StepInstance;

/// A closed interval [lo, hi].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// The interval [lo, hi].
    pub fn new(lo: f64, hi: f64) -> Self {
        Self { lo, hi }
    }

    /// Intersection with [lo, hi] (may come out empty: lo > hi).
    pub fn clamp_to(self, lo: f64, hi: f64) -> Self {
        Self::new(self.lo.max(lo), self.hi.min(hi))
    }

    /// Whether no point lies inside.
    pub fn is_empty(&self) -> bool {
        self.lo > self.hi
    }
}

/// How a binary of the emergency logic enters the problem after presolve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// Still a decision variable.
    Free,
    /// Decided on the whole reachable set.
    Fixed(bool),
}

/// The big-M policy of the iff rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BigM {
    /// Bounds from reachability, with decided binaries fixed (the default).
    Tight,
    /// The same constant magnitude for every row and no fixing: a reference that is valid
    /// as long as the constant exceeds every reachable |Dd + d_min| and |v - v_low|.
    Loose(f64),
}

/// Reachable intervals per step k = 0..N of the four states.
#[derive(Clone, Debug, PartialEq)]
pub struct Reach {
    /// Spacing error Dd(k).
    pub dd: Vec<Interval>,
    /// Relative speed Dv(k).
    pub dv: Vec<Interval>,
    /// Own acceleration a(k).
    pub a: Vec<Interval>,
    /// Own speed v(k).
    pub v: Vec<Interval>,
    /// Range of the first input once step-0 mode and rate bound are applied.
    pub u0: Interval,
}

impl Reach {
    /// Whether some state interval (or the first input's range) is empty: the instance is
    /// then infeasible, whatever the binaries.
    pub fn is_empty(&self) -> bool {
        self.u0.is_empty()
            || [&self.dd, &self.dv, &self.a, &self.v]
                .iter()
                .any(|s| s.iter().any(Interval::is_empty))
    }
}

/// An affine function c + sum_j gu[j] u(j) + sum_j gn[j] n(j) of the inputs and levels.
#[derive(Clone)]
struct Affine {
    c: f64,
    gu: Vec<f64>,
    gn: Vec<f64>,
}

impl Affine {
    fn constant(c: f64, n: usize) -> Self {
        Self {
            c,
            gu: vec![0.0; n],
            gn: vec![0.0; n],
        }
    }

    /// self = self + s * other (in place: the recursion allocates nothing per step)
    fn add_scaled(&mut self, s: f64, other: &Affine) {
        self.c += s * other.c;
        for (a, b) in self.gu.iter_mut().zip(&other.gu) {
            *a += s * b;
        }
        for (a, b) in self.gn.iter_mut().zip(&other.gn) {
            *a += s * b;
        }
    }

    /// self = 0 + s * self
    fn scale(&mut self, s: f64) {
        self.c = 0.0 + s * self.c;
        for a in &mut self.gu {
            *a = 0.0 + s * *a;
        }
        for a in &mut self.gn {
            *a = 0.0 + s * *a;
        }
    }

    fn range(&self, u: &[Interval], n: &[Interval]) -> Interval {
        let (mut lo, mut hi) = (self.c, self.c);
        // `g lo <= g hi` for g >= 0 and the other way round for g < 0 (rounding keeps
        // that order), so the smaller product is the end that bounds from below: a
        // select instead of a branch on the sign, which follows no pattern.
        let mut add = |g: f64, r: &Interval| {
            let (at_lo, at_hi) = (g * r.lo, g * r.hi);
            lo += at_lo.min(at_hi);
            hi += at_lo.max(at_hi);
        };
        // The inputs' terms, then the levels' (two loops: a chained iterator checks
        // which half it is in at every step).
        for (&g, r) in self.gu.iter().zip(u) {
            add(g, r);
        }
        for (&g, r) in self.gn.iter().zip(n) {
            add(g, r);
        }
        Interval::new(lo, hi)
    }
}

/// Reachable intervals of the instance's states, intersected with the state bounds.
pub fn reach(inst: &StepInstance) -> Reach {
    let p = &inst.params;
    let n = p.horizon;
    let (_, _, xi_big_e0) = inst.measured_modes();
    // Input ranges: the box, narrowed at k = 0 by what is already known there.
    let mut u0 = Interval::new(p.u_min, p.u_max);
    if xi_big_e0 {
        u0 = u0.clamp_to(p.u_min, p.u_min);
    }
    if !xi_big_e0 && inst.xi_e_prev == 0 {
        u0 = u0.clamp_to(
            inst.u_prev + p.ts * p.jerk_min(),
            inst.u_prev + p.ts * p.jerk_max(),
        );
    }
    let mut u = vec![Interval::new(p.u_min, p.u_max); n];
    u[0] = u0;
    let noise: Vec<Interval> = inst
        .levels
        .iter()
        .map(|l| {
            let lo = l.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            Interval::new(lo, hi)
        })
        .collect();

    let mut dd = Affine::constant(inst.x0[0], n);
    let mut dv = Affine::constant(inst.x0[1], n);
    let mut a = Affine::constant(inst.x0[2], n);
    let mut v = Affine::constant(inst.v0, n);
    let point = |x: f64| Interval::new(x, x);
    let first = |x: f64| super::trajectory(point(x), n);
    let mut out = Reach {
        dd: first(inst.x0[0]),
        dv: first(inst.x0[1]),
        a: first(inst.x0[2]),
        v: first(inst.v0),
        u0,
    };
    for k in 0..n {
        // Every update reads the step-k values of the others: a, which all of them
        // read, is updated last.
        dd.add_scaled(p.ts, &dv);
        dd.add_scaled(-p.tau * p.ts, &a);
        v.add_scaled(p.ts, &a);
        dv.add_scaled(-p.ts, &a);
        dv.c += p.ts * inst.pred_accel[k];
        dv.gn[k] += 1.0;
        a.scale(1.0 - p.ts * p.f);
        a.gu[k] += p.ts * p.f;
        out.dd.push(dd.range(&u, &noise));
        out.dv.push(dv.range(&u, &noise));
        out.a.push(a.range(&u, &noise).clamp_to(p.a_min, p.a_max));
        out.v.push(v.range(&u, &noise).clamp_to(0.0, p.v_max));
    }
    out
}

/// Big-M bounds and presolve decisions of the emergency logic at steps 1..N-1.
#[derive(Clone, Debug, PartialEq)]
pub struct LogicBounds {
    /// Lower/upper bound of Dd(k) + d_min, index k (entry 0 unused).
    pub gap_margin: Vec<Interval>,
    /// Lower/upper bound of v(k) - v_low, index k (entry 0 unused).
    pub speed_margin: Vec<Interval>,
    /// Decision on xi_e(k).
    pub xi_e: Vec<Decision>,
    /// Decision on xi_v(k).
    pub xi_v: Vec<Decision>,
    /// Some step is contradictory on its own: infeasible whatever the binaries.
    pub contradiction: bool,
}

/// Derives the big-M bounds and fixed binaries for steps k = 1..N-1 under `policy`.
pub fn logic_bounds(inst: &StepInstance, reach: &Reach, policy: BigM) -> LogicBounds {
    let p = &inst.params;
    let n = p.horizon;
    let mut out = LogicBounds {
        gap_margin: Vec::with_capacity(n),
        speed_margin: Vec::with_capacity(n),
        xi_e: vec![Decision::Free; n],
        xi_v: vec![Decision::Free; n],
        contradiction: false,
    };
    for k in 0..n {
        match policy {
            BigM::Loose(m) => {
                out.gap_margin.push(Interval::new(-m, m));
                out.speed_margin.push(Interval::new(-m, m));
            }
            BigM::Tight => {
                let g = reach.dd[k];
                let s = reach.v[k];
                let g = Interval::new(g.lo + p.d_min, g.hi + p.d_min);
                let s = Interval::new(s.lo - p.v_low, s.hi - p.v_low);
                out.gap_margin.push(g);
                out.speed_margin.push(s);
                if k == 0 {
                    continue;
                }
                // xi_e = 1 needs g <= 0, xi_e = 0 needs g >= eps, each up to the
                // feasibility tolerance: a margin decided by the measurement alone can
                // land a rounding error inside the epsilon band in a closed loop.
                let tol = FEASIBILITY_TOLERANCE;
                out.xi_e[k] = match (g.lo > tol, g.hi < p.eps - tol) {
                    (true, true) => {
                        out.contradiction = true;
                        Decision::Free
                    }
                    (true, false) => Decision::Fixed(false),
                    (false, true) => Decision::Fixed(true),
                    (false, false) => Decision::Free,
                };
                // xi_v = 1 needs s >= eps, xi_v = 0 needs s <= 0 (same tolerance).
                out.xi_v[k] = match (s.lo > tol, s.hi < p.eps - tol) {
                    (true, true) => {
                        out.contradiction = true;
                        Decision::Free
                    }
                    (true, false) => Decision::Fixed(true),
                    (false, true) => Decision::Fixed(false),
                    (false, false) => Decision::Free,
                };
            }
        }
    }
    out
}
