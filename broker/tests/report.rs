//! `platoon report` through the library: metrics of small hand-made logs against
//! hand-computed values, the figure, the CSV, truncated and broken logs.

use platoon_shared::vehicle::Mode;
use std::path::{Path, PathBuf};

use platoon_broker::report::{self, csv, figure, Metrics, Report, ReportError};
use platoon_shared::runlog::{
    self, Delivery, Event, LinkEvent, RunHeader, RunLog, RunLogError, RunLogWriter, SolveStatus,
    TickRecord, VehicleTick,
};

/// 3 vehicles, tau 0.7 s, d_s 2 m (default), ts 0.1 s (default), a packet every second,
/// horizon 5 and GP window 4 so the packet size (56 + 8·5 + 16·4 = 160 B) is not the
/// default one.
const CONFIG: &str = r#"
vehicles = 3
controller = "dh-dhsmpc"
tau = 0.7
horizon = 5
comm_period = 1.0
loss = 0.25
duration = 4.0
seed = 7

[gp]
window = 4
"#;

const TICKS: u64 = 40;
const TS: f64 = 0.1;
const TAU: f64 = 0.7;
const D_S: f64 = 2.0;
const SPEED: f64 = 20.0;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + b.abs())
}

#[track_caller]
fn assert_close(a: Option<f64>, b: f64) {
    let a = a.expect("a value");
    assert!(close(a, b), "{a} != {b}");
}

fn header() -> RunHeader {
    RunHeader {
        program_version: "0.1.0".into(),
        run_id: "synthetic-1".into(),
        source: "sim".into(),
        config_path: "synthetic.toml".into(),
        config_text: CONFIG.into(),
        seed: 7,
        vehicles: 3,
        ts: TS,
        ticks_planned: TICKS,
    }
}

fn vehicle(speed: f64, accel: f64, gap: Option<f64>) -> VehicleTick {
    VehicleTick {
        position: 0.0,
        speed,
        accel,
        input: accel,
        mode: Mode::Follow,
        gap,
        link: LinkEvent::Idle,
        packet_age: None,
        packets_lost: 0,
        status: SolveStatus::Optimal,
        nodes: 1,
        solve_time_us: 100.0,
        measured_gap: None,
        measured_dv: None,
        shield: None,
    }
}

/// The desired gap at `SPEED` plus the spacing error `e`.
fn gap_with_error(e: f64) -> f64 {
    TAU * SPEED + D_S + e
}

// Known sequences of the "smooth" log.
fn leader_accel(t: u64) -> f64 {
    match t % 2 {
        0 => 1.0,
        _ => -1.0,
    }
}
fn f2_accel(t: u64) -> f64 {
    0.1 * t as f64
}
fn e1(t: u64) -> f64 {
    if t < 20 {
        2.0
    } else {
        -1.0
    }
}
fn e2(t: u64) -> f64 {
    if t == 5 {
        3.0
    } else {
        0.0
    }
}

