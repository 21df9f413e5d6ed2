//! Tests of the predictor against formulation §3, written out by hand.

use proptest::prelude::*;

use super::shift::{extrapolate, gp_time, horizon_index, packet_age};
use super::*;
use crate::gp::{GpHyper, GpPosterior};
use crate::params::StepParams;

const TIMES: [f64; 5] = [-0.4, -0.3, -0.2, -0.1, 0.0];

fn params() -> StepParams {
    StepParams::paper_defaults(0.7)
}

/// The spec's first check window (gentle braking) with its fitted hyper-parameters.
fn gentle_gp() -> GpModel {
    GpModel {
        hyper: GpHyper {
            lengthscale: 3.5395,
            signal_var: 306.01,
            noise_var: 1e-6,
        },
        times: TIMES.to_vec(),
        speeds: vec![27.0, 27.0, 26.96, 26.88, 26.76],
    }
}

/// The spec's second check window (braking onset): the zero-mean GP extrapolates hard.
fn braking_gp() -> GpModel {
    GpModel {
        hyper: GpHyper {
            lengthscale: 1.4431,
            signal_var: 174.39,
            noise_var: 0.0044475,
        },
        times: TIMES.to_vec(),
        speeds: vec![20.0, 20.0, 20.0, 19.6, 19.2],
    }
}

const HORIZON: [f64; 7] = [0.1, 0.3, 0.6, 1.0, 1.5, 2.0, 2.4];

fn packet(tick_sent: u64, horizon: &[f64], gp: GpModel) -> MbcPacket {
    MbcPacket {
        sender: 3,
        tick_sent,
        horizon: horizon.to_vec(),
        gp,
        accel_bounds: [params().a_min, params().a_max],
    }
}

fn run(kind: ControllerKind, tick: u64, p: Option<&MbcPacket>, lost: bool) -> Prediction {
    let levels = UncertaintyLevels::default();
    predict(
        kind,
        PredictionMode::Paper,
        &params(),
        &levels,
        tick,
        p,
        lost,
    )
}

/// The paper's prediction with these parameters and levels, the packet not lost.
fn run_with(
    kind: ControllerKind,
    params: &StepParams,
    levels: &UncertaintyLevels,
    tick: u64,
    p: Option<&MbcPacket>,
) -> Prediction {
    predict(kind, PredictionMode::Paper, params, levels, tick, p, false)
}

fn assert_deterministic_step(pred: &Prediction, k: usize) {
    assert_eq!(pred.levels[k], vec![0.0], "levels of step {k}");
    assert_eq!(pred.probs[k], vec![1.0], "probs of step {k}");
}

