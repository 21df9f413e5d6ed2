//! Scenario configs (`platoon_shared::config`): the shipped files, the defaults, and the
//! errors of bad files (one line naming the file and the field; never a panic).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use platoon_shared::config::{self, ConfigError, ScenarioConfig};
use platoon_shared::gp::GpFitOptions;
use platoon_shared::miqp::DEFAULT_NODE_BUDGET;
use platoon_shared::params::StepParams;
use platoon_shared::predictor::{ControllerKind, SpeedProfile, UncertaintyLevels};
use proptest::prelude::*;

fn configs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

// ------------------------------------------------------------------ shipped files

/// (file, controller, tau, comm_period, loss, P)
const PAPER_CASES: [(&str, ControllerKind, f64, f64, f64, u64); 6] = [
    ("case1-dhmpc.toml", ControllerKind::Dhmpc, 1.0, 0.1, 0.0, 1),
    (
        "case1-dhsmpc.toml",
        ControllerKind::Dhsmpc,
        1.0,
        0.1,
        0.0,
        1,
    ),
    ("case2-dhmpc.toml", ControllerKind::Dhmpc, 0.7, 0.1, 0.0, 1),
    (
        "case2-dhsmpc.toml",
        ControllerKind::Dhsmpc,
        0.7,
        0.1,
        0.0,
        1,
    ),
    (
        "case3-dhmpc.toml",
        ControllerKind::Dhmpc,
        0.7,
        1.0,
        0.25,
        10,
    ),
    (
        "case3-dh-dhsmpc.toml",
        ControllerKind::DhDhsmpc,
        0.7,
        1.0,
        0.25,
        10,
    ),
];

#[test]
fn config_paper_cases_load_with_their_documented_values() {
    let dir = configs_dir().join("paper");
    let present: BTreeSet<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".toml"))
        .collect();
    let expected: BTreeSet<String> = PAPER_CASES.iter().map(|c| c.0.to_string()).collect();
    assert_eq!(
        present, expected,
        "configs/paper holds exactly the six cases"
    );

    for (file, controller, tau, comm_period, loss, p) in PAPER_CASES {
        let path = dir.join(file);
        let loaded = platoon_files::load_config(&path).unwrap_or_else(|e| panic!("{e}"));
        let c = &loaded.config;
        assert_eq!(c.validate(), Ok(()), "{file}");
        assert_eq!(loaded.path, path);
        assert_eq!(loaded.text, std::fs::read_to_string(&path).unwrap());
        assert!(
            loaded
                .text
                .lines()
                .any(|l| l.starts_with('#') && l.contains("Fig. ")),
            "{file} says which figure it reproduces"
        );
        // The case's keys as documented, and every other key at its default.
        let want = ScenarioConfig {
            controller,
            tau,
            comm_period,
            loss,
            vehicles: 10,
            duration: 60.0,
            seed: 1,
            ..ScenarioConfig::default()
        };
        assert_eq!(c, &want, "{file}");
        assert_eq!(c.comm_period_ticks(), p, "{file}");
        assert_eq!(c.ticks(), 600, "{file}");
        assert_eq!(
            c.follower_params(),
            StepParams::paper_defaults(tau),
            "{file}"
        );
    }
}

#[test]
fn config_example_full_is_exactly_the_default() {
    let path = configs_dir().join("example-full.toml");
    let loaded = platoon_files::load_config(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(loaded.config, ScenarioConfig::default());

    // ... and it lists every key: its key tree equals that of the serialised default.
    fn keys(value: &toml::Value, prefix: &str, out: &mut BTreeSet<String>) {
        match value {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let path = format!("{prefix}{k}");
                    out.insert(path.clone());
                    keys(v, &format!("{path}."), out);
                }
            }
            toml::Value::Array(items) => {
                for item in items {
                    keys(item, &format!("{prefix}[]."), out);
                }
            }
            _ => {}
        }
    }
    let written: toml::Value = toml::from_str(&loaded.text).unwrap();
    let default = toml::Value::try_from(ScenarioConfig::default()).unwrap();
    let (mut a, mut b) = (BTreeSet::new(), BTreeSet::new());
    keys(&written, "", &mut a);
    keys(&default, "", &mut b);
    assert_eq!(a, b);
    assert!(a.contains("runtime.restart_backoff") && a.contains("gp.levels.p"));
}

