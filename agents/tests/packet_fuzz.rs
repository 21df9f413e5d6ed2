//! The receiver's packet validator under arbitrary input (proptest): it never panics,
//! rejects everything out of its domain, and accepts what a real sender produces.

use iceoryx2_bb_container::vector::StaticVec;
use platoon_agents::vehicle::accept_packet;
use platoon_shared::gp::{GpBounds, GpHyper};
use platoon_shared::predictor::{GpModel, MbcPacket};
use platoon_shared::vehicle::Arrival;
use platoon_wire::{WirePacket, FORMAT_VERSION, MAX_HORIZON, MAX_WINDOW};
use proptest::prelude::*;

fn any_float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -50.0..50.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => any::<f64>(),
    ]
}

fn good_packet(sender: u32, tick_sent: u64) -> MbcPacket {
    MbcPacket {
        sender,
        tick_sent,
        horizon: vec![-1.0, -0.5, 0.0, 0.5, 1.0, 1.0, 0.8],
        gp: GpModel {
            hyper: GpHyper {
                lengthscale: 1.5,
                signal_var: 200.0,
                noise_var: 1e-3,
            },
            times: vec![-0.4, -0.3, -0.2, -0.1, 0.0],
            speeds: vec![27.0, 26.9, 26.8, 26.6, 26.4],
        },
        accel_bounds: [-4.0, 3.0],
    }
}

#[test]
fn a_real_packet_is_accepted_and_each_defect_is_rejected() {
    let bounds = GpBounds::default();
    let wire = WirePacket::from_packet(&good_packet(2, 10)).unwrap();
    assert_eq!(
        accept_packet(&wire, 3, 11, 7, &bounds).unwrap(),
        good_packet(2, 10)
    );
    let mut bad = wire.clone();
    bad.format_version = FORMAT_VERSION + 1;
    assert!(
        accept_packet(&bad, 3, 11, 7, &bounds).is_err(),
        "wrong version"
    );
    assert!(
        accept_packet(&wire, 4, 11, 7, &bounds).is_err(),
        "wrong sender"
    );
    assert!(
        accept_packet(&wire, 3, 10, 7, &bounds).is_err(),
        "sent at the arrival tick"
    );
    assert!(
        accept_packet(&wire, 3, 11, 5, &bounds).is_err(),
        "wrong horizon length"
    );
    let mut nan = good_packet(2, 10);
    nan.horizon[3] = f64::NAN;
    assert!(accept_packet(&WirePacket::from_packet(&nan).unwrap(), 3, 11, 7, &bounds).is_err());
    let mut wide = good_packet(2, 10);
    wide.gp.hyper.lengthscale = 50.0;
    assert!(accept_packet(&WirePacket::from_packet(&wide).unwrap(), 3, 11, 7, &bounds).is_err());
    for bounds_pair in [[f64::NAN, 3.0], [1.0, 3.0], [-4.0, -1.0], [-1e9, 3.0]] {
        let mut odd = good_packet(2, 10);
        odd.accel_bounds = bounds_pair;
        assert!(
            accept_packet(&WirePacket::from_packet(&odd).unwrap(), 3, 11, 7, &bounds).is_err(),
            "{bounds_pair:?}"
        );
    }
    let mut back = good_packet(2, 10);
    back.gp.times.swap(1, 2);
    assert!(accept_packet(&WirePacket::from_packet(&back).unwrap(), 3, 11, 7, &bounds).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_packets_never_panic_and_accepted_ones_are_in_domain(
        version in prop_oneof![Just(FORMAT_VERSION), any::<u32>()],
        sender in 0u32..12,
        tick_sent in 0u64..40,
        tick in 0u64..40,
        receiver in 0u32..12,
        horizon in prop::collection::vec(any_float(), 0..=MAX_HORIZON),
        hyper in prop::array::uniform3(any_float()),
        times in prop::collection::vec(any_float(), 0..=MAX_WINDOW),
        speeds in prop::collection::vec(any_float(), 0..=MAX_WINDOW),
        accel_bounds in prop::array::uniform2(any_float()),
    ) {
        let wire = WirePacket {
            format_version: version,
            sender,
            tick_sent,
            horizon: StaticVec::try_from(horizon.as_slice()).unwrap(),
            hyper,
            times: StaticVec::try_from(times.as_slice()).unwrap(),
            speeds: StaticVec::try_from(speeds.as_slice()).unwrap(),
            accel_bounds,
        };
        if let Ok(p) = accept_packet(&wire, receiver, tick, 7, &GpBounds::default()) {
            prop_assert_eq!(p.sender + 1, receiver);
            prop_assert!(p.tick_sent < tick);
            prop_assert_eq!(p.horizon.len(), 7);
            prop_assert!(p.horizon.iter().all(|a| a.is_finite()));
            prop_assert!(p.gp.speeds.iter().chain(&p.gp.times).all(|x| x.is_finite()));
            prop_assert!(p.gp.times.windows(2).all(|w| w[1] > w[0]));
            let [lo, hi] = p.accel_bounds;
            prop_assert!((-20.0..=0.0).contains(&lo) && (0.0..=20.0).contains(&hi));
        }
    }
}

/// What every controller kind really sends is accepted by the receiving process, also
/// when the configured GP box excludes the spec's first start (1, 100, 1e-2): a DHMPC
/// vehicle sent that start unclamped, its follower's process refused it, and `run`
/// drifted from `sim` (found by the config fuzz test).
#[test]
fn packets_real_senders_make_pass_the_receivers_check() {
    use platoon_shared::config::parse;
    use platoon_shared::vehicle::{VehicleController, VehicleSetup};
    use platoon_shared::world::{World, WorldSetup};
    for controller in ["dhmpc", "dhsmpc", "dh-dhsmpc"] {
        for gp in [
            "",
            "signal_var = [1e-300, 1e-300]",
            "lengthscale = [3600.0, 3600.0]\nnoise_var = [1e4, 1e4]",
        ] {
            let text = format!("controller = \"{controller}\"\n[gp]\n{gp}\n");
            let config = parse(std::path::Path::new("c.toml"), &text).unwrap();
            let world = World::new(WorldSetup::from_config(&config));
            let mut sender = VehicleController::new(VehicleSetup::from_config(&config, 0));
            let Some(packet) = sender.step(&world.reading(0, 0), Arrival::default()).packet else {
                continue; // a failed fit sends nothing, in sim and run alike
            };
            let wire = WirePacket::from_packet(&packet).unwrap();
            let bounds = config.gp_fit_options().bounds;
            let accepted = accept_packet(&wire, 1, 1, config.horizon, &bounds);
            assert_eq!(accepted.ok(), Some(packet), "{controller}, {gp:?}");
        }
    }
}
