//! The numbers of the step problem (formulation section 1).
//!
//! Every constant the solver uses is a field here, so that a scenario can change any of
//! them and an instance file states all of them. Step instances must spell every field
//! (an instance is a complete, self-describing problem); scenario configs fill in the
//! spec's defaults through [`StepParams::paper_defaults`].

use serde::{Deserialize, Serialize};

use crate::limits::{
    show, MAX_ACCELERATION, MAX_DISTANCE, MAX_JERK, MAX_SPEED, MAX_TIME_GAP, MAX_TS, MAX_WEIGHT,
    MIN_LN_P_HAT,
};
use crate::step::FieldError;

/// Parameters of one vehicle's step problem, as in `interfaces.md` (`params`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepParams {
    /// Prediction horizon N (steps).
    pub horizon: usize,
    /// Sampling time ts (s).
    pub ts: f64,
    /// Time gap tau of the spacing policy (s).
    pub tau: f64,
    /// Drive-line constant f (1/s).
    pub f: f64,
    /// Standstill distance d_s (m).
    pub d_standstill: f64,
    /// Emergency margin d_min (m): emergency when Dd + d_min <= 0.
    pub d_min: f64,
    /// Speed below which emergency braking is not enforced (m/s).
    pub v_low: f64,
    /// Road speed limit (m/s).
    pub v_max: f64,
    /// Lower acceleration bound (m/s^2).
    pub a_min: f64,
    /// Upper acceleration bound (m/s^2).
    pub a_max: f64,
    /// Lower input bound (m/s^2).
    pub u_min: f64,
    /// Upper input bound (m/s^2).
    pub u_max: f64,
    /// Comfort bound on (u(k) - u(k-1)) / ts, lower side (m/s^3); `None` means `u_min`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jerk_min: Option<f64>,
    /// Comfort bound on (u(k) - u(k-1)) / ts, upper side (m/s^3); `None` means `u_max`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jerk_max: Option<f64>,
    /// Diagonal of the state weight Q over (Dd, Dv, a).
    pub q_diag: [f64; 3],
    /// Weight q of the probability term.
    pub q_prob: f64,
    /// Natural log of the chance bound p_hat.
    pub ln_p_hat: f64,
    /// Strictness epsilon of the iff constraints.
    pub eps: f64,
}

impl StepParams {
    /// The spec's defaults (formulation section 1) for a follower with time gap `tau`.
    pub fn paper_defaults(tau: f64) -> Self {
        let horizon = 7;
        Self {
            horizon,
            ts: 0.1,
            tau,
            f: 10.0,
            d_standstill: 2.0,
            d_min: 1.0,
            v_low: 1.0,
            v_max: 35.0,
            a_min: -4.0,
            a_max: 3.0,
            u_min: -4.0,
            u_max: 3.0,
            jerk_min: Some(-4.0),
            jerk_max: Some(3.0),
            q_diag: [1.0, 4.0, 1.0],
            q_prob: 10.0,
            ln_p_hat: horizon as f64 * 0.01f64.ln(),
            eps: 1e-5,
        }
    }

    /// Lower comfort bound on (u(k) - u(k-1)) / ts.
    pub fn jerk_min(&self) -> f64 {
        self.jerk_min.unwrap_or(self.u_min)
    }

    /// Upper comfort bound on (u(k) - u(k-1)) / ts.
    pub fn jerk_max(&self) -> f64 {
        self.jerk_max.unwrap_or(self.u_max)
    }

    /// The big-M that relaxes the rate constraint: u_max - u_min.
    pub fn u_span(&self) -> f64 {
        self.u_max - self.u_min
    }

