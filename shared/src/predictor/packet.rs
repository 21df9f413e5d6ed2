//! The model-based-communication (MBC) packet, in memory.
//!
//! A vehicle broadcasts, on the ticks it transmits, both kinds of information the paper
//! combines (formulation §3): its *plan* (the accelerations a(t0+1 .. t0+N) of the step
//! problem it has just solved, the model-free part) and its *model* (the GP of its own
//! speed, section 4, the model-based part). The GP travels as hyper-parameters plus the
//! training samples rather than as predictions, because the receiver must evaluate it at
//! whatever age the packet has when it is used; with the samples and the hyper-parameters
//! the receiver rebuilds the exact posterior the sender had.
//!
//! This is the form the predictor reads; the zero-copy wire form converts to and from it.

use serde::{Deserialize, Serialize};

use crate::gp::{GpError, GpHyper, GpPosterior};
use crate::params::MAX_HORIZON;
use crate::step::FieldError;

/// A vehicle's GP speed model as broadcast: hyper-parameters and training window.
///
/// `times` are seconds relative to the sender's newest sample (which is the sample of the
/// send tick), so -0.4 .. 0 for W = 5 samples at ts = 0.1 s; `speeds` are the sender's own
/// speeds at those times (m/s). The prior mean is zero and the data are not centred
/// (formulation §4), so these three things determine the posterior completely.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpModel {
    /// Fitted kernel hyper-parameters.
    pub hyper: GpHyper,
    /// Sample times (s), relative to the newest sample (the newest is 0).
    pub times: Vec<f64>,
    /// Sampled speeds (m/s), one per time.
    pub speeds: Vec<f64>,
}

impl GpModel {
    /// The model of a posterior (its hyper-parameters and training window), as a sender
    /// puts it into its packet.
    pub fn from_posterior(posterior: &GpPosterior) -> Self {
        GpModel {
            hyper: posterior.hyper(),
            times: posterior.times().to_vec(),
            speeds: posterior.speeds().to_vec(),
        }
    }

    /// Rebuilds the posterior the sender had (zero prior mean, exact Cholesky).
    ///
    /// Errors are those of [`GpPosterior::new`]: an empty or mismatched window,
    /// non-finite numbers, non-positive hyper-parameters.
    pub fn posterior(&self) -> Result<GpPosterior, GpError> {
        GpPosterior::new(&self.times, &self.speeds, self.hyper)
    }
}

/// One MBC packet from vehicle `sender`, sent at tick `tick_sent`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MbcPacket {
    /// Vehicle id of the sender (0 is the leader).
    pub sender: u32,
    /// Tick t0 on which the packet was sent.
    pub tick_sent: u64,
    /// The sender's planned accelerations a(t0+1 .. t0+N) (m/s^2): `horizon[h]` is its
    /// acceleration at tick t0 + 1 + h. (The window starts one tick after the send tick:
    /// a(t0) is a measurement, not a plan.)
    pub horizon: Vec<f64>,
    /// The sender's GP speed model, fitted at its send tick.
    pub gp: GpModel,
    /// The sender's acceleration bounds [a_min, a_max] (m/s^2), which clamp the
    /// receiver's predictions of it (a truck behind a car must not assume it brakes like
    /// a car).
    pub accel_bounds: [f64; 2],
}

impl MbcPacket {
    /// Checks that the packet can be used as it stands: a horizon of 1 to
    /// [`MAX_HORIZON`] finite values, acceleration bounds a config could hold, a non-empty GP window of matching, finite times and
    /// speeds, and finite, strictly positive hyper-parameters.
    ///
    /// [`predict`](super::predict()) does not require this (it reads any packet without
    /// panicking, turning unusable parts into ACC steps); the check is for the boundary
    /// where packets enter a vehicle, so that a bad one is reported rather than absorbed.
    pub fn validate(&self) -> Result<(), FieldError> {
        let n = self.horizon.len();
        if n == 0 || n > MAX_HORIZON {
            return Err(FieldError::new(
                "horizon",
                format!("has {n} entries, must have 1 to {MAX_HORIZON}"),
            ));
        }
        for (h, a) in self.horizon.iter().enumerate() {
            if !a.is_finite() {
                return Err(FieldError::new(
                    format!("horizon[{h}]"),
                    "must be a finite number",
                ));
            }
        }
        let [a_min, a_max] = self.accel_bounds;
        let limit = crate::limits::MAX_ACCELERATION;
        if !((-limit..=0.0).contains(&a_min) && (0.0..=limit).contains(&a_max)) {
            return Err(FieldError::new(
                "accel_bounds",
                format!("[{a_min}, {a_max}] is not a pair of bounds in [-{limit}, 0] and [0, {limit}] m/s^2"),
            ));
        }
        let gp = &self.gp;
        if gp.times.is_empty() {
            return Err(FieldError::new("gp.times", "needs at least one sample"));
        }
        if gp.times.len() != gp.speeds.len() {
            return Err(FieldError::new(
                "gp.speeds",
                format!(
                    "has {} entries, gp.times has {}",
                    gp.speeds.len(),
                    gp.times.len()
                ),
            ));
        }
        for (name, values) in [("gp.times", &gp.times), ("gp.speeds", &gp.speeds)] {
            for (i, x) in values.iter().enumerate() {
                if !x.is_finite() {
                    return Err(FieldError::new(
                        format!("{name}[{i}]"),
                        "must be a finite number",
                    ));
                }
            }
        }
        for (name, x) in [
            ("gp.hyper.lengthscale", gp.hyper.lengthscale),
            ("gp.hyper.signal_var", gp.hyper.signal_var),
            ("gp.hyper.noise_var", gp.hyper.noise_var),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(FieldError::new(name, "must be a finite number > 0"));
            }
        }
        Ok(())
    }
}
