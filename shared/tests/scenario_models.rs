//! The scenario models beyond the paper, run in one process: the channel models of
//! `[channel]` (the Gilbert-Elliott chain against the spec's check value and its
//! long-run formulas, its reduction to the Bernoulli channel, delayed and jittered
//! deliveries) and the radar noise of `[sensor]`.

use platoon_shared::config::{ChannelModel, ScenarioConfig};
use platoon_shared::metrics::{RunIdentity, RunParams, SummaryBuilder};
use platoon_shared::predictor::ControllerKind;
use platoon_shared::runlog::{Event, TickRecord, TrajectoryDigest};
use platoon_shared::tick::{Platoon, Reply, VehicleCommand};
use platoon_shared::vehicle::{VehicleController, VehicleSetup};

/// Runs `config` in one process, every controller stepped in turn; the tick records.
fn run(config: &ScenarioConfig) -> Vec<TickRecord> {
    let mut platoon = Platoon::new(config, config.seed);
    let mut controllers: Vec<VehicleController> = (0..config.vehicles)
        .map(|i| VehicleController::new(VehicleSetup::from_config(config, i as u32)))
        .collect();
    let ticks = (config.duration / config.ts).round() as u64;
    let mut records = Vec::new();
    for _ in 0..ticks {
        let start = platoon.begin();
        let replies = controllers
            .iter_mut()
            .enumerate()
            .map(|(i, c)| {
                let out = c.step(&start.readings[i], start.inbox[i].clone());
                Reply::command(VehicleCommand::from_step(out, c.state().clone(), 0.0))
            })
            .collect();
        records.push(platoon.finish(start, replies, Vec::new()).unwrap());
    }
    records
}

fn digest(records: &[TickRecord]) -> String {
    let mut d = TrajectoryDigest::new();
    for r in records {
        d.update(r);
    }
    d.hex()
}

/// Delivered, scheduled, and the lengths of every burst of consecutive drops to one
/// receiver (a burst cut by the end of the run counts as it is).
fn loss_statistics(records: &[TickRecord], vehicles: usize) -> (u64, u64, Vec<u64>) {
    let mut delivered = 0;
    let mut scheduled = 0;
    let mut bursts = Vec::new();
    let mut current = vec![0u64; vehicles];
    for r in records {
        for d in &r.deliveries {
            scheduled += 1;
            let run = &mut current[d.receiver as usize];
            if d.delivered {
                delivered += 1;
                if *run > 0 {
                    bursts.push(*run);
                }
                *run = 0;
            } else {
                *run += 1;
            }
        }
    }
    bursts.extend(current.into_iter().filter(|&b| b > 0));
    (delivered, scheduled, bursts)
}

/// The spec's check-value scenario: 10 vehicles, a packet every tick, 600 ticks, seed 1,
/// DHMPC, a Gilbert-Elliott channel (0.05, 0.25, 0, 1).
fn bursty() -> ScenarioConfig {
    let mut c = ScenarioConfig {
        controller: ControllerKind::Dhmpc,
        comm_period: 0.1,
        loss: 0.0,
        ..ScenarioConfig::default()
    };
    c.channel.model = ChannelModel::GilbertElliott;
    c.validate().unwrap();
    c
}

/// The same scenario on the paper's (Bernoulli) channel, without loss.
fn lossless() -> ScenarioConfig {
    let mut c = bursty();
    c.channel.model = ChannelModel::Bernoulli;
    c
}

#[test]
fn gilbert_elliott_meets_the_spec_check_value() {
    let c = bursty();
    let records = run(&c);
    let (delivered, scheduled, bursts) = loss_statistics(&records, c.vehicles);
    assert_eq!((delivered, scheduled), (4397, 5391));
    let dropped: u64 = bursts.iter().sum();
    assert_eq!(dropped, scheduled - delivered);
    let mean = dropped as f64 / bursts.len() as f64;
    assert!((mean - 4.2298).abs() < 5e-5, "mean burst {mean}");
    assert_eq!(bursts.iter().max(), Some(&33));
    // The run summary's `channel` object says the same.
    let mut builder = SummaryBuilder::new(&c);
    records.iter().for_each(|r| builder.add(r));
    let summary = builder.finish(RunIdentity {
        run_id: "check".into(),
        digest: digest(&records),
        log: String::new(),
        wall_time_s: 1.0,
        deterministic: true,
        ticks_planned: 600,
        params: RunParams::of(&c, c.seed, 600),
        version: "test".into(),
    });
    let ch = &summary.channel;
    assert_eq!(ch.model, "gilbert-elliott");
    assert_eq!(ch.loss_rate, Some(994.0 / 5391.0));
    assert!((ch.burst_mean.unwrap() - 4.2298).abs() < 5e-5);
    assert_eq!(ch.burst_max, 33);
    assert_eq!((ch.delay_ticks, ch.delay_jitter_ticks), (0, 0));
}

#[test]
fn over_a_long_run_loss_and_bursts_follow_the_chain() {
    let mut c = bursty();
    c.duration = 600.0;
    c.vehicles = 6;
    c.seed = 7;
    let (p_gb, p_bg) = (c.channel.p_good_to_bad, c.channel.p_bad_to_good);
    let records = run(&c);
    let (delivered, scheduled, bursts) = loss_statistics(&records, c.vehicles);
    let loss = 1.0 - delivered as f64 / scheduled as f64;
    let long_run = (p_bg * c.channel.loss_good + p_gb * c.channel.loss_bad) / (p_gb + p_bg);
    assert!((loss - long_run).abs() < 0.03, "loss {loss} vs {long_run}");
    let mean = (scheduled - delivered) as f64 / bursts.len() as f64;
    assert!(
        (mean - 1.0 / p_bg).abs() < 0.15 / p_bg,
        "mean burst {mean} vs {}",
        1.0 / p_bg
    );
}

