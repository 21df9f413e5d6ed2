//! The physical world of a run: every vehicle's plant, the radar, and collisions
//! (formulation section 6).
//!
//! The plant is the controllers' own forward-Euler model, with two physical limits the
//! model lacks: speed never goes below zero, and a stopped vehicle does not accelerate
//! backwards. Each vehicle has its own plant ([`PlantModel`]: drive line, length and
//! limits, `[[vehicle_override]]` and `[[plant_override]]`), which saturates: the input
//! is clamped to its actuator limits and the acceleration to its acceleration limits
//! (clamps that never bind when the plant is the controller's model). Collisions
//! (gap < 0) are recorded once per episode and never stop a run.

use crate::config::PlantModel;
use crate::metrics::EpisodeTracker;
use crate::runlog::Event;
use crate::vehicle::SensorReading;

/// The numbers the world needs.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldSetup {
    /// Sampling time (s).
    pub ts: f64,
    /// Time gap of the initial spacing (s).
    pub tau: f64,
    /// Speed of every vehicle at tick 0 (m/s).
    pub initial_speed: f64,
    /// Each vehicle's plant, leader first.
    pub plants: Vec<PlantModel>,
}

/// One vehicle's physical state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Rear-bumper position (m).
    pub position: f64,
    /// Speed (m/s).
    pub speed: f64,
    /// Acceleration (m/s^2).
    pub accel: f64,
}

/// A quantity of the world that stopped being a finite number.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("vehicle {vehicle}: {quantity} is not a finite number ({value})")]
pub struct NonFinite {
    /// The vehicle (0 = leader).
    pub vehicle: u32,
    /// What it is: `position`, `speed`, `acceleration` or `gap`.
    pub quantity: &'static str,
    /// The value (NaN or an infinity).
    pub value: f64,
}

/// All vehicles' plants.
#[derive(Clone, Debug)]
pub struct World {
    setup: WorldSetup,
    bodies: Vec<Body>,
    episodes: EpisodeTracker,
}

impl WorldSetup {
    /// The world of scenario `config`.
    pub fn from_config(config: &crate::config::ScenarioConfig) -> Self {
        Self {
            ts: config.ts,
            tau: config.tau,
            initial_speed: config.initial_speed,
            plants: (0..config.vehicles)
                .map(|i| config.plant_model(i))
                .collect(),
        }
    }

    /// Vehicles, leader included.
    pub fn vehicles(&self) -> usize {
        self.plants.len()
    }
}

impl World {
    /// Tick 0: every vehicle at the initial speed, a = 0, at its desired gap (its own
    /// length and standstill distance).
    pub fn new(setup: WorldSetup) -> Self {
        let v = setup.initial_speed;
        let spacing = |p: &PlantModel| p.length + setup.tau * v + p.d_standstill;
        let followers = setup.plants.get(1..).unwrap_or_default();
        let uniform = followers
            .windows(2)
            .all(|w| spacing(&w[0]) == spacing(&w[1]));
        let mut position = 0.0;
        let bodies = (0..setup.vehicles())
            .map(|i| {
                if i > 0 {
                    // Identical vehicles: i times the spacing, the paper's start exactly
                    // (a running sum rounds differently).
                    position = if uniform {
                        -(i as f64) * spacing(&setup.plants[1])
                    } else {
                        position - spacing(&setup.plants[i])
                    };
                }
                Body {
                    position,
                    speed: v,
                    accel: 0.0,
                }
            })
            .collect();
        let vehicles = setup.vehicles();
        Self {
            setup,
            bodies,
            episodes: EpisodeTracker::new(vehicles),
        }
    }

    /// A world whose vehicles are in the given states (leader first, one body per plant
    /// of `setup`): a start other than the paper's, e.g. to test what keeps a gap.
    pub fn from_bodies(setup: WorldSetup, bodies: Vec<Body>) -> Self {
        let vehicles = setup.vehicles();
        debug_assert_eq!(bodies.len(), vehicles);
        Self {
            setup,
            bodies,
            episodes: EpisodeTracker::new(vehicles),
        }
    }

    /// Vehicle `i`'s plant.
    pub fn plant(&self, i: usize) -> &PlantModel {
        &self.setup.plants[i]
    }

    /// The bodies, leader first.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Gap of vehicle `i` to its predecessor (m); `None` for the leader.
    pub fn gap(&self, i: usize) -> Option<f64> {
        (i > 0).then(|| {
            self.bodies[i - 1].position - self.bodies[i].position - self.setup.plants[i].length
        })
    }

    /// What vehicle `i` measures at the start of `tick`.
    pub fn reading(&self, i: usize, tick: u64) -> SensorReading {
        let me = self.bodies[i];
        SensorReading {
            tick,
            gap: self.gap(i),
            dv: if i > 0 {
                self.bodies[i - 1].speed - me.speed
            } else {
                0.0
            },
            v: me.speed,
            a: me.accel,
        }
    }