fn assert_all_acc(pred: &Prediction, n: usize) {
    assert_eq!(pred.len(), n);
    for k in 0..n {
        assert_eq!(pred.source[k], StepSource::Acc, "source of step {k}");
        assert_eq!(pred.pred_accel[k], 0.0, "ahat of step {k}");
        assert_deterministic_step(pred, k);
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

// ---------------------------------------------------------------- shift arithmetic

#[test]
fn age_and_index_conventions() {
    assert_eq!(packet_age(11, 10), 1);
    assert_eq!(packet_age(17, 10), 7);
    assert_eq!(packet_age(10, 10), 1, "same tick is read as age 1");
    assert_eq!(
        packet_age(5, 10),
        1,
        "a packet from the future is read as age 1"
    );
    assert_eq!(horizon_index(1, 0), 0);
    assert_eq!(horizon_index(3, 4), 6);
    assert_eq!(horizon_index(0, 2), 2, "age 0 is read as 1");
    assert_eq!(horizon_index(u64::MAX, 5), u64::MAX - 1);
    assert_eq!(gp_time(3, 2, 0.1), 5.0 * 0.1);
}

// ---------------------------------------------------------------- DHMPC

#[test]
fn dhmpc_age_one_reproduces_the_horizon() {
    let p = packet(40, &HORIZON, gentle_gp());
    let pred = run(ControllerKind::Dhmpc, 41, Some(&p), false);
    assert_eq!(pred.pred_accel, HORIZON.to_vec());
    for k in 0..7 {
        assert_eq!(pred.source[k], StepSource::Horizon);
        assert_deterministic_step(&pred, k);
    }
}

#[test]
fn dhmpc_age_three_shifts_by_two_and_extrapolates_with_clamp() {
    let p = packet(40, &HORIZON, gentle_gp());
    let pred = run(ControllerKind::Dhmpc, 43, Some(&p), false);
    // h = 2..6 from the horizon.
    assert_eq!(&pred.pred_accel[..5], &HORIZON[2..]);
    assert!(pred.source[..5].iter().all(|s| *s == StepSource::Horizon));
    // h = 7: 2.4 + 1 * (2.4 - 2.0) = 2.8; h = 8: 2.4 + 2 * 0.4 = 3.2, clamped to a_max = 3.
    assert!(
        close(pred.pred_accel[5], 2.8, 1e-12),
        "{}",
        pred.pred_accel[5]
    );
    assert_eq!(pred.pred_accel[6], 3.0);
    assert_eq!(pred.source[5], StepSource::Extrapolated);
    assert_eq!(pred.source[6], StepSource::Extrapolated);
    assert!(pred.is_deterministic());
}

#[test]
fn dhmpc_extrapolation_clamps_at_a_min() {
    let horizon = [-2.0, -2.25, -2.5, -2.75, -3.0, -3.25, -3.5];
    let p = packet(100, &horizon, gentle_gp());
    // g = 8: h = 7 .. 13, ahat = -3.5 - 0.25 (h - 6), clamped at a_min = -4.
    let pred = run(ControllerKind::Dhmpc, 108, Some(&p), false);
    assert!(close(pred.pred_accel[0], -3.75, 1e-12));
    assert!(close(pred.pred_accel[1], -4.0, 1e-12));
    for k in 2..7 {
        assert_eq!(pred.pred_accel[k], -4.0, "step {k}");
    }
    assert!(pred.source.iter().all(|s| *s == StepSource::Extrapolated));
    // A very old packet stays clamped (and finite).
    let old = run(ControllerKind::Dhmpc, u64::MAX, Some(&p), false);
    assert!(old.pred_accel.iter().all(|a| *a == -4.0));
}

#[test]
fn dhmpc_horizon_of_one_is_extended_flat() {
    let mut params = params();
    params.horizon = 1;
    let p = packet(0, &[1.2], gentle_gp());
    let levels = UncertaintyLevels::default();
    let pred = run_with(ControllerKind::Dhmpc, &params, &levels, 1, Some(&p));
    assert_eq!(pred.pred_accel, vec![1.2]);
    assert_eq!(pred.source, vec![StepSource::Horizon]);
    let pred = run_with(ControllerKind::Dhmpc, &params, &levels, 6, Some(&p));
    assert_eq!(pred.pred_accel, vec![1.2]);
    assert_eq!(pred.source, vec![StepSource::Extrapolated]);
    assert_eq!(extrapolate(&[], 3, -4.0, 3.0), None);
}

#[test]
fn acc_before_the_first_packet() {
    for kind in [
        ControllerKind::Dhmpc,
        ControllerKind::Dhsmpc,
        ControllerKind::DhDhsmpc,
    ] {
        for lost in [false, true] {
            assert_all_acc(&run(kind, 0, None, lost), 7);
            assert_all_acc(&run(kind, 250, None, lost), 7);
        }
    }
}

#[test]
fn dhmpc_runs_acc_after_a_loss_while_the_others_do_not() {
    let p = packet(40, &HORIZON, gentle_gp());
    assert_all_acc(&run(ControllerKind::Dhmpc, 52, Some(&p), true), 7);
    for (kind, tick) in [
        (ControllerKind::DhDhsmpc, 43),
        (ControllerKind::DhDhsmpc, 52),
        (ControllerKind::Dhsmpc, 52),
    ] {
        let lost = run(kind, tick, Some(&p), true);
        let kept = run(kind, tick, Some(&p), false);
        assert_eq!(lost, kept, "{kind} at tick {tick}");
        assert!(
            lost.source.iter().all(|s| *s != StepSource::Acc),
            "{kind}: {:?}",
            lost.source
        );
    }
    // DH-DHSMPC at age 3 after a loss still reads the horizon on its first steps.
    let pred = run(ControllerKind::DhDhsmpc, 43, Some(&p), true);
    assert_eq!(&pred.pred_accel[..5], &HORIZON[2..]);
}

// ---------------------------------------------------------------- DHSMPC

#[test]
fn dhsmpc_matches_a_direct_evaluation_of_the_posterior() {
    let gp = gentle_gp();
    let posterior = GpPosterior::new(&gp.times, &gp.speeds, gp.hyper).unwrap();
    let p = packet(40, &HORIZON, gp);
    // Age g = 3: steps k = 0..7 are the sender's times (3 + k) * 0.1 s.
    let pred = run(ControllerKind::Dhsmpc, 43, Some(&p), false);
    let times = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0];
    let s3 = 3.0f64.sqrt();
    for k in 0..7 {
        let (mu0, sd0) = posterior.predict(times[k]);
        let (mu1, sd1) = posterior.predict(times[k + 1]);
        let ahat = ((mu1 - mu0) / 0.1).clamp(-4.0, 3.0);
        assert!(
            close(pred.pred_accel[k], ahat, 1e-9),
            "step {k}: {} vs {ahat}",
            pred.pred_accel[k]
        );
        let d = sd1 - sd0;
        let expect = [-s3 * d, 0.0, s3 * d];
        for j in 0..3 {
            assert!(
                close(pred.levels[k][j], expect[j], 1e-12),
                "level {j} of step {k}"
            );
        }
        assert_eq!(pred.probs[k], vec![1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0]);
        assert_eq!(pred.source[k], StepSource::Gp);
    }
    // The zero-mean GP of this gentle window extrapolates a deceleration that deepens
    // (not the horizon's accelerations): about -2.7 m/s^2 at 0.3 s, clamped at a_min by
    // 0.8 s.
    assert!(
        pred.pred_accel[0] < -2.0 && pred.pred_accel[0] > -4.0,
        "{:?}",
        pred.pred_accel
    );
    assert!(pred.pred_accel.windows(2).all(|w| w[1] <= w[0]));
    assert_eq!(pred.pred_accel[6], -4.0);
}

#[test]
fn dhsmpc_clamps_the_zero_mean_extrapolation() {
    let gp = braking_gp();
    let posterior = GpPosterior::new(&gp.times, &gp.speeds, gp.hyper).unwrap();
    let p = packet(0, &HORIZON, gp);
    let pred = run(ControllerKind::Dhsmpc, 5, Some(&p), false);
    // Mean from 15.0 m/s at 0.5 s to 9.0 m/s at 1.0 s: about -12 m/s^2, clamped.
    let raw = (posterior.predict(0.6).0 - posterior.predict(0.5).0) / 0.1;
    assert!(raw < -4.0, "raw slope {raw}");
    assert_eq!(pred.pred_accel[0], -4.0);
    assert!(pred.pred_accel.iter().all(|a| *a >= -4.0));
}

#[test]
fn gp_levels_are_symmetric_zero_sum_and_widen() {
    let p = packet(40, &HORIZON, braking_gp());
    let pred = run(ControllerKind::Dhsmpc, 41, Some(&p), false);
    for k in 0..7 {
        let l = &pred.levels[k];
        assert_eq!(l.len(), 3);
        assert_eq!(l[0], -l[2], "step {k}");
        assert_eq!(l[1], 0.0, "step {k}");
        assert!(close(l.iter().sum::<f64>(), 0.0, 1e-15));
        // Away from the data the latent std grows: the upper level is positive.
        assert!(l[2] > 0.0, "step {k}: {l:?}");
    }
    // Custom five-point levels are applied as z_j * (sigma(k+1) - sigma(k)).
    let levels = UncertaintyLevels {
        z: vec![-2.0, -1.0, 0.0, 1.0, 2.0],
        p: vec![0.1, 0.2, 0.4, 0.2, 0.1],
    };
    let five = run_with(ControllerKind::Dhsmpc, &params(), &levels, 41, Some(&p));
    for k in 0..7 {
        let d = pred.levels[k][2] / 3.0f64.sqrt();
        assert!(close(five.levels[k][4], 2.0 * d, 1e-12));
        assert!(close(five.levels[k][1], -d, 1e-12));
        assert_eq!(five.probs[k], levels.p);
        assert_eq!(five.pred_accel[k], pred.pred_accel[k]);
    }
}

// ---------------------------------------------------------------- DH-DHSMPC

#[test]
fn dh_dhsmpc_switches_from_horizon_to_gp_where_h_passes_n_minus_1() {
    let p = packet(200, &HORIZON, gentle_gp());
    for g in [1u64, 5, 7, 8, 12] {
        let pred = run(ControllerKind::DhDhsmpc, 200 + g, Some(&p), false);
        let gp_only = run(ControllerKind::Dhsmpc, 200 + g, Some(&p), false);
        // Step k is covered while g + k - 1 <= 6, i.e. k <= 7 - g.
        let covered = (8 - g.min(8)) as usize;
        for k in 0..7 {
            if k < covered {
                assert_eq!(pred.source[k], StepSource::Horizon, "g {g} step {k}");
                assert_eq!(
                    pred.pred_accel[k],
                    HORIZON[g as usize + k - 1],
                    "g {g} step {k}"
                );
                assert_deterministic_step(&pred, k);
            } else {
                assert_eq!(pred.source[k], StepSource::Gp, "g {g} step {k}");
                assert_eq!(pred.pred_accel[k], gp_only.pred_accel[k], "g {g} step {k}");
                assert_eq!(pred.levels[k], gp_only.levels[k], "g {g} step {k}");
                assert_eq!(pred.levels[k].len(), 3);
            }
        }
        let n_horizon = pred
            .source
            .iter()
            .filter(|s| **s == StepSource::Horizon)
            .count();
        assert_eq!(
            n_horizon,
            [7, 3, 1, 0, 0][[1, 5, 7, 8, 12].iter().position(|x| *x == g).unwrap()]
        );
    }
}

// ---------------------------------------------------------------- odd packets

#[test]
fn an_unusable_gp_falls_back_to_acc_on_its_steps() {
    let mut empty = gentle_gp();
    empty.times.clear();
    empty.speeds.clear();
    let mut bad_hyper = gentle_gp();
    bad_hyper.hyper.lengthscale = -1.0;
    let mut nan_speed = gentle_gp();
    nan_speed.speeds[2] = f64::NAN;
    for gp in [empty, bad_hyper, nan_speed] {
        assert!(gp.posterior().is_err());
        let p = packet(10, &HORIZON, gp);
        assert_all_acc(&run(ControllerKind::Dhsmpc, 15, Some(&p), false), 7);
        let pred = run(ControllerKind::DhDhsmpc, 15, Some(&p), false);
        assert_eq!(&pred.pred_accel[..3], &HORIZON[4..]);
        assert!(pred.source[..3].iter().all(|s| *s == StepSource::Horizon));
        for k in 3..7 {
            assert_eq!(pred.source[k], StepSource::Acc);
            assert_eq!(pred.pred_accel[k], 0.0);
            assert_deterministic_step(&pred, k);
        }
        // DHMPC does not need the GP.
        let dhmpc = run(ControllerKind::Dhmpc, 15, Some(&p), false);
        assert!(dhmpc.source.iter().all(|s| *s != StepSource::Acc));
    }
}

#[test]
fn odd_horizons_are_read_as_they_stand() {
    // Shorter than N: covers 3 values, then the line through its own last two.
    let p = packet(10, &[1.0, 1.5, 1.75], gentle_gp());
    let pred = run(ControllerKind::Dhmpc, 11, Some(&p), false);
    assert_eq!(&pred.pred_accel[..3], &[1.0, 1.5, 1.75]);
    assert_eq!(pred.pred_accel[3], 2.0);
    assert_eq!(pred.pred_accel[4], 2.25);
    assert_eq!(pred.source[3], StepSource::Extrapolated);
    let mixed = run(ControllerKind::DhDhsmpc, 11, Some(&p), false);
    assert_eq!(mixed.source[2], StepSource::Horizon);
    assert_eq!(mixed.source[3], StepSource::Gp);
    // Empty: DHMPC has nothing to read (ACC), DH-DHSMPC is all GP.
    let p = packet(10, &[], gentle_gp());
    assert_all_acc(&run(ControllerKind::Dhmpc, 11, Some(&p), false), 7);
    let mixed = run(ControllerKind::DhDhsmpc, 11, Some(&p), false);
    assert!(mixed.source.iter().all(|s| *s == StepSource::Gp));
    // A non-finite entry makes its own step ACC, and the extrapolation from it too.
    let mut h = HORIZON;
    h[6] = f64::INFINITY;
    let p = packet(10, &h, gentle_gp());
    let pred = run(ControllerKind::Dhmpc, 13, Some(&p), false);
    assert_eq!(pred.source[3], StepSource::Horizon);
    assert_eq!(&pred.source[4..], &[StepSource::Acc; 3]);
    let mixed = run(ControllerKind::DhDhsmpc, 13, Some(&p), false);
    assert_eq!(mixed.source[4], StepSource::Acc);
    assert_eq!(mixed.source[5], StepSource::Gp);
    // A packet stamped at or after the current tick is read as age 1.
    let p = packet(50, &HORIZON, gentle_gp());
    assert_eq!(
        run(ControllerKind::Dhmpc, 50, Some(&p), false).pred_accel,
        HORIZON.to_vec()
    );
    assert_eq!(
        run(ControllerKind::Dhmpc, 20, Some(&p), false).pred_accel,
        HORIZON.to_vec()
    );
}

#[test]
fn packet_checks_and_model_round_trip() {
    let p = packet(10, &HORIZON, gentle_gp());
    assert_eq!(p.validate(), Ok(()));
    let mut q = p.clone();
    q.horizon.clear();
    assert_eq!(q.validate().unwrap_err().field, "horizon");
    let mut q = p.clone();
    q.horizon[2] = f64::NAN;
    assert_eq!(q.validate().unwrap_err().field, "horizon[2]");
    let mut q = p.clone();
    q.gp.speeds.pop();
    assert_eq!(q.validate().unwrap_err().field, "gp.speeds");
    let mut q = p.clone();
    q.gp.hyper.noise_var = 0.0;
    assert_eq!(q.validate().unwrap_err().field, "gp.hyper.noise_var");

    let posterior = p.gp.posterior().unwrap();
    let model = GpModel::from_posterior(&posterior);
    assert_eq!(model, p.gp);
    assert_eq!(
        model.posterior().unwrap().predict(0.7),
        posterior.predict(0.7)
    );

    let json = serde_json::to_string(&p).unwrap();
    let back: MbcPacket = serde_json::from_str(&json).unwrap();
    assert_eq!(back, p);
}

// ---------------------------------------------------------------- config values

#[test]
fn config_spellings_and_defaults() {
    for (kind, name) in [
        (ControllerKind::Dhmpc, "dhmpc"),
        (ControllerKind::Dhsmpc, "dhsmpc"),
        (ControllerKind::DhDhsmpc, "dh-dhsmpc"),
    ] {
        assert_eq!(serde_json::to_string(&kind).unwrap(), format!("\"{name}\""));
        let back: ControllerKind = serde_json::from_str(&format!("\"{name}\"")).unwrap();
        assert_eq!(back, kind);
        assert_eq!(kind.to_string(), name);
    }
    assert!(serde_json::from_str::<ControllerKind>("\"DhDhsmpc\"").is_err());

    let levels = UncertaintyLevels::default();
    let s = 3.0f64.sqrt();
    assert_eq!(levels.z, vec![-s, 0.0, s]);
    assert_eq!(levels.p, vec![1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0]);
    assert_eq!(levels.validate("levels."), Ok(()));
    let bad = UncertaintyLevels {
        z: vec![0.0, 1.0],
        p: vec![0.5, 0.6],
    };
    assert_eq!(bad.validate("levels.").unwrap_err().field, "levels.p");
    assert!(serde_json::from_str::<UncertaintyLevels>(r#"{"z":[0.0],"p":[1.0],"w":1}"#).is_err());
    let one: UncertaintyLevels = serde_json::from_str(r#"{"z":[0.0],"p":[1.0]}"#).unwrap();
    assert_eq!(one.validate(""), Ok(()));
}

#[test]
fn speed_profile_values() {
    let profile = SpeedProfile::default();
    for (t, v) in [
        (0.0, 27.0),
        (14.9, 27.0),
        (15.0, 0.0),
        (29.99, 0.0),
        (30.0, 25.0),
        (60.0, 25.0),
    ] {
        assert_eq!(profile.at(t), v, "t = {t}");
    }
    assert_eq!(profile.at(-1.0), 27.0, "before the first segment");
    assert_eq!(profile.at(f64::NAN), 27.0);
    assert_eq!(profile.at_tick(149, 0.1), 27.0);
    assert_eq!(profile.at_tick(150, 0.1), 0.0);
    assert_eq!(profile.at_tick(300, 0.1), 25.0);
    assert_eq!(profile.validate("profile."), Ok(()));

    let late = SpeedProfile {
        segments: vec![
            SpeedSegment {
                from: 5.0,
                speed: 10.0,
            },
            SpeedSegment {
                from: 8.0,
                speed: 12.0,
            },
        ],
        points: vec![],
    };
    assert_eq!(late.at(0.0), 10.0);
    assert_eq!(late.at(8.0), 12.0);
    assert_eq!(
        SpeedProfile {
            segments: vec![],
            points: vec![]
        }
        .at(3.0),
        0.0
    );
    assert!(SpeedProfile {
        segments: vec![],
        points: vec![]
    }
    .validate("")
    .is_err());
    let unordered = SpeedProfile {
        segments: vec![
            SpeedSegment {
                from: 5.0,
                speed: 10.0,
            },
            SpeedSegment {
                from: 1.0,
                speed: 12.0,
            },
        ],
        points: vec![],
    };
    assert_eq!(
        unordered.validate("p.").unwrap_err().field,
        "p.segments[1].from"
    );

    let json = r#"{"segments":[{"from":0.0,"speed":20.0},{"from":10.0,"speed":5.0}]}"#;
    let parsed: SpeedProfile = serde_json::from_str(json).unwrap();
    assert_eq!(parsed.at(12.0), 5.0);
    assert!(
        serde_json::from_str::<SpeedProfile>(r#"{"segments":[{"from":0,"speed":1,"x":2}]}"#)
            .is_err()
    );
}

// ---------------------------------------------------------------- instances

#[test]
fn follower_instance_converts_the_measurement() {
    let params = params();
    let p = packet(40, &HORIZON, braking_gp());
    let pred = run(ControllerKind::DhDhsmpc, 45, Some(&p), false);
    let m = Measurement {
        gap: 30.0,
        dv: -0.5,
        v: 27.0,
        a: -1.0,
    };
    let inst = follower_instance(&params, &m, -0.8, 1, &pred);
    assert!(close(inst.x0[0], 30.0 - (0.7 * 27.0 + 2.0), 1e-12));
    assert_eq!(inst.x0[1], -0.5);
    assert_eq!(inst.x0[2], -1.0);
    assert_eq!(inst.v0, 27.0);
    assert_eq!(inst.u_prev, -0.8);
    assert_eq!(inst.xi_e_prev, 1);
    assert!(inst.emergency_enabled && inst.gap_enabled);
    assert_eq!(inst.pred_accel, pred.pred_accel);
    assert_eq!(inst.levels, pred.levels);
    assert_eq!(inst.probs, pred.probs);
    assert_eq!(inst.params, params);
    assert_eq!(inst.validate(), Ok(()));
}

#[test]
fn leader_instance_has_no_gap_and_no_emergency() {
    let mut params = params();
    params.q_diag = [0.0, 4.0, 1.0];
    let inst = leader_instance(&params, 25.0, 27.0, 0.5, 0.3);
    assert_eq!(inst.x0, [0.0, -2.0, 0.5]);
    assert_eq!(inst.v0, 27.0);
    assert_eq!(inst.u_prev, 0.3);
    assert_eq!(inst.xi_e_prev, 0);
    assert!(!inst.emergency_enabled);
    assert!(!inst.gap_enabled);
    assert_eq!(inst.pred_accel, vec![0.0; 7]);
    assert_eq!(inst.levels, vec![vec![0.0]; 7]);
    assert_eq!(inst.probs, vec![vec![1.0]; 7]);
    assert_eq!(inst.params.q_diag, [0.0, 4.0, 1.0]);
    assert_eq!(inst.measured_modes(), (false, false, false));
    assert_eq!(inst.validate(), Ok(()));
}

#[test]
fn every_produced_instance_validates() {
    let params = params();
    let m = Measurement {
        gap: 12.0,
        dv: 1.0,
        v: 10.0,
        a: 0.0,
    };
    let packets = [
        packet(100, &HORIZON, gentle_gp()),
        packet(100, &HORIZON, braking_gp()),
        packet(100, &[-4.0; 7], braking_gp()),
    ];
    for kind in [
        ControllerKind::Dhmpc,
        ControllerKind::Dhsmpc,
        ControllerKind::DhDhsmpc,
    ] {
        for lost in [false, true] {
            assert_eq!(
                follower_instance(&params, &m, 0.0, 0, &run(kind, 3, None, lost)).validate(),
                Ok(())
            );
            for p in &packets {
                for tick in [101, 102, 104, 105, 107, 108, 110, 150, 1000] {
                    let pred = run(kind, tick, Some(p), lost);
                    let inst = follower_instance(&params, &m, 0.0, 0, &pred);
                    assert_eq!(inst.validate(), Ok(()), "{kind} tick {tick} lost {lost}");
                }
            }
        }
    }
}

proptest! {
    #[test]
    fn predict_is_total_and_bounded(
        horizon in proptest::collection::vec(-4.0f64..3.0, 0..10),
        speeds in proptest::collection::vec(0.0f64..35.0, 5),
        ell in 0.1f64..10.0,
        sf2 in 1e-2f64..2e3,
        sn2 in 1e-6f64..1.0,
        tick_sent in 0u64..1000,
        age in 0u64..40,
        lost: bool,
        kind in prop_oneof![
            Just(ControllerKind::Dhmpc),
            Just(ControllerKind::Dhsmpc),
            Just(ControllerKind::DhDhsmpc)
        ],
    ) {
        let gp = GpModel {
            hyper: GpHyper { lengthscale: ell, signal_var: sf2, noise_var: sn2 },
            times: TIMES.to_vec(),
            speeds,
        };
        let p = packet(tick_sent, &horizon, gp);
        let pred = run(kind, tick_sent + age, Some(&p), lost);
        prop_assert_eq!(pred.len(), 7);
        prop_assert_eq!(pred.source.len(), 7);
        for k in 0..7 {
            prop_assert!(pred.pred_accel[k].is_finite());
            // Extrapolated and GP steps are clamped; horizon steps copy in-range values.
            prop_assert!((-4.0..=3.0).contains(&pred.pred_accel[k]));
            if pred.source[k] != StepSource::Gp {
                prop_assert_eq!(&pred.levels[k], &vec![0.0]);
            }
        }
        let m = Measurement { gap: 20.0, dv: 0.0, v: 20.0, a: 0.0 };
        prop_assert_eq!(follower_instance(&params(), &m, 0.0, 0, &pred).validate(), Ok(()));
    }
}

/// A predecessor braking into standstill: its zero-mean GP, fitted as a sender fits it,
/// extrapolates the speed through zero. The paper's prediction keeps the deceleration
/// below zero speed; the consistent one clamps the speed path to [0, v_max] first, so the
/// predicted speed stops at 0 (checked against the posterior evaluated directly).
#[test]
fn the_consistent_prediction_stops_a_braking_predecessor_at_zero_speed() {
    let speeds = vec![2.0, 1.6, 1.2, 0.8, 0.4];
    let options = crate::gp::GpFitOptions::default();
    let hyper = crate::gp::fit(&TIMES, &speeds, &options).unwrap().hyper;
    let gp = GpModel {
        hyper,
        times: TIMES.to_vec(),
        speeds,
    };
    let posterior = GpPosterior::new(&gp.times, &gp.speeds, gp.hyper).unwrap();
    let p = packet(40, &HORIZON, gp);
    let params = params();
    let levels = UncertaintyLevels::default();
    let at = |mode| {
        predict(
            ControllerKind::Dhsmpc,
            mode,
            &params,
            &levels,
            41,
            Some(&p),
            false,
        )
    };
    let (paper, consistent) = (at(PredictionMode::Paper), at(PredictionMode::Consistent));
    let mean = |k: usize| posterior.predict(gp_time(1, k, params.ts)).0;
    assert!(mean(7) < 0.0, "the mean goes through zero: {}", mean(7));
    let mut speed = mean(0).clamp(0.0, params.v_max);
    for k in 0..params.horizon {
        let clamped = |k| mean(k).clamp(0.0, params.v_max);
        let expect = ((clamped(k + 1) - clamped(k)) / params.ts).clamp(params.a_min, params.a_max);
        assert!(close(consistent.pred_accel[k], expect, 1e-12), "step {k}");
        speed += params.ts * consistent.pred_accel[k];
        assert!(speed >= -1e-9, "step {k}: predicted speed {speed}");
        // Uncertainty levels and probabilities are the paper's.
        assert_eq!(consistent.levels[k], paper.levels[k]);
        assert_eq!(consistent.probs[k], paper.probs[k]);
    }
    assert_ne!(paper.pred_accel, consistent.pred_accel);
    assert_eq!(consistent.pred_accel[params.horizon - 1], 0.0);
}