    /// Checks every field against its physical range ([`limits`](crate::limits));
    /// `prefix` is prepended to field names in the error (`params.`).
    pub fn validate(&self, prefix: &str) -> Result<(), FieldError> {
        let field = |name: &str| format!("{prefix}{name}");
        let check = |ok: bool, name: &str, what: &str| {
            if ok {
                Ok(())
            } else {
                Err(FieldError::new(field(name), what))
            }
        };
        check(
            (1..=MAX_HORIZON).contains(&self.horizon),
            "horizon",
            &format!("must be between 1 and {MAX_HORIZON}"),
        )?;
        for (name, x, range) in self.ranges() {
            check(x.is_finite(), name, "must be a finite number")?;
            check(range.contains(x), name, &range.describe())?;
        }
        for (j, q) in self.q_diag.iter().enumerate() {
            let name = format!("q_diag[{j}]");
            let range = Range::closed(0.0, MAX_WEIGHT);
            check(q.is_finite(), &name, "must be a finite number")?;
            check(range.contains(*q), &name, &range.describe())?;
        }
        check(self.v_max > self.v_low, "v_max", "must be > v_low")?;
        check(self.a_max > self.a_min, "a_max", "must be > a_min")?;
        check(self.u_max > self.u_min, "u_max", "must be > u_min")?;
        Ok(())
    }

    /// Every scalar field with its value and physical range, in declaration order.
    fn ranges(&self) -> [(&'static str, f64, Range); 16] {
        let closed = Range::closed;
        [
            ("ts", self.ts, Range::above(0.0, MAX_TS)),
            ("tau", self.tau, closed(0.0, MAX_TIME_GAP)),
            // ts f <= 1 within the config's tolerance: beyond it the drive line overshoots.
            ("f", self.f, Range::above(0.0, (1.0 + 1e-9) / self.ts)),
            ("d_standstill", self.d_standstill, closed(0.0, MAX_DISTANCE)),
            ("d_min", self.d_min, closed(0.0, MAX_DISTANCE)),
            ("v_low", self.v_low, closed(0.0, MAX_SPEED)),
            ("v_max", self.v_max, Range::above(0.0, MAX_SPEED)),
            ("a_min", self.a_min, closed(-MAX_ACCELERATION, 0.0)),
            ("a_max", self.a_max, closed(0.0, MAX_ACCELERATION)),
            ("u_min", self.u_min, closed(-MAX_ACCELERATION, 0.0)),
            ("u_max", self.u_max, closed(0.0, MAX_ACCELERATION)),
            ("jerk_min", self.jerk_min(), closed(-MAX_JERK, 0.0)),
            ("jerk_max", self.jerk_max(), closed(0.0, MAX_JERK)),
            ("q_prob", self.q_prob, closed(0.0, MAX_WEIGHT)),
            ("ln_p_hat", self.ln_p_hat, closed(MIN_LN_P_HAT, 0.0)),
            ("eps", self.eps, Range::open(0.0, 1.0)),
        ]
    }
}

/// A range of a scalar field: `[lo, hi]`, `(lo, hi]` or `(lo, hi)`.
#[derive(Clone, Copy, Debug)]
struct Range {
    lo: f64,
    hi: f64,
    lo_open: bool,
    hi_open: bool,
}

impl Range {
    fn closed(lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            lo_open: false,
            hi_open: false,
        }
    }

    fn above(lo: f64, hi: f64) -> Self {
        Self {
            lo_open: true,
            ..Self::closed(lo, hi)
        }
    }

    fn open(lo: f64, hi: f64) -> Self {
        Self {
            hi_open: true,
            ..Self::above(lo, hi)
        }
    }

    fn contains(&self, x: f64) -> bool {
        let above = if self.lo_open {
            x > self.lo
        } else {
            x >= self.lo
        };
        let below = if self.hi_open {
            x < self.hi
        } else {
            x <= self.hi
        };
        above && below
    }

    /// `must be in (0, 10]`.
    fn describe(&self) -> String {
        format!(
            "must be in {}{}, {}{}",
            if self.lo_open { "(" } else { "[" },
            show(self.lo),
            show(self.hi),
            if self.hi_open { ")" } else { "]" },
        )
    }
}

/// The largest horizon accepted (the wire packets carry at most this many values).
pub const MAX_HORIZON: usize = 32;