#[test]
fn config_defaults_are_the_spec_numbers() {
    let d = ScenarioConfig::default();
    assert_eq!(d.validate(), Ok(()));
    assert_eq!(config::parse(Path::new("empty.toml"), "").unwrap(), d);

    assert_eq!(d.follower_params(), StepParams::paper_defaults(0.7));
    let leader = StepParams {
        q_diag: [0.0, 4.0, 1.0],
        ..StepParams::paper_defaults(0.7)
    };
    assert_eq!(d.leader_params(), leader);
    // interfaces.md's instance: ln_p_hat = 7 ln 0.01.
    assert!((d.ln_p_hat() - (-32.23619130191664)).abs() < 1e-12);
    assert_eq!(d.follower_params().ln_p_hat, d.ln_p_hat());

    assert_eq!(d.vehicles, 10);
    assert_eq!(d.followers(), 9);
    assert_eq!(d.controller, ControllerKind::DhDhsmpc);
    assert_eq!((d.tau, d.horizon, d.ts, d.duration), (0.7, 7, 0.1, 60.0));
    assert_eq!((d.seed, d.loss, d.comm_period), (1, 0.0, 1.0));
    assert_eq!(d.initial_speed, 27.0);
    assert_eq!(d.vehicle.length, 5.0);
    assert_eq!(d.comm_period_ticks(), 10);
    assert_eq!(d.ticks(), 600);
    assert_eq!(d.mpc.node_budget, DEFAULT_NODE_BUDGET);
    assert_eq!(d.gp.window, 5);
    assert_eq!(d.gp_fit_options(), GpFitOptions::default());
    assert_eq!(d.gp.levels, UncertaintyLevels::default());
    assert_eq!(d.speed_profile(), SpeedProfile::default());
    assert_eq!((d.watchdog.hold_ticks, d.watchdog.brake_decel), (2, -2.0));
    let r = &d.runtime;
    assert_eq!(
        (
            r.hang_timeout,
            r.start_timeout,
            r.max_restarts,
            r.restart_backoff
        ),
        (10.0, 30.0, 5, 0.2)
    );
}

#[test]
fn config_derived_quantities_round_as_the_spec_says() {
    let with = |text: &str| config::parse(Path::new("d.toml"), text).unwrap();
    assert_eq!(with("comm_period = 0.3").comm_period_ticks(), 3); // 2.9999999999999996
    assert_eq!(with("comm_period = 0.7").comm_period_ticks(), 7); // 6.999999999999999
    assert_eq!(with("comm_period = 0.1").comm_period_ticks(), 1);
    assert_eq!(with("ts = 0.03\ncomm_period = 0.09").comm_period_ticks(), 3);
    assert_eq!(with("duration = 0.3").ticks(), 3);
    assert_eq!(with("duration = 30").ticks(), 300);
    assert_eq!(with("ts = 0.05\nduration = 30.0").ticks(), 600);
    assert_eq!(with("ts = 0.05").comm_period_ticks(), 20);
    let c = with("horizon = 10\n[mpc]\np_hat_per_step = 0.5\nq_leader = [0, 1, 2]");
    assert!((c.follower_params().ln_p_hat - 10.0 * 0.5f64.ln()).abs() < 1e-15);
    assert_eq!(c.leader_params().q_diag, [0.0, 1.0, 2.0]);
    assert_eq!(c.follower_params().horizon, 10);
    let c = with("[gp]\nlengthscale = [0.2, 5.0]\nmax_iterations = 7");
    let o = c.gp_fit_options();
    assert_eq!(o.bounds.lengthscale, (0.2, 5.0));
    assert_eq!(o.max_iterations, 7);
}

// ------------------------------------------------------------------ bad files

const FILE: &str = "configs/bad-case.toml";

fn error_of(text: &str) -> ConfigError {
    match config::parse(Path::new(FILE), text) {
        Ok(c) => panic!("{text:?} parsed: {c:?}"),
        Err(e) => e,
    }
}

