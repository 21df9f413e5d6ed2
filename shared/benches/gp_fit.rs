//! GP fit benchmark: the time of one fit over seeded five-sample windows like the ones a
//! vehicle fits on every transmit tick, for the fit the controllers use (the profiled
//! grid search) and for the reference (the spec's 33 starts, formulation section 4), side
//! by side on the same windows.
//!
//! `cargo bench -p platoon-shared --bench gp_fit`. Each window is fitted `REPEATS` times
//! in one process and the median of its repeats is its time; the table gives the
//! percentiles over the windows. Three kinds of window: steady speed, constant
//! deceleration (0.1 s apart: the transmit period of cases 1 and 2) and a braking onset
//! with measurement noise (1 s apart: case 3's).

use std::time::Instant;

// Shared with the step-solver benches, of which this one uses the percentile rule only.
#[allow(dead_code)]
mod support;

use platoon_shared::corpus::Rng;
use platoon_shared::gp::{fit, fit_reference, GpError, GpFit, GpFitOptions};
use support::percentile;

const REPEATS: usize = 5;
const WINDOWS: usize = 120;

type Fit = fn(&[f64], &[f64], &GpFitOptions) -> Result<GpFit, GpError>;

fn main() {
    let windows = windows();
    // `cargo bench ... -- fast` (or `reference`) times one of the two only.
    let only: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    for (name, fit) in [("fast", fit as Fit), ("reference", fit_reference as Fit)] {
        if !only.is_empty() && !only.iter().any(|o| o == name) {
            continue;
        }
        let mut times_us = Vec::with_capacity(WINDOWS);
        for (w, (times, speeds)) in windows.iter().enumerate() {
            let mut runs = Vec::with_capacity(REPEATS);
            for _ in 0..REPEATS {
                let start = Instant::now();
                let fitted = fit(times, speeds, &GpFitOptions::default());
                runs.push(start.elapsed().as_secs_f64() * 1e6);
                assert!(fitted.is_ok(), "window {w}: {fitted:?}");
            }
            runs.sort_by(f64::total_cmp);
            times_us.push(runs[REPEATS / 2]);
        }
        times_us.sort_by(f64::total_cmp);
        println!("GP fit ({name}), {WINDOWS} windows (median of {REPEATS} repeats each), us");
        println!(
            "p50 {:.1}   p90 {:.1}   p99 {:.1}   max {:.1}",
            percentile(&times_us, 0.5),
            percentile(&times_us, 0.9),
            percentile(&times_us, 0.99),
            percentile(&times_us, 1.0)
        );
    }
}

/// The benchmark's seeded windows: steady, constant deceleration, braking onsets.
fn windows() -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = Rng(11);
    let mut windows = Vec::with_capacity(WINDOWS);
    for w in 0..WINDOWS {
        let v0 = rng.uniform(2.0, 33.0);
        let (dt, speeds): (f64, Vec<f64>) = match w % 3 {
            0 => (0.1, vec![v0; 5]),
            1 => {
                let a = rng.uniform(-4.0, 1.0);
                (0.1, (0..5).map(|i| v0 + a * 0.1 * i as f64).collect())
            }
            _ => {
                // Steady for three samples, then braking at a, with 5 cm/s of noise.
                let a = rng.uniform(-4.0, -0.5);
                let onset = |i: usize| a * (i as f64 - 2.0).max(0.0);
                let noisy = (0..5).map(|i| v0 + onset(i) + rng.uniform(-0.05, 0.05));
                (1.0, noisy.collect())
            }
        };
        let speeds: Vec<f64> = speeds.into_iter().map(|v| v.max(0.0)).collect();
        let times: Vec<f64> = (0..5).map(|i| (i as f64 - 4.0) * dt).collect();
        windows.push((times, speeds));
    }
    windows
}
