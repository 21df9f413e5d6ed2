//! The range checks of a scenario config, with dotted field names.
//!
//! Deserialisation checks types; this checks meaning. Every float must be finite (TOML
//! allows `nan` and `inf`), every bound pair ordered, every probability a probability,
//! and the derived quantities usable (P >= 1, at least one tick). The checks run top
//! level first, then section by section in file order, so the first error reported is
//! the first a reader meets. Finally the derived [`StepParams`](crate::params::StepParams)
//! of the leader and the followers go through their own
//! [`validate`](crate::params::StepParams::validate), as a safety net whose field names
//! are mapped back to config paths.

use super::ScenarioConfig;
use crate::params::MAX_HORIZON;
use crate::step::FieldError;

/// The most vehicles a scenario may have (the leader included); the wire's
/// `MAX_VEHICLES` is this constant.
pub const MAX_VEHICLES: usize = 64;

/// The longest GP training window (samples): what a packet carries (the wire's
/// `MAX_WINDOW` is this constant), so that `check`, `sim` and `run` accept the same
/// windows.
pub const MAX_GP_WINDOW: usize = 16;

/// The most control ticks a run may have (10^9: about 3 years at ts = 0.1 s), so that
/// per-tick bookkeeping can never overflow.
pub const MAX_TICKS: u64 = 1_000_000_000;

/// `Err` naming `field` unless `ok`.
fn require(ok: bool, field: &str, message: impl Into<String>) -> Result<(), FieldError> {
    if ok {
        Ok(())
    } else {
        Err(FieldError::new(field, message))
    }
}

/// `Err` naming `field` unless `x` is finite and satisfies `ok`.
fn number(field: &str, x: f64, ok: bool, message: &str) -> Result<(), FieldError> {
    require(x.is_finite(), field, "must be a finite number")?;
    require(ok, field, message)
}

/// Checks an ordered pair of positive bounds `[lower, upper]` named `field`.
fn positive_bounds(field: &str, [lo, hi]: [f64; 2]) -> Result<(), FieldError> {
    number(&format!("{field}[0]"), lo, lo > 0.0, "must be > 0")?;
    number(
        &format!("{field}[1]"),
        hi,
        hi >= lo,
        "must be >= the lower bound (the first entry)",
    )
}

