//! What every field of a scenario config holds, in the user's words.
//!
//! One table ([`FIELDS`]) says, for every dotted path of the config (array indices
//! written `[]`), what a value there must be: "an integer from 1 to 32 (steps)", "a
//! number in seconds", "one of "dhmpc", ...". Type errors are reported with it
//! ([`locate`](super::locate) turns serde's "expected usize" into "expected an integer
//! from 1 to 32"), and the integer fields' ranges in it are the ones
//! [`validate`](super::validate) checks, so a bound is written once: the type error of
//! `horizon = -1` and the range error of `horizon = 33` quote the same numbers.

use std::fmt;

use super::validate::{MAX_GP_WINDOW, MAX_VEHICLES};
use crate::params::MAX_HORIZON;
use crate::step::FieldError;

/// The largest integer a TOML file can hold (2^63 - 1): the upper end of integer fields
/// that have no bound of their own.
pub const TOML_MAX_INTEGER: u64 = i64::MAX as u64;

/// The config spellings of the controllers, in the order the docs list them
/// ([`ControllerKind::name`](crate::predictor::ControllerKind::name) of each).
pub const CONTROLLER_NAMES: [&str; 4] = ["dhmpc", "dhsmpc", "dh-dhsmpc", "acc"];

/// The range of an integer field, and what it counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IntRange {
    /// Smallest valid value.
    pub min: u64,
    /// Largest valid value ([`TOML_MAX_INTEGER`] when only the file format bounds it).
    pub max: u64,
    /// What the integer counts (`"steps"`), shown in parentheses; may be empty.
    pub what: &'static str,
}

impl IntRange {
    /// `from MIN to MAX (WHAT)`, or `>= MIN (WHAT)` when only TOML bounds it above.
    pub fn describe(&self) -> String {
        let range = if self.max >= TOML_MAX_INTEGER {
            format!(">= {}", self.min)
        } else {
            format!("from {} to {}", self.min, self.max)
        };
        if self.what.is_empty() {
            range
        } else {
            format!("{range} ({})", self.what)
        }
    }

    /// `Err` naming `field` unless `value` is in the range ("must be from 1 to 32
    /// (steps)").
    pub fn check(&self, field: &str, value: u64) -> Result<(), FieldError> {
        if (self.min..=self.max).contains(&value) {
            Ok(())
        } else {
            Err(FieldError::new(
                field,
                format!("must be {}", self.describe()),
            ))
        }
    }
}

/// What a value of a config field must be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Expect {
    /// An integer in a range.
    Integer(IntRange),
    /// A number; `unit` completes "a number" (`"in seconds"`, `"per second"`, empty).
    Number {
        /// The unit phrase, e.g. `"in m/s"`; empty for dimensionless numbers.
        unit: &'static str,
    },
    /// An array of exactly `len` numbers.
    Numbers {
        /// The number of entries.
        len: usize,
        /// The unit phrase of every entry, e.g. `"in seconds"`; may be empty.
        unit: &'static str,
        /// What the entries are, e.g. `"[lower, upper]"`.
        what: &'static str,
    },
    /// An array of numbers, as many as another field says.
    List {
        /// What the entries are.
        what: &'static str,
    },
    /// One of a fixed set of names (strings).
    OneOf(&'static [&'static str]),
    /// A string; the text says what it holds.
    Text(&'static str),
    /// `true` or `false`.
    Bool,
    /// A table; the text shows how it is written.
    Table(&'static str),
    /// An array of tables; the text shows how an entry is written.
    Tables(&'static str),
}

impl fmt::Display for Expect {
    /// The expectation as the continuation of "expected ": `an integer from 1 to 32
    /// (steps)`, `a number in seconds`, `one of "dhmpc", "dhsmpc", "dh-dhsmpc"`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expect::Integer(range) => write!(f, "an integer {}", range.describe()),
            Expect::Number { unit: "" } => write!(f, "a number"),
            Expect::Number { unit } => write!(f, "a number {unit}"),
            Expect::Numbers { len, unit, what } => {
                write!(f, "an array of exactly {len} numbers")?;
                if !unit.is_empty() {
                    write!(f, " {unit}")?;
                }
                if !what.is_empty() {
                    write!(f, ", {what}")?;
                }
                Ok(())
            }
            Expect::List { what } => write!(f, "an array of numbers ({what})"),
            Expect::OneOf(names) => {
                let quoted: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
                write!(f, "one of {}", quoted.join(", "))
            }
            Expect::Text(what) => write!(f, "a string ({what})"),
            Expect::Bool => write!(f, "true or false"),
            Expect::Table(how) => write!(f, "a table ({how})"),
            Expect::Tables(how) => write!(f, "an array of tables ({how} each)"),
        }
    }
}

