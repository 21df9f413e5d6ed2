//! The range checks of a scenario config, with dotted field names.
//!
//! Deserialisation checks types; this checks meaning. Every float must be finite (TOML
//! allows `nan` and `inf`), every bound pair ordered, every probability a probability,
//! every time in seconds within a finite range (code converts them with
//! `Duration::from_secs_f64`, which panics on 1e300), `duration` and `comm_period` whole
//! numbers of ticks, and the derived quantities usable (P >= 1, at least one tick, a drive
//! line that does not overshoot). The integer ranges are those of the field table
//! ([`fields`](super::fields)), so type and range errors quote the same bounds. The checks
//! run top level first, then section by section in file order, so the first error
//! reported is the first a reader meets. Finally the derived
//! [`StepParams`](crate::params::StepParams) of the leader and the followers go through
//! their own [`validate`](crate::params::StepParams::validate), as a safety net whose
//! field names are mapped back to config paths.
//!
//! The bounds on `vehicles`, `horizon` and `gp.window` are what a multi-process run's
//! messages carry (`platoon_wire` defines its capacities as these constants), so
//! `platoon check`, `platoon sim` and `platoon run` accept exactly the same configs.

use super::fields::{
    DELAY_TICKS, GP_MAX_ITERATIONS, GP_WINDOW, HORIZON, MAX_RESTARTS, NODE_BUDGET, VEHICLES,
};
use super::fleet::PlantModel;
use super::ScenarioConfig;
pub use crate::limits::show;
use crate::limits::{
    MAX_ACCELERATION, MAX_DISTANCE, MAX_GRADIENT_TOLERANCE, MAX_JERK, MAX_LEVEL_Z, MAX_SPEED,
    MAX_TIME_GAP, MAX_TS, MAX_VARIANCE, MAX_WEIGHT,
};
use crate::step::FieldError;

/// The most vehicles a scenario may have (the leader included); the wire's
/// `MAX_VEHICLES` is this constant.
pub const MAX_VEHICLES: usize = 256;
/// Most `[[vehicle_override]]` and `[[plant_override]]` entries of one config, together.
pub const MAX_OVERRIDE_ENTRIES: usize = 1024;

/// The longest GP training window (samples); the wire's `MAX_WINDOW` is this constant:
/// a packet carries the whole window.
pub const MAX_GP_WINDOW: usize = 16;

/// The most control ticks a run may have (10^9: about 3 years at ts = 0.1 s), so that
/// per-tick bookkeeping can never overflow.
pub const MAX_TICKS: u64 = 1_000_000_000;

/// The longest time any seconds field other than `duration` may hold (one hour): `ts`,
/// `tau`, `comm_period` and the `[runtime]` timeouts. Finite, so that converting one to a
/// `Duration` can never panic.
pub const MAX_SECONDS: f64 = 3600.0;

/// Relative tolerance of "a whole number of ticks": x is one when
/// |x / ts - round(x / ts)| <= this * max(1, x / ts).
pub const WHOLE_TICKS_TOLERANCE: f64 = 1e-9;

/// `round(seconds / ts)` when `seconds` is a whole number of ticks of `ts` (within
/// [`WHOLE_TICKS_TOLERANCE`]), `None` otherwise (also for non-finite quotients).
pub fn whole_ticks(seconds: f64, ts: f64) -> Option<f64> {
    let ticks = seconds / ts;
    let rounded = ticks.round();
    let ok = ticks.is_finite()
        && (ticks - rounded).abs() <= WHOLE_TICKS_TOLERANCE * ticks.abs().max(1.0);
    ok.then_some(rounded)
}

/// Why a time in seconds is not a number of ticks (see [`ticks_of`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TicksError {
    /// NaN or infinite.
    NotFinite,
    /// Zero or negative.
    NotPositive,
    /// Less than one tick.
    UnderOneTick,
    /// Not a whole number of ticks (within [`WHOLE_TICKS_TOLERANCE`]).
    NotWhole,
    /// More than [`MAX_TICKS`] ticks (only [`run_ticks`] checks it).
    TooMany,
}