/// The error of `text` names `field` on one line `FILE: FIELD: message`.
fn assert_names(text: &str, field: &str) -> ConfigError {
    let e = error_of(text);
    let line = e.to_string();
    assert!(!line.contains('\n'), "one line: {line:?}");
    assert!(
        line.starts_with(&format!("{FILE}: {field}: ")),
        "{text:?} gave {line:?}, wanted field {field}"
    );
    assert_eq!(e.file(), FILE);
    assert_eq!(e.field(), field);
    assert_eq!(line, format!("{FILE}: {field}: {}", e.message()));
    e
}

#[test]
fn config_syntax_errors_name_the_file_the_key_and_the_line() {
    let e = assert_names("vehicles = = 3", "vehicles");
    assert!(matches!(e, ConfigError::Syntax { .. }), "{e:?}");
    assert!(e.to_string().contains("line 1"), "{e}");

    let e = assert_names("[mpc]\nd_min = 1.0.0\n", "mpc.d_min");
    assert!(matches!(e, ConfigError::Syntax { ref location, .. } if location.line == 2));

    let e = assert_names("seed = 1\nseed = 2\n", "seed"); // duplicate key
    assert!(matches!(e, ConfigError::Syntax { .. }), "{e:?}");

    // Nothing to blame but the file: `FILE: message` with the position.
    let e = error_of("}{ this is not toml");
    assert!(matches!(e, ConfigError::Syntax { .. }), "{e:?}");
    let line = e.to_string();
    assert!(line.starts_with(&format!("{FILE}: ")), "{line}");
    assert!(line.contains("line 1, column 1"), "{line}");
    assert!(!line.contains('\n'));
}

#[test]
fn config_unknown_fields_are_rejected_at_every_level() {
    for (text, field) in [
        ("colour = \"red\"", "colour"),
        ("comm_perod = 1.0", "comm_perod"),
        ("[vehicle]\nmass = 1500.0", "vehicle.mass"),
        ("vehicle.mass = 1500.0", "vehicle.mass"),
        ("[mpc]\nq = 10.0", "mpc.q"),
        ("[gp]\nwindows = 5", "gp.windows"),
        ("[gp.levels]\nz = [0.0]\np = [1.0]\nw = [1.0]", "gp.levels.w"),
        (
            "[leader]\nprofile = [{ from = 0.0, speed = 27.0 }, { from = 1.0, speed = 2.0, ramp = 1.0 }]",
            "leader.profile[1].ramp",
        ),
        (
            "[[leader.profile]]\nfrom = 0.0\nspeed = 1.0\nramp = 2.0",
            "leader.profile[0].ramp",
        ),
        ("[watchdog]\nhold = 2", "watchdog.hold"),
        ("[runtime]\nrestarts = 1", "runtime.restarts"),
        ("[plant]\nnoise = 0.1", "plant"),
    ] {
        let e = assert_names(text, field);
        assert!(matches!(e, ConfigError::UnknownField { .. }), "{e:?}");
    }
}

#[test]
fn config_wrong_types_are_named() {
    for (text, field) in [
        ("tau = \"fast\"", "tau"),
        ("vehicles = 2.5", "vehicles"),
        ("seed = -1", "seed"),
        ("controller = \"pid\"", "controller"),
        ("vehicle.f = \"ten\"", "vehicle.f"),
        ("[vehicle]\nf = true", "vehicle.f"),
        ("vehicle = 3", "vehicle"),
        ("[mpc]\nq_follower = [1.0, 4.0, 1.0, 9.0]", "mpc.q_follower"),
        ("[gp]\nlengthscale = [0.1]", "gp.lengthscale"),
        ("[gp.levels]\nz = [0.0]", "gp.levels.p"),
        (
            "[leader]\nprofile = [{ from = 0.0, speed = 27.0 }, { from = 15.0 }]",
            "leader.profile[1].speed",
        ),
        (
            "[leader]\nprofile = [{ from = 0.0, speed = \"stop\" }]",
            "leader.profile[0].speed",
        ),
        ("[watchdog]\nhold_ticks = -1", "watchdog.hold_ticks"),
        (
            "[runtime]\nmax_restarts = 4294967296",
            "runtime.max_restarts",
        ),
        ("horizon = 7.0", "horizon"),
        ("vehicles = -1", "vehicles"),
        ("vehicles = 99999999999999999999", "vehicles"),
        ("tau = 1979-05-27", "tau"),
        ("tau = [0.7]", "tau"),
        ("controller = 3", "controller"),
        // An array where a table belongs: serde would fill the keys positionally.
        ("vehicle = [1.0, 2.0]", "vehicle"),
        ("runtime = []", "runtime"),
        ("[gp]\nlevels = [[0.0], [1.0]]", "gp.levels"),
        ("[leader]\nprofile = [[3.0, 4.0]]", "leader.profile[0]"),
    ] {
        let e = assert_names(text, field);
        assert!(matches!(e, ConfigError::Type { .. }), "{e:?}");
        assert_no_rust_words(&e.to_string());
        assert!(
            e.message().starts_with("expected ") || e.message().starts_with("missing"),
            "{e}"
        );
    }
}

