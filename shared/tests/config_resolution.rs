//! The resolved config: `--set KEY=VALUE` overrides (scenarios.md section 6) and leader
//! profiles read from CSV (section 5), through the loader every process uses.

use std::path::{Path, PathBuf};

use platoon_files::load_config_with;
use platoon_shared::config::{self, overrides, ConfigError, ScenarioConfig};

fn paper(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../configs/paper")
        .join(name)
}

fn with_set(path: &Path, sets: &[&str]) -> Result<config::LoadedConfig, ConfigError> {
    let overrides = overrides::parse_all(sets)?;
    load_config_with(path, &overrides)
}

fn error_line(path: &Path, sets: &[&str]) -> String {
    with_set(path, sets)
        .expect_err("the override must be refused")
        .to_string()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

// ------------------------------------------------------------------ --set

#[test]
fn a_string_value_may_be_written_with_or_without_quotes() {
    let case3 = paper("case3-dhmpc.toml");
    let bare = with_set(&case3, &["channel.model=gilbert-elliott", "loss=0"]).unwrap();
    let quoted = with_set(&case3, &["channel.model=\"gilbert-elliott\"", "loss=0"]).unwrap();
    assert_eq!(bare.config, quoted.config);
    assert_eq!(
        bare.config.channel.model,
        config::ChannelModel::GilbertElliott
    );
}

#[test]
fn values_are_toml_arrays_numbers_and_names_applied_in_order() {
    let loaded = with_set(
        &paper("case1-dhmpc.toml"),
        &[
            "mpc.q_follower=[1,4,1]",
            "tau=0.5",
            "controller=dh-dhsmpc",
            "tau=0.9",
            "sensor.gap_std=0.25",
        ],
    )
    .unwrap();
    let c = &loaded.config;
    assert_eq!(c.mpc.q_follower, [1.0, 4.0, 1.0]);
    assert_eq!(c.tau, 0.9, "the later --set of a key wins");
    assert_eq!(c.controller.name(), "dh-dhsmpc");
    assert_eq!(c.sensor.gap_std, 0.25, "a missing section is created");
}

#[test]
fn the_resolved_text_is_the_file_with_the_values_edited_in_and_reproduces_the_config() {
    let path = paper("case3-dh-dhsmpc.toml");
    let file = std::fs::read_to_string(&path).unwrap();
    let loaded = with_set(&path, &["tau=0.5", "vehicles=4"]).unwrap();
    // Every comment of the file survives; the edited keys hold the new values.
    for comment in file.lines().filter(|l| l.trim_start().starts_with('#')) {
        assert!(
            loaded.text.contains(comment),
            "lost the comment {comment:?}"
        );
    }
    assert!(loaded.text.contains("tau = 0.5"), "{}", loaded.text);
    assert_eq!(loaded.text.matches("tau =").count(), 1);
    let reparsed = config::parse(&path, &loaded.text).unwrap();
    assert_eq!(reparsed, loaded.config);
    assert_eq!((reparsed.tau, reparsed.vehicles), (0.5, 4));
    // Without overrides the text is the file's, byte for byte.
    assert_eq!(with_set(&path, &[]).unwrap().text, file);
}

#[test]
fn bad_overrides_name_the_flag_and_the_key() {
    let case3 = paper("case3-dhmpc.toml");
    let unknown = error_line(&case3, &["taux=1"]);
    assert!(
        unknown.starts_with("--set taux: unknown key `taux`"),
        "{unknown}"
    );
    assert!(
        error_line(&case3, &["tau=fast"]).starts_with("--set tau: expected a number in seconds"),
    );
    assert!(error_line(&case3, &["tau=-1"]).starts_with("--set tau: "));
    assert!(error_line(&case3, &["mpc.q_follower=[1,2]"]).starts_with("--set mpc.q_follower"));
    assert!(error_line(&case3, &["tau.x=1"]).starts_with("--set tau.x: tau is not a table"));
    assert!(error_line(&case3, &["vehicle=1"]).starts_with("--set vehicle: "));
    assert!(error_line(&case3, &["mpc=1"]).starts_with("--set mpc: "));
    assert_eq!(
        error_line(&case3, &["no-equals"]),
        "--set no-equals: expected KEY=VALUE"
    );
    assert!(error_line(&case3, &["=3"]).starts_with("--set: the key before"));
    assert!(error_line(&case3, &["leader.profile[0].from=1"])
        .starts_with("--set leader.profile[0].from: a key is a dotted path"));
    // A value that makes another field inconsistent is still the flag's fault.
    let line = error_line(&case3, &["channel.model=gilbert-elliott"]);
    assert!(
        line.starts_with("--set channel.model: gilbert-elliott sets the loss itself"),
        "{line}"
    );
    // No error names a Rust type or spans two lines.
    for line in [unknown, line] {
        assert!(!line.contains('\n') && !line.contains("f64") && !line.contains("usize"));
    }
}

#[test]
fn a_file_wrong_on_its_own_is_still_the_files_fault() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write(dir.path(), "bad.toml", "tau = 0.7\nhorizon = 0\n");
    let line = error_line(&bad, &["tau=0.5"]);
    assert!(
        line.starts_with(&format!("{}: horizon:", bad.display())),
        "{line}"
    );
    let syntax = write(dir.path(), "syntax.toml", "tau = = 1\n");
    let line = error_line(&syntax, &["tau=0.5"]);
    assert!(line.contains("TOML syntax error at line 1"), "{line}");
}

