//! `[vehicle]`: the vehicle model and its physical bounds (formulation sections 1 and 6).
//!
//! These describe the car, not the controller: every vehicle of a run shares them, and
//! both the plant and the step problem read them, so the model the MPC plans with is the
//! plant it drives (formulation section 6: plant = the controller's model).

use serde::{Deserialize, Serialize};

/// The vehicle model: length, standstill distance, drive line, and bounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleConfig {
    /// Vehicle length l (m): the gap is the predecessor's position minus own position
    /// minus this.
    pub length: f64,
    /// Standstill distance d_s (m) of the spacing policy d = tau v + d_s.
    pub d_standstill: f64,
    /// Drive-line constant f (1/s): a+ = (1 - ts f) a + ts f u.
    pub f: f64,
    /// Lower acceleration bound a_min (m/s^2).
    pub a_min: f64,
    /// Upper acceleration bound a_max (m/s^2).
    pub a_max: f64,
    /// Lower input bound u_min (m/s^2), also the emergency brake.
    pub u_min: f64,
    /// Upper input bound u_max (m/s^2).
    pub u_max: f64,
    /// Comfort bound on (u(k) - u(k-1)) / ts, lower side (m/s^3).
    pub jerk_min: f64,
    /// Comfort bound on (u(k) - u(k-1)) / ts, upper side (m/s^3).
    pub jerk_max: f64,
    /// Speed limit v_max (m/s).
    pub v_max: f64,
}

impl Default for VehicleConfig {
    /// formulation.md section 1: l 5, d_s 2, f 10, a and u in [-4, 3], jerk in [-4, 3],
    /// v_max 35.
    fn default() -> Self {
        VehicleConfig {
            length: 5.0,
            d_standstill: 2.0,
            f: 10.0,
            a_min: -4.0,
            a_max: 3.0,
            u_min: -4.0,
            u_max: 3.0,
            jerk_min: -4.0,
            jerk_max: 3.0,
            v_max: 35.0,
        }
    }
}
