//! The predictor: formulation §3 as one pure function.

use super::controller::{ControllerKind, PredictionMode};
use super::levels::UncertaintyLevels;
use super::packet::MbcPacket;
use super::prediction::{Prediction, StepSource};
use super::shift::{clamp, covered, extrapolate, gp_time, horizon_index, packet_age};
use crate::params::StepParams;

/// The predecessor prediction a follower feeds its step problem at `tick`.
///
/// `packet` is the last packet received from the predecessor (`None` before the first
/// one); `lost_since_packet` says that a scheduled delivery was lost after it arrived.
/// With g = `tick - packet.tick_sent` (at least 1, see [`packet_age`]) and
/// h = g + k - 1, step k = 0..N-1 (N = `params.horizon`) is:
///
/// - **ACC** (`ahat = 0`, level `[0.0]`, probability `[1.0]`) for every controller before
///   the first packet, for [`ControllerKind::Dhmpc`] while `lost_since_packet`, and
///   always for [`ControllerKind::Acc`] (a vehicle without V2X ignores any packet).
/// - **DHMPC**: `horizon[h]` while h <= M - 1 ([`StepSource::Horizon`]), else the clamped
///   line through the last two horizon values ([`extrapolate`],
///   [`StepSource::Extrapolated`]; a one-value horizon is extended flat). Deterministic.
/// - **DHSMPC**: with mu(k), sigma(k) the mean and latent standard deviation of the
///   packet's GP at `(g + k) ts` seconds after the sender's newest sample, k = 0..N:
///   `ahat(k) = clamp((mu(k+1) - mu(k)) / ts, a_min, a_max)` (the sender's bounds,
///   [`MbcPacket::accel_bounds`], here and in the extrapolation),
///   `n_j(k) = z_j (sigma(k+1) - sigma(k))`, `p_j(k) = levels.p[j]`
///   ([`StepSource::Gp`]). The horizon is ignored; a loss only makes g larger.
/// - **DH-DHSMPC**: the horizon on the steps it covers (h <= M - 1, deterministic), the GP
///   as in DHSMPC on the others. `lost_since_packet` is ignored.
///
/// M is the packet's horizon length, N for every well-formed packet; a packet with another
/// length is read as it stands (its values cover what they cover, the extrapolation
/// starts from its own last two values).
///
/// **Fallbacks (never a panic):** if the GP posterior cannot be rebuilt from the packet
/// (any [`GpError`](crate::gp::GpError): empty or mismatched window, non-finite samples,
/// bad hyper-parameters), the steps that would use it run ACC and are marked
/// [`StepSource::Acc`]. Likewise a step whose value would not be finite (a non-finite
/// horizon entry, an empty horizon for DHMPC, a GP slope that overflows) runs ACC. The
/// `levels` are copied as given (check them with [`UncertaintyLevels::validate`]).
///
/// With [`PredictionMode::Consistent`] the GP mean is clamped to [0, `params.v_max`]
/// before it is differenced (mu above); the horizon's values are used as they are.
pub fn predict(
    kind: ControllerKind,
    mode: PredictionMode,
    params: &StepParams,
    levels: &UncertaintyLevels,
    tick: u64,
    packet: Option<&MbcPacket>,
    lost_since_packet: bool,
) -> Prediction {
    let n = params.horizon;
    let mut prediction = Prediction::acc(n);
    let Some(packet) = packet.filter(|_| kind.has_v2x()) else {
        return prediction;
    };
    if kind.acc_after_loss() && lost_since_packet {
        return prediction;
    }
    let age = packet_age(tick, packet.tick_sent);
    let horizon = packet.horizon.as_slice();
    // The predecessor's own bounds clamp what is predicted of it (scenarios.md
    // section 3).
    let [a_min, a_max] = packet.accel_bounds;
    let mut gp_steps = Vec::new();
    for k in 0..n {
        let h = horizon_index(age, k);
        match kind {
            ControllerKind::Dhmpc => {
                let (value, source) = match covered(horizon, h) {
                    Some(a) => (Some(a), StepSource::Horizon),
                    None => (
                        extrapolate(horizon, h, a_min, a_max),
                        StepSource::Extrapolated,
                    ),
                };
                if let Some(a) = value.filter(|a| a.is_finite()) {
                    prediction.set_deterministic(k, a, source);
                }
            }
            ControllerKind::Dhsmpc => gp_steps.push(k),
            ControllerKind::Acc => {}
            ControllerKind::DhDhsmpc => match covered(horizon, h) {
                Some(a) if a.is_finite() => prediction.set_deterministic(k, a, StepSource::Horizon),
                // A non-finite entry covers its step but is unusable: ACC.
                Some(_) => {}
                None => gp_steps.push(k),
            },
        }
    }
    if !gp_steps.is_empty() {
        fill_from_gp(
            &mut prediction,
            &gp_steps,
            packet,
            age,
            params,
            levels,
            mode,
        );
    }
    prediction
}

/// Writes the GP prediction into `steps` of `prediction`; leaves them ACC if the posterior
/// cannot be rebuilt or a step's numbers are not finite.
fn fill_from_gp(
    prediction: &mut Prediction,
    steps: &[usize],
    packet: &MbcPacket,
    age: u64,
    params: &StepParams,
    levels: &UncertaintyLevels,
    mode: PredictionMode,
) {
    let Ok(posterior) = packet.gp.posterior() else {
        return;
    };
    let ts = params.ts;
    for &k in steps {
        let (mu0, sigma0) = posterior.predict(gp_time(age, k, ts));
        let (mu1, sigma1) = posterior.predict(gp_time(age, k + 1, ts));
        let (mu0, mu1) = match mode {
            PredictionMode::Paper => (mu0, mu1),
            // NaN stays NaN through the clamp and is caught below.
            PredictionMode::Consistent => {
                (mu0.clamp(0.0, params.v_max), mu1.clamp(0.0, params.v_max))
            }
        };
        let slope = (mu1 - mu0) / ts;
        let dsigma = sigma1 - sigma0;
        if !(slope.is_finite() && dsigma.is_finite()) {
            continue;
        }
        let step_levels: Vec<f64> = levels.z.iter().map(|z| z * dsigma).collect();
        if step_levels.iter().any(|x| !x.is_finite()) {
            continue;
        }
        let [a_min, a_max] = packet.accel_bounds;
        let ahat = clamp(slope, a_min, a_max);
        prediction.set_gp(k, ahat, step_levels, levels.p.clone());
    }
}
