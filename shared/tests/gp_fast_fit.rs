//! The fast GP fit against the spec's 33-start reference, on a seeded corpus of windows
//! (steady, ramps, braking onsets that bend, standstills, noisy and rough ones; five
//! samples mostly, a run's first shorter windows, other spacings, other boxes).
//!
//! The contract (formulation, section 4): the fast fit's log likelihood is never below
//! the reference's by more than `1e-6 max(1, |L_ref|)`, on every window. The corpus size
//! is `PLATOON_GP_CORPUS` (default 3 000 windows).

use platoon_shared::corpus::{gp_windows, GpWindow};
use platoon_shared::gp::{fit, fit_reference, GpBounds, GpFitOptions, GpPosterior};

fn corpus_size() -> usize {
    std::env::var("PLATOON_GP_CORPUS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3000)
}

/// Compares the two fits on `windows` under `options`; returns (worst shortfall relative
/// to the tolerance, windows where the fast fit is strictly better).
fn compare(windows: &[GpWindow], options: &GpFitOptions) -> (f64, usize) {
    let mut worst: f64 = f64::NEG_INFINITY;
    let mut better = 0;
    for (k, w) in windows.iter().enumerate() {
        let reference = fit_reference(&w.times, &w.speeds, options);
        let fast = fit(&w.times, &w.speeds, options);
        let (reference, fast) = match (reference, fast) {
            (Ok(r), Ok(f)) => (r, f),
            (Err(_), Err(_)) => continue,
            (r, f) => panic!("window {k} {w:?}: reference {r:?}, fast {f:?}"),
        };
        let l_ref = reference.log_marginal_likelihood;
        let l_new = fast.log_marginal_likelihood;
        let tolerance = 1e-6 * l_ref.abs().max(1.0);
        assert!(
            l_new >= l_ref - tolerance,
            "window {k} {w:?}: fast {l_new} at {:?}, reference {l_ref} at {:?}",
            fast.hyper,
            reference.hyper
        );
        assert_eq!(
            options.bounds.clamp(fast.hyper),
            fast.hyper,
            "window {k}: inside the box"
        );
        // The reported likelihood is the posterior's, which the receiver rebuilds.
        let rebuilt = GpPosterior::new(&w.times, &w.speeds, fast.hyper).unwrap();
        assert_eq!(rebuilt, fast.posterior);
        worst = worst.max((l_ref - l_new) / tolerance);
        if l_new > l_ref + tolerance {
            better += 1;
        }
    }
    (worst, better)
}

#[test]
fn fast_fit_never_has_a_lower_likelihood_than_the_reference() {
    let windows = gp_windows(20_261_222, corpus_size());
    let (worst, better) = compare(&windows, &GpFitOptions::default());
    eprintln!(
        "{} windows: worst shortfall {worst:.3} of the tolerance, fast fit strictly better on {better}",
        windows.len()
    );
}

#[test]
fn fast_fit_holds_in_other_boxes_and_longer_windows() {
    let boxes = [
        GpBounds {
            lengthscale: (0.05, 10.0),
            signal_var: (1e-3, 5e3),
            noise_var: (1e-6, 10.0),
        },
        GpBounds {
            lengthscale: (1.0, 2.0),
            signal_var: (10.0, 20.0),
            noise_var: (1e-3, 1e-2),
        },
        GpBounds {
            lengthscale: (0.5, 0.5),
            signal_var: (1e-2, 2e3),
            noise_var: (1e-6, 1e-6),
        },
    ];
    let windows = gp_windows(7, corpus_size() / 10);
    for bounds in boxes {
        let options = GpFitOptions {
            bounds,
            ..GpFitOptions::default()
        };
        compare(&windows, &options);
    }
    // Windows of 8 and 16 samples take the larger fixed-size arrays.
    let mut rng = platoon_shared::corpus::Rng(3);
    let long: Vec<GpWindow> = (0..60)
        .map(|i| {
            let kind = platoon_shared::corpus::WINDOW_KINDS[i % 6];
            platoon_shared::corpus::gp_window(&mut rng, kind, [8, 16][i % 2], 0.1)
        })
        .collect();
    compare(&long, &GpFitOptions::default());
}

#[test]
fn fast_fit_is_a_pure_function_of_the_window() {
    for w in gp_windows(99, 60) {
        let a = fit(&w.times, &w.speeds, &GpFitOptions::default()).unwrap();
        let b = fit(&w.times, &w.speeds, &GpFitOptions::default()).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.hyper.lengthscale.to_bits(), b.hyper.lengthscale.to_bits());
    }
}
