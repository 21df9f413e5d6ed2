use super::*;
use crate::config::ScenarioConfig;
use crate::runlog::TrajectoryDigest;

/// A short paper-like scenario: 3 vehicles, a packet every tick, no loss.
fn config() -> ScenarioConfig {
    ScenarioConfig {
        vehicles: 3,
        duration: 2.0,
        comm_period: 0.1,
        loss: 0.0,
        ..ScenarioConfig::default()
    }
}

/// Every controller's reply to the tick `start` began.
fn controller_replies(controllers: &mut [VehicleController], start: &TickStart) -> Vec<Reply> {
    controllers
        .iter_mut()
        .enumerate()
        .map(|(i, c)| {
            let out = c.step(&start.readings[i], start.inbox[i].clone());
            Reply::command(VehicleCommand::from_step(out, c.state().clone(), 0.0))
        })
        .collect()
}

fn controllers(c: &ScenarioConfig) -> Vec<VehicleController> {
    (0..c.vehicles)
        .map(|i| VehicleController::new(VehicleSetup::from_config(c, i as u32)))
        .collect()
}

#[test]
fn a_packet_sent_at_t_is_delivered_at_the_start_of_t_plus_1() {
    let c = config();
    let mut platoon = Platoon::new(&c, 1);
    let mut ctl = controllers(&c);
    let start = platoon.begin();
    assert!(
        start.deliveries.is_empty(),
        "nothing was sent before tick 0"
    );
    assert!(start
        .inbox
        .iter()
        .all(|a| a.packet.is_none() && a.lost == 0));
    let replies = controller_replies(&mut ctl, &start);
    platoon.finish(start, replies, Vec::new()).unwrap();
    let start = platoon.begin();
    assert_eq!(start.tick, 1);
    assert_eq!(start.deliveries.len(), 2, "one per follower");
    for d in &start.deliveries {
        assert!(d.delivered && d.tick_sent == 0 && d.sender + 1 == d.receiver);
        let got = start.inbox[d.receiver as usize]
            .packet
            .as_ref()
            .expect("delivered");
        assert_eq!((got.sender, got.tick_sent), (d.sender, 0));
    }
}

#[test]
fn a_silent_sender_loses_its_delivery_and_the_record_says_so() {
    let c = config();
    let mut platoon = Platoon::new(&c, 1);
    let mut ctl = controllers(&c);
    let start = platoon.begin();
    let mut replies = controller_replies(&mut ctl, &start);
    replies[0] = Reply::Missing;
    platoon.finish(start, replies, Vec::new()).unwrap();
    let start = platoon.begin();
    let from_leader = start
        .deliveries
        .iter()
        .find(|d| d.sender == 0)
        .expect("scheduled");
    assert!(
        !from_leader.delivered && from_leader.silent,
        "the watchdog's vehicle sends nothing"
    );
    assert!(start
        .deliveries
        .iter()
        .filter(|d| d.sender != 0)
        .all(|d| !d.silent));
    assert!(start.inbox[1].packet.is_none());
    assert_eq!(start.inbox[1].lost, 1, "a silent sender's delivery is lost");
    assert_eq!(link_event(&start.deliveries, 1), LinkEvent::Lost);
    assert_eq!(link_event(&start.deliveries, 2), LinkEvent::Delivered);
}

#[test]
fn non_finite_and_out_of_bounds_commands_are_driven_by_the_watchdog_and_logged() {
    let c = config();
    let u_max = c.follower_params().u_max;
    for bad in [f64::NAN, f64::INFINITY, u_max + 0.5, -1e9] {
        let mut platoon = Platoon::new(&c, 1);
        let mut ctl = controllers(&c);
        let start = platoon.begin();
        let mut replies = controller_replies(&mut ctl, &start);
        if let Reply::Command(cmd) = &mut replies[2] {
            cmd.u = bad;
        }
        let record = platoon.finish(start, replies, Vec::new()).unwrap();
        let v = &record.vehicles[2];
        assert_eq!(v.status, SolveStatus::Watchdog, "u = {bad}");
        // Tick 0 of the watchdog holds the previous input (0 at the start).
        assert_eq!(v.input, 0.0);
        assert!(record
            .vehicles
            .iter()
            .all(|v| v.position.is_finite() && v.accel.is_finite()));
        let rejected: Vec<_> = record
            .events
            .iter()
            .filter(|e| matches!(e, Event::CommandRejected { vehicle: 2, .. }))
            .collect();
        assert_eq!(rejected.len(), 1, "u = {bad}: {:?}", record.events);
        assert!(!record
            .events
            .iter()
            .any(|e| matches!(e, Event::DeadlineMiss { .. })));
    }
}

