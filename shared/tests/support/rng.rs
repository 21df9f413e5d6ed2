//! The tests' random numbers: the project's SplitMix64 with the distributions the
//! generators draw from.

use platoon_shared::channel::SplitMix64;

/// A [`SplitMix64`] stream with the test generators' distributions.
pub struct Rng(SplitMix64);

impl Rng {
    /// The stream seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Self(SplitMix64::new(seed))
    }

    /// Uniform in [0, 1).
    pub fn unif(&mut self) -> f64 {
        self.0.unit()
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.uniform(lo, hi)
    }

    /// Uniform in [0, k) (k > 0).
    pub fn below(&mut self, k: usize) -> usize {
        self.0.below(k as u64) as usize
    }

    /// True with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unif() < p
    }

    /// Roughly standard normal (sum of 4 uniforms, rescaled).
    pub fn normal(&mut self) -> f64 {
        let s: f64 = (0..4).map(|_| self.unif()).sum();
        (s - 2.0) * 3.0_f64.sqrt()
    }
}
