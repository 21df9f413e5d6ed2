//! A seeded corpus of step instances, many near the switching surfaces.
//!
//! Tests, benchmarks and the outside checks all need the same instances on every
//! machine, so the generator is a fixed SplitMix64 stream and the corpus a pure function
//! of (seed, count, horizon, levels). The regimes cover what makes the search hard:
//! states near the emergency surface Dd = -d_min, speeds near v_low while braking, both
//! at once, ordinary following, and fast vehicles near v_max (often infeasible).

use crate::params::StepParams;
use crate::step::StepInstance;

/// The corpus's generator: the project's one SplitMix64
/// ([`SplitMix64`](crate::channel::SplitMix64)), under the name the corpus and its users
/// have always given it.
pub use crate::channel::SplitMix64 as Rng;

/// The kind of state a generated instance starts from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regime {
    /// Dd0 close to -d_min: emergency switching within the horizon.
    NearGapSwitch,
    /// v0 close to v_low while braking: the speed flag switches.
    NearSpeedSwitch,
    /// Both at once (slow and close).
    NearBoth,
    /// Ordinary following.
    Generic,
    /// Fast and still accelerating toward v_max: often infeasible.
    NearSpeedLimit,
}

/// One instance of `regime` with `n_levels` levels on stochastic steps.
pub fn instance(rng: &mut Rng, horizon: usize, n_levels: usize, regime: Regime) -> StepInstance {
    let tau = if rng.below(2) == 0 { 0.7 } else { 1.0 };
    let mut params = StepParams::paper_defaults(tau);
    params.horizon = horizon;
    params.ln_p_hat = horizon as f64 * 0.01f64.ln();
    let (dd0, dv0, v0, a0) = start_state(rng, regime);
    let u_prev = (a0 + rng.uniform(-0.3, 0.3)).clamp(-4.0, 3.0);
    let xi_e_prev = u8::from(dd0 + 1.0 <= 0.0 && v0 > 1.0 && rng.below(3) > 0);
    let u_prev = if xi_e_prev == 1 { -4.0 } else { u_prev };
    let pred_accel = (0..horizon).map(|_| rng.uniform(-4.0, 2.0)).collect();
    let (levels, probs) = step_levels(rng, horizon, n_levels);
    StepInstance {
        params,
        emergency_enabled: true,
        gap_enabled: true,
        x0: [dd0, dv0, a0],
        v0,
        u_prev,
        xi_e_prev,
        pred_accel,
        levels,
        probs,
    }
}