#[test]
fn a_claimed_watchdog_status_or_an_unreadable_reply_is_rejected_and_rounding_is_not() {
    let c = config();
    let u_min = c.follower_params().u_min;
    let cases: [(f64, SolveStatus, bool); 4] = [
        (0.5, SolveStatus::Watchdog, false),
        (0.5, SolveStatus::Optimal, true),
        (u_min - INPUT_TOLERANCE / 2.0, SolveStatus::Optimal, true),
        (u_min - 2.0 * INPUT_TOLERANCE, SolveStatus::Optimal, false),
    ];
    for (u, status, applied) in cases {
        let mut platoon = Platoon::new(&c, 1);
        let mut ctl = controllers(&c);
        let start = platoon.begin();
        let mut replies = controller_replies(&mut ctl, &start);
        if let Reply::Command(cmd) = &mut replies[1] {
            (cmd.u, cmd.status) = (u, status);
        }
        let record = platoon.finish(start, replies, Vec::new()).unwrap();
        let v = &record.vehicles[1];
        assert_eq!(v.status != SolveStatus::Watchdog, applied, "{u} {status:?}");
        if applied {
            assert_eq!(v.input, u);
        }
    }
    let mut platoon = Platoon::new(&c, 1);
    let start = platoon.begin();
    let mut replies = controller_replies(&mut controllers(&c), &start);
    replies[2] = Reply::Unreadable("mode 7 is neither 0 nor 1".into());
    let record = platoon.finish(start, replies, Vec::new()).unwrap();
    assert_eq!(record.vehicles[2].status, SolveStatus::Watchdog);
    let reason = record.events.iter().find_map(|e| match e {
        Event::CommandRejected { vehicle: 2, reason } => Some(reason.as_str()),
        _ => None,
    });
    assert_eq!(reason, Some("mode 7 is neither 0 nor 1"));
}

#[test]
fn the_watchdog_holds_then_brakes_and_the_shadow_keeps_sensing() {
    let c = config();
    let mut platoon = Platoon::new(&c, 1);
    let mut ctl = controllers(&c);
    let mut inputs = Vec::new();
    for tick in 0..8 {
        let start = platoon.begin();
        let mut replies = controller_replies(&mut ctl, &start);
        if tick >= 2 {
            replies[2] = Reply::Missing;
        }
        let record = platoon
            .finish(
                start,
                replies,
                vec![Event::Note {
                    text: "mine".into(),
                }],
            )
            .unwrap();
        assert_eq!(
            record.events[0],
            Event::Note {
                text: "mine".into()
            },
            "the caller's events first"
        );
        if tick >= 2 {
            assert_eq!(record.vehicles[2].status, SolveStatus::Watchdog);
            assert!(record.events.contains(&Event::DeadlineMiss { vehicle: 2 }));
            let after = platoon.controller(2).state();
            let heard = after.last_packet.as_ref().map(|p| p.tick_sent);
            assert_eq!(
                heard,
                Some(tick - 1),
                "the shadow took in the tick's delivery"
            );
            assert_eq!(after.u_prev, record.vehicles[2].input);
            assert_eq!(record.vehicles[2].packet_age, Some(1));
            inputs.push(record.vehicles[2].input);
        }
    }
    let hold = c.watchdog.hold_ticks as usize;
    assert!(
        inputs[..hold].windows(2).all(|w| w[0] == w[1]),
        "held: {inputs:?}"
    );
    assert!(
        inputs[hold] < inputs[hold - 1] || inputs[hold] <= c.watchdog.brake_decel,
        "{inputs:?}"
    );
}