/// `vehicles`: the leader included; at most what the wire carries.
pub const VEHICLES: IntRange = IntRange {
    min: 1,
    max: MAX_VEHICLES as u64,
    what: "vehicles, the leader included",
};
/// A vehicle id of an override entry (0 is the leader; the platoon's size is checked
/// with the rest of the config).
pub const VEHICLE_ID: IntRange = IntRange {
    min: 0,
    max: MAX_VEHICLES as u64 - 1,
    what: "a vehicle id, 0 the leader",
};
/// `horizon`: steps N, at most what the step problem and the wire carry.
pub const HORIZON: IntRange = IntRange {
    min: 1,
    max: MAX_HORIZON as u64,
    what: "steps",
};
/// `seed`: any integer a TOML file can hold that is not negative.
pub const SEED: IntRange = IntRange {
    min: 0,
    max: TOML_MAX_INTEGER,
    what: "",
};
/// `mpc.node_budget`.
pub const NODE_BUDGET: IntRange = IntRange {
    min: 1,
    max: TOML_MAX_INTEGER,
    what: "branch-and-bound nodes",
};
/// `gp.window`: samples, at most what a packet carries.
pub const GP_WINDOW: IntRange = IntRange {
    min: 1,
    max: MAX_GP_WINDOW as u64,
    what: "samples",
};
/// `gp.max_iterations`.
pub const GP_MAX_ITERATIONS: IntRange = IntRange {
    min: 1,
    max: TOML_MAX_INTEGER,
    what: "steps per start",
};
/// `watchdog.hold_ticks`.
pub const HOLD_TICKS: IntRange = IntRange {
    min: 0,
    max: TOML_MAX_INTEGER,
    what: "ticks",
};
/// `channel.delay_ticks` and `channel.delay_jitter_ticks`: at most a day at 10 Hz.
pub const DELAY_TICKS: IntRange = IntRange {
    min: 0,
    max: 864_000,
    what: "ticks",
};
/// The config spellings of `mpc.prediction`.
pub const PREDICTION_MODES: [&str; 2] = ["paper", "consistent"];
/// The config spellings of the channel models.
pub const CHANNEL_MODELS: [&str; 2] = ["bernoulli", "gilbert-elliott"];
const PROBABILITY: Expect = Expect::Number {
    unit: "(a probability)",
};
/// `runtime.max_restarts` (a `u32` in the launcher).
pub const MAX_RESTARTS: IntRange = IntRange {
    min: 0,
    max: u32::MAX as u64,
    what: "restarts",
};

const SECONDS: Expect = Expect::Number { unit: "in seconds" };
const METRES: Expect = Expect::Number { unit: "in metres" };
const SPEED: Expect = Expect::Number { unit: "in m/s" };
const ACCELERATION: Expect = Expect::Number { unit: "in m/s^2" };
const JERK: Expect = Expect::Number { unit: "in m/s^3" };
const PLAIN: Expect = Expect::Number { unit: "" };
const WEIGHTS: Expect = Expect::Numbers {
    len: 3,
    unit: "",
    what: "the diagonal of Q over (Dd, Dv, a)",
};
const PROFILE_ENTRY: &str = "{ from = seconds, speed = m/s }";
const VEHICLE_ENTRY: &str = "ids = [...] and [vehicle] keys or controller";
const PLANT_ENTRY: &str = "ids = [...] and f, a_min, a_max, u_min, u_max or length";
const IDS: Expect = Expect::List {
    what: "vehicle ids, 0 the leader",
};