/// The words of `message` outside quotes (`...`, "..."), which hold what the user wrote.
fn unquoted_words(message: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let mut quote: Option<char> = None;
    for c in message.chars() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '`' || c == '"' => {
                quote = Some(c);
                words.push(std::mem::take(&mut word));
            }
            None if c.is_alphanumeric() || c == '_' => word.push(c),
            None => words.push(std::mem::take(&mut word)),
        }
    }
    words.push(word);
    words.retain(|w| !w.is_empty());
    words
}

/// Rust's names of types and shapes, which a config error must not use.
const RUST_WORDS: [&str; 17] = [
    "u8", "u16", "u32", "u64", "u128", "usize", "i8", "i16", "i32", "i64", "i128", "isize", "f32",
    "f64", "sequence", "struct", "enum",
];

fn assert_no_rust_words(message: &str) {
    for word in unquoted_words(message) {
        assert!(
            !RUST_WORDS.contains(&word.as_str()) && word != "map" && word != "variant",
            "{word:?} in {message:?}"
        );
    }
}

#[test]
fn config_type_errors_are_in_the_users_words() {
    let message = |text: &str| error_of(text).to_string();
    assert_eq!(
        message("horizon = 7.0"),
        format!("{FILE}: horizon: expected an integer from 1 to 32 (steps), found 7.0 (line 1, column 11)")
    );
    assert_eq!(
        message("tau = \"x\""),
        format!(
            "{FILE}: tau: expected a number in seconds, found the string \"x\" (line 1, column 7)"
        )
    );
    assert_eq!(
        message("vehicles = -1"),
        format!("{FILE}: vehicles: expected an integer from 1 to 256 (vehicles, the leader included), found -1 (line 1, column 12)")
    );
    assert_eq!(
        message("controller = \"pid\""),
        format!("{FILE}: controller: expected one of \"dhmpc\", \"dhsmpc\", \"dh-dhsmpc\", \"acc\", found the string \"pid\" (line 1, column 14)")
    );
    assert_eq!(
        message("[leader]\nprofile = [{ from = 0.0 }]"),
        format!("{FILE}: leader.profile[0].speed: missing: expected a number in m/s (line 2, column 12)")
    );
    assert_eq!(
        message("[mpc]\nq_follower = [1.0, 4.0, 1.0, 9.0]"),
        format!("{FILE}: mpc.q_follower: expected an array of exactly 3 numbers, the diagonal of Q over (Dd, Dv, a), found an array of 4 entries (line 2, column 14)")
    );
    // The range error of the same field quotes the same bounds as its type error.
    assert_eq!(
        message("horizon = 33"),
        format!("{FILE}: horizon: must be from 1 to 32 (steps)")
    );
    assert_eq!(
        message("vehicles = 0"),
        format!("{FILE}: vehicles: must be from 1 to 256 (vehicles, the leader included)")
    );
    // Unknown keys are called keys.
    assert!(message("speed = 3").contains("unknown key `speed`, expected one of `vehicles`"));
}

