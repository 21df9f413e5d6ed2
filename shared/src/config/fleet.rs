//! `[[vehicle_override]]` and `[[plant_override]]`: mixed fleets and model mismatch
//! (scenarios.md section 3).
//!
//! The paper's platoon is ten identical cars whose controllers know their plant exactly.
//! Two kinds of entry take a run outside that world, and the difference between them is
//! the point:
//!
//! - a **vehicle override** changes a vehicle: its plant *and* the model its own MPC
//!   plans with (a truck that knows it is a truck), and optionally its controller
//!   (`"acc"`: a vehicle without V2X, which never sends or uses a packet);
//! - a **plant override** changes only the physics: the vehicle's MPC keeps planning with
//!   the `[vehicle]` model (a drive line slower than the controller assumes).
//!
//! Entries apply in file order, a later one winning per key. What each vehicle ends up
//! with is computed here, once ([`ScenarioConfig::vehicle_model`],
//! [`ScenarioConfig::plant_model`], [`ScenarioConfig::controller_of`]), so that the
//! plant, the controllers and the checks cannot disagree.

use serde::{Deserialize, Serialize};

use super::{ScenarioConfig, VehicleConfig};
use crate::predictor::ControllerKind;

/// How far beyond a plant limit a value passes unchanged (m/s^2): the solver's rounding,
/// which the tick's command check also accepts. So a plant that is its controller's
/// model never saturates a command the controller was allowed to give, and the paper's
/// runs keep their bits.
pub const SATURATION_TOLERANCE: f64 = crate::tick::INPUT_TOLERANCE;

/// One `[[vehicle_override]]` entry: any `[vehicle]` key and `controller`, for `ids`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleOverride {
    /// The vehicles it applies to (0 is the leader).
    pub ids: Vec<u64>,
    /// Their controller (`"acc"`: always ACC, no packets sent or used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<ControllerKind>,
    /// Vehicle length (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Standstill distance (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_standstill: Option<f64>,
    /// Drive-line constant (1/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f: Option<f64>,
    /// Lower acceleration bound (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_min: Option<f64>,
    /// Upper acceleration bound (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max: Option<f64>,
    /// Lower input bound (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_min: Option<f64>,
    /// Upper input bound (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
    /// Comfort bound on the input's rate, lower side (m/s^3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jerk_min: Option<f64>,
    /// Comfort bound on the input's rate, upper side (m/s^3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jerk_max: Option<f64>,
    /// Speed limit (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max: Option<f64>,
}

/// One `[[plant_override]]` entry: the physics of `ids`, not their controllers' model.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantOverride {
    /// The vehicles it applies to (0 is the leader).
    pub ids: Vec<u64>,
    /// Drive-line constant of the plant (1/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f: Option<f64>,
    /// The plant's lower acceleration limit (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_min: Option<f64>,
    /// The plant's upper acceleration limit (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max: Option<f64>,
    /// The actuator's lower input limit (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_min: Option<f64>,
    /// The actuator's upper input limit (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_max: Option<f64>,
    /// The body's length (m): what the radar's gap is measured to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
}

/// A vehicle's physics: what the plant integrates and saturates with.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantModel {
    /// Drive-line constant f (1/s).
    pub f: f64,
    /// Body length (m).
    pub length: f64,
    /// Standstill distance of the initial spacing (m, the vehicle's own model's).
    pub d_standstill: f64,
    /// Acceleration limits (m/s^2): the plant's acceleration is clamped into them.
    pub accel: [f64; 2],
    /// Actuator limits (m/s^2): the applied input is clamped into them.
    pub input: [f64; 2],
}

impl PlantModel {
    /// The plant of a vehicle of model `model` (what it is without plant overrides).
    pub fn of(model: &VehicleConfig) -> Self {
        PlantModel {
            f: model.f,
            length: model.length,
            d_standstill: model.d_standstill,
            accel: [model.a_min, model.a_max],
            input: [model.u_min, model.u_max],
        }
    }

    /// `u` clamped to the actuator's limits, widened by [`SATURATION_TOLERANCE`].
    pub fn saturate(&self, u: f64) -> f64 {
        u.clamp(
            self.input[0] - SATURATION_TOLERANCE,
            self.input[1] + SATURATION_TOLERANCE,
        )
    }

