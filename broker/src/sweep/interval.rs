//! The 95 % intervals a sweep report states: the exact two-sided Clopper-Pearson
//! interval of a binomial proportion (sweeps.md section 3), from statrs' Beta quantile,
//! and the normal-approximation interval of a mean.
//!
//! lo = 0 when k = 0, hi = 1 when k = n; otherwise lo is the 0.025 quantile of
//! Beta(k, n - k + 1) and hi the 0.975 quantile of Beta(k + 1, n - k). "Exact" means the
//! coverage is at least 95 % for every true probability, which is what a safety claim
//! needs (the normal approximation gives [0, 0] for zero collisions).

use statrs::distribution::{Beta, ContinuousCDF};
use statrs::statistics::Statistics;

/// The interval for `k` successes in `n` trials (`None` for n = 0 or k > n).
pub fn clopper_pearson(k: u64, n: u64) -> Option<[f64; 2]> {
    if n == 0 || k > n {
        return None;
    }
    let (k, n) = (k as f64, n as f64);
    let lo = if k == 0.0 {
        0.0
    } else {
        Beta::new(k, n - k + 1.0).ok()?.inverse_cdf(0.025)
    };
    let hi = if k == n {
        1.0
    } else {
        Beta::new(k + 1.0, n - k).ok()?.inverse_cdf(0.975)
    };
    Some([lo, hi])
}

/// mean ± 1.96 standard errors of independent values `x` (the sample standard deviation
/// over sqrt(n)); `None` below 2 values. For a mean over hundreds of runs the normal
/// approximation is what the reports use; for proportions they use Clopper-Pearson.
pub fn mean_interval(x: &[f64]) -> Option<[f64; 2]> {
    if x.len() < 2 {
        return None;
    }
    let mean = x.iter().mean();
    let half = 1.96 * x.iter().std_dev() / (x.len() as f64).sqrt();
    Some([mean - half, mean + half])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The spec's reference values.
    #[test]
    fn the_interval_meets_the_reference_values() {
        for (k, n, lo, hi) in [
            (0, 10, 0.0, 0.30849711),
            (3, 10, 0.06673951, 0.65245285),
            (5, 1000, 0.00162542, 0.01162947),
            (0, 1000, 0.0, 0.00368208),
        ] {
            let [l, h] = clopper_pearson(k, n).unwrap();
            assert!((l - lo).abs() < 1e-6, "k {k} n {n}: lo {l}");
            assert!((h - hi).abs() < 1e-6, "k {k} n {n}: hi {h}");
        }
    }

    /// A second method: the interval's ends are where the binomial tail probabilities
    /// equal 2.5 % (summed directly), and all of [0, 1] for k = n = 1 ... the edges.
    #[test]
    fn the_ends_are_where_the_binomial_tails_are_two_and_a_half_percent() {
        let tail_at_least = |k: u64, n: u64, p: f64| -> f64 {
            (k..=n)
                .map(|j| {
                    let ln_choose: f64 =
                        (1..=j).map(|i| ((n - j + i) as f64 / i as f64).ln()).sum();
                    (ln_choose + j as f64 * p.ln() + (n - j) as f64 * (1.0 - p).ln()).exp()
                })
                .sum()
        };
        for (k, n) in [(1, 7), (3, 10), (12, 40), (99, 100)] {
            let [lo, hi] = clopper_pearson(k, n).unwrap();
            // P(X >= k | lo) = 0.025 and P(X <= k | hi) = 0.025.
            assert!(
                (tail_at_least(k, n, lo) - 0.025).abs() < 1e-7,
                "lo of {k}/{n}"
            );
            let at_most = 1.0 - tail_at_least(k + 1, n, hi);
            assert!((at_most - 0.025).abs() < 1e-7, "hi of {k}/{n}");
        }
        assert_eq!(clopper_pearson(4, 4).unwrap()[1], 1.0);
        assert_eq!(clopper_pearson(0, 0), None);
        assert_eq!(clopper_pearson(5, 4), None);
    }

    /// By hand: 1, 2, 3, 4 have mean 2.5 and sample variance 5/3, so the half-width is
    /// 1.96 sqrt(5/12).
    #[test]
    fn the_mean_interval_is_the_mean_plus_minus_two_standard_errors() {
        let [lo, hi] = mean_interval(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        let half = 1.96 * (5.0f64 / 12.0).sqrt();
        assert!((lo - (2.5 - half)).abs() < 1e-12 && (hi - (2.5 + half)).abs() < 1e-12);
        assert_eq!(mean_interval(&[7.0, 7.0, 7.0]), Some([7.0, 7.0]));
        assert_eq!(mean_interval(&[1.0]), None);
    }
}