#[test]
fn the_same_replies_give_the_same_bits() {
    let run = || {
        let c = config();
        let mut platoon = Platoon::new(&c, 7);
        let mut ctl = controllers(&c);
        let mut digest = TrajectoryDigest::new();
        for _ in 0..c.ticks() {
            let start = platoon.begin();
            let replies = controller_replies(&mut ctl, &start);
            digest.update(&platoon.finish(start, replies, Vec::new()).unwrap());
        }
        digest.hex()
    };
    assert_eq!(run(), run());
}

#[test]
fn a_short_reply_list_counts_the_absent_vehicles_as_missing() {
    let c = config();
    let mut platoon = Platoon::new(&c, 1);
    let start = platoon.begin();
    let record = platoon.finish(start, Vec::new(), Vec::new()).unwrap();
    assert!(record
        .vehicles
        .iter()
        .all(|v| v.status == SolveStatus::Watchdog));
    assert_eq!(record.vehicles.len(), 3);
    assert_eq!(platoon.next_tick(), 1);
}

/// A platoon pushed outside the physical ranges (a config the validator would refuse)
/// stops at the tick whose plant left the finite numbers, naming vehicle and quantity.
#[test]
fn a_tick_that_leaves_the_finite_numbers_is_an_error() {
    let config = ScenarioConfig {
        initial_speed: f64::MAX,
        ..ScenarioConfig::default()
    };
    assert!(config.validate().is_err());
    let mut platoon = Platoon::new(&config, 1);
    let err = (0..100)
        .find_map(|_| {
            let start = platoon.begin();
            platoon.finish(start, Vec::new(), Vec::new()).err()
        })
        .expect("the positions overflow");
    assert_eq!(err.source.quantity, "position");
    assert!(err
        .to_string()
        .starts_with(&format!("tick {}: vehicle ", err.tick)));
}

/// Follower 1's process is dead from the start while the leader brakes to a stop at its
/// hardest: the watchdog alone (hold, then -2 m/s^2) would run it into the leader; with
/// the shield between the watchdog and the actuator it stops behind it.
fn dead_follower_behind_a_stop(shield: bool) -> (f64, u64) {
    let mut c = ScenarioConfig {
        vehicles: 2,
        duration: 20.0,
        ..ScenarioConfig::default()
    };
    c.leader.profile = vec![crate::predictor::SpeedSegment {
        from: 0.0,
        speed: 0.0,
    }];
    c.shield.enabled = shield;
    let mut platoon = Platoon::new(&c, 1);
    let mut leader = VehicleController::new(VehicleSetup::from_config(&c, 0));
    let (mut min_gap, mut shielded) = (f64::INFINITY, 0);
    for _ in 0..c.ticks() {
        let start = platoon.begin();
        let out = leader.step(&start.readings[0], start.inbox[0].clone());
        let replies = vec![
            Reply::command(VehicleCommand::from_step(out, leader.state().clone(), 0.0)),
            Reply::Missing,
        ];
        let record = platoon.finish(start, replies, Vec::new()).unwrap();
        let follower = &record.vehicles[1];
        assert_eq!(follower.status, SolveStatus::Watchdog);
        assert_eq!(follower.shield.is_some(), shield);
        shielded += u64::from(follower.shield.is_some_and(|s| s.acted));
        min_gap = min_gap.min(follower.gap.unwrap());
    }
    (min_gap, shielded)
}

#[test]
fn the_shield_filters_the_watchdogs_input_of_a_dead_vehicle() {
    let (unshielded_gap, _) = dead_follower_behind_a_stop(false);
    assert!(
        unshielded_gap < 0.0,
        "the watchdog alone collides: {unshielded_gap}"
    );
    let (gap, acted) = dead_follower_behind_a_stop(true);
    assert!(acted > 0, "the shield lowered the watchdog's input");
    assert!(gap >= 0.5 - 1e-9, "the margin holds: {gap}");
}