    /// One forward-Euler tick of ts seconds from speed `v` and acceleration `a` with
    /// input `u`: the new (speed, acceleration). The input and acceleration saturate,
    /// speed never goes below zero, and a stopped vehicle does not accelerate backwards.
    /// The plant integrates with it, and the safety shield simulates with it.
    pub fn step(&self, ts: f64, v: f64, a: f64, u: f64) -> (f64, f64) {
        let u = self.saturate(u);
        let v_next = (v + ts * a).max(0.0);
        let mut a_next = self.limit_accel((1.0 - ts * self.f) * a + ts * self.f * u);
        if v_next == 0.0 {
            a_next = a_next.max(0.0);
        }
        (v_next, a_next)
    }

    /// `a` clamped to the acceleration limits, widened by [`SATURATION_TOLERANCE`].
    pub fn limit_accel(&self, a: f64) -> f64 {
        a.clamp(
            self.accel[0] - SATURATION_TOLERANCE,
            self.accel[1] + SATURATION_TOLERANCE,
        )
    }

    /// `model` with this plant's numbers, so the plant's ranges are checked as a
    /// model's are.
    pub fn as_model(&self, model: &VehicleConfig) -> VehicleConfig {
        VehicleConfig {
            f: self.f,
            length: self.length,
            a_min: self.accel[0],
            a_max: self.accel[1],
            u_min: self.input[0],
            u_max: self.input[1],
            ..model.clone()
        }
    }
}

impl VehicleOverride {
    /// `model` with this entry's keys set.
    pub fn apply(&self, model: &mut VehicleConfig) {
        let keys = [
            (&mut model.length, self.length),
            (&mut model.d_standstill, self.d_standstill),
            (&mut model.f, self.f),
            (&mut model.a_min, self.a_min),
            (&mut model.a_max, self.a_max),
            (&mut model.u_min, self.u_min),
            (&mut model.u_max, self.u_max),
            (&mut model.jerk_min, self.jerk_min),
            (&mut model.jerk_max, self.jerk_max),
            (&mut model.v_max, self.v_max),
        ];
        for (field, value) in keys {
            if let Some(v) = value {
                *field = v;
            }
        }
    }
}

impl PlantOverride {
    /// `plant` with this entry's keys set.
    pub fn apply(&self, plant: &mut PlantModel) {
        let [a_min, a_max] = &mut plant.accel;
        let [u_min, u_max] = &mut plant.input;
        let keys = [
            (&mut plant.f, self.f),
            (&mut plant.length, self.length),
            (a_min, self.a_min),
            (a_max, self.a_max),
            (u_min, self.u_min),
            (u_max, self.u_max),
        ];
        for (field, value) in keys {
            if let Some(v) = value {
                *field = v;
            }
        }
    }
}

/// Whether an entry's `ids` name vehicle `id`.
fn names(ids: &[u64], id: usize) -> bool {
    ids.contains(&(id as u64))
}

impl ScenarioConfig {
    /// Vehicle `id`'s own model: `[vehicle]` with the vehicle overrides naming it,
    /// in file order. Its MPC plans with this, and its plant starts from it.
    pub fn vehicle_model(&self, id: usize) -> VehicleConfig {
        let mut model = self.vehicle.clone();
        for entry in self.vehicle_override.iter().filter(|e| names(&e.ids, id)) {
            entry.apply(&mut model);
        }
        model
    }

    /// Vehicle `id`'s physics: its own model with the plant overrides naming it.
    pub fn plant_model(&self, id: usize) -> PlantModel {
        let mut plant = PlantModel::of(&self.vehicle_model(id));
        for entry in self.plant_override.iter().filter(|e| names(&e.ids, id)) {
            entry.apply(&mut plant);
        }
        plant
    }

    /// The controller vehicle `id` runs: `controller`, unless a vehicle override names
    /// another.
    pub fn controller_of(&self, id: usize) -> ControllerKind {
        self.vehicle_override
            .iter()
            .filter(|e| names(&e.ids, id))
            .filter_map(|e| e.controller)
            .next_back()
            .unwrap_or(self.controller)
    }

    /// Whether any override entry is written (the paper's world has none).
    pub fn has_overrides(&self) -> bool {
        !(self.vehicle_override.is_empty() && self.plant_override.is_empty())
    }
}
