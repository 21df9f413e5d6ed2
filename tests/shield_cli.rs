//! The safety shield, checked on what `platoon sim` and `platoon run` write: no collision
//! for either controller on case 3, at 100 % loss, in bursts and behind a full stop; the
//! shield decides on the radar's measurement; near standstill it leaves the next step
//! problem feasible and the input smooth (docs/safety.md).

mod common;

use std::path::Path;

use platoon_shared::config::ScenarioConfig;
use platoon_shared::runlog::{RunLog, SolveStatus};
use platoon_shared::shield::ShieldSetup;
use platoon_shared::vehicle::SensorReading;
use serde_json::Value;

const MARGIN: f64 = 0.5;

fn safety(name: &str) -> String {
    format!("{}/configs/safety/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> (RunLog, ScenarioConfig) {
    let log = platoon_files::read_log(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let config = platoon_shared::config::parse(path, &log.header.config_text).unwrap();
    (log, config)
}

/// No collision, every recorded gap at least the margin, every applied input's
/// worst-case margin non-negative.
fn assert_safe(what: &str, summary: &Value) {
    assert_eq!(summary["collisions"], Value::Array(Vec::new()), "{what}");
    for gap in summary["min_gap"].as_array().unwrap() {
        let gap = gap.as_f64().unwrap();
        assert!(gap >= MARGIN - 1e-9, "{what}: gap {gap}");
    }
    let margin = summary["shield_min_margin"].as_f64().unwrap();
    assert!(margin >= 0.0, "{what}: worst-case margin {margin}");
}

#[test]
fn with_the_shield_neither_controller_collides_on_case_3() {
    let dir = tempfile::tempdir().unwrap();
    let mut acted = 0;
    for controller in ["dhmpc", "dh-dhsmpc"] {
        for seed in 1..=8 {
            let what = format!("{controller} seed {seed}");
            let config = safety(&format!("case3-{controller}-shield"));
            let log = dir.path().join(format!("{controller}-{seed}.log"));
            let summary = common::sim(&config, &log, &["--seed", &seed.to_string()]);
            assert_safe(&what, &summary);
            acted += summary["shield_ticks"]
                .as_array()
                .unwrap()
                .iter()
                .map(|t| t.as_u64().unwrap())
                .sum::<u64>();
        }
    }
    assert!(acted > 0, "the shield had something to do");
}

#[test]
fn with_the_shield_nothing_collides_at_full_loss_in_bursts_or_behind_a_full_stop() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["blackout-shield", "bursty-shield", "full-stop-shield"] {
        for seed in 1..=3 {
            let log = dir.path().join(format!("{name}-{seed}.log"));
            let summary = common::sim(&safety(name), &log, &["--seed", &seed.to_string()]);
            assert_safe(&format!("{name} seed {seed}"), &summary);
            if name == "blackout-shield" {
                assert_eq!(summary["packets_delivered"], 0, "no packet ever arrives");
            }
        }
    }
    // The same blackout without the shield collides: the test above is not idle.
    let log = dir.path().join("blackout-unshielded.log");
    let summary = common::sim(
        &safety("blackout-shield"),
        &log,
        &["--set", "shield.enabled=false"],
    );
    assert_ne!(summary["collisions"], Value::Array(Vec::new()));
}

/// The reading vehicle `i` had at the start of `tick`, rebuilt from the log: its own
/// state from the record before (tick 0: the initial speed, no acceleration), the
/// radar's measurement from the record itself.
fn reading_of(log: &RunLog, config: &ScenarioConfig, tick: usize, i: usize) -> SensorReading {
    let (v, a) = match tick.checked_sub(1) {
        Some(prev) => (
            log.ticks[prev].vehicles[i].speed,
            log.ticks[prev].vehicles[i].accel,
        ),
        None => (config.initial_speed, 0.0),
    };
    let now = &log.ticks[tick].vehicles[i];
    SensorReading {
        tick: tick as u64,
        gap: now.measured_gap,
        dv: now.measured_dv.unwrap(),
        v,
        a,
    }
}

#[test]
fn with_a_noisy_radar_the_shield_acted_on_what_was_measured() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("noisy.log");
    let config = format!(
        "{}/configs/scenarios/noisy-radar.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    common::sim(&config, &path, &["--set", "shield.enabled=true"]);
    let (log, config) = read(&path);
    let (mut replayed, mut differs) = (0, 0);
    for tick in 0..log.ticks.len() {
        for i in 1..config.vehicles {
            let record = &log.ticks[tick].vehicles[i];
            let shield = record.shield.expect("every follower has a shield");
            if shield.acted {
                continue;
            }
            let setup = ShieldSetup::from_config(&config, i).unwrap();
            let measured = reading_of(&log, &config, tick, i);
            let decision = setup.decide(&measured, None, record.input).unwrap();
            // Bit for bit what the vehicle computed, from what its radar measured ...
            assert_eq!(
                decision.worst_margin, shield.worst_margin,
                "tick {tick} vehicle {i}"
            );
            replayed += 1;
            // ... and not what the true gap and speed would have given.
            let before = tick.checked_sub(1).map(|t| &log.ticks[t].vehicles);
            let truth = SensorReading {
                gap: before.map_or(Some(measured.gap.unwrap()), |b| b[i].gap),
                dv: before.map_or(0.0, |b| b[i - 1].speed - b[i].speed),
                ..measured
            };
            let on_truth = setup.decide(&truth, None, record.input).unwrap();
            differs += u64::from(on_truth.worst_margin != shield.worst_margin);
        }
    }
    assert!(replayed > 1000, "{replayed} ticks replayed");
    assert!(
        differs * 10 > replayed * 9,
        "{differs} of {replayed} differ from the truth"
    );
}

#[test]
fn near_standstill_an_override_keeps_the_next_problem_feasible_and_the_input_smooth() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("blackout.log");
    common::sim(&safety("blackout-shield"), &path, &[]);
    let (log, config) = read(&path);
    let mut near_standstill = 0;
    for i in 1..config.vehicles {
        let rows: Vec<_> = log.ticks.iter().map(|r| &r.vehicles[i]).collect();
        for t in 0..rows.len().saturating_sub(3) {
            if !rows[t].shield.is_some_and(|s| s.acted) {
                continue;
            }
            near_standstill += u64::from(rows[t].speed < 1.0);
            assert_ne!(
                rows[t + 1].status,
                SolveStatus::Fallback,
                "vehicle {i} tick {}",
                t + 1
            );
            // No zigzag: the input does not reverse by more than 0.5 m/s^2 twice in a row.
            let du: Vec<f64> = (t..t + 3)
                .map(|k| rows[k + 1].input - rows[k].input)
                .collect();
            for w in du.windows(2) {
                let zigzag = w[0] * w[1] < 0.0 && w[0].abs() > 0.5 && w[1].abs() > 0.5;
                assert!(!zigzag, "vehicle {i} after tick {t}: {du:?}");
            }
        }
    }
    assert!(near_standstill > 0, "the run has overrides near standstill");
}

