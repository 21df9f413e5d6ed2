//! Mixed fleets and model mismatch (scenarios.md section 3): what each vehicle ends up
//! with, the errors of bad entries, and the plant's saturation.

use std::path::Path;

use platoon_shared::config::{self, ConfigError, PlantModel, ScenarioConfig};
use platoon_shared::predictor::ControllerKind;
use platoon_shared::world::{World, WorldSetup};

fn parse(text: &str) -> Result<ScenarioConfig, ConfigError> {
    config::parse(Path::new("fleet.toml"), text)
}

fn refusal(text: &str) -> String {
    parse(text).expect_err(text).to_string()
}

const FLEET: &str = r#"
vehicles = 6
controller = "dhmpc"

[[vehicle_override]]
ids = [2, 3]
length = 16.5
a_min = -3.0
u_min = -3.0

[[vehicle_override]]
ids = [3]
u_min = -2.5
controller = "acc"

[[plant_override]]
ids = [3, 5]
f = 4.0

[[plant_override]]
ids = [5]
f = 5.0
u_max = 2.0
"#;

#[test]
fn entries_apply_in_file_order_and_a_later_one_wins_per_key() {
    let c = parse(FLEET).unwrap();
    let truck = c.vehicle_model(2);
    assert_eq!((truck.length, truck.a_min, truck.u_min), (16.5, -3.0, -3.0));
    assert_eq!(truck.f, 10.0, "untouched keys keep [vehicle]'s value");
    let v3 = c.vehicle_model(3);
    assert_eq!((v3.length, v3.u_min), (16.5, -2.5));
    assert_eq!(
        c.vehicle_model(4),
        c.vehicle,
        "an unnamed vehicle is [vehicle]"
    );
    let kinds: Vec<ControllerKind> = (0..6).map(|i| c.controller_of(i)).collect();
    use ControllerKind::{Acc, Dhmpc};
    assert_eq!(kinds, [Dhmpc, Dhmpc, Dhmpc, Acc, Dhmpc, Dhmpc]);
    // The model the MPC plans with is the vehicle's; a plant override does not reach it.
    assert_eq!(c.params_of(3).f, 10.0);
    assert_eq!(c.params_of(3).u_min, -2.5);
    assert_eq!(c.params_of(5), c.follower_params());
    // The plant: the vehicle's model, then the plant entries.
    assert_eq!(
        c.plant_model(3),
        PlantModel {
            f: 4.0,
            length: 16.5,
            d_standstill: 2.0,
            accel: [-3.0, 3.0],
            input: [-2.5, 3.0],
        }
    );
    let p5 = c.plant_model(5);
    assert_eq!((p5.f, p5.input), (5.0, [-4.0, 2.0]));
}

#[test]
fn bad_entries_are_named_by_their_place_in_the_file() {
    for (entry, expected) in [
        (
            "[[vehicle_override]]\nids = [6]\nlength = 3.0\n",
            "fleet.toml: vehicle_override[2].ids: vehicle 6 is not in the platoon (ids are 0 to 5, 0 the leader)",
        ),
        (
            "[[vehicle_override]]\nids = []\nlength = 3.0\n",
            "fleet.toml: vehicle_override[2].ids: needs at least one vehicle id",
        ),
        (
            "[[vehicle_override]]\nids = [1]\nmass = 3.0\n",
            "fleet.toml: vehicle_override[2].mass: unknown key",
        ),
        (
            "[[vehicle_override]]\nids = [1]\na_min = 1.0\n",
            "fleet.toml: vehicle_override[2].a_min: must be in [-20, 0]",
        ),
        (
            "[[vehicle_override]]\nids = [1]\ncontroller = \"fast\"\n",
            "fleet.toml: vehicle_override[2].controller: expected one of \"dhmpc\", \"dhsmpc\", \"dh-dhsmpc\", \"acc\"",
        ),
        (
            "[[vehicle_override]]\nlength = 3.0\n",
            "fleet.toml: vehicle_override[2].ids: missing",
        ),
        (
            "[[plant_override]]\nids = [1]\nd_standstill = 3.0\n",
            "fleet.toml: plant_override[2].d_standstill: unknown key",
        ),
        (
            "[[plant_override]]\nids = [1]\nf = 11.0\n",
            "fleet.toml: plant_override[2].f: must be at most 1 / ts = 10 per second",
        ),
    ] {
        let line = refusal(&format!("{FLEET}\n{entry}"));
        assert!(line.starts_with(expected), "{entry}:\n{line}\nexpected {expected}");
        assert!(!line.contains('\n'));
    }
}

#[test]
fn the_plant_saturates_at_its_own_limits() {
    let c = parse(FLEET).unwrap();
    let mut world = World::new(WorldSetup::from_config(&c));
    // Everyone commands -4 (a car's emergency brake) for a tick, then +3.
    world.step(&[-4.0; 6]);
    let a: Vec<f64> = world.bodies().iter().map(|b| b.accel).collect();
    // ts f = 1 for the cars: a+ = u. Vehicle 2: input fine (-3 limit, as its a_min) →
    // clamped to -3. Vehicle 3: input clamped to -2.5, then a+ = 0.6 * 0 + 0.4 * -2.5.
    // Vehicle 5: f = 5: a+ = 0.5 * -4.
    // (Limits pass 1e-6 of rounding: see the next test.)
    let near = |x: f64, y: f64| (x - y).abs() <= 1.01e-6;
    assert_eq!(a[0], -4.0);
    assert!(near(a[2], -3.0), "{}", a[2]);
    assert!(near(a[3], 0.4 * -2.5), "{}", a[3]);
    assert!(near(a[5], -2.0), "{}", a[5]);
    world.step(&[3.0; 6]);
    assert!(near(world.bodies()[5].accel, 0.5 * -2.0 + 0.5 * 2.0));
    // The truck's length is what its gap is measured to.
    let start = World::new(WorldSetup::from_config(&c));
    let spacing = |i: usize| start.bodies()[i - 1].position - start.bodies()[i].position;
    assert!((spacing(2) - (16.5 + 0.7 * 27.0 + 2.0)).abs() < 1e-9);
    assert!((spacing(4) - (5.0 + 0.7 * 27.0 + 2.0)).abs() < 1e-9);
    assert!((start.gap(2).unwrap() - (0.7 * 27.0 + 2.0)).abs() < 1e-9);
}

#[test]
fn a_plant_that_is_its_model_never_saturates_a_command_the_check_allows() {
    let c = parse("vehicles = 2").unwrap();
    let plant = c.plant_model(1);
    // The tick accepts inputs up to 1e-6 beyond the bounds (solver rounding); the plant
    // applies them as they are.
    for u in [-4.0 - 1e-7, -4.0, 0.0, 3.0, 3.0 + 9e-7] {
        assert_eq!(plant.saturate(u), u);
    }
    assert_eq!(plant.saturate(-7.0), -4.0 - 1e-6);
}