#[test]
fn every_top_level_and_section_key_of_the_default_config_can_be_set() {
    // Setting a key to its current value through --set changes nothing: the flag reaches
    // every key the file can hold (sections other than arrays of entries).
    let path = paper("case2-dhmpc.toml");
    let base = with_set(&path, &[]).unwrap().config;
    let value = toml::Value::try_from(&base).unwrap();
    let mut sets = Vec::new();
    for (key, v) in value.as_table().unwrap() {
        match v {
            toml::Value::Table(t) => {
                for (inner, v) in t {
                    if !matches!(v, toml::Value::Array(a) if a.iter().any(toml::Value::is_table)) {
                        sets.push(format!("{key}.{inner}={v}"));
                    }
                }
            }
            toml::Value::Array(a) if a.iter().any(toml::Value::is_table) => {}
            v => sets.push(format!("{key}={v}")),
        }
    }
    assert!(sets.len() > 40, "{sets:?}");
    let loaded = with_set(&path, &sets.iter().map(String::as_str).collect::<Vec<_>>())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(loaded.config, base);
}

// ------------------------------------------------------------------ CSV profiles

const STOP_AND_GO: &str = "# a test cycle\ntime_s,speed_mps\n2,20\n4,10\n10,10\n12,0\n";

fn csv_config(dir: &Path, csv: &str) -> PathBuf {
    write(dir, "cycle.csv", csv);
    write(
        dir,
        "run.toml",
        "vehicles = 3\ninitial_speed = 20.0\n[leader]\nprofile_csv = \"cycle.csv\" # the cycle\n",
    )
}

#[test]
fn a_csv_profile_is_linear_between_rows_and_constant_outside_them() {
    let dir = tempfile::tempdir().unwrap();
    let loaded = load_config_with(&csv_config(dir.path(), STOP_AND_GO), &[]).unwrap();
    let profile = loaded.config.speed_profile();
    // Hand-computed: before the first row its speed; halfway 2..4 s is 15; 10..12 s
    // falls 5 m/s per second; after the last row its speed.
    for (t, v) in [
        (0.0, 20.0),
        (2.0, 20.0),
        (3.0, 15.0),
        (3.5, 12.5),
        (4.0, 10.0),
        (7.0, 10.0),
        (11.0, 5.0),
        (11.9, 0.5),
        (12.0, 0.0),
        (50.0, 0.0),
        (f64::NAN, 20.0),
    ] {
        let got = profile.at(t);
        assert!((got - v).abs() < 1e-12, "v_ref({t}) = {got}, expected {v}");
    }
    assert!((profile.at_tick(31, 0.1) - 14.5).abs() < 1e-9);
}

#[test]
fn the_resolved_config_carries_the_csv_content_not_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = csv_config(dir.path(), STOP_AND_GO);
    let loaded = load_config_with(&path, &[]).unwrap();
    assert!(!loaded.text.contains("cycle.csv"), "{}", loaded.text);
    assert_eq!(
        loaded.config.leader.profile_csv_text.as_deref(),
        Some(STOP_AND_GO)
    );
    // The resolved text alone reproduces the run: with the CSV file gone, it still
    // parses to the same config.
    std::fs::remove_file(dir.path().join("cycle.csv")).unwrap();
    let again: ScenarioConfig = config::parse(&path, &loaded.text).unwrap();
    assert_eq!(again, loaded.config);
    assert_eq!(again.speed_profile().at(3.0), 15.0);
}

