//! The safety shield (`platoon_shared::shield`): it never lets the gap fall below the
//! margin from a safe start whatever the predecessor does within its bounds (a property
//! test through the real plant), and it is least restrictive (a brute-force search finds
//! no larger safe input, and just above its choice a predecessor within bounds breaks the
//! margin).

use platoon_shared::config::PlantModel;
use platoon_shared::shield::{shield, worst_margin, ShieldModel, ShieldState, SLACK};
use platoon_shared::world::{Body, World, WorldSetup};
use proptest::prelude::*;

const TS: f64 = 0.1;
const MARGIN: f64 = 0.5;

fn plant(f: f64, accel: [f64; 2], input: [f64; 2]) -> PlantModel {
    PlantModel {
        f,
        length: 5.0,
        d_standstill: 2.0,
        accel,
        input,
    }
}

fn model(p: PlantModel) -> ShieldModel {
    ShieldModel {
        ts: TS,
        plant: p,
        margin: MARGIN,
    }
}

/// The predecessor's braking bound as the shield must assume it: the plant lets an
/// acceleration pass 1e-6 beyond its limit (solver rounding).
fn bound(p: &PlantModel) -> f64 {
    p.accel[0] - platoon_shared::config::fleet::SATURATION_TOLERANCE
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    /// From any safe start, with any drive lines (0 < ts f <= 1), a predecessor driven by
    /// arbitrary inputs within its bounds through its own drive line, and a follower
    /// commanding anything, the shielded follower keeps the gap >= margin every tick.
    #[test]
    fn the_gap_never_falls_below_the_margin(
        v in 0.0..35.0f64,
        a in -4.0..3.0f64,
        v_pred in 0.0..35.0f64,
        a_pred in -3.0..2.0f64,
        extra_gap in 0.0..30.0f64,
        f_follow in 0.5..10.0f64,
        f_pred in 0.5..10.0f64,
        pred_inputs in prop::collection::vec(-3.0..2.0f64, 300),
        commands in prop::collection::vec(-10.0..10.0f64, 300),
    ) {
        let follower = plant(f_follow, [-4.0, 3.0], [-4.0, 3.0]);
        let pred = plant(f_pred, [-3.0, 2.0], [-3.0, 2.0]);
        let m = model(follower);
        // The smallest gap u_min keeps safe, plus some.
        let probe = |gap: f64| ShieldState { v, a, gap, v_pred, a_pred_min: bound(&pred) };
        let needed = MARGIN - worst_margin(&m, &probe(0.0), follower.input[0]);
        let gap0 = (needed - MARGIN).max(MARGIN) + extra_gap;
        let setup = WorldSetup { ts: TS, tau: 0.0, initial_speed: 0.0, plants: vec![pred, follower] };
        let mut world = World::from_bodies(setup, vec![
            Body { position: gap0 + follower.length, speed: v_pred, accel: a_pred },
            Body { position: 0.0, speed: v, accel: a },
        ]);
        for (u_pred, command) in pred_inputs.iter().zip(&commands) {
            let me = world.bodies()[1];
            let state = ShieldState {
                v: me.speed,
                a: me.accel,
                gap: world.gap(1).unwrap(),
                v_pred: world.bodies()[0].speed,
                a_pred_min: bound(&pred),
            };
            let decision = shield(&m, &state, *command);
            prop_assert!(decision.worst_margin >= 0.0, "a safe start stays safe: {decision:?}");
            world.step(&[*u_pred, decision.u]);
            let gap = world.gap(1).unwrap();
            prop_assert!(gap >= MARGIN - 1e-9, "gap {gap} below the margin");
        }
    }
}

/// The largest safe input on a fine grid of [u_min, u_max], by exhaustive search.
fn largest_safe_by_search(m: &ShieldModel, s: &ShieldState) -> Option<f64> {
    let (lo, hi) = (m.plant.input[0], m.plant.input[1]);
    let steps = 4_000;
    (0..=steps)
        .map(|i| lo + (hi - lo) * i as f64 / steps as f64)
        .filter(|&u| worst_margin(m, s, u) >= SLACK)
        .reduce(f64::max)
}