/// Every field of a scenario config: its dotted path (array entries as `[]`) and what it
/// holds, in file order (`docs/config.md` has the same rows).
pub const FIELDS: &[(&str, Expect)] = &[
    ("vehicles", Expect::Integer(VEHICLES)),
    ("controller", Expect::OneOf(&CONTROLLER_NAMES)),
    ("tau", SECONDS),
    ("horizon", Expect::Integer(HORIZON)),
    ("ts", SECONDS),
    ("duration", SECONDS),
    ("seed", Expect::Integer(SEED)),
    (
        "loss",
        Expect::Number {
            unit: "(a probability)",
        },
    ),
    ("comm_period", SECONDS),
    ("channel", Expect::Table("[channel]")),
    ("channel.model", Expect::OneOf(&CHANNEL_MODELS)),
    ("channel.delay_ticks", Expect::Integer(DELAY_TICKS)),
    ("channel.delay_jitter_ticks", Expect::Integer(DELAY_TICKS)),
    ("channel.p_good_to_bad", PROBABILITY),
    ("channel.p_bad_to_good", PROBABILITY),
    ("channel.loss_good", PROBABILITY),
    ("channel.loss_bad", PROBABILITY),
    ("sensor", Expect::Table("[sensor]")),
    ("sensor.gap_std", METRES),
    ("sensor.speed_std", SPEED),
    ("link", Expect::Table("[link]")),
    ("link.timeout", SECONDS),
    ("shield", Expect::Table("[shield]")),
    ("shield.enabled", Expect::Bool),
    ("shield.margin", METRES),
    (
        "shield.noise_sigmas",
        Expect::Number {
            unit: "(standard deviations)",
        },
    ),
    ("initial_speed", SPEED),
    ("vehicle", Expect::Table("[vehicle]")),
    ("vehicle.length", METRES),
    ("vehicle.d_standstill", METRES),
    ("vehicle.f", Expect::Number { unit: "per second" }),
    ("vehicle.a_min", ACCELERATION),
    ("vehicle.a_max", ACCELERATION),
    ("vehicle.u_min", ACCELERATION),
    ("vehicle.u_max", ACCELERATION),
    ("vehicle.jerk_min", JERK),
    ("vehicle.jerk_max", JERK),
    ("vehicle.v_max", SPEED),
    ("vehicle_override", Expect::Tables(VEHICLE_ENTRY)),
    ("vehicle_override[]", Expect::Table(VEHICLE_ENTRY)),
    ("vehicle_override[].ids", IDS),
    ("vehicle_override[].ids[]", Expect::Integer(VEHICLE_ID)),
    (
        "vehicle_override[].controller",
        Expect::OneOf(&CONTROLLER_NAMES),
    ),
    ("vehicle_override[].length", METRES),
    ("vehicle_override[].d_standstill", METRES),
    (
        "vehicle_override[].f",
        Expect::Number { unit: "per second" },
    ),
    ("vehicle_override[].a_min", ACCELERATION),
    ("vehicle_override[].a_max", ACCELERATION),
    ("vehicle_override[].u_min", ACCELERATION),
    ("vehicle_override[].u_max", ACCELERATION),
    ("vehicle_override[].jerk_min", JERK),
    ("vehicle_override[].jerk_max", JERK),
    ("vehicle_override[].v_max", SPEED),
    ("plant_override", Expect::Tables(PLANT_ENTRY)),
    ("plant_override[]", Expect::Table(PLANT_ENTRY)),
    ("plant_override[].ids", IDS),
    ("plant_override[].ids[]", Expect::Integer(VEHICLE_ID)),
    ("plant_override[].f", Expect::Number { unit: "per second" }),
    ("plant_override[].a_min", ACCELERATION),
    ("plant_override[].a_max", ACCELERATION),
    ("plant_override[].u_min", ACCELERATION),
    ("plant_override[].u_max", ACCELERATION),
    ("plant_override[].length", METRES),
    ("mpc", Expect::Table("[mpc]")),
    ("mpc.d_min", METRES),
    ("mpc.v_low", SPEED),
    ("mpc.q_follower", WEIGHTS),
    ("mpc.q_follower[]", PLAIN),
    ("mpc.q_leader", WEIGHTS),
    ("mpc.q_leader[]", PLAIN),
    ("mpc.q_prob", PLAIN),
    (
        "mpc.p_hat_per_step",
        Expect::Number {
            unit: "(a probability)",
        },
    ),
    ("mpc.eps", PLAIN),
    ("mpc.node_budget", Expect::Integer(NODE_BUDGET)),
    ("mpc.prediction", Expect::OneOf(&PREDICTION_MODES)),
    ("gp", Expect::Table("[gp]")),
    ("gp.window", Expect::Integer(GP_WINDOW)),
    (
        "gp.lengthscale",
        Expect::Numbers {
            len: 2,
            unit: "in seconds",
            what: "[lower, upper]",
        },
    ),
    ("gp.lengthscale[]", SECONDS),
    (
        "gp.signal_var",
        Expect::Numbers {
            len: 2,
            unit: "in (m/s)^2",
            what: "[lower, upper]",
        },
    ),
    ("gp.signal_var[]", Expect::Number { unit: "in (m/s)^2" }),
    (
        "gp.noise_var",
        Expect::Numbers {
            len: 2,
            unit: "in (m/s)^2",
            what: "[lower, upper]",
        },
    ),
    ("gp.noise_var[]", Expect::Number { unit: "in (m/s)^2" }),
    ("gp.gradient_tolerance", PLAIN),
    ("gp.max_iterations", Expect::Integer(GP_MAX_ITERATIONS)),
    ("gp.levels", Expect::Table("{ z = [...], p = [...] }")),
    (
        "gp.levels.z",
        Expect::List {
            what: "levels in GP standard deviations",
        },
    ),
    ("gp.levels.z[]", PLAIN),
    (
        "gp.levels.p",
        Expect::List {
            what: "one probability per level",
        },
    ),
    (
        "gp.levels.p[]",
        Expect::Number {
            unit: "(a probability)",
        },
    ),
    ("leader", Expect::Table("[leader]")),
    ("leader.profile", Expect::Tables(PROFILE_ENTRY)),
    ("leader.profile[]", Expect::Table(PROFILE_ENTRY)),
    ("leader.profile[].from", SECONDS),
    ("leader.profile[].speed", SPEED),
    (
        "leader.profile_csv",
        Expect::Text("a CSV file's path, relative to the config file"),
    ),
    (
        "leader.profile_csv_text",
        Expect::Text("CSV text, header time_s,speed_mps"),
    ),
    ("watchdog", Expect::Table("[watchdog]")),
    ("watchdog.hold_ticks", Expect::Integer(HOLD_TICKS)),
    ("watchdog.brake_decel", ACCELERATION),
    ("runtime", Expect::Table("[runtime]")),
    ("runtime.hang_timeout", SECONDS),
    ("runtime.start_timeout", SECONDS),
    ("runtime.max_restarts", Expect::Integer(MAX_RESTARTS)),
    ("runtime.restart_window", SECONDS),
    ("runtime.restart_backoff", SECONDS),
];

