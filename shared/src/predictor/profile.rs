//! The leader's speed reference: a piecewise-constant profile, or a drive cycle.
//!
//! The paper's scenario (Sec. V) drives the leader at 27 m/s, brakes it to a stop at
//! 15 s and restarts it to 25 m/s at 30 s; the sudden steps are what stress the platoon.
//! The profile is data (a config value) rather than code so that other scenarios can be
//! run; the leader evaluates it on ticks, v_ref(t) at t = tick ts (formulation §2).
//! A measured drive cycle (scenarios.md section 5) is a list of points instead, linear
//! between them.

use serde::{Deserialize, Serialize};

use crate::step::FieldError;

/// One piece of a [`SpeedProfile`]: `speed` from time `from` on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedSegment {
    /// Start time of the segment (s).
    pub from: f64,
    /// Reference speed from `from` on (m/s).
    pub speed: f64,
}

/// One point of a drive cycle: the reference speed at one time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfilePoint {
    /// Time (s).
    pub time: f64,
    /// Reference speed at that time (m/s).
    pub speed: f64,
}

/// A speed reference: piecewise constant (`segments`, in increasing `from`), or, when
/// `points` is not empty, linear between points of strictly increasing time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedProfile {
    /// The pieces, in order of their start times (unused when `points` has any).
    pub segments: Vec<SpeedSegment>,
    /// A drive cycle's points, in strictly increasing time; empty for a piecewise
    /// constant profile.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<ProfilePoint>,
}

impl Default for SpeedProfile {
    /// The paper's profile: 27 m/s for t < 15 s, 0 for 15 <= t < 30 s, 25 m/s after.
    fn default() -> Self {
        SpeedProfile {
            segments: vec![
                SpeedSegment {
                    from: 0.0,
                    speed: 27.0,
                },
                SpeedSegment {
                    from: 15.0,
                    speed: 0.0,
                },
                SpeedSegment {
                    from: 30.0,
                    speed: 25.0,
                },
            ],
            points: Vec::new(),
        }
    }
}

impl SpeedProfile {
    /// The reference speed at time `t` (s): the speed of the last segment whose `from` is
    /// at most `t`; before the first segment (or for a NaN `t`), the first segment's speed;
    /// 0 for a profile without segments. A drive cycle ([`SpeedProfile::points`]) is
    /// evaluated by [`SpeedProfile::interpolate`] instead.
    pub fn at(&self, t: f64) -> f64 {
        if !self.points.is_empty() {
            return self.interpolate(t);
        }
        let first = match self.segments.first() {
            Some(s) => s.speed,
            None => return 0.0,
        };
        self.segments
            .iter()
            .rev()
            .find(|s| s.from <= t)
            .map_or(first, |s| s.speed)
    }

    /// The drive cycle at time `t`: linear between the two points around `t`, the first
    /// point's speed before it (and for a NaN `t`), the last point's after it.
    pub fn interpolate(&self, t: f64) -> f64 {
        let (Some(first), Some(last)) = (self.points.first(), self.points.last()) else {
            return 0.0;
        };
        if !(t > first.time) {
            return first.speed;
        }
        if t >= last.time {
            return last.speed;
        }
        // The first point later than t; t > first.time, so it is not the first.
        let after = self.points.partition_point(|p| p.time <= t);
        let (a, b) = (self.points[after - 1], self.points[after]);
        a.speed + (t - a.time) / (b.time - a.time) * (b.speed - a.speed)
    }

    /// The reference at tick `tick` with sampling time `ts`: `at(tick ts)`, as the
    /// formulation evaluates it.
    pub fn at_tick(&self, tick: u64, ts: f64) -> f64 {
        self.at(tick as f64 * ts)
    }

    /// Checks the profile as a config value: at least one segment, finite start times in
    /// non-decreasing order, finite speeds >= 0. `prefix` is prepended to field names.
    pub fn validate(&self, prefix: &str) -> Result<(), FieldError> {
        if self.segments.is_empty() {
            return Err(FieldError::new(
                format!("{prefix}segments"),
                "needs at least one segment",
            ));
        }
        let mut previous = f64::NEG_INFINITY;
        for (i, s) in self.segments.iter().enumerate() {
            let field = |name: &str| format!("{prefix}segments[{i}].{name}");
            if !s.from.is_finite() {
                return Err(FieldError::new(field("from"), "must be a finite number"));
            }
            if s.from < previous {
                return Err(FieldError::new(
                    field("from"),
                    "must not be before the previous segment",
                ));
            }
            if !(s.speed.is_finite() && s.speed >= 0.0) {
                return Err(FieldError::new(
                    field("speed"),
                    "must be a finite number >= 0",
                ));
            }
            previous = s.from;
        }
        Ok(())
    }
}