/// A log with known comfort, spacing-error, channel, solver and event numbers:
/// - accelerations: leader ±1 alternating, follower 1 constant 0.5, follower 2 0.1·t;
/// - followers at 20 m/s with spacing errors e1 (2 m then −1 m) and e2 (3 m at tick 5);
/// - follower 1 in emergency mode on ticks 10..=19, follower 2 on tick 0;
/// - deliveries on ticks 1, 11, 21, 31 to both followers, two of the eight dropped;
/// - the leader's command on ticks 30..=34 from the watchdog (solve time 1e9, which must
///   not count); every other vehicle-tick solves in 1, 2, 3, ... us in order; follower 2
///   falls back on ticks 2, 3, 4;
/// - events: 2 deadline misses, 1 rejected packet, 1 restart, 1 note.
fn smooth_ticks() -> Vec<TickRecord> {
    let mut solve = 0.0;
    (0..TICKS)
        .map(|t| {
            let mut vs = vec![
                vehicle(27.0, leader_accel(t), None),
                vehicle(SPEED, 0.5, Some(gap_with_error(e1(t)))),
                vehicle(SPEED, f2_accel(t), Some(gap_with_error(e2(t)))),
            ];
            vs[1].mode = Mode::try_from(u8::from((10..20).contains(&t))).unwrap();
            vs[2].mode = Mode::try_from(u8::from(t == 0)).unwrap();
            for (i, v) in vs.iter_mut().enumerate() {
                if i == 0 && (30..35).contains(&t) {
                    v.status = SolveStatus::Watchdog;
                    v.solve_time_us = 1e9;
                } else {
                    solve += 1.0;
                    v.solve_time_us = solve;
                }
            }
            if (2..5).contains(&t) {
                vs[2].status = SolveStatus::Fallback;
            }
            let deliveries = if t % 10 == 1 {
                (1..3)
                    .map(|r| Delivery {
                        sender: r - 1,
                        receiver: r,
                        tick_sent: t - 1,
                        delivered: !((t == 11 && r == 1) || (t == 31 && r == 2)),
                        silent: false,
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let events = match t {
                3 => vec![
                    Event::DeadlineMiss { vehicle: 0 },
                    Event::Note {
                        text: "hello".into(),
                    },
                ],
                4 => vec![Event::DeadlineMiss { vehicle: 0 }],
                12 => vec![Event::PacketRejected {
                    vehicle: 2,
                    reason: "bad".into(),
                }],
                30 => vec![Event::AgentRestart { vehicle: 0 }],
                _ => Vec::new(),
            };
            TickRecord {
                tick: t,
                vehicles: vs,
                deliveries,
                events,
            }
        })
        .collect()
}

/// Follower 1's gap is negative on ticks 10..=12 and 30..=31 (two episodes; the
/// smallest gap −0.7 m on tick 11); follower 2 never collides. Follower 1 drives at
/// 22 m/s on tick 10 and 23.5 m/s on tick 30 behind a leader at 20 m/s.
fn crash_ticks() -> Vec<TickRecord> {
    (0..TICKS)
        .map(|t| {
            let g1 = match t {
                10 => -0.2,
                11 => -0.7,
                12 => -0.1,
                30 | 31 => -0.3,
                _ => 5.0,
            };
            let v1 = match t {
                10 => 22.0,
                30 => 23.5,
                _ => 20.0,
            };
            let mut events = Vec::new();
            if t == 10 || t == 30 {
                events.push(Event::Collision {
                    follower: 1,
                    rel_speed: v1 - 20.0,
                });
            }
            TickRecord {
                tick: t,
                vehicles: vec![
                    vehicle(20.0, 0.0, None),
                    vehicle(v1, 0.0, Some(g1)),
                    vehicle(20.0, 0.0, Some(3.0 + 0.01 * t as f64)),
                ],
                deliveries: Vec::new(),
                events,
            }
        })
        .collect()
}

/// Every follower exactly at its desired gap: spacing errors 0, ratios undefined.
fn steady_ticks() -> Vec<TickRecord> {
    (0..TICKS)
        .map(|t| TickRecord {
            tick: t,
            vehicles: vec![
                vehicle(SPEED, 0.0, None),
                vehicle(SPEED, 0.0, Some(gap_with_error(0.0))),
                vehicle(SPEED, 0.0, Some(gap_with_error(0.0))),
            ],
            deliveries: Vec::new(),
            events: Vec::new(),
        })
        .collect()
}

/// The bytes of a log of `ticks` under `header`, closed with a footer if `finish`.
fn log_bytes(header: &RunHeader, ticks: &[TickRecord], finish: bool) -> Vec<u8> {
    let mut buf = Vec::new();
    let mut w = RunLogWriter::new(&mut buf, header).unwrap();
    for t in ticks {
        w.write_tick(t).unwrap();
    }
    if finish {
        w.finish().unwrap();
    } else {
        drop(w);
    }
    buf
}

fn report_of(ticks: &[TickRecord]) -> Report {
    let log = runlog::read_bytes(&log_bytes(&header(), ticks, true)).unwrap();
    report::from_log(log).unwrap()
}

/// A file in the temp dir, removed when dropped (no tempfile dev-dependency here).
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str) -> Self {
        let file = format!("platoon-report-test-{}-{name}", std::process::id());
        TempFile(std::env::temp_dir().join(file))
    }

    fn with_bytes(name: &str, bytes: &[u8]) -> Self {
        let f = Self::new(name);
        std::fs::write(&f.0, bytes).unwrap();
        f
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[test]
fn comfort_metrics_match_hand_computed_values() {
    let m = report_of(&smooth_ticks()).metrics;
    assert_eq!(m.ticks, TICKS);
    assert!(close(m.duration_s, 4.0));
    assert_eq!(m.per_vehicle.len(), 3);
    // Jerk: the T = 40 differences from a(0) = 0, the acceleration every vehicle starts
    // with. Leader: a = ±1 → rms 1; the first step changes a by 1 (10 m/s^3), the 39
    // others by 2 (20 m/s^3): sqrt((100 + 39 · 400) / 40).
    assert_close(m.per_vehicle[0].rms_accel, 1.0);
    assert_close(m.per_vehicle[0].jerk_rms, (15_700.0_f64 / 40.0).sqrt());
    // Follower 1: constant 0.5: one step of 5 m/s^3, then none.
    assert_close(m.per_vehicle[1].rms_accel, 0.5);
    assert_close(m.per_vehicle[1].jerk_rms, (25.0_f64 / 40.0).sqrt());
    // Follower 2: a = 0.1 t, sum t^2 (t = 0..39) = 39·40·79/6 = 20540; a(1) = 0 = a(0),
    // then 39 steps of 1 m/s^3.
    assert_close(
        m.per_vehicle[2].rms_accel,
        (0.01 * 20540.0 / 40.0_f64).sqrt(),
    );
    assert_close(m.per_vehicle[2].jerk_rms, (39.0_f64 / 40.0).sqrt());
    // The follower entries carry the same jerk.
    assert_eq!(m.followers[1].jerk_rms, m.per_vehicle[2].jerk_rms);
}

#[test]
fn safety_and_emergency_metrics() {
    let m = report_of(&smooth_ticks()).metrics;
    assert_eq!(m.followers.len(), 2);
    let f1 = &m.followers[0];
    assert_eq!(f1.follower, 1);
    assert_close(f1.min_gap, gap_with_error(-1.0));
    assert_eq!(f1.min_gap_tick, Some(20));
    assert_eq!(f1.emergency_ticks, 10);
    assert_close(f1.emergency_fraction, 0.25);
    let f2 = &m.followers[1];
    assert_close(f2.min_gap, gap_with_error(0.0));
    assert_eq!(f2.emergency_ticks, 1);
    assert_close(f2.emergency_fraction, 1.0 / 40.0);
    assert!(m.collisions.is_empty());
    assert_eq!(f1.collisions + f2.collisions, 0);
}

#[test]
fn string_stability_ratios_of_known_spacing_errors() {
    let m = report_of(&smooth_ticks()).metrics;
    let (f1, f2) = (&m.followers[0], &m.followers[1]);
    // e1: 20 ticks of 2 m, 20 of -1 m → ||e1||_2 = sqrt(0.1 (80 + 20)) = sqrt(10).
    assert_close(f1.spacing_error_l2, 10.0_f64.sqrt());
    assert_close(f1.spacing_error_linf, 2.0);
    // e2: one tick of 3 m → sqrt(0.1 · 9), max 3.
    assert_close(f2.spacing_error_l2, 0.9_f64.sqrt());
    assert_close(f2.spacing_error_linf, 3.0);
    // Gains exist from the second follower on.
    assert_eq!(f1.string_gain_l2, None);
    assert_eq!(f1.string_gain_linf, None);
    assert_close(f2.string_gain_l2, 0.3);
    assert_close(f2.string_gain_linf, 1.5);
    assert_close(m.string_stability.max_string_gain_l2, 0.3);
    assert_close(m.string_stability.max_string_gain_linf, 1.5);
}

#[test]
fn zero_denominator_ratios_are_null_in_json() {
    let m = report_of(&steady_ticks()).metrics;
    assert_close(m.followers[0].spacing_error_l2, 0.0);
    assert_close(m.followers[0].spacing_error_linf, 0.0);
    assert_eq!(m.followers[1].string_gain_l2, None);
    assert_eq!(m.followers[1].string_gain_linf, None);
    assert_eq!(m.string_stability.max_string_gain_l2, None);
    let json = serde_json::to_value(&m).unwrap();
    assert!(json["followers"][1]["string_gain_l2"].is_null());
    assert!(json["followers"][1]["string_gain_linf"].is_null());
    assert!(json["string_stability"]["max_string_gain_l2"].is_null());
    // No deliveries: no loss rate, zero rates.
    assert!(json["channel"]["loss_rate"].is_null());
    assert_eq!(json["channel"]["packets_per_s"], 0.0);
}

#[test]
fn channel_metrics_use_the_configs_packet_size() {
    let m = report_of(&smooth_ticks()).metrics;
    let c = &m.channel;
    assert_eq!(c.packets_scheduled, 8);
    assert_eq!(c.packets_delivered, 6);
    assert_close(c.loss_rate, 0.25);
    // 6 packets in 4 simulated seconds.
    assert_close(c.packets_per_s, 1.5);
    // 4 + 8 + 8·5 + 24 + 16·4 + 16 + 4 = 160 bytes.
    assert_eq!(c.packet_bytes, 160);
    assert_eq!(report::mbc_packet_bytes(7, 5), 192);
    assert_close(c.bytes_per_s, 1.5 * 160.0);
    assert_eq!(m.comm_period_ticks, 10);
    assert_eq!(m.seed, 7);
    assert_eq!(m.controller, "dh-dhsmpc");
}

#[test]
fn solver_and_event_counts() {
    let m = report_of(&smooth_ticks()).metrics;
    // 120 vehicle-ticks, 5 by the watchdog: the other 115 solved in 1..=115 us.
    let s = &m.solve_time_us;
    assert_eq!(s.samples, 115);
    assert_close(s.p50, 58.0); // ceil(0.5 · 115) = 58th smallest
    assert_close(s.p99, 114.0); // ceil(0.99 · 115) = 114th
    assert_close(s.max, 115.0);
    assert_eq!(m.watchdog_ticks, 5);
    assert_eq!(m.fallbacks, 3);
    assert_eq!(m.budget_exhausted, 0);
    assert_eq!(m.deadline_misses, 2);
    assert_eq!(m.packets_rejected, 1);
    assert_eq!(m.agent_restarts, 1);
    assert!(!m.truncated);
    assert!(m
        .trajectory_digest
        .as_deref()
        .is_some_and(|d| d.len() == 64));
}

#[test]
fn a_collision_is_counted_once_per_episode() {
    let m = report_of(&crash_ticks()).metrics;
    assert_eq!(m.collisions.len(), 2);
    assert_eq!(m.collisions[0].tick, 10);
    assert_eq!(m.collisions[0].follower, 1);
    assert!(close(m.collisions[0].rel_speed, 2.0));
    assert_eq!(m.collisions[1].tick, 30);
    assert!(close(m.collisions[1].rel_speed, 3.5));
    assert_eq!(m.followers[0].collisions, 2);
    assert_eq!(m.followers[1].collisions, 0);
    assert_eq!(m.collision_events, 2);
    assert_close(m.followers[0].min_gap, -0.7);
    assert_eq!(m.followers[0].min_gap_tick, Some(11));
    assert_close(m.followers[1].min_gap, 3.0);
    let table = m.table();
    assert!(table.contains("collisions (2)"), "{table}");
    assert!(table.contains("-0.700"), "{table}");
}

#[test]
fn a_truncated_log_reports_its_complete_ticks() {
    let ticks = smooth_ticks();
    let mut bytes = log_bytes(&header(), &ticks, false);
    // Cut inside the last tick frame: 39 complete ticks remain.
    bytes.truncate(bytes.len() - 5);
    let file = TempFile::with_bytes("cut.log", &bytes);
    let path = file.0.clone();
    let rep = report::report(&path).unwrap();
    assert!(rep.log.truncated);
    assert!(rep.metrics.truncated);
    assert_eq!(rep.metrics.ticks, 39);
    assert_eq!(rep.metrics.trajectory_digest, None);
    let warning = rep.truncation_warning(&path).unwrap();
    assert!(
        warning.contains("truncated") && warning.contains("39"),
        "{warning}"
    );
    assert!(rep.metrics.table().contains("TRUNCATED"));

    // Exactly the metrics of a closed log of the same 39 ticks.
    let full = report_of(&ticks[..39]).metrics;
    assert_eq!(
        Metrics {
            truncated: true,
            trajectory_digest: None,
            ..full.clone()
        },
        rep.metrics
    );
    assert!(full.table().find("TRUNCATED").is_none());
    assert!(report_of(&ticks).truncation_warning(&path).is_none());
}

#[test]
fn random_bytes_and_damage_are_errors() {
    // Deterministic pseudo-random bytes.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let random: Vec<u8> = (0..4096)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect();
    let file = TempFile::with_bytes("random.bin", &random);
    let path = file.0.clone();
    assert!(matches!(
        report::report(&path),
        Err(ReportError::Log(RunLogError::NotARunLog))
    ));

    // A damaged payload byte (in the middle of the ticks) is corruption, not truncation.
    let mut bytes = log_bytes(&header(), &smooth_ticks(), true);
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xFF;
    let file = TempFile::with_bytes("damaged.log", &bytes);
    let path = file.0.clone();
    assert!(matches!(
        report::report(&path),
        Err(ReportError::Log(RunLogError::Corrupt { .. }))
    ));

    // A missing file.
    assert!(matches!(
        report::report(Path::new("/nonexistent/platoon/run.log")),
        Err(ReportError::Log(RunLogError::Io(_)))
    ));
}

#[test]
fn an_unusable_header_config_or_inconsistent_records_are_errors() {
    let mut h = header();
    h.config_text = "tau = \"fast\"\n".into();
    let log = runlog::read_bytes(&log_bytes(&h, &smooth_ticks(), true)).unwrap();
    let err = report::from_log(log).unwrap_err();
    assert!(matches!(err, ReportError::Config(_)), "{err}");
    assert!(err.to_string().contains("tau"), "{err}");

    let mut ticks = smooth_ticks();
    ticks[7].vehicles.pop();
    let log = runlog::read_bytes(&log_bytes(&header(), &ticks, true)).unwrap();
    let err = report::from_log(log).unwrap_err();
    assert!(matches!(err, ReportError::Inconsistent(_)), "{err}");
    assert!(err.to_string().contains("tick 7"), "{err}");
}

fn count(haystack: &str, needle: &str) -> usize {
    haystack.matches(needle).count()
}

#[test]
fn the_svg_has_four_labelled_panels_with_one_line_per_vehicle() {
    let rep = report_of(&crash_ticks());
    let file = TempFile::new("fig.svg");
    let path = file.0.clone();
    figure::write_svg(&rep.log, &rep.config, &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(svg.contains(&format!("width=\"{}\"", figure::WIDTH)));
    assert!(svg.contains(&format!("height=\"{}\"", figure::HEIGHT)));
    assert_eq!(count(&svg, "<text"), count(&svg, "</text>"));
    for label in figure::PANEL_LABELS.iter().chain([&figure::TIME_LABEL]) {
        assert!(
            svg.contains(&format!(">\n{label}\n</text>")),
            "no label {label}"
        );
    }
    // Leader: speed and acceleration panels + legend; followers: all four + legend.
    for (i, expected) in [(0, 3), (1, 5), (2, 5)] {
        let stroke = format!("stroke=\"{}\"", figure::vehicle_stroke(i));
        let polylines = svg
            .split('<')
            .filter(|el| el.starts_with("polyline") && el.contains(&stroke))
            .count();
        assert_eq!(polylines, expected, "vehicle {i}");
    }
    // Each vehicle's colour is distinct.
    let strokes: std::collections::HashSet<String> = (0..12).map(figure::vehicle_stroke).collect();
    assert_eq!(strokes.len(), 12);
    // Two collision episodes, two labelled markers; the title names the scenario.
    assert_eq!(count(&svg, "collision f1"), 2);
    assert_eq!(count(&svg, "<circle"), 2);
    assert!(svg.contains("controller dh-dhsmpc"));
    assert!(svg.contains("tau = 0.7 s"));
    assert!(svg.contains("loss p = 0.25"));
    assert!(svg.contains("seed 7"));
    assert!(svg.contains("0 leader"));

    // No collision, no marker.
    let calm = report_of(&smooth_ticks());
    let svg = figure::render_svg(&calm.log, &calm.config).unwrap();
    assert_eq!(count(&svg, "collision f"), 0);
    assert_eq!(count(&svg, "<circle"), 0);

    // An unwritable path is a write error naming it.
    let bad = Path::new("/nonexistent/platoon/fig.svg");
    let err = figure::write_svg(&calm.log, &calm.config, bad).unwrap_err();
    assert!(matches!(err, ReportError::Write { .. }));
    assert!(err.to_string().contains("/nonexistent/platoon/fig.svg"));
}

#[test]
fn the_csv_has_one_row_per_tick_and_vehicle() {
    let rep = report_of(&smooth_ticks());
    let file = TempFile::new("ticks.csv");
    let path = file.0.clone();
    csv::write_csv(&rep.log, &rep.config, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // A header, the initial state of the 3 vehicles, then every record.
    assert_eq!(lines.len(), (3 + TICKS * 3 + 1) as usize);
    assert_eq!(
        lines[0],
        "tick,time_s,vehicle,position,speed,accel,input,mode,gap,spacing_error,ttc,link,packet_age,packets_lost,status,nodes,solve_time_us,shield,shield_lowered_by,shield_margin"
    );
    assert!(lines.iter().all(|l| l.split(',').count() == 20));
    // Time 0, follower 1: the config's start, at its desired gap (spacing error 0).
    let row: Vec<&str> = lines[2].split(',').collect();
    assert_eq!(&row[..3], &["", "0.0", "1"]);
    assert_eq!(row[4], "27.0");
    assert!(close(row[9].parse().unwrap(), 0.0), "{row:?}");
    assert_eq!(row[6], "", "no input before the first tick");
    // Tick 0, leader: no gap, no packet age; state at time 0.1 s.
    let row: Vec<&str> = lines[4].split(',').collect();
    assert_eq!(&row[..3], &["0", "0.1", "0"]);
    assert_eq!(row[4], "27.0");
    assert_eq!(row[8], "");
    assert_eq!(row[9], "");
    assert_eq!(row[12], "");
    assert_eq!(row[14], "optimal");
    // Tick 10, follower 1: emergency mode, gap 18 m, spacing error and no closing in.
    let row: Vec<&str> = lines[4 + 10 * 3 + 1].split(',').collect();
    assert_eq!(row[0], "10");
    assert_eq!(row[2], "1");
    assert_eq!(row[7], "1");
    let gap: f64 = row[8].parse().unwrap();
    assert!(close(gap, gap_with_error(2.0)));
    let speed: f64 = row[4].parse().unwrap();
    let error: f64 = row[9].parse().unwrap();
    assert!(close(error, gap - (TAU * speed + D_S)), "{row:?}");
    // Watchdog and fallback statuses are spelt out.
    assert!(text.contains(",watchdog,"));
    assert!(text.contains(",fallback,"));
}

#[test]
fn the_paper_config_reports_too() {
    // The real case-3 config: 10 vehicles, default horizon and window (192-byte packets).
    let mut h = header();
    h.config_text = include_str!("../../configs/paper/case3-dh-dhsmpc.toml").into();
    h.vehicles = 10;
    let ticks: Vec<TickRecord> = (0..20)
        .map(|t| TickRecord {
            tick: t,
            vehicles: (0..10)
                .map(|i| vehicle(27.0, 0.0, (i > 0).then_some(20.9)))
                .collect(),
            deliveries: if t == 1 {
                (1..10)
                    .map(|r| Delivery {
                        sender: r - 1,
                        receiver: r,
                        tick_sent: 0,
                        delivered: true,
                        silent: false,
                    })
                    .collect()
            } else {
                Vec::new()
            },
            events: Vec::new(),
        })
        .collect();
    let log: RunLog = runlog::read_bytes(&log_bytes(&h, &ticks, true)).unwrap();
    let m = report::from_log(log).unwrap().metrics;
    assert_eq!(m.channel.packet_bytes, 192);
    assert_close(m.channel.packets_per_s, 9.0 / 2.0);
    assert_eq!(m.followers.len(), 9);
    assert_eq!(m.per_vehicle.len(), 10);
    assert_close(m.followers[8].min_gap, 20.9);
}

#[test]
fn an_empty_log_reports_missing_values_and_still_draws() {
    let bytes = log_bytes(&header(), &[], false);
    let rep = report::from_log(runlog::read_bytes(&bytes).unwrap()).unwrap();
    let m = &rep.metrics;
    assert!(m.truncated);
    assert_eq!(m.ticks, 0);
    assert_eq!(m.followers[0].min_gap, None);
    assert_eq!(m.followers[0].emergency_fraction, None);
    assert_eq!(m.per_vehicle[0].rms_accel, None);
    assert_eq!(m.per_vehicle[0].jerk_rms, None);
    assert_eq!(m.channel.packets_per_s, None);
    assert_eq!(m.solve_time_us.samples, 0);
    assert_eq!(m.solve_time_us.p50, None);
    assert!(m.table().contains("0 ticks"));
    let svg = figure::render_svg(&rep.log, &rep.config).unwrap();
    assert!(svg.contains(figure::PANEL_LABELS[3]));
    let mut out = Vec::new();
    csv::write_csv_to(&rep.log, &rep.config, &mut out).unwrap();
    // The header and the initial state of the 3 vehicles.
    assert_eq!(String::from_utf8(out).unwrap().lines().count(), 4);

    // A log of the leader alone: no followers, no ratios, one speed line.
    let mut h = header();
    h.vehicles = 1;
    h.config_text = CONFIG.replace("vehicles = 3", "vehicles = 1");
    let ticks: Vec<TickRecord> = (0..5)
        .map(|t| TickRecord {
            tick: t,
            vehicles: vec![vehicle(27.0, 0.0, None)],
            deliveries: Vec::new(),
            events: Vec::new(),
        })
        .collect();
    let rep = report::from_log(runlog::read_bytes(&log_bytes(&h, &ticks, true)).unwrap()).unwrap();
    assert!(rep.metrics.followers.is_empty());
    assert_eq!(rep.metrics.string_stability.max_string_gain_l2, None);
    let svg = figure::render_svg(&rep.log, &rep.config).unwrap();
    let stroke = format!("stroke=\"{}\"", figure::vehicle_stroke(0));
    assert_eq!(count(&svg, &stroke), 3);
}

/// Four ticks with hand-computed times to collision and hard brakes:
/// - follower 1 at 22, 21, 20, 19 m/s behind a leader at 20 m/s, gaps 10, 8, 7, 7 m:
///   closing on ticks 0 and 1, TTC 10 / 2 = 5 s and 8 / 1 = 8 s, so min 5 s; inputs
///   -4 (u_min), u_min + 1e-10 (within 1e-9: a hard brake), -3.9 and 0: 2 hard brakes;
/// - follower 2 at 20, 23, 20, 25 m/s, gaps 6, 6, 0, 4 m: closing on ticks 1 (TTC
///   6 / 2 = 3 s) and 3 (4 / 6 s); tick 2 has no positive gap. Min 2/3 s; no hard brake.
fn closing_ticks() -> Vec<TickRecord> {
    let f1 = [
        (22.0, 10.0, -4.0),
        (21.0, 8.0, -4.0 + 1e-10),
        (20.0, 7.0, -3.9),
        (19.0, 7.0, 0.0),
    ];
    let f2 = [(20.0, 6.0), (23.0, 6.0), (20.0, 0.0), (25.0, 4.0)];
    (0..4)
        .map(|t| {
            let (v1, g1, u1) = f1[t];
            let (v2, g2) = f2[t];
            let mut follower1 = vehicle(v1, 0.0, Some(g1));
            follower1.input = u1;
            TickRecord {
                tick: t as u64,
                vehicles: vec![
                    vehicle(20.0, 0.0, None),
                    follower1,
                    vehicle(v2, 0.0, Some(g2)),
                ],
                deliveries: Vec::new(),
                events: Vec::new(),
            }
        })
        .collect()
}

/// The CSV of `ticks` checked row by row: where `ttc` is given it is gap over closing
/// speed, recomputed from the row and its predecessor's; otherwise the follower is not
/// closing in. Returns each follower's smallest `ttc` (index 0 = follower 1).
fn csv_min_ttc(ticks: &[TickRecord]) -> Vec<Option<f64>> {
    let rep = report_of(ticks);
    let mut out = Vec::new();
    csv::write_csv_to(&rep.log, &rep.config, &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let mut min = vec![None; 2];
    for pair in rows.windows(2) {
        let (pred, row) = (&pair[0], &pair[1]);
        let Ok(follower) = row[2].parse::<usize>() else {
            continue;
        };
        if follower == 0 {
            continue;
        }
        let (gap, v, vp): (f64, f64, f64) = (
            row[8].parse().unwrap(),
            row[4].parse().unwrap(),
            pred[4].parse().unwrap(),
        );
        if row[10].is_empty() {
            assert!(v <= vp || gap <= 0.0, "{row:?}");
            continue;
        }
        let ttc: f64 = row[10].parse().unwrap();
        assert!(close(ttc, gap / (v - vp)), "{row:?}");
        let m: &mut Option<f64> = &mut min[follower - 1];
        *m = Some(m.map_or(ttc, |x: f64| x.min(ttc)));
    }
    min
}

#[test]
fn time_to_collision_and_hard_brakes_of_a_small_log() {
    let ticks = closing_ticks();
    let m = report_of(&ticks).metrics;
    assert_close(m.followers[0].min_ttc, 5.0);
    assert_close(m.followers[1].min_ttc, 4.0 / 6.0);
    // The CSV's per-row TTC gives the same smallest values.
    let from_csv = csv_min_ttc(&ticks);
    assert_close(from_csv[0], 5.0);
    assert_close(from_csv[1], 4.0 / 6.0);
    assert_eq!(m.followers[0].hard_brake_ticks, 2);
    assert_eq!(m.followers[1].hard_brake_ticks, 0);
    // Never closing: no time to collision.
    assert_eq!(
        report_of(&steady_ticks()).metrics.followers[0].min_ttc,
        None
    );
    // The run summary computes these with the same code: same numbers.
    let config = platoon_shared::config::parse(Path::new("c.toml"), CONFIG).unwrap();
    let mut builder = platoon_shared::metrics::SummaryBuilder::new(&config);
    ticks.iter().for_each(|r| builder.add(r));
    let summary = builder.finish(platoon_shared::metrics::RunIdentity {
        run_id: "r".into(),
        digest: String::new(),
        log: String::new(),
        wall_time_s: 1.0,
        deterministic: true,
        ticks_planned: 4,
        params: platoon_shared::metrics::RunParams::of(&config, 7, 4),
        version: "v".into(),
    });
    for (i, f) in m.followers.iter().enumerate() {
        assert_eq!(summary.min_ttc[i], f.min_ttc);
        assert_eq!(summary.hard_brake_ticks[i], f.hard_brake_ticks);
        assert_eq!(summary.spacing_error_l2[i], f.spacing_error_l2);
        assert_eq!(summary.string_gain_linf[i], f.string_gain_linf);
        assert_eq!(summary.jerk_rms[i], f.jerk_rms);
    }
    assert_eq!(summary.params.duration, 0.4);
    assert_eq!(summary.params.overrides, 0);
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(json["params"]["controller"], "dh-dhsmpc");
    assert_eq!(json["params"]["channel"]["model"], "bernoulli");
    assert!(json["string_gain_l2"][0].is_null());
}

/// The comparison figure's string-stability panel and the metrics compute the spacing-
/// error norm independently (a sum over the log there, the follower tracker here): the
/// same numbers.
#[test]
fn the_string_stability_panel_is_the_metrics_spacing_error_norm() {
    let rep = report_of(&closing_ticks());
    let runs = [platoon_broker::report::compare::Run::of("a".into(), &rep)];
    let norms = platoon_broker::report::compare::string_norms(&runs);
    let points = &norms[0].2;
    assert_eq!(points.len(), rep.metrics.followers.len());
    for (&(follower, norm), f) in points.iter().zip(&rep.metrics.followers) {
        assert_eq!(follower as u32, f.follower);
        assert_close(f.spacing_error_l2, norm);
    }
}
