//! The top level of a scenario config and the quantities derived from it.
//!
//! The top-level keys are what distinguishes one scenario from another (number of
//! vehicles, controller, time gap, channel, duration, seed), plus the two timing numbers
//! every part of the system shares (horizon and sampling time). The derived quantities
//! ([`ScenarioConfig::follower_params`], [`ScenarioConfig::comm_period_ticks`], ...) are
//! computed here, once, so that the simulator, the runtime and the tests cannot disagree
//! on how, e.g., P = round(t_c / ts) is rounded.

use serde::{Deserialize, Serialize};

use super::{
    ChannelConfig, GpConfig, LeaderConfig, LinkConfig, MpcConfig, PlantOverride, RuntimeConfig,
    SensorConfig, ShieldConfig, VehicleConfig, VehicleOverride, WatchdogConfig,
};
use crate::gp::{GpBounds, GpFitOptions};
use crate::params::StepParams;
use crate::predictor::{ControllerKind, SpeedProfile};

/// A whole scenario: what `configs/*.toml` deserialises to (see `docs/config.md`).
///
/// Every field has the spec's default (`ScenarioConfig::default()` is the paper's setting
/// with tau = 0.7 s, DH-DHSMPC, a packet every second and no loss) and unknown keys are
/// rejected at every level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Number of vehicles, the leader included (1 = the leader alone).
    pub vehicles: usize,
    /// The controller every follower runs.
    pub controller: ControllerKind,
    /// Time gap tau of the spacing policy (s).
    pub tau: f64,
    /// Prediction horizon N (steps).
    pub horizon: usize,
    /// Sampling time ts (s): one control tick.
    pub ts: f64,
    /// Length of the run (s), a whole number of ticks: ticks = round(duration / ts).
    pub duration: f64,
    /// Seed of the loss draws (formulation section 5).
    pub seed: u64,
    /// Probability that a scheduled delivery is dropped, i.i.d. per (tick, receiver).
    pub loss: f64,
    /// Communication period t_c (s), a whole number of ticks: packets every
    /// P = round(comm_period / ts) ticks.
    pub comm_period: f64,
    /// The channel's loss model and delay.
    pub channel: ChannelConfig,
    /// The radar's noise.
    pub sensor: SensorConfig,
    /// Speed of every vehicle at tick 0 (m/s), each at its desired gap.
    pub initial_speed: f64,
    /// The vehicle model and its bounds.
    pub vehicle: VehicleConfig,
    /// The step problem's controller parameters.
    pub mpc: MpcConfig,
    /// The GP speed model and its uncertainty levels.
    pub gp: GpConfig,
    /// The leader's speed profile.
    pub leader: LeaderConfig,
    /// The actuator watchdog.
    pub watchdog: WatchdogConfig,
    /// Limits of the multi-process runtime.
    pub runtime: RuntimeConfig,
    /// The safety shield (left out of a serialised config at its defaults).
    #[serde(skip_serializing_if = "ShieldConfig::is_default")]
    pub shield: ShieldConfig,
    /// A run across hosts (left out of a serialised config at its defaults).
    #[serde(skip_serializing_if = "LinkConfig::is_default")]
    pub link: LinkConfig,
    /// Vehicles that differ from `[vehicle]` (plant and own model), in file order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub vehicle_override: Vec<VehicleOverride>,
    /// Plants that differ from their vehicle's model (physics only), in file order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub plant_override: Vec<PlantOverride>,
}

impl Default for ScenarioConfig {
    /// formulation.md: 10 vehicles, tau 0.7 s, N 7, ts 0.1 s, 60 s, t_c 1 s, 27 m/s at
    /// the start; DH-DHSMPC, seed 1, no loss; every section at its own default.
    fn default() -> Self {
        ScenarioConfig {
            vehicles: 10,
            controller: ControllerKind::DhDhsmpc,
            tau: 0.7,
            horizon: 7,
            ts: 0.1,
            duration: 60.0,
            seed: 1,
            loss: 0.0,
            comm_period: 1.0,
            channel: ChannelConfig::default(),
            sensor: SensorConfig::default(),
            initial_speed: 27.0,
            vehicle: VehicleConfig::default(),
            mpc: MpcConfig::default(),
            gp: GpConfig::default(),
            leader: LeaderConfig::default(),
            watchdog: WatchdogConfig::default(),
            runtime: RuntimeConfig::default(),
            shield: ShieldConfig::default(),
            link: LinkConfig::default(),
            vehicle_override: Vec::new(),
            plant_override: Vec::new(),
        }
    }
}