/// The gap path of the follower applying `u` then u_min against a predecessor applying
/// `pred_inputs` through its drive line in the real plant: its smallest gap minus margin.
fn margin_against(
    m: &ShieldModel,
    s: &ShieldState,
    pred: PlantModel,
    u: f64,
    pred_inputs: &[f64],
) -> f64 {
    let setup = WorldSetup {
        ts: TS,
        tau: 0.0,
        initial_speed: 0.0,
        plants: vec![pred, m.plant],
    };
    let mut world = World::from_bodies(
        setup,
        vec![
            Body {
                position: s.gap + m.plant.length,
                speed: s.v_pred,
                accel: s.a_pred_min.max(pred.accel[0]),
            },
            Body {
                position: 0.0,
                speed: s.v,
                accel: s.a,
            },
        ],
    );
    let mut worst = f64::INFINITY;
    for (k, up) in pred_inputs.iter().enumerate() {
        world.step(&[*up, if k == 0 { u } else { m.u_min() }]);
        worst = worst.min(world.gap(1).unwrap() - m.margin);
    }
    worst
}

#[test]
fn the_shield_is_the_largest_safe_input_and_no_larger_one_is_safe() {
    let follower = plant(10.0, [-4.0, 3.0], [-4.0, 3.0]);
    let pred = plant(10.0, [-4.0, 3.0], [-4.0, 3.0]);
    let m = model(follower);
    let mut binding = 0;
    for v in [0.0, 2.0, 10.0, 20.0, 27.0] {
        for v_pred in [0.0, 5.0, 20.0, 27.0] {
            for gap in [0.6, 1.5, 3.0, 6.0, 10.0, 15.0, 20.0, 25.0, 35.0] {
                for a in [-4.0, 0.0, 2.0] {
                    let s = ShieldState {
                        v,
                        a,
                        gap,
                        v_pred,
                        a_pred_min: bound(&pred),
                    };
                    let d = shield(&m, &s, 3.0);
                    match largest_safe_by_search(&m, &s) {
                        None => assert_eq!(d.u, -4.0, "{s:?}"),
                        Some(best) => {
                            // The search's grid is 1.75e-3 wide: the shield is within it
                            // above the best grid point, never below it.
                            assert!(
                                d.u >= best - 1e-6 && d.u <= best + 1.8e-3,
                                "{s:?}: {} vs {best}",
                                d.u
                            );
                            assert!(worst_margin(&m, &s, d.u) >= 0.0);
                        }
                    }
                    if d.acted && d.worst_margin >= 0.0 {
                        binding += 1;
                        // Least restrictive: just above its choice, the predecessor
                        // braking flat out (an input within bounds, through its own
                        // drive line from a_min) breaks the margin.
                        let hard = vec![pred.input[0]; 600];
                        assert!(
                            margin_against(&m, &s, pred, d.u + 1e-3, &hard) < 0.0,
                            "{s:?}"
                        );
                        assert!(margin_against(&m, &s, pred, d.u, &hard) >= -1e-9, "{s:?}");
                    }
                }
            }
        }
    }
    assert!(
        binding >= 10,
        "the grid has states where the shield binds ({binding})"
    );
}

