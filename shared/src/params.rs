//! The numbers of the step problem (formulation section 1).
//!
//! Every constant the solver uses is a field here, so that a scenario can change any of
//! them and an instance file states all of them. Step instances must spell every field
//! (an instance is a complete, self-describing problem); scenario configs fill in the
//! spec's defaults through [`StepParams::paper_defaults`].

use serde::{Deserialize, Serialize};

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

    /// Checks every field; `prefix` is prepended to field names in the error (`params.`).
    pub fn validate(&self, prefix: &str) -> Result<(), FieldError> {
        let field = |name: &str| format!("{prefix}{name}");
        let finite = |name: &str, x: f64| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(FieldError::new(field(name), "must be a finite number"))
            }
        };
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
        for (name, x) in [
            ("ts", self.ts),
            ("tau", self.tau),
            ("f", self.f),
            ("d_standstill", self.d_standstill),
            ("d_min", self.d_min),
            ("v_low", self.v_low),
            ("v_max", self.v_max),
            ("a_min", self.a_min),
            ("a_max", self.a_max),
            ("u_min", self.u_min),
            ("u_max", self.u_max),
            ("jerk_min", self.jerk_min()),
            ("jerk_max", self.jerk_max()),
            ("q_prob", self.q_prob),
            ("ln_p_hat", self.ln_p_hat),
            ("eps", self.eps),
        ] {
            finite(name, x)?;
        }
        for (j, q) in self.q_diag.iter().enumerate() {
            finite(&format!("q_diag[{j}]"), *q)?;
            check(*q >= 0.0, &format!("q_diag[{j}]"), "must be >= 0")?;
        }
        check(self.ts > 0.0, "ts", "must be > 0")?;
        check(self.tau >= 0.0, "tau", "must be >= 0")?;
        check(self.f > 0.0, "f", "must be > 0")?;
        check(self.d_standstill >= 0.0, "d_standstill", "must be >= 0")?;
        check(self.d_min >= 0.0, "d_min", "must be >= 0")?;
        check(self.v_low >= 0.0, "v_low", "must be >= 0")?;
        check(self.v_max > self.v_low, "v_max", "must be > v_low")?;
        check(self.a_max > self.a_min, "a_max", "must be > a_min")?;
        check(self.u_max > self.u_min, "u_max", "must be > u_min")?;
        check(self.jerk_min() <= 0.0, "jerk_min", "must be <= 0")?;
        check(self.jerk_max() >= 0.0, "jerk_max", "must be >= 0")?;
        check(self.q_prob >= 0.0, "q_prob", "must be >= 0")?;
        check(
            self.ln_p_hat <= 0.0,
            "ln_p_hat",
            "must be <= 0 (a log-probability)",
        )?;
        check(self.eps > 0.0 && self.eps < 1.0, "eps", "must be in (0, 1)")?;
        Ok(())
    }
}

/// The largest horizon accepted (the wire packets carry at most this many values).
pub const MAX_HORIZON: usize = 32;
