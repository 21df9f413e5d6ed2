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
        let loaded = config::load(&path).unwrap_or_else(|e| panic!("{e}"));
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
    let loaded = config::load(&path).unwrap_or_else(|e| panic!("{e}"));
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
    assert_eq!(with("comm_period = 0.05").comm_period_ticks(), 1); // 0.5 rounds up
    assert_eq!(with("comm_period = 0.25").comm_period_ticks(), 3);
    assert_eq!(with("comm_period = 0.1").comm_period_ticks(), 1);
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
    ] {
        let e = assert_names(text, field);
        assert!(matches!(e, ConfigError::Type { .. }), "{e:?}");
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
        ("vehicles = 65", "vehicles"),
        ("horizon = 0", "horizon"),
        ("horizon = 33", "horizon"),
        ("ts = 0.0", "ts"),
        ("duration = 0.0", "duration"),
        ("duration = 0.04", "duration"),
        ("duration = 1e300", "duration"),
        ("comm_period = 0.04", "comm_period"),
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
        ("[watchdog]\nbrake_decel = -5.0", "watchdog.brake_decel"),
        ("[watchdog]\nbrake_decel = 0.5", "watchdog.brake_decel"),
        ("[runtime]\nhang_timeout = 0.0", "runtime.hang_timeout"),
        ("[runtime]\nrestart_backoff = -1.0", "runtime.restart_backoff"),
    ] {
        let e = assert_names(text, field);
        assert!(matches!(e, ConfigError::Invalid { .. }), "{text:?}: {e:?}");
    }
}

#[test]
fn config_validate_after_changes_in_code() {
    let mut c = ScenarioConfig::default();
    c.duration = -1.0;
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
    let loaded = config::load(&path).unwrap();
    assert_eq!(loaded.text, text);
    assert_eq!(loaded.path, path);
    assert_eq!(loaded.config.tau, 1.0);

    let missing = dir.path().join("missing.toml");
    let e = config::load(&missing).unwrap_err();
    assert!(matches!(e, ConfigError::Unreadable { .. }), "{e:?}");
    let line = e.to_string();
    assert!(
        line.starts_with(&format!("{}: cannot read", missing.display())),
        "{line}"
    );
    assert!(!line.contains('\n'));

    std::fs::write(&path, [0xff, 0xfe, b'=']).unwrap();
    assert!(matches!(
        config::load(&path),
        Err(ConfigError::Unreadable { .. })
    ));
}

// ------------------------------------------------------------------ never a panic

fn check_total(text: &str) {
    if let Err(e) = config::parse(Path::new(FILE), text) {
        let line = e.to_string();
        assert!(line.starts_with(&format!("{FILE}: ")), "{line:?}");
        assert!(!line.contains('\n'), "{line:?}");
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
