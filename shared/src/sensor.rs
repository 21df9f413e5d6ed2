//! The radar as a follower's controller sees it (scenario models, section 4).
//!
//! Vehicle r at tick t measures gap + gap_std z1 and predecessor speed + speed_std z2,
//! with (z1, z2) the Box-Muller pair of the uniforms U_2 and U_3 at (seed, t, r)
//! ([`crate::channel::draw`], streams 2 and 3): the same numbers in `sim` and `run`,
//! whatever the number of vehicles or threads. Without noise the reading is returned
//! untouched, so a noiseless radar is the exact one bit for bit.

use crate::channel::{draw, Stream};
use crate::config::SensorConfig;
use crate::vehicle::SensorReading;

/// The radar noise of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarNoise {
    /// Standard deviation of the gap noise (m).
    pub gap_std: f64,
    /// Standard deviation of the predecessor-speed noise (m/s).
    pub speed_std: f64,
    /// Seed of the draws.
    pub seed: u64,
}

impl RadarNoise {
    /// The noise of `sensor`, seeded with `seed`.
    pub fn new(sensor: &SensorConfig, seed: u64) -> Self {
        Self {
            gap_std: sensor.gap_std,
            speed_std: sensor.speed_std,
            seed,
        }
    }

    /// The standard normal pair (z1, z2) of vehicle `vehicle` at `tick`.
    pub fn normals(&self, tick: u64, vehicle: u64) -> (f64, f64) {
        let u2 = draw(self.seed, tick, vehicle, Stream::RadarFirst);
        let u3 = draw(self.seed, tick, vehicle, Stream::RadarSecond);
        // 1 - u2 is in (0, 1]: the logarithm is finite.
        let rho = (-2.0 * (1.0 - u2).ln()).sqrt();
        let angle = 2.0 * std::f64::consts::PI * u3;
        (rho * angle.cos(), rho * angle.sin())
    }

    /// What vehicle `vehicle` measures, given the true reading: the gap and the
    /// predecessor's speed (hence `dv`) with noise; own speed and acceleration exact. The
    /// leader (no radar target) and a noiseless radar get the true reading.
    pub fn measure(&self, truth: SensorReading, vehicle: usize) -> SensorReading {
        let Some(gap) = truth.gap else {
            return truth;
        };
        if self.gap_std == 0.0 && self.speed_std == 0.0 {
            return truth;
        }
        let (z1, z2) = self.normals(truth.tick, vehicle as u64);
        SensorReading {
            gap: Some(gap + self.gap_std * z1),
            // dv = predecessor speed - own speed: the noise of the former.
            dv: truth.dv + self.speed_std * z2,
            ..truth
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(gap: Option<f64>) -> SensorReading {
        SensorReading {
            tick: 7,
            gap,
            dv: -0.5,
            v: 20.0,
            a: 0.1,
        }
    }

    #[test]
    fn no_noise_and_the_leader_read_true_and_noise_is_the_box_muller_pair() {
        let exact = RadarNoise::new(&SensorConfig::default(), 1);
        assert_eq!(exact.measure(reading(Some(12.0)), 3), reading(Some(12.0)));
        let noisy = RadarNoise {
            gap_std: 0.5,
            speed_std: 0.2,
            seed: 1,
        };
        assert_eq!(noisy.measure(reading(None), 0), reading(None));
        let m = noisy.measure(reading(Some(12.0)), 3);
        let (z1, z2) = noisy.normals(7, 3);
        assert_eq!(m.gap, Some(12.0 + 0.5 * z1));
        assert_eq!(m.dv, -0.5 + 0.2 * z2);
        assert_eq!((m.v, m.a, m.tick), (20.0, 0.1, 7));
        // By hand from the spec's stream vectors at (1, 0, 1): U2 = 0.9139871959378112,
        // U3 = 0.06086841402204057.
        let (z1, z2) = noisy.normals(0, 1);
        let rho = (-2.0 * (1.0 - 0.9139871959378112f64).ln()).sqrt();
        let angle = 2.0 * std::f64::consts::PI * 0.06086841402204057;
        assert_eq!((z1, z2), (rho * angle.cos(), rho * angle.sin()));
        assert!(
            (z1 - 2.055_036_556).abs() < 1e-8 && (z2 - 0.826_645_614).abs() < 1e-8,
            "{z1} {z2}"
        );
    }
}
