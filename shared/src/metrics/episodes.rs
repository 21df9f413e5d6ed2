//! Collision episodes: the one definition the world, the run summary and the report share.
//!
//! An episode is a stretch of consecutive ticks in which a follower's gap to its
//! predecessor is negative; it is reported once, at its first tick, with the follower's
//! speed minus the predecessor's at that tick. A collision never stops a run, so one
//! follower can have several episodes.

use serde::Serialize;

use crate::runlog::TickRecord;

/// One collision episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Collision {
    /// First tick of the episode.
    pub tick: u64,
    /// The vehicle behind (1-based follower index).
    pub follower: u32,
    /// Follower speed minus predecessor speed (m/s).
    pub rel_speed: f64,
}

/// Which followers are inside an episode, tick after tick.
#[derive(Clone, Debug, Default)]
pub struct EpisodeTracker {
    colliding: Vec<bool>,
}

impl EpisodeTracker {
    /// A tracker for a platoon of `vehicles` (leader included), nobody colliding.
    pub fn new(vehicles: usize) -> Self {
        Self {
            colliding: vec![false; vehicles],
        }
    }

    /// Notes vehicle `i`'s gap at one tick (`None`: no gap known, which ends an episode);
    /// returns whether an episode begins here.
    pub fn observe(&mut self, i: usize, gap: Option<f64>) -> bool {
        if i >= self.colliding.len() {
            self.colliding.resize(i + 1, false);
        }
        let overlapping = gap.is_some_and(|g| g < 0.0);
        let begins = overlapping && !self.colliding[i];
        self.colliding[i] = overlapping;
        begins
    }

    /// Notes every follower of one tick's vehicles, as (gap, speed) leader first; returns
    /// the episodes that begin, in follower order.
    pub fn observe_tick(&mut self, tick: u64, vehicles: &[(Option<f64>, f64)]) -> Vec<Collision> {
        let mut begun = Vec::new();
        for i in 1..vehicles.len() {
            if self.observe(i, vehicles[i].0) {
                begun.push(Collision {
                    tick,
                    follower: i as u32,
                    rel_speed: vehicles[i].1 - vehicles[i - 1].1,
                });
            }
        }
        for i in vehicles.len().max(1)..self.colliding.len() {
            self.colliding[i] = false;
        }
        begun
    }

    /// Notes one recorded tick.
    pub fn observe_record(&mut self, record: &TickRecord) -> Vec<Collision> {
        let vehicles: Vec<(Option<f64>, f64)> =
            record.vehicles.iter().map(|v| (v.gap, v.speed)).collect();
        self.observe_tick(record.tick, &vehicles)
    }
}

/// Every episode of a sequence of records, in tick order then follower order.
pub fn collisions_of<'a>(records: impl IntoIterator<Item = &'a TickRecord>) -> Vec<Collision> {
    let mut tracker = EpisodeTracker::default();
    records
        .into_iter()
        .flat_map(|r| tracker.observe_record(r))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_episode_per_negative_stretch_reported_at_its_first_tick() {
        let gaps = [1.0, -0.5, -1.0, 0.2, -0.1, -0.1, 3.0];
        let mut tracker = EpisodeTracker::new(2);
        let begun: Vec<u64> = gaps
            .iter()
            .enumerate()
            .flat_map(|(t, &g)| tracker.observe_tick(t as u64, &[(None, 10.0), (Some(g), 12.0)]))
            .map(|c| {
                assert_eq!((c.follower, c.rel_speed), (1, 2.0));
                c.tick
            })
            .collect();
        assert_eq!(begun, vec![1, 4]);
    }

    #[test]
    fn a_missing_gap_or_vehicle_ends_an_episode() {
        let mut tracker = EpisodeTracker::new(3);
        assert!(tracker.observe(2, Some(-1.0)));
        assert!(!tracker.observe(2, Some(-1.0)));
        assert!(!tracker.observe(2, None));
        assert!(tracker.observe(2, Some(-1.0)));
        // A tick with only two vehicles ends vehicle 2's episode.
        tracker.observe_tick(5, &[(None, 0.0), (Some(1.0), 0.0)]);
        assert!(tracker.observe(2, Some(-1.0)));
    }
}