#[test]
fn a_safe_command_passes_unchanged_and_an_unsafe_start_brakes_fully() {
    let car = plant(10.0, [-4.0, 3.0], [-4.0, 3.0]);
    let m = model(car);
    let far = ShieldState {
        v: 27.0,
        a: 0.0,
        gap: 60.0,
        v_pred: 27.0,
        a_pred_min: -4.0,
    };
    let d = shield(&m, &far, 1.0);
    assert_eq!((d.u, d.acted), (1.0, false));
    let close = ShieldState { gap: 0.2, ..far };
    let d = shield(&m, &close, 1.0);
    assert_eq!((d.u, d.acted), (-4.0, true));
    assert!(d.worst_margin < 0.0);
    // At standstill behind a stopped predecessor, at the margin: creeping forward is
    // refused, standing still is safe (no chatter between the two).
    let stopped = ShieldState {
        v: 0.0,
        a: 0.0,
        gap: 0.5,
        v_pred: 0.0,
        a_pred_min: -4.0,
    };
    let d = shield(&m, &stopped, 1.0);
    assert!(
        d.u <= 0.0 + 1e-9 && worst_margin(&m, &stopped, d.u) >= 0.0,
        "{d:?}"
    );
    // A truck's weaker brakes need more room than a car's at the same speeds.
    let truck = model(plant(10.0, [-3.0, 3.0], [-3.0, 3.0]));
    let s = ShieldState {
        v: 27.0,
        a: 0.0,
        gap: 20.9,
        v_pred: 27.0,
        a_pred_min: -4.0,
    };
    assert!(
        worst_margin(&truck, &s, -3.0) < 0.0,
        "a truck at the car's 0.7 s gap is not safe"
    );
    assert!(worst_margin(&m, &s, -4.0) >= 0.0, "a car is");
}

fn config_error(text: &str) -> String {
    platoon_shared::config::parse(std::path::Path::new("s.toml"), text)
        .expect_err(text)
        .to_string()
}

#[test]
fn the_shield_and_prediction_settings_are_checked_by_name() {
    let on = platoon_shared::config::parse(
        std::path::Path::new("s.toml"),
        "[shield]\nenabled = true\n[mpc]\nprediction = \"consistent\"\n",
    )
    .unwrap();
    assert!(on.shield.enabled);
    assert_eq!(on.shield.margin, 0.5);
    assert_eq!(on.shield.noise_sigmas, 3.0);
    for (text, field) in [
        ("[shield]\nmargin = -1.0\n", "shield.margin"),
        ("[shield]\nnoise_sigmas = 11.0\n", "shield.noise_sigmas"),
        ("[shield]\nenabled = 1\n", "shield.enabled"),
        ("[shield]\nbrake = true\n", "brake"),
        ("[mpc]\nprediction = \"clamped\"\n", "mpc.prediction"),
        (
            "[shield]\nenabled = true\n[[vehicle_override]]\nids = [3]\nu_min = 0.0\n",
            "vehicle_override[0].u_min",
        ),
    ] {
        let message = config_error(text);
        assert!(message.contains(field), "{text}: {message}");
        assert!(!message.contains("ShieldConfig"), "{message}");
    }
}

/// The shield's setup takes the predecessor's bound from its plant, and a packet can only
/// tighten it: a packet claiming a harder brake, or no brake at all, or not a number,
/// changes nothing but what can only be true.
#[test]
fn a_packet_tightens_the_predecessors_bound_and_never_loosens_it() {
    use platoon_shared::shield::ShieldSetup;
    use platoon_shared::vehicle::SensorReading;
    let mut config = platoon_shared::config::ScenarioConfig::default();
    config.shield.enabled = true;
    let setup = ShieldSetup::from_config(&config, 1).unwrap();
    assert!(
        ShieldSetup::from_config(&config, 0).is_none(),
        "the leader has none"
    );
    let reading = SensorReading {
        tick: 0,
        gap: Some(20.9),
        dv: 0.0,
        v: 27.0,
        a: 0.0,
    };
    let bound = |stated| setup.state(&reading, stated).unwrap().a_pred_min;
    let tol = platoon_shared::config::fleet::SATURATION_TOLERANCE;
    assert_eq!(bound(None), -4.0 - tol);
    assert_eq!(bound(Some(-3.0)), -3.0 - tol, "tightened");
    assert_eq!(bound(Some(-6.0)), -4.0 - tol, "never loosened");
    assert_eq!(
        bound(Some(2.0)),
        -tol,
        "a claim of no brake at all is read as 0"
    );
    assert_eq!(bound(Some(f64::NAN)), -4.0 - tol);
}