#[test]
fn run_equals_sim_with_the_shield() {
    let _one = common::one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let args = ["--duration", "20"];
    let sim = common::sim(
        &safety("blackout-shield"),
        &dir.path().join("sim.log"),
        &args,
    );
    let (code, run) = common::launch(
        &safety("blackout-shield"),
        &dir.path().join("run.log"),
        &args,
    )
    .finish();
    assert_eq!(code, 0);
    assert_eq!(run["trajectory_digest"], sim["trajectory_digest"]);
    assert_eq!(run["shield_ticks"], sim["shield_ticks"]);
    assert_eq!(run["shield_min_margin"], sim["shield_min_margin"]);
}

/// Outside its assumptions the shield promises nothing, and this is the counterexample
/// docs/safety.md states: with vehicles 3 and 6 driven by a slower drive line (f = 4)
/// than the model the shield simulates (f = 10), DHMPC collides on seed 1 with the
/// shield on, and the shield's own record says why: at some tick no input was safe any
/// more (a negative worst-case margin).
#[test]
fn a_slower_drive_line_than_the_model_breaks_the_guarantee() {
    let dir = tempfile::tempdir().unwrap();
    let mismatch = format!(
        "{}/configs/scenarios/mismatch.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let log = dir.path().join("mismatch.log");
    let summary = common::sim(
        &mismatch,
        &log,
        &["--set", "shield.enabled=true", "--set", "controller=dhmpc"],
    );
    let collisions = summary["collisions"].as_array().unwrap();
    assert!(!collisions.is_empty(), "seed 1 collides: {summary}");
    assert_eq!(
        collisions[0]["follower"], 3,
        "behind its own slow drive line"
    );
    assert!(summary["shield_min_margin"].as_f64().unwrap() < 0.0);
}

/// The summary table a person reads has the shield's column only when it was on.
#[test]
fn the_summary_table_shows_the_shield_only_when_it_was_on() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("blackout.log");
    let log = log.to_str().unwrap();
    let config = safety("blackout-shield");
    let (code, on, _) = common::platoon_output(&["sim", &config, "--out", log]);
    assert_eq!(code, 0);
    assert!(on.contains("shield ticks"), "{on}");
    assert!(on.contains("shield: smallest worst-case margin"), "{on}");
    let (code, off, _) = common::platoon_output(&[
        "sim",
        &config,
        "--out",
        log,
        "--set",
        "shield.enabled=false",
    ]);
    assert_eq!(code, 0);
    assert!(
        !off.contains("shield ticks") && !off.contains("margin"),
        "{off}"
    );
}