/// The ticks of `ts` in `seconds`: a finite, positive time of at least one tick that is
/// a whole number of ticks. The one rule for `duration`, `comm_period` and `--duration`.
pub fn ticks_of(seconds: f64, ts: f64) -> Result<f64, TicksError> {
    if !seconds.is_finite() {
        return Err(TicksError::NotFinite);
    }
    if seconds <= 0.0 {
        return Err(TicksError::NotPositive);
    }
    if seconds / ts < 1.0 - WHOLE_TICKS_TOLERANCE {
        return Err(TicksError::UnderOneTick);
    }
    whole_ticks(seconds, ts).ok_or(TicksError::NotWhole)
}

/// The ticks of a run of `seconds` ([`ticks_of`], and at most [`MAX_TICKS`]).
pub fn run_ticks(seconds: f64, ts: f64) -> Result<u64, TicksError> {
    let ticks = ticks_of(seconds, ts)?;
    if ticks > MAX_TICKS as f64 {
        return Err(TicksError::TooMany);
    }
    Ok(ticks as u64)
}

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

/// `Err` naming `field` unless `x` is finite and in `[lo, hi]` ("must be in [0, 100] m").
fn within(field: &str, x: f64, [lo, hi]: [f64; 2], unit: &str) -> Result<(), FieldError> {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    number(
        field,
        x,
        (lo..=hi).contains(&x),
        &format!("must be in [{}, {}]{unit}", show(lo), show(hi)),
    )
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

/// `Err` naming `field` unless `x` is a finite time in seconds, at most [`MAX_SECONDS`]
/// and above `min` (or at `min` when `min_ok`).
fn seconds(field: &str, x: f64, min: f64, min_ok: bool) -> Result<(), FieldError> {
    let (above, sign) = if min_ok {
        (x >= min, ">=")
    } else {
        (x > min, ">")
    };
    number(field, x, above, &format!("must be {sign} {}", show(min)))?;
    require(
        x <= MAX_SECONDS,
        field,
        format!("must be at most {} s", show(MAX_SECONDS)),
    )
}

impl ScenarioConfig {
    /// Checks every field; the error names the field by its dotted path (`tau`,
    /// `vehicle.f`, `leader.profile[1].speed`, `gp.levels.p`). The ranges are those of
    /// `docs/config.md`.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.validate_top_level()?;
        self.validate_channel()?;
        within("sensor.gap_std", self.sensor.gap_std, [0.0, 100.0], "m")?;
        within(
            "sensor.speed_std",
            self.sensor.speed_std,
            [0.0, 50.0],
            "m/s",
        )?;
        self.validate_vehicle()?;
        self.validate_mpc()?;
        self.validate_gp()?;
        self.validate_leader()?;
        self.validate_watchdog()?;
        self.validate_runtime()?;
        self.validate_shield()?;
        for (params, q_name) in [
            (self.follower_params(), "mpc.q_follower"),
            (self.leader_params(), "mpc.q_leader"),
        ] {
            params
                .validate("")
                .map_err(|e| FieldError::new(step_field(&e.field, q_name), e.message))?;
        }
        self.validate_overrides()
    }

    fn validate_top_level(&self) -> Result<(), FieldError> {
        VEHICLES.check("vehicles", self.vehicles as u64)?;
        within("tau", self.tau, [0.0, MAX_TIME_GAP], "s")?;
        HORIZON.check("horizon", self.horizon as u64)?;
        number(
            "ts",
            self.ts,
            self.ts > 0.0 && self.ts <= MAX_TS,
            &format!("must be in (0, {}] s", show(MAX_TS)),
        )?;
        let duration = run_ticks(self.duration, self.ts).map(drop);
        self.ticks_field("duration", self.duration, duration)?;
        number(
            "loss",
            self.loss,
            (0.0..1.0).contains(&self.loss),
            "must be in [0, 1)",
        )?;
        let period = ticks_of(self.comm_period, self.ts).map(drop);
        self.ticks_field("comm_period", self.comm_period, period)?;
        seconds("comm_period", self.comm_period, 0.0, false)?;
        number(
            "initial_speed",
            self.initial_speed,
            self.initial_speed >= 0.0 && self.initial_speed <= self.vehicle.v_max,
            "must be in [0, vehicle.v_max]",
        )
    }

    /// The config's message for `field`, of `x` seconds, when the tick rule refused it.
    /// `ts` must be valid.
    fn ticks_field(
        &self,
        field: &str,
        x: f64,
        ticks: Result<(), TicksError>,
    ) -> Result<(), FieldError> {
        let ts = show(self.ts);
        let message = match ticks {
            Ok(_) => return Ok(()),
            Err(TicksError::NotFinite) => "must be a finite number".to_string(),
            Err(TicksError::NotPositive) => "must be > 0".to_string(),
            Err(TicksError::UnderOneTick) => format!("must be at least one tick (ts = {ts} s)"),
            Err(TicksError::NotWhole) => {
                format!("{} s is not a whole number of ticks (ts = {ts} s)", show(x))
            }
            Err(TicksError::TooMany) => format!(
                "must be at most {MAX_TICKS} ticks ({} s at ts = {ts} s)",
                show(MAX_TICKS as f64 * self.ts)
            ),
        };
        Err(FieldError::new(field, message))
    }

    fn validate_vehicle(&self) -> Result<(), FieldError> {
        self.validate_model(&self.vehicle, "vehicle.")
    }

    /// The ranges of a vehicle model; `prefix` names where it was written
    /// (`vehicle.`, `vehicle_override[1].`).
    fn validate_model(&self, v: &super::VehicleConfig, prefix: &str) -> Result<(), FieldError> {
        let field = |name: &str| format!("{prefix}{name}");
        within(&field("length"), v.length, [0.0, MAX_DISTANCE], "m")?;
        within(
            &field("d_standstill"),
            v.d_standstill,
            [0.0, MAX_DISTANCE],
            "m",
        )?;
        number(&field("f"), v.f, v.f > 0.0, "must be > 0")?;
        // a+ = (1 - ts f) a + ts f u is a convex combination of a and u only when
        // ts f <= 1; beyond it a+ overshoots u (f = 15, a = 3, u = -4: a+ = -7.5).
        require(
            self.ts * v.f <= 1.0 + WHOLE_TICKS_TOLERANCE,
            &field("f"),
            format!(
                "must be at most 1 / ts = {} per second (ts * f > 1 makes the drive line overshoot)",
                show(1.0 / self.ts)
            ),
        )?;
        // The vehicles start with a = 0 and u_prev = 0 (formulation section 6), so 0 must
        // lie within both pairs of bounds.
        let (lower, upper) = ([-MAX_ACCELERATION, 0.0], [0.0, MAX_ACCELERATION]);
        within(
            &field("a_min"),
            v.a_min,
            lower,
            "m/s^2 (vehicles start at a = 0)",
        )?;
        within(&field("a_max"), v.a_max, upper, "m/s^2")?;
        require(
            v.a_max > v.a_min,
            &field("a_max"),
            format!("must be > {prefix}a_min"),
        )?;
        within(
            &field("u_min"),
            v.u_min,
            lower,
            "m/s^2 (vehicles start at u = 0)",
        )?;
        within(&field("u_max"), v.u_max, upper, "m/s^2")?;
        require(
            v.u_max > v.u_min,
            &field("u_max"),
            format!("must be > {prefix}u_min"),
        )?;
        within(&field("jerk_min"), v.jerk_min, [-MAX_JERK, 0.0], "m/s^3")?;
        within(&field("jerk_max"), v.jerk_max, [0.0, MAX_JERK], "m/s^3")?;
        number(
            &field("v_max"),
            v.v_max,
            v.v_max > 0.0 && v.v_max <= MAX_SPEED,
            &format!("must be in (0, {}] m/s", show(MAX_SPEED)),
        )
    }

    /// The override entries: ids within the platoon, every value in its `[vehicle]`
    /// range, and every vehicle's resolved model and plant consistent.
    fn validate_overrides(&self) -> Result<(), FieldError> {
        let entries = self.vehicle_override.len() + self.plant_override.len();
        require(
            entries <= MAX_OVERRIDE_ENTRIES,
            "vehicle_override",
            format!("at most {MAX_OVERRIDE_ENTRIES} override entries in all"),
        )?;
        for (k, entry) in self.vehicle_override.iter().enumerate() {
            let prefix = format!("vehicle_override[{k}].");
            self.validate_ids(&entry.ids, &prefix)?;
            let mut model = self.vehicle.clone();
            entry.apply(&mut model);
            self.validate_model(&model, &prefix)?;
        }
        for (k, entry) in self.plant_override.iter().enumerate() {
            let prefix = format!("plant_override[{k}].");
            self.validate_ids(&entry.ids, &prefix)?;
            let mut plant = PlantModel::of(&self.vehicle);
            entry.apply(&mut plant);
            self.validate_model(&plant.as_model(&self.vehicle), &prefix)?;
        }
        for id in 0..self.vehicles {
            // Entries valid one by one may still combine into an inconsistent vehicle
            // (a_min from one, a_max from another): name the last entry for it.
            let last = |kind: &str, ids: &mut dyn Iterator<Item = &Vec<u64>>| {
                ids.enumerate()
                    .filter(|(_, ids)| ids.contains(&(id as u64)))
                    .last()
                    .map(|(k, _)| format!("{kind}[{k}]."))
            };
            let model = self.vehicle_model(id);
            if let Some(prefix) = last(
                "vehicle_override",
                &mut self.vehicle_override.iter().map(|e| &e.ids),
            ) {
                self.validate_model(&model, &prefix)?;
                for params in [self.follower_params_of(id), self.leader_params_of(id)] {
                    params
                        .validate("")
                        .map_err(|e| FieldError::new(format!("{prefix}{}", e.field), e.message))?;
                }
            }
            if let Some(prefix) = last(
                "plant_override",
                &mut self.plant_override.iter().map(|e| &e.ids),
            ) {
                self.validate_model(&self.plant_model(id).as_model(&model), &prefix)?;
            }
        }
        Ok(())
    }

    /// An entry's `ids`: at least one, each a vehicle of the platoon.
    fn validate_ids(&self, ids: &[u64], prefix: &str) -> Result<(), FieldError> {
        let field = format!("{prefix}ids");
        require(!ids.is_empty(), &field, "needs at least one vehicle id")?;
        if let Some(bad) = ids.iter().find(|&&i| i >= self.vehicles as u64) {
            return Err(FieldError::new(
                field,
                format!(
                    "vehicle {bad} is not in the platoon (ids are 0 to {}, 0 the leader)",
                    self.vehicles.saturating_sub(1)
                ),
            ));
        }
        Ok(())
    }

    fn validate_mpc(&self) -> Result<(), FieldError> {
        let m = &self.mpc;
        within("mpc.d_min", m.d_min, [0.0, MAX_DISTANCE], "m")?;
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
                within(&format!("{name}[{j}]"), *x, [0.0, MAX_WEIGHT], "")?;
            }
        }
        within("mpc.q_prob", m.q_prob, [0.0, MAX_WEIGHT], "")?;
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
        NODE_BUDGET.check("mpc.node_budget", m.node_budget)
    }

    fn validate_gp(&self) -> Result<(), FieldError> {
        let g = &self.gp;
        GP_WINDOW.check("gp.window", g.window as u64)?;
        positive_bounds("gp.lengthscale", g.lengthscale)?;
        seconds("gp.lengthscale[1]", g.lengthscale[1], 0.0, false)?;
        for (name, bounds) in [
            ("gp.signal_var", g.signal_var),
            ("gp.noise_var", g.noise_var),
        ] {
            positive_bounds(name, bounds)?;
            within(
                &format!("{name}[1]"),
                bounds[1],
                [0.0, MAX_VARIANCE],
                "(m/s)^2",
            )?;
        }
        within(
            "gp.gradient_tolerance",
            g.gradient_tolerance,
            [0.0, MAX_GRADIENT_TOLERANCE],
            "",
        )?;
        GP_MAX_ITERATIONS.check("gp.max_iterations", g.max_iterations as u64)?;
        g.levels.validate("gp.levels.")?;
        for (j, z) in g.levels.z.iter().enumerate() {
            within(
                &format!("gp.levels.z[{j}]"),
                *z,
                [-MAX_LEVEL_Z, MAX_LEVEL_Z],
                "standard deviations",
            )?;
        }
        Ok(())
    }

    fn validate_leader(&self) -> Result<(), FieldError> {
        if !self.leader.points.is_empty() {
            return self.validate_drive_cycle();
        }
        let profile = &self.leader.profile;
        require(
            !profile.is_empty(),
            "leader.profile",
            "needs at least one { from, speed } entry",
        )?;
        // No run is longer than MAX_TICKS ticks: a later `from` is a mistake.
        let longest = MAX_TICKS as f64 * self.ts;
        let mut previous = 0.0;
        for (i, s) in profile.iter().enumerate() {
            let field = format!("leader.profile[{i}].from");
            number(
                &field,
                s.from,
                s.from >= 0.0 && s.from <= longest,
                &format!(
                    "must be in [0, {} s] (a time of the longest run, {MAX_TICKS} ticks)",
                    show(longest)
                ),
            )?;
            number(
                &field,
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

    /// A CSV profile's points (their format is checked by the CSV reader): within the
    /// longest run and the speed limit.
    fn validate_drive_cycle(&self) -> Result<(), FieldError> {
        let longest = MAX_TICKS as f64 * self.ts;
        for (i, p) in self.leader.points.iter().enumerate() {
            let row = i + 1;
            require(
                p.time <= longest,
                "leader.profile_csv",
                format!(
                    "row {row}: time {} s is beyond the longest run ({} s, {MAX_TICKS} ticks)",
                    p.time,
                    show(longest)
                ),
            )?;
            require(
                p.speed <= self.vehicle.v_max,
                "leader.profile_csv",
                format!(
                    "row {row}: speed {} m/s is above vehicle.v_max ({} m/s)",
                    p.speed, self.vehicle.v_max
                ),
            )?;
        }
        Ok(())
    }

    fn validate_channel(&self) -> Result<(), FieldError> {
        let c = &self.channel;
        DELAY_TICKS.check("channel.delay_ticks", c.delay_ticks)?;
        DELAY_TICKS.check("channel.delay_jitter_ticks", c.delay_jitter_ticks)?;
        for (field, p) in [
            ("channel.p_good_to_bad", c.p_good_to_bad),
            ("channel.p_bad_to_good", c.p_bad_to_good),
            ("channel.loss_good", c.loss_good),
            ("channel.loss_bad", c.loss_bad),
        ] {
            number(field, p, (0.0..=1.0).contains(&p), "must be in [0, 1]")?;
        }
        require(
            c.model == super::ChannelModel::Bernoulli || self.loss == 0.0,
            "channel.model",
            "gilbert-elliott sets the loss itself: the top-level loss must be 0 or absent",
        )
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

    fn validate_shield(&self) -> Result<(), FieldError> {
        let s = &self.shield;
        within("shield.margin", s.margin, [0.0, MAX_DISTANCE], "m")?;
        within("shield.noise_sigmas", s.noise_sigmas, [0.0, 10.0], "")?;
        if !s.enabled {
            return Ok(());
        }
        // The shield's continuation brakes at u_min: a vehicle that cannot brake has no
        // safe continuation to fall back on.
        require(
            self.vehicle.u_min < 0.0,
            "vehicle.u_min",
            "must be < 0 when shield.enabled (the shield brakes at u_min)",
        )?;
        for (j, o) in self.vehicle_override.iter().enumerate() {
            if let Some(u_min) = o.u_min {
                require(
                    u_min < 0.0,
                    &format!("vehicle_override[{j}].u_min"),
                    "must be < 0 when shield.enabled (the shield brakes at u_min)",
                )?;
            }
        }
        Ok(())
    }

    fn validate_runtime(&self) -> Result<(), FieldError> {
        let r = &self.runtime;
        seconds("runtime.hang_timeout", r.hang_timeout, 0.0, false)?;
        seconds("runtime.start_timeout", r.start_timeout, 0.0, false)?;
        MAX_RESTARTS.check("runtime.max_restarts", u64::from(r.max_restarts))?;
        seconds("runtime.restart_window", r.restart_window, 0.0, false)?;
        seconds("runtime.restart_backoff", r.restart_backoff, 0.0, false)?;
        seconds("link.timeout", self.link.timeout, 0.0, false)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_whole_ticks_allow_rounding_error_only() {
        assert_eq!(whole_ticks(0.3, 0.1), Some(3.0)); // 2.9999999999999996
        assert_eq!(whole_ticks(60.0, 0.1), Some(600.0));
        assert_eq!(whole_ticks(0.15, 0.1), None);
        assert_eq!(whole_ticks(0.05, 0.1), None);
        assert_eq!(whole_ticks(1e300, 1e-300), None); // not finite
        assert_eq!(whole_ticks(f64::NAN, 0.1), None);
    }

    #[test]
    fn config_show_keeps_messages_short() {
        assert_eq!(show(0.1), "0.1");
        assert_eq!(show(10.0), "10");
        assert_eq!(show(1e300), "1e300");
        assert_eq!(show(1e-7), "1e-7");
        assert_eq!(show(0.0), "0");
    }
}
