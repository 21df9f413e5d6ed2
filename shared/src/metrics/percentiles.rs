//! The one percentile rule of the project: nearest rank.
//!
//! The p-th percentile of n values is the ⌈p·n⌉-th smallest (the smallest for p·n ≤ 1).
//! It is always one of the values, needs no interpolation convention, and is what
//! outside scripts re-implement to check the run summary and the report.

use serde::Serialize;

/// Nearest-rank percentiles of the finite values of a sample.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Percentiles {
    /// Finite values counted (non-finite ones are ignored).
    pub samples: u64,
    /// Median; `None` without samples.
    pub p50: Option<f64>,
    /// 99th percentile; `None` without samples.
    pub p99: Option<f64>,
    /// Largest value; `None` without samples.
    pub max: Option<f64>,
}

impl Percentiles {
    /// The percentiles of the finite `values`.
    pub fn nearest_rank(values: &[f64]) -> Self {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        Self {
            samples: v.len() as u64,
            p50: nearest_rank(&v, 0.5),
            p99: nearest_rank(&v, 0.99),
            max: v.last().copied(),
        }
    }
}

/// The `q` quantile (0 < q <= 1) of the ascending `sorted`: its ⌈q·n⌉-th smallest value;
/// `None` when it is empty.
pub fn nearest_rank(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    let k = ((n as f64 * q).ceil() as usize).clamp(1, n.max(1));
    sorted.get(k - 1).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_matches_its_definition_by_counting() {
        // For every n up to 300: the p-th percentile is the smallest value v with at
        // least p·n values <= v (an independent statement of the same rule).
        for n in 1..=300usize {
            let values: Vec<f64> = (0..n).map(|i| ((i * 7919) % n) as f64 * 0.5).collect();
            let p = Percentiles::nearest_rank(&values);
            for (q, got) in [(0.5, p.p50), (0.99, p.p99), (1.0, p.max)] {
                let want = values
                    .iter()
                    .copied()
                    .filter(|&v| values.iter().filter(|&&x| x <= v).count() as f64 >= q * n as f64)
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(got, Some(want), "n {n} q {q}");
            }
            assert_eq!(p.samples, n as u64);
        }
    }

    #[test]
    fn non_finite_values_are_ignored_and_an_empty_sample_has_none() {
        let p = Percentiles::nearest_rank(&[f64::NAN, 3.0, f64::INFINITY, 1.0]);
        assert_eq!((p.samples, p.p50, p.max), (2, Some(1.0), Some(3.0)));
        let empty = Percentiles::nearest_rank(&[f64::NAN]);
        assert_eq!(
            (empty.samples, empty.p50, empty.p99, empty.max),
            (0, None, None, None)
        );
    }
}