/// The measured state `(Dd0, Dv0, v0, a0)` of an instance of `regime`.
fn start_state(rng: &mut Rng, regime: Regime) -> (f64, f64, f64, f64) {
    match regime {
        Regime::NearGapSwitch => (
            rng.uniform(-1.6, -0.4),
            rng.uniform(-2.0, 1.0),
            rng.uniform(5.0, 30.0),
            rng.uniform(-3.0, 1.0),
        ),
        Regime::NearSpeedSwitch => (
            rng.uniform(-2.5, 0.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(0.6, 2.5),
            rng.uniform(-4.0, 0.0),
        ),
        Regime::NearBoth => (
            rng.uniform(-1.3, -0.7),
            rng.uniform(-1.0, 0.5),
            rng.uniform(0.8, 1.6),
            rng.uniform(-4.0, -1.0),
        ),
        Regime::Generic => (
            rng.uniform(-3.0, 3.0),
            rng.uniform(-3.0, 3.0),
            rng.uniform(0.0, 34.0),
            rng.uniform(-4.0, 3.0),
        ),
        Regime::NearSpeedLimit => (
            rng.uniform(2.0, 8.0),
            rng.uniform(-0.5, 0.5),
            rng.uniform(33.0, 35.0),
            rng.uniform(1.5, 3.0),
        ),
    }
}

/// The disturbance levels and their probabilities at each step: `n_levels` levels for a
/// random spread (a single level 0 at the first step half the time); two or three are
/// the nodes and weights of the Gauss-Hermite rule for that standard deviation, more
/// are equally spaced and equally likely.
fn step_levels(rng: &mut Rng, horizon: usize, n_levels: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let mut levels = Vec::new();
    let mut probs = Vec::new();
    for k in 0..horizon {
        let m = if k == 0 && rng.below(2) == 0 {
            1
        } else {
            n_levels
        };
        if m == 1 {
            levels.push(vec![0.0]);
            probs.push(vec![1.0]);
            continue;
        }
        let spread = rng.uniform(0.0, 0.4);
        let (l, p): (Vec<f64>, Vec<f64>) = match m {
            2 => (vec![-spread, spread], vec![0.5, 0.5]),
            3 => (
                vec![-3f64.sqrt() * spread, 0.0, 3f64.sqrt() * spread],
                vec![1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
            ),
            m => (
                (0..m)
                    .map(|j| spread * (2.0 * j as f64 / (m - 1) as f64 - 1.0))
                    .collect(),
                vec![1.0 / m as f64; m],
            ),
        };
        levels.push(l);
        probs.push(p);
    }
    (levels, probs)
}

/// Every regime, in the order the corpus cycles through them.
pub const REGIMES: [Regime; 5] = [
    Regime::NearGapSwitch,
    Regime::NearSpeedSwitch,
    Regime::NearBoth,
    Regime::Generic,
    Regime::NearSpeedLimit,
];

/// A seeded corpus: `count` instances cycling through the regimes.
pub fn corpus(seed: u64, count: usize, horizon: usize, n_levels: usize) -> Vec<StepInstance> {
    let mut rng = Rng(seed);
    (0..count)
        .map(|i| instance(&mut rng, horizon, n_levels, REGIMES[i % REGIMES.len()]))
        .collect()
}

/// A GP training window: sample times (relative to the newest, in seconds) and speeds.
#[derive(Clone, Debug, PartialEq)]
pub struct GpWindow {
    /// Sample times, oldest first, the newest at 0.
    pub times: Vec<f64>,
    /// Speeds (m/s), one per time.
    pub speeds: Vec<f64>,
}

/// The kind of speed trace a generated GP window samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WindowKind {
    /// Constant speed (the likelihood's optimum sits on bounds).
    Steady,
    /// Constant acceleration.
    Ramp,
    /// Steady, then braking from a random sample on: the windows that bend and whose
    /// likelihood has several local optima.
    BrakingOnset,
    /// Braking to a standstill: speeds clamped at zero.
    Standstill,
    /// A smooth curve with measurement noise.
    Noisy,
    /// Independent speeds: no smooth explanation.
    Rough,
}

/// Every window kind, in the order [`gp_windows`] cycles through them.
pub const WINDOW_KINDS: [WindowKind; 6] = [
    WindowKind::Steady,
    WindowKind::Ramp,
    WindowKind::BrakingOnset,
    WindowKind::Standstill,
    WindowKind::Noisy,
    WindowKind::Rough,
];

/// One window of `kind` with `len` samples `dt` apart.
pub fn gp_window(rng: &mut Rng, kind: WindowKind, len: usize, dt: f64) -> GpWindow {
    let times: Vec<f64> = (0..len)
        .map(|i| (i as f64 - (len - 1) as f64) * dt)
        .collect();
    let v0 = rng.uniform(0.5, 33.0);
    let a = rng.uniform(-6.0, 2.0);
    let onset = rng.below(len as u64) as f64;
    let noise = 10f64.powf(rng.uniform(-3.0, -1.0));
    let speeds = (0..len).map(|i| {
        let t = i as f64 * dt;
        match kind {
            WindowKind::Steady => v0,
            WindowKind::Ramp => v0 + a * t,
            WindowKind::BrakingOnset => v0 - a.abs() * dt * (i as f64 - onset).max(0.0),
            WindowKind::Standstill => (v0.min(3.0) - a.abs() * t).max(0.0),
            WindowKind::Noisy => v0 + a * t + 0.3 * a * t * t + noise * rng.uniform(-1.0, 1.0),
            WindowKind::Rough => rng.uniform(0.0, 30.0),
        }
    });
    GpWindow {
        times,
        speeds: speeds.collect(),
    }
}

/// A seeded corpus of `count` GP windows, cycling through [`WINDOW_KINDS`]; every
/// window has five samples (the spec's), 0.1 s apart (cases 1 and 2) or 1 s apart
/// (case 3), a few of them fewer samples (a run's first ticks) or other spacings.
pub fn gp_windows(seed: u64, count: usize) -> Vec<GpWindow> {
    let mut rng = Rng(seed);
    (0..count)
        .map(|i| {
            let kind = WINDOW_KINDS[i % WINDOW_KINDS.len()];
            let (len, dt) = match rng.below(10) {
                0 => (1 + rng.below(4) as usize, 0.1),
                1 => (5, rng.uniform(0.05, 2.0)),
                2..=5 => (5, 0.1),
                _ => (5, 1.0),
            };
            gp_window(&mut rng, kind, len, dt)
        })
        .collect()
}