impl ScenarioConfig {
    /// The step-problem parameters of a follower of the `[vehicle]` model
    /// (Q = `mpc.q_follower`).
    pub fn follower_params(&self) -> StepParams {
        self.step_params(&self.vehicle, self.mpc.q_follower)
    }

    /// The step-problem parameters of the leader of the `[vehicle]` model
    /// (Q = `mpc.q_leader`; otherwise the same as a follower's, formulation section 2).
    pub fn leader_params(&self) -> StepParams {
        self.step_params(&self.vehicle, self.mpc.q_leader)
    }

    /// Vehicle `id`'s step-problem parameters as a follower, with its own model
    /// ([`ScenarioConfig::vehicle_model`]).
    pub fn follower_params_of(&self, id: usize) -> StepParams {
        self.step_params(&self.vehicle_model(id), self.mpc.q_follower)
    }

    /// Vehicle `id`'s step-problem parameters as the leader, with its own model.
    pub fn leader_params_of(&self, id: usize) -> StepParams {
        self.step_params(&self.vehicle_model(id), self.mpc.q_leader)
    }

    /// The step-problem parameters vehicle `id` plans with (the leader's Q for id 0).
    pub fn params_of(&self, id: usize) -> StepParams {
        if id == 0 {
            self.leader_params_of(id)
        } else {
            self.follower_params_of(id)
        }
    }

    /// ln p_hat = N ln(p_hat_per_step).
    pub fn ln_p_hat(&self) -> f64 {
        self.horizon as f64 * self.mpc.p_hat_per_step.ln()
    }

    /// The communication period in ticks, P = round(comm_period / ts); at least 1 (a
    /// validated config's comm_period is a whole number >= 1 of ticks, so the rounding
    /// only removes floating-point error).
    pub fn comm_period_ticks(&self) -> u64 {
        // `as` saturates and maps NaN to 0, so no input panics here.
        ((self.comm_period / self.ts).round() as u64).max(1)
    }

    /// Control ticks of a complete run, round(duration / ts) (a validated config's
    /// duration is a whole number of ticks).
    pub fn ticks(&self) -> u64 {
        // `as` saturates and maps NaN to 0, so no input panics here.
        (self.duration / self.ts).round() as u64
    }

    /// Number of followers (vehicles minus the leader).
    pub fn followers(&self) -> usize {
        self.vehicles.saturating_sub(1)
    }

    /// The leader's reference profile.
    pub fn speed_profile(&self) -> SpeedProfile {
        self.leader.speed_profile()
    }

    /// The GP fit options: the `[gp]` box and optimiser tolerances.
    pub fn gp_fit_options(&self) -> GpFitOptions {
        let pair = |[lo, hi]: [f64; 2]| (lo, hi);
        GpFitOptions {
            bounds: GpBounds {
                lengthscale: pair(self.gp.lengthscale),
                signal_var: pair(self.gp.signal_var),
                noise_var: pair(self.gp.noise_var),
            },
            gradient_tolerance: self.gp.gradient_tolerance,
            max_iterations: self.gp.max_iterations,
        }
    }

    fn step_params(&self, v: &VehicleConfig, q_diag: [f64; 3]) -> StepParams {
        StepParams {
            horizon: self.horizon,
            ts: self.ts,
            tau: self.tau,
            f: v.f,
            d_standstill: v.d_standstill,
            d_min: self.mpc.d_min,
            v_low: self.mpc.v_low,
            v_max: v.v_max,
            a_min: v.a_min,
            a_max: v.a_max,
            u_min: v.u_min,
            u_max: v.u_max,
            jerk_min: Some(v.jerk_min),
            jerk_max: Some(v.jerk_max),
            q_diag,
            q_prob: self.mpc.q_prob,
            ln_p_hat: self.ln_p_hat(),
            eps: self.mpc.eps,
        }
    }
}