#[test]
fn config_ticks_drive_line_and_durations_are_explained() {
    let message = |text: &str| error_of(text).to_string();
    assert_eq!(
        message("comm_period = 0.15"),
        format!("{FILE}: comm_period: 0.15 s is not a whole number of ticks (ts = 0.1 s)")
    );
    assert_eq!(
        message("comm_period = 0.05"),
        format!("{FILE}: comm_period: must be at least one tick (ts = 0.1 s)")
    );
    assert_eq!(
        message("duration = 60.05"),
        format!("{FILE}: duration: 60.05 s is not a whole number of ticks (ts = 0.1 s)")
    );
    assert_eq!(
        message("[vehicle]\nf = 15"),
        format!("{FILE}: vehicle.f: must be at most 1 / ts = 10 per second (ts * f > 1 makes the drive line overshoot)")
    );
    assert_eq!(
        message("[runtime]\nrestart_backoff = 1e300"),
        format!("{FILE}: runtime.restart_backoff: must be at most 3600 s")
    );
    // At the bounds: one tick, ts f = 1, an hour, the widest window a packet carries.
    let ok = |text: &str| {
        config::parse(Path::new(FILE), text).unwrap_or_else(|e| panic!("{text:?}: {e}"))
    };
    ok("comm_period = 0.1\nduration = 0.1");
    ok("ts = 0.05\n[vehicle]\nf = 20.0");
    ok("ts = 0.3\ncomm_period = 0.9\nduration = 2.1\n[vehicle]\nf = 3.3333333333333335");
    ok("[runtime]\nrestart_backoff = 3600\nrestart_window = 3600\nstart_timeout = 3600\nhang_timeout = 3600");
    ok(&format!("[gp]\nwindow = {}", config::MAX_GP_WINDOW));
    assert_eq!(config::MAX_GP_WINDOW, 16);
    assert_eq!(config::MAX_VEHICLES, 256);
}

/// Every number of `configs/example-full.toml`, replaced in place by a string, a float
/// (where an integer belongs) and a negative integer: a wrong type names the field in
/// the config's words, and nothing is reported in Rust's.
#[test]
fn config_every_numeric_field_of_the_example_rejects_wrong_types_in_the_users_words() {
    let text = example_full();
    let numbers = config::locate::numbers(FILE, &text).unwrap();
    assert!(numbers.len() > 40, "{}", numbers.len());
    let fields: BTreeSet<&str> = numbers.iter().map(|n| n.field.as_str()).collect();
    for field in [
        "vehicles",
        "vehicle.f",
        "mpc.q_leader[2]",
        "gp.levels.p[1]",
        "leader.profile[2].from",
        "runtime.restart_backoff",
    ] {
        assert!(fields.contains(field), "{field}");
    }
    for n in &numbers {
        let integer = matches!(config::expected(&n.field), Some(config::Expect::Integer(_)));
        let edit = |value: &str| format!("{}{value}{}", &text[..n.span.start], &text[n.span.end..]);
        let mut wrong = vec!["\"x\"".to_string()];
        if integer {
            wrong.push("7.5".to_string());
            wrong.push("-1".to_string());
        }
        for value in wrong {
            let e = assert_names(&edit(&value), &n.field);
            assert!(matches!(e, ConfigError::Type { .. }), "{}: {e:?}", n.field);
            assert!(e.message().starts_with("expected "), "{e}");
            assert_no_rust_words(&e.to_string());
        }
        if !integer {
            // A negative integer is a number: valid, or a range error in plain words.
            if let Err(e) = config::parse(Path::new(FILE), &edit("-1")) {
                assert!(
                    matches!(e, ConfigError::Invalid { .. }),
                    "{}: {e:?}",
                    n.field
                );
                assert_no_rust_words(&e.to_string());
            }
        }
    }
}

