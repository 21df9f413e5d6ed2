//! The physical ranges of every quantity a config or a step instance may hold.
//!
//! A number that passes "is finite" can still have no physical meaning: a vehicle 1e308 m
//! long puts the platoon at infinite positions and turns every gap into NaN, a weight of
//! 1e308 makes the step problem's cost overflow. Each limit here is far outside any road
//! vehicle (a 100 m road train, 100 m/s = 360 km/h, 20 m/s^2 = 2 g) yet small enough that
//! every product the model forms stays finite and well scaled. The config's validator and
//! the step instance's use the same constants, so `platoon check` and `platoon solve`
//! quote the same bounds; `docs/config.md` lists them.

/// Largest length, standstill distance and emergency margin (m).
pub const MAX_DISTANCE: f64 = 100.0;

/// Largest time gap `tau` of the spacing policy (s).
pub const MAX_TIME_GAP: f64 = 10.0;

/// Largest sampling time `ts` (s).
pub const MAX_TS: f64 = 10.0;

/// Largest speed limit `v_max`, and largest magnitude of a measured speed, speed
/// difference or uncertainty level of a step instance (m/s).
pub const MAX_SPEED: f64 = 100.0;

/// Largest magnitude of an acceleration or input bound, of the watchdog's brake, and of a
/// step instance's accelerations and previous input (m/s^2).
pub const MAX_ACCELERATION: f64 = 20.0;

/// Largest magnitude of a comfort (jerk) bound (m/s^3).
pub const MAX_JERK: f64 = 1000.0;

/// Largest weight: each entry of Q and the probability weight q.
pub const MAX_WEIGHT: f64 = 1e6;

/// Largest upper bound on the GP's signal and noise variances ((m/s)^2).
pub const MAX_VARIANCE: f64 = 1e4;

/// Largest magnitude of a standardised uncertainty level `z` (GP standard deviations).
pub const MAX_LEVEL_Z: f64 = 10.0;

/// Largest magnitude of a step instance's spacing error `Dd` (m).
pub const MAX_SPACING_ERROR: f64 = 1e5;

/// Smallest log chance bound `ln p_hat` of a step instance (a config's `p_hat_per_step`
/// in (0, 1] at the longest horizon stays above it: 32 ln(5e-324) = -23 836).
pub const MIN_LN_P_HAT: f64 = -1e5;

/// Largest GP gradient tolerance (dimensionless).
pub const MAX_GRADIENT_TOLERANCE: f64 = 1.0;

/// `x` written for a message: plain decimal when short, scientific when huge or tiny
/// (so that `1e300` is not printed with 300 digits).
pub fn show(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e9).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