    /// `Err` naming the first vehicle and quantity (position, speed, acceleration, gap)
    /// that is not a finite number. Every valid config keeps the world finite (its
    /// physical ranges see to that); this is the tripwire that stops a run before a NaN
    /// reaches the controllers, the log or the metrics.
    pub fn check_finite(&self) -> Result<(), NonFinite> {
        for (i, body) in self.bodies.iter().enumerate() {
            let gap = self.gap(i).unwrap_or(0.0);
            let quantities = [
                ("position", body.position),
                ("speed", body.speed),
                ("acceleration", body.accel),
                ("gap", gap),
            ];
            if let Some((quantity, value)) = quantities.into_iter().find(|(_, x)| !x.is_finite()) {
                return Err(NonFinite {
                    vehicle: i as u32,
                    quantity,
                    value,
                });
            }
        }
        Ok(())
    }

    /// Applies one input per vehicle for one tick (clamped to the vehicle's actuator
    /// limits); returns the collisions that began.
    pub fn step(&mut self, inputs: &[f64]) -> Vec<Event> {
        let ts = self.setup.ts;
        for ((body, &u), plant) in self.bodies.iter_mut().zip(inputs).zip(&self.setup.plants) {
            let (v, a) = plant.step(ts, body.speed, body.accel, u);
            body.position += ts * body.speed;
            body.speed = v;
            body.accel = a;
        }
        let observed: Vec<(Option<f64>, f64)> = (0..self.bodies.len())
            .map(|i| (self.gap(i), self.bodies[i].speed))
            .collect();
        self.episodes
            .observe_tick(0, &observed)
            .into_iter()
            .map(|c| Event::Collision {
                follower: c.follower,
                rel_speed: c.rel_speed,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car() -> PlantModel {
        PlantModel {
            f: 10.0,
            length: 5.0,
            d_standstill: 2.0,
            accel: [-4.0, 3.0],
            input: [-4.0, 3.0],
        }
    }

    fn setup() -> WorldSetup {
        WorldSetup {
            ts: 0.1,
            tau: 0.7,
            initial_speed: 27.0,
            plants: vec![car(); 3],
        }
    }

    #[test]
    fn starts_at_the_desired_gap() {
        let w = World::new(setup());
        for i in 1..3 {
            assert!((w.gap(i).unwrap() - (0.7 * 27.0 + 2.0)).abs() < 1e-12);
            assert_eq!(w.reading(i, 0).dv, 0.0);
        }
        assert_eq!(w.gap(0), None);
    }

    #[test]
    fn plant_follows_the_forward_euler_model() {
        let mut w = World::new(setup());
        w.step(&[1.0, 0.0, -4.0]);
        let b = w.bodies();
        // a+ = (1 - ts f) a + ts f u = u with ts f = 1; v+ = v + ts a (a was 0).
        assert_eq!((b[0].accel, b[0].speed), (1.0, 27.0));
        assert_eq!(b[0].position, 2.7);
        w.step(&[1.0, 0.0, -4.0]);
        assert!((w.bodies()[0].speed - 27.1).abs() < 1e-12);
        assert!((w.bodies()[2].speed - 26.6).abs() < 1e-12);
    }

    #[test]
    fn a_stopped_vehicle_neither_reverses_nor_accelerates_backwards() {
        let mut w = World::new(WorldSetup {
            initial_speed: 0.3,
            ..setup()
        });
        for _ in 0..5 {
            w.step(&[-4.0, -4.0, -4.0]);
        }
        for b in w.bodies() {
            assert_eq!(b.speed, 0.0);
            assert!(b.accel >= 0.0);
        }
    }

    #[test]
    fn a_world_that_leaves_the_finite_numbers_names_the_vehicle_and_quantity() {
        let mut w = World::new(WorldSetup {
            initial_speed: 1e307,
            tau: 0.0,
            ..setup()
        });
        assert_eq!(w.check_finite(), Ok(()));
        // Every position grows by ts v = 1e306 a tick; the leader, furthest ahead, is the
        // first to overflow (after about 180 ticks).
        for _ in 0..300 {
            w.step(&[0.0, 0.0, 0.0]);
        }
        let err = w.check_finite().unwrap_err();
        assert_eq!((err.vehicle, err.quantity), (0, "position"));
        assert!(err.value.is_infinite());
        assert_eq!(
            err.to_string(),
            "vehicle 0: position is not a finite number (inf)"
        );
    }

    #[test]
    fn a_collision_is_reported_once_per_episode_and_the_world_goes_on() {
        let mut w = World::new(WorldSetup {
            initial_speed: 10.0,
            ..setup()
        });
        let mut first = Vec::new();
        for t in 0..80 {
            // The leader brakes hard; the others keep going.
            for e in w.step(&[-4.0, 0.0, 0.0]) {
                first.push((t, e));
            }
        }
        let followers: Vec<u32> = first
            .iter()
            .map(|(_, e)| match e {
                Event::Collision {
                    follower,
                    rel_speed,
                } => {
                    assert!(*rel_speed > 0.0);
                    *follower
                }
                other => panic!("{other:?}"),
            })
            .collect();
        assert_eq!(
            followers,
            vec![1],
            "one episode, follower 1 (follower 2 keeps its gap)"
        );
        assert!(
            w.gap(1).unwrap() < 0.0,
            "the record goes on through the collision"
        );
    }
}