#[test]
fn config_invalid_values_are_named() {
    for (text, field) in [
        ("tau = -0.5", "tau"),
        ("tau = nan", "tau"),
        ("tau = inf", "tau"),
        ("loss = 1.0", "loss"),
        ("loss = -0.1", "loss"),
        ("loss = nan", "loss"),
        ("vehicles = 0", "vehicles"),
        ("vehicles = 257", "vehicles"),
        ("horizon = 0", "horizon"),
        ("horizon = 33", "horizon"),
        ("ts = 0.0", "ts"),
        ("duration = 0.0", "duration"),
        ("duration = 0.04", "duration"),
        ("duration = 1e300", "duration"),
        ("duration = 60.05", "duration"),
        ("ts = 0.2\nduration = 0.3", "duration"),
        ("comm_period = 0.04", "comm_period"),
        ("comm_period = 0.05", "comm_period"),
        ("comm_period = 0.15", "comm_period"),
        ("comm_period = 0.25", "comm_period"),
        ("comm_period = 7200.0", "comm_period"),
        ("comm_period = -1.0", "comm_period"),
        ("ts = 1e300", "ts"),
        ("ts = 4000", "ts"),
        ("tau = 1e300", "tau"),
        ("[vehicle]\nf = 15.0", "vehicle.f"),
        ("ts = 0.2", "vehicle.f"), // f = 10 and ts = 0.2: ts f = 2
        ("[gp]\nwindow = 17", "gp.window"),
        ("[gp]\nwindow = 64", "gp.window"),
        ("initial_speed = 36.0", "initial_speed"),
        ("[vehicle]\nf = 0.0", "vehicle.f"),
        ("[vehicle]\nv_max = inf", "vehicle.v_max"),
        ("[vehicle]\na_max = -5.0", "vehicle.a_max"),
        ("[vehicle]\nu_min = 1.0", "vehicle.u_min"),
        ("[vehicle]\njerk_min = 1.0", "vehicle.jerk_min"),
        ("[vehicle]\nlength = -1.0", "vehicle.length"),
        ("[mpc]\nv_low = 40.0", "mpc.v_low"),
        ("[mpc]\nq_leader = [0.0, -4.0, 1.0]", "mpc.q_leader[1]"),
        ("[mpc]\np_hat_per_step = 0.0", "mpc.p_hat_per_step"),
        ("[mpc]\neps = 0.0", "mpc.eps"),
        ("[mpc]\nnode_budget = 0", "mpc.node_budget"),
        ("[gp]\nwindow = 0", "gp.window"),
        ("[gp]\nlengthscale = [1.0, 0.5]", "gp.lengthscale[1]"),
        ("[gp]\nnoise_var = [0.0, 1.0]", "gp.noise_var[0]"),
        ("[gp]\nsignal_var = [nan, 1.0]", "gp.signal_var[0]"),
        ("[gp]\nmax_iterations = 0", "gp.max_iterations"),
        (
            "[gp]\nlevels = { z = [-1.0, 0.0, 1.0], p = [0.2, 0.6, 0.3] }",
            "gp.levels.p",
        ),
        ("[gp]\nlevels = { z = [-1.0, 1.0], p = [1.0] }", "gp.levels.p"),
        ("[gp]\nlevels = { z = [], p = [] }", "gp.levels.z"),
        ("[gp]\nlevels = { z = [0.0, 1.0], p = [1.0, 0.0] }", "gp.levels.p[1]"),
        ("[leader]\nprofile = []", "leader.profile"),
        (
            "[leader]\nprofile = [{ from = 0.0, speed = 27.0 }, { from = 30.0, speed = 0.0 }, { from = 15.0, speed = 25.0 }]",
            "leader.profile[2].from",
        ),
        (
            "[leader]\nprofile = [{ from = 0.0, speed = 27.0 }, { from = 15.0, speed = 36.0 }]",
            "leader.profile[1].speed",
        ),
        ("[leader]\nprofile = [{ from = 0.0, speed = -1.0 }]", "leader.profile[0].speed"),
        ("[leader]\nprofile = [{ from = -1.0, speed = 1.0 }]", "leader.profile[0].from"),
        ("[leader]\nprofile = [{ from = 1e300, speed = 1.0 }]", "leader.profile[0].from"),
        ("[gp]\nlengthscale = [0.1, 1e300]", "gp.lengthscale[1]"),
        ("[watchdog]\nbrake_decel = -5.0", "watchdog.brake_decel"),
        ("[watchdog]\nbrake_decel = 0.5", "watchdog.brake_decel"),
        ("[runtime]\nhang_timeout = 0.0", "runtime.hang_timeout"),
        ("[runtime]\nrestart_backoff = -1.0", "runtime.restart_backoff"),
        ("[runtime]\nrestart_backoff = 1e300", "runtime.restart_backoff"),
        ("[runtime]\nrestart_window = 1e300", "runtime.restart_window"),
        ("[runtime]\nstart_timeout = 0.0", "runtime.start_timeout"),
        ("[runtime]\nstart_timeout = 3600.5", "runtime.start_timeout"),
        ("[runtime]\nhang_timeout = 1e20", "runtime.hang_timeout"),
    ] {
        let e = assert_names(text, field);
        assert!(matches!(e, ConfigError::Invalid { .. }), "{text:?}: {e:?}");
    }
}