#[test]
fn a_profile_csv_given_with_set_is_relative_to_the_current_directory() {
    let dir = tempfile::tempdir().unwrap();
    let csv = write(dir.path(), "elsewhere.csv", STOP_AND_GO);
    let config = write(dir.path(), "plain.toml", "vehicles = 2\n");
    let set = format!("leader.profile_csv={}", csv.display());
    let loaded = with_set(&config, &[&set]).unwrap();
    assert_eq!(loaded.config.speed_profile().at(11.0), 5.0);
    // The written profile (the default one here is not written) and a CSV exclude each
    // other only when both are written.
    let both = write(
        dir.path(),
        "both.toml",
        "[leader]\nprofile = [{ from = 0.0, speed = 5.0 }]\n",
    );
    let line = error_line(&both, &[&set]);
    assert!(
        line.starts_with("--set leader.profile_csv: cannot be used with leader.profile"),
        "{line}"
    );
}

#[test]
fn bad_profile_rows_name_the_file_the_line_and_the_column() {
    let dir = tempfile::tempdir().unwrap();
    let csv_path = dir.path().join("cycle.csv");
    for (csv, expected) in [
        (
            "time_s,speed_mps\n0,20\n1,abc\n",
            "line 3, column 2 (speed_mps): expected a finite number, found `abc`",
        ),
        (
            "time_s,speed_mps\n0,20\n0,10\n",
            "line 3, column 1 (time_s): must be later than the previous row's 0",
        ),
        (
            "time_s,speed_mps\n0,20\n-1,10\n",
            "line 3, column 1 (time_s): must be >= 0",
        ),
        (
            "time_s,speed_mps\n0,-2\n",
            "line 2, column 2 (speed_mps): must be >= 0",
        ),
        (
            "time_s,speed_mps\n0,20,3\n",
            "line 2: expected 2 fields, found 3",
        ),
        (
            "time,speed\n0,20\n",
            "line 1: the header must be `time_s,speed_mps`",
        ),
        ("time_s,speed_mps\n", "line 1: no rows after the header"),
        ("", "line 1: empty"),
        (
            "time_s,speed_mps\n# comment\n\n0,20\n5,inf\n",
            "line 5, column 2 (speed_mps): expected a finite number, found `inf`",
        ),
    ] {
        let line = load_config_with(&csv_config(dir.path(), csv), &[])
            .expect_err(csv)
            .to_string();
        assert!(
            line.starts_with(&format!("{}: {expected}", csv_path.display())),
            "{line}"
        );
    }
    // Ranges the config sets: the speed limit.
    let line = load_config_with(
        &csv_config(dir.path(), "time_s,speed_mps\n0,20\n5,40\n"),
        &[],
    )
    .unwrap_err()
    .to_string();
    assert!(
        line.ends_with("leader.profile_csv: row 2: speed 40 m/s is above vehicle.v_max (35 m/s)"),
        "{line}"
    );
    // A missing file is named.
    std::fs::remove_file(&csv_path).unwrap();
    let missing = write(
        dir.path(),
        "m.toml",
        "[leader]\nprofile_csv = \"cycle.csv\"\n",
    );
    let line = load_config_with(&missing, &[]).unwrap_err().to_string();
    assert!(
        line.starts_with(&format!("{}: cannot read", csv_path.display())),
        "{line}"
    );
}

#[test]
fn a_path_and_inline_text_or_entries_exclude_each_other() {
    let dir = tempfile::tempdir().unwrap();
    write(dir.path(), "cycle.csv", STOP_AND_GO);
    let both = write(
        dir.path(),
        "both.toml",
        "[leader]\nprofile_csv = \"cycle.csv\"\nprofile = [{ from = 0.0, speed = 5.0 }]\n",
    );
    let line = load_config_with(&both, &[]).unwrap_err().to_string();
    assert!(line.ends_with("leader.profile_csv: cannot be used with leader.profile (a profile is one or the other)"), "{line}");
}