#[test]
fn a_chain_with_one_loss_rate_is_the_bernoulli_channel_bit_for_bit() {
    let mut bernoulli = lossless();
    bernoulli.loss = 0.25;
    bernoulli.duration = 20.0;
    let mut chain = bursty();
    chain.channel.loss_good = 0.25;
    chain.channel.loss_bad = 0.25;
    chain.duration = 20.0;
    let (b, g) = (run(&bernoulli), run(&chain));
    assert_eq!(digest(&b), digest(&g));
    let (delivered, scheduled, _) = loss_statistics(&b, bernoulli.vehicles);
    assert!(delivered < scheduled, "the channel drops something");
}

#[test]
fn a_delayed_packet_is_late_not_lost() {
    let mut c = lossless();
    c.channel.delay_ticks = 3;
    c.duration = 10.0;
    let records = run(&c);
    for r in &records {
        for v in &r.vehicles {
            assert_eq!(v.packets_lost, 0, "tick {}", r.tick);
        }
        for d in &r.deliveries {
            assert!(d.delivered);
            assert_eq!(r.tick, d.tick_sent + 4, "due 1 + 3 ticks after its send");
        }
    }
    // Nothing arrives before tick 4; from then on every follower holds a packet 4 ticks
    // old, every tick (a packet every tick, each 4 ticks on its way).
    assert!(records[..4].iter().all(|r| r.deliveries.is_empty()));
    for r in &records[4..] {
        for v in &r.vehicles[1..] {
            assert_eq!(v.packet_age, Some(4), "tick {}", r.tick);
        }
    }
}

#[test]
fn with_jitter_the_newest_packet_wins_and_older_ones_are_stale() {
    let mut c = lossless();
    c.channel.delay_ticks = 1;
    c.channel.delay_jitter_ticks = 3;
    c.duration = 20.0;
    let records = run(&c);
    let mut stale = 0;
    let mut held = vec![None::<u64>; c.vehicles];
    for r in &records {
        for d in &r.deliveries {
            let due = r.tick - d.tick_sent;
            assert!((2..=5).contains(&due), "due {due} ticks after its send");
        }
        for (i, v) in r.vehicles.iter().enumerate().skip(1) {
            assert_eq!(v.packets_lost, 0, "late is not lost");
            if let Some(age) = v.packet_age {
                let sent = r.tick - age;
                // The packet held never gets older in send time.
                assert!(
                    held[i].is_none_or(|h| sent >= h),
                    "tick {} vehicle {i}",
                    r.tick
                );
                held[i] = Some(sent);
            }
        }
        for e in &r.events {
            if let Event::PacketStale {
                receiver,
                tick_sent,
            } = e
            {
                stale += 1;
                let newest = held[*receiver as usize].expect("a newer packet is held");
                assert!(
                    *tick_sent < newest,
                    "tick {}: stale {tick_sent}, held {newest}",
                    r.tick
                );
            }
        }
    }
    assert!(
        stale > 0,
        "jitter of 3 ticks at a packet per tick reorders some"
    );
}

/// (mean, standard deviation) of `xs`.
fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[test]
fn a_noiseless_sensor_section_is_the_exact_radar_bit_for_bit() {
    let mut exact = bursty();
    exact.duration = 10.0;
    let mut zero: ScenarioConfig =
        toml::from_str("[sensor]\ngap_std = 0.0\nspeed_std = 0.0\n").unwrap();
    zero.controller = exact.controller;
    zero.comm_period = exact.comm_period;
    zero.channel = exact.channel.clone();
    zero.duration = exact.duration;
    zero.validate().unwrap();
    let (a, b) = (run(&exact), run(&zero));
    assert_eq!(digest(&a), digest(&b));
    // Measured and true agree exactly: the measurement at the start of tick t is the
    // state after tick t - 1.
    for w in a.windows(2) {
        for (now, before) in w[1].vehicles.iter().zip(&w[0].vehicles).skip(1) {
            assert_eq!(now.measured_gap, before.gap);
        }
    }
}

#[test]
fn radar_noise_has_the_configured_mean_and_spread_and_the_plant_stays_true() {
    let mut c = lossless();
    c.sensor.gap_std = 0.3;
    c.sensor.speed_std = 0.1;
    c.duration = 200.0;
    c.validate().unwrap();
    let records = run(&c);
    let (mut gap_noise, mut speed_noise) = (Vec::new(), Vec::new());
    for w in records.windows(2) {
        let (before, now) = (&w[0].vehicles, &w[1].vehicles);
        for i in 1..c.vehicles {
            let true_gap = before[i].gap.unwrap();
            let true_dv = before[i - 1].speed - before[i].speed;
            gap_noise.push(now[i].measured_gap.unwrap() - true_gap);
            speed_noise.push(now[i].measured_dv.unwrap() - true_dv);
        }
        assert_eq!(now[0].measured_gap, None, "the leader has no radar target");
    }
    let n = gap_noise.len() as f64;
    for (noise, std) in [(&gap_noise, 0.3), (&speed_noise, 0.1)] {
        let (m, s) = mean_std(noise);
        assert!(m.abs() < 4.0 * std / n.sqrt(), "mean {m} of {n} samples");
        assert!((s - std).abs() < 0.1 * std, "std {s} against {std}");
    }
    // The plant is the true one: a noiseless run of the same seed drives differently,
    // but both start from the same true state.
    let mut exact = c.clone();
    exact.sensor = Default::default();
    let reference = run(&exact);
    assert_eq!(records[0].vehicles[0], reference[0].vehicles[0]);
    assert_ne!(digest(&records), digest(&reference));
}