#[test]
fn config_validate_after_changes_in_code() {
    let c = ScenarioConfig {
        duration: -1.0,
        ..ScenarioConfig::default()
    };
    let e = c.validate().unwrap_err();
    assert_eq!(e.field, "duration");
    let e = ConfigError::invalid(Path::new("configs/x.toml"), e);
    assert_eq!(e.to_string(), "configs/x.toml: duration: must be > 0");

    let mut c = ScenarioConfig::default();
    c.vehicle.v_max = 0.5; // below v_low: caught with its config name
    assert_eq!(c.validate().unwrap_err().field, "initial_speed");
    c.initial_speed = 0.0;
    c.leader.profile.iter_mut().for_each(|s| s.speed = 0.0);
    assert_eq!(c.validate().unwrap_err().field, "mpc.v_low");
}

#[test]
fn config_load_reads_the_file_and_reports_unreadable_ones() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mine.toml");
    let text = "# a comment that run logs keep\ntau = 1.0\n";
    std::fs::write(&path, text).unwrap();
    let loaded = platoon_files::load_config(&path).unwrap();
    assert_eq!(loaded.text, text);
    assert_eq!(loaded.path, path);
    assert_eq!(loaded.config.tau, 1.0);

    let missing = dir.path().join("missing.toml");
    let e = platoon_files::load_config(&missing).unwrap_err();
    assert!(matches!(e, ConfigError::Unreadable { .. }), "{e:?}");
    let line = e.to_string();
    assert!(
        line.starts_with(&format!("{}: cannot read", missing.display())),
        "{line}"
    );
    assert!(!line.contains('\n'));

    std::fs::write(&path, [0xff, 0xfe, b'=']).unwrap();
    assert!(matches!(
        platoon_files::load_config(&path),
        Err(ConfigError::Unreadable { .. })
    ));
}

// ------------------------------------------------------------------ never a panic

fn check_total(text: &str) {
    if let Err(e) = config::parse(Path::new(FILE), text) {
        let line = e.to_string();
        assert!(line.starts_with(&format!("{FILE}: ")), "{line:?}");
        assert!(!line.contains('\n'), "{line:?}");
        if !matches!(e, ConfigError::Syntax { .. }) {
            assert_no_rust_words(&e.message());
        }
    }
}

fn example_full() -> String {
    std::fs::read_to_string(configs_dir().join("example-full.toml")).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn config_parse_never_panics_on_arbitrary_text(text in any::<String>()) {
        check_total(&text);
    }

    #[test]
    fn config_parse_never_panics_on_toml_like_text(
        text in "[a-z_.\\[\\]{}=\"', 0-9\n#+-]{0,120}"
    ) {
        check_total(&text);
    }

    #[test]
    fn config_parse_never_panics_on_edited_valid_config(
        position in 0usize..4000,
        op in 0u8..3,
        c in prop::sample::select(vec![
            '=', '[', ']', '{', '}', '"', '\'', ',', '.', '#', '\n', ' ', '-', '+',
            '0', '9', 'e', 'x', 'n', 'é', '\u{0}',
        ]),
    ) {
        let text = example_full();
        let chars: Vec<char> = text.chars().collect();
        let i = position % (chars.len() + 1);
        let mut edited = chars.clone();
        match op {
            0 if i < edited.len() => { edited.remove(i); }
            1 if i < edited.len() => edited[i] = c,
            _ => edited.insert(i, c),
        }
        let edited: String = edited.into_iter().collect();
        check_total(&edited);
    }
}