/// `path` with every array index written `[]` (`leader.profile[1].speed` ->
/// `leader.profile[].speed`), the form [`FIELDS`] uses.
pub fn generic_path(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    let mut in_index = false;
    for c in path.chars() {
        match c {
            '[' => {
                in_index = true;
                out.push(c);
            }
            ']' => {
                in_index = false;
                out.push(c);
            }
            _ if in_index && c.is_ascii_digit() => {}
            _ => out.push(c),
        }
    }
    out
}

/// What the field at dotted `path` holds (`leader.profile[1].speed`: a number in m/s),
/// or `None` for a path the config does not have.
pub fn expected(path: &str) -> Option<Expect> {
    let path = generic_path(path);
    FIELDS
        .iter()
        .find(|(name, _)| *name == path)
        .map(|(_, expect)| *expect)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predictor::ControllerKind;

    #[test]
    fn config_fields_generic_paths_and_lookup() {
        assert_eq!(
            generic_path("leader.profile[12].speed"),
            "leader.profile[].speed"
        );
        assert_eq!(generic_path("mpc.q_leader[0]"), "mpc.q_leader[]");
        assert_eq!(generic_path("tau"), "tau");
        assert_eq!(expected("horizon"), Some(Expect::Integer(HORIZON)));
        assert_eq!(expected("leader.profile[3].from"), Some(SECONDS));
        assert_eq!(expected("plant"), None);
    }

    #[test]
    fn config_fields_describe_in_the_users_words() {
        assert_eq!(
            Expect::Integer(HORIZON).to_string(),
            "an integer from 1 to 32 (steps)"
        );
        assert_eq!(
            Expect::Integer(VEHICLES).to_string(),
            "an integer from 1 to 256 (vehicles, the leader included)"
        );
        assert_eq!(Expect::Integer(SEED).to_string(), "an integer >= 0");
        assert_eq!(SECONDS.to_string(), "a number in seconds");
        assert_eq!(PLAIN.to_string(), "a number");
        assert_eq!(
            Expect::OneOf(&CONTROLLER_NAMES).to_string(),
            r#"one of "dhmpc", "dhsmpc", "dh-dhsmpc", "acc""#
        );
        assert_eq!(
            HORIZON.check("horizon", 33).unwrap_err().message,
            "must be from 1 to 32 (steps)"
        );
        assert_eq!(HORIZON.check("horizon", 32), Ok(()));
    }

    #[test]
    fn config_fields_controller_names_are_the_enums() {
        let kinds = [
            ControllerKind::Dhmpc,
            ControllerKind::Dhsmpc,
            ControllerKind::DhDhsmpc,
            ControllerKind::Acc,
        ];
        assert_eq!(kinds.map(ControllerKind::name), CONTROLLER_NAMES);
    }

    #[test]
    fn config_fields_cover_every_key_of_the_default() {
        fn walk(value: &toml::Value, path: &str, out: &mut Vec<String>) {
            out.push(path.to_string());
            match value {
                toml::Value::Table(t) => {
                    for (k, v) in t {
                        let p = if path.is_empty() {
                            k.clone()
                        } else {
                            format!("{path}.{k}")
                        };
                        walk(v, &p, out);
                    }
                }
                toml::Value::Array(items) => {
                    for item in items {
                        walk(item, &format!("{path}[]"), out);
                    }
                }
                _ => {}
            }
        }
        // The default with every optional key written: one entry of each override kind
        // with all its keys, and both forms of a CSV profile.
        let mut full = super::super::ScenarioConfig::default();
        full.vehicle_override.push(super::super::VehicleOverride {
            ids: vec![1],
            controller: Some(ControllerKind::Acc),
            length: Some(1.0),
            d_standstill: Some(1.0),
            f: Some(1.0),
            a_min: Some(-1.0),
            a_max: Some(1.0),
            u_min: Some(-1.0),
            u_max: Some(1.0),
            jerk_min: Some(-1.0),
            jerk_max: Some(1.0),
            v_max: Some(1.0),
        });
        full.plant_override.push(super::super::PlantOverride {
            ids: vec![1],
            f: Some(1.0),
            a_min: Some(-1.0),
            a_max: Some(1.0),
            u_min: Some(-1.0),
            u_max: Some(1.0),
            length: Some(1.0),
        });
        full.leader.profile_csv = Some("x.csv".into());
        // Sections left out at their defaults are written once they differ.
        full.shield.enabled = true;
        full.link.timeout = 2.0;
        full.mpc.prediction = crate::predictor::PredictionMode::Consistent;
        full.leader.profile_csv_text = Some("time_s,speed_mps".into());
        let default = toml::Value::try_from(full).unwrap();
        let mut paths = Vec::new();
        walk(&default, "", &mut paths);
        let mut paths: Vec<String> = paths.into_iter().filter(|p| !p.is_empty()).collect();
        paths.sort();
        paths.dedup();
        let mut table: Vec<String> = FIELDS.iter().map(|(p, _)| p.to_string()).collect();
        table.sort();
        assert_eq!(paths, table, "FIELDS lists exactly the config's keys");
    }
}