impl ScenarioConfig {
    /// Checks every field; the error names the field by its dotted path (`tau`,
    /// `vehicle.f`, `leader.profile[1].speed`, `gp.levels.p`). The ranges are those of
    /// `docs/config.md`.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.validate_top_level()?;
        self.validate_vehicle()?;
        self.validate_mpc()?;
        self.validate_gp()?;
        self.validate_leader()?;
        self.validate_watchdog()?;
        self.validate_runtime()?;
        for (params, q_name) in [
            (self.follower_params(), "mpc.q_follower"),
            (self.leader_params(), "mpc.q_leader"),
        ] {
            params
                .validate("")
                .map_err(|e| FieldError::new(step_field(&e.field, q_name), e.message))?;
        }
        Ok(())
    }

    fn validate_top_level(&self) -> Result<(), FieldError> {
        require(
            (1..=MAX_VEHICLES).contains(&self.vehicles),
            "vehicles",
            format!("must be between 1 and {MAX_VEHICLES} (the leader included)"),
        )?;
        number("tau", self.tau, self.tau >= 0.0, "must be >= 0")?;
        require(
            (1..=MAX_HORIZON).contains(&self.horizon),
            "horizon",
            format!("must be between 1 and {MAX_HORIZON}"),
        )?;
        number("ts", self.ts, self.ts > 0.0, "must be > 0")?;
        number(
            "duration",
            self.duration,
            self.duration > 0.0,
            "must be > 0",
        )?;
        let ticks = (self.duration / self.ts).round();
        require(
            ticks >= 1.0,
            "duration",
            "must be at least ts / 2 (round(duration / ts) >= 1 tick)",
        )?;
        require(
            ticks <= MAX_TICKS as f64,
            "duration",
            format!("must give at most {MAX_TICKS} ticks of ts"),
        )?;
        number(
            "loss",
            self.loss,
            (0.0..1.0).contains(&self.loss),
            "must be in [0, 1)",
        )?;
        number(
            "comm_period",
            self.comm_period,
            (self.comm_period / self.ts).round() >= 1.0,
            "must be >= ts / 2 (P = round(comm_period / ts) must be >= 1)",
        )?;
        number(
            "initial_speed",
            self.initial_speed,
            self.initial_speed >= 0.0 && self.initial_speed <= self.vehicle.v_max,
            "must be in [0, vehicle.v_max]",
        )
    }

    fn validate_vehicle(&self) -> Result<(), FieldError> {
        let v = &self.vehicle;
        number("vehicle.length", v.length, v.length >= 0.0, "must be >= 0")?;
        number(
            "vehicle.d_standstill",
            v.d_standstill,
            v.d_standstill >= 0.0,
            "must be >= 0",
        )?;
        number("vehicle.f", v.f, v.f > 0.0, "must be > 0")?;
        // The vehicles start with a = 0 and u_prev = 0 (formulation section 6), so 0 must
        // lie within both pairs of bounds.
        number(
            "vehicle.a_min",
            v.a_min,
            v.a_min <= 0.0,
            "must be <= 0 (vehicles start at a = 0)",
        )?;
        number(
            "vehicle.a_max",
            v.a_max,
            v.a_max >= 0.0 && v.a_max > v.a_min,
            "must be >= 0 and > vehicle.a_min",
        )?;
        number(
            "vehicle.u_min",
            v.u_min,
            v.u_min <= 0.0,
            "must be <= 0 (vehicles start at u = 0)",
        )?;
        number(
            "vehicle.u_max",
            v.u_max,
            v.u_max >= 0.0 && v.u_max > v.u_min,
            "must be >= 0 and > vehicle.u_min",
        )?;
        number(
            "vehicle.jerk_min",
            v.jerk_min,
            v.jerk_min <= 0.0,
            "must be <= 0",
        )?;
        number(
            "vehicle.jerk_max",
            v.jerk_max,
            v.jerk_max >= 0.0,
            "must be >= 0",
        )?;
        number("vehicle.v_max", v.v_max, v.v_max > 0.0, "must be > 0")
    }

    fn validate_mpc(&self) -> Result<(), FieldError> {
        let m = &self.mpc;
        number("mpc.d_min", m.d_min, m.d_min >= 0.0, "must be >= 0")?;
        number(
            "mpc.v_low",
            m.v_low,
            m.v_low >= 0.0 && m.v_low < self.vehicle.v_max,
            "must be >= 0 and < vehicle.v_max",
        )?;
        for (name, q) in [
            ("mpc.q_follower", m.q_follower),
            ("mpc.q_leader", m.q_leader),
        ] {
            for (j, x) in q.iter().enumerate() {
                number(&format!("{name}[{j}]"), *x, *x >= 0.0, "must be >= 0")?;
            }
        }
        number("mpc.q_prob", m.q_prob, m.q_prob >= 0.0, "must be >= 0")?;
        number(
            "mpc.p_hat_per_step",
            m.p_hat_per_step,
            m.p_hat_per_step > 0.0 && m.p_hat_per_step <= 1.0,
            "must be in (0, 1]",
        )?;
        number(
            "mpc.eps",
            m.eps,
            m.eps > 0.0 && m.eps < 1.0,
            "must be in (0, 1)",
        )?;
        require(m.node_budget >= 1, "mpc.node_budget", "must be >= 1")
    }

    fn validate_gp(&self) -> Result<(), FieldError> {
        let g = &self.gp;
        require(
            (1..=MAX_GP_WINDOW).contains(&g.window),
            "gp.window",
            format!("must be between 1 and {MAX_GP_WINDOW} samples"),
        )?;
        positive_bounds("gp.lengthscale", g.lengthscale)?;
        positive_bounds("gp.signal_var", g.signal_var)?;
        positive_bounds("gp.noise_var", g.noise_var)?;
        number(
            "gp.gradient_tolerance",
            g.gradient_tolerance,
            g.gradient_tolerance >= 0.0,
            "must be >= 0",
        )?;
        require(g.max_iterations >= 1, "gp.max_iterations", "must be >= 1")?;
        g.levels.validate("gp.levels.")
    }

    fn validate_leader(&self) -> Result<(), FieldError> {
        let profile = &self.leader.profile;
        require(
            !profile.is_empty(),
            "leader.profile",
            "needs at least one { from, speed } entry",
        )?;
        let mut previous = f64::NEG_INFINITY;
        for (i, s) in profile.iter().enumerate() {
            number(
                &format!("leader.profile[{i}].from"),
                s.from,
                s.from >= previous,
                "must not be before the previous entry's from",
            )?;
            number(
                &format!("leader.profile[{i}].speed"),
                s.speed,
                s.speed >= 0.0 && s.speed <= self.vehicle.v_max,
                "must be in [0, vehicle.v_max]",
            )?;
            previous = s.from;
        }
        Ok(())
    }

    fn validate_watchdog(&self) -> Result<(), FieldError> {
        let w = &self.watchdog;
        number(
            "watchdog.brake_decel",
            w.brake_decel,
            w.brake_decel >= self.vehicle.u_min && w.brake_decel <= 0.0,
            "must be in [vehicle.u_min, 0]",
        )
    }

    fn validate_runtime(&self) -> Result<(), FieldError> {
        let r = &self.runtime;
        for (name, x) in [
            ("runtime.hang_timeout", r.hang_timeout),
            ("runtime.start_timeout", r.start_timeout),
            ("runtime.restart_backoff", r.restart_backoff),
            ("runtime.restart_window", r.restart_window),
        ] {
            number(name, x, x > 0.0, "must be > 0")?;
        }
        Ok(())
    }
}

/// The config path of a [`StepParams`](crate::params::StepParams) field; `q_name` is the
/// section key its `q_diag` came from.
fn step_field(field: &str, q_name: &str) -> String {
    if let Some(index) = field.strip_prefix("q_diag") {
        return format!("{q_name}{index}");
    }
    let section = match field {
        "f" | "d_standstill" | "v_max" | "a_min" | "a_max" | "u_min" | "u_max" | "jerk_min"
        | "jerk_max" => "vehicle.",
        "d_min" | "v_low" | "q_prob" | "eps" => "mpc.",
        "ln_p_hat" => return "mpc.p_hat_per_step".to_string(),
        _ => "",
    };
    format!("{section}{field}")
}
