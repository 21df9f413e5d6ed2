//! # Scenario configs: one TOML file per run (interfaces.md, "Scenario configs")
//!
//! A run of the platoon is fully described by a [`ScenarioConfig`]: the scenario
//! (vehicles, controller, time gap, duration, seed, channel), every number of the
//! formulation (horizon, bounds, weights, GP box, levels, watchdog) and the limits of the
//! multi-process runtime. Why it is shaped the way it is:
//!
//! - **Every number of `formulation.md` is a field, with the spec's value as its
//!   default.** A scenario file states only what defines the scenario (the paper's
//!   cases differ in four keys); everything else comes from [`Default`] impls that equal
//!   the spec, so `ScenarioConfig::default()` *is* the paper's setting and
//!   [`ScenarioConfig::follower_params`] of it equals
//!   [`StepParams::paper_defaults`](crate::params::StepParams::paper_defaults).
//! - **Unknown keys are rejected at every level** (`deny_unknown_fields` on every
//!   struct): a misspelt key (`comm_perod`) would otherwise silently run the default,
//!   which is the worst kind of wrong result.
//! - **Errors are one line naming the file and the field** (`configs/x.toml: tau: must
//!   be >= 0`), as the exit-code contract requires: TOML syntax and type errors are
//!   located by their byte span in the document tree ([`locate`]), validation errors
//!   carry dotted paths (`leader.profile[1].speed`, `gp.levels.p`).
//! - **[`parse`] validates** (and so does `platoon_files::load_config`, which reads the
//!   file and calls it): a config that loads is usable. Code that
//!   changes a loaded config (command-line overrides of seed or duration) calls
//!   [`ScenarioConfig::validate`] again and reports with [`ConfigError::invalid`].
//! - **The resolved text is kept** ([`LoadedConfig::text`]): the file's text, comments
//!   included, with `--set` values edited in and a drive cycle's CSV by content, so that
//!   run logs record exactly what was run.
//!
//! Layout: [`scenario`] (the top level and the derived quantities: step parameters,
//! P, ticks, GP fit options), one file per section ([`vehicle`], [`mpc`], [`gp`],
//! [`leader`], [`watchdog`], [`runtime`]), [`fields`] (what every field holds, in the
//! user's words, and the integer ranges), [`validate`] (the range checks),
//! [`fixed_array`] (arrays of exactly N numbers), [`error`] and [`locate`] (turning
//! `toml` errors into named fields in the config's words). `docs/config.md` lists every
//! field with its unit, default and range.
//! - **Type errors speak the config's language**, not Rust's: `horizon = 7.0` is
//!   "horizon: expected an integer from 1 to 32 (steps), found 7.0", never "expected
//!   usize".

pub mod channel;
pub mod error;
pub mod fields;
pub mod fixed_array;
pub mod fleet;
pub mod gp;
pub mod leader;
pub mod link;
pub mod locate;
pub mod mpc;
pub mod overrides;
pub mod profile_csv;
pub mod runtime;
pub mod scenario;
pub mod sensor;
pub mod shield;
pub mod validate;
pub mod vehicle;
pub mod watchdog;

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use channel::{ChannelConfig, ChannelModel};
pub use error::{ConfigError, Location};
pub use fields::{expected, Expect};
pub use fleet::{PlantModel, PlantOverride, VehicleOverride};
pub use gp::GpConfig;
pub use leader::LeaderConfig;
pub use link::LinkConfig;
pub use mpc::MpcConfig;
pub use overrides::Override;
pub use runtime::RuntimeConfig;
pub use scenario::ScenarioConfig;
pub use sensor::SensorConfig;
pub use shield::ShieldConfig;
pub use validate::{MAX_GP_WINDOW, MAX_SECONDS, MAX_TICKS, MAX_VEHICLES};
pub use vehicle::VehicleConfig;
pub use watchdog::WatchdogConfig;

/// A config read from a file, with its resolved text.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedConfig {
    /// The parsed and validated config.
    pub config: ScenarioConfig,
    /// The resolved config text, recorded in run logs: the file's text exactly as read
    /// when nothing was overridden, else that text with the `--set` values edited in and
    /// a `leader.profile_csv` path replaced by the file's content.
    pub text: String,
    /// The path the file was read from, as given.
    pub path: PathBuf,
}

/// Parses and validates `text`, the contents of the file `path` (used in errors only).
///
/// Never panics, whatever the text. Errors: [`ConfigError::Syntax`] (not TOML),
/// [`ConfigError::Type`] (a value of the wrong type or shape, an array where a table
/// belongs, an unknown controller, an entry missing a required key), [`ConfigError::UnknownField`] and
/// [`ConfigError::Invalid`] (a value out of range, from [`ScenarioConfig::validate`]).
///
/// A `leader.profile_csv` path is left unread (this crate does no I/O; the loader,
/// `platoon_files::load_config`, reads it); a `leader.profile_csv_text` is parsed.
pub fn parse(path: &Path, text: &str) -> Result<ScenarioConfig, ConfigError> {
    let file = path.display().to_string();
    let tree = toml::de::DeTable::parse(text).map_err(|e| locate::syntax_error(&file, text, &e))?;
    if let Some(e) = locate::shape_error(&file, text, tree.get_ref()) {
        return Err(e);
    }
    let mut config = ScenarioConfig::deserialize(toml::de::Deserializer::from(tree.clone()))
        .map_err(|e| locate::deserialize_error(&file, text, tree.get_ref(), &e))?;
    let leader_keys = |key: &str| {
        tree.get_ref()
            .get("leader")
            .and_then(|l| l.get_ref().as_table())
            .is_some_and(|t| t.get(key).is_some())
    };
    let invalid = |field: &str, message: String| {
        ConfigError::invalid(path, crate::step::FieldError::new(field, message))
    };
    for (a, b) in [
        ("profile", "profile_csv"),
        ("profile", "profile_csv_text"),
        ("profile_csv", "profile_csv_text"),
    ] {
        if leader_keys(a) && leader_keys(b) {
            return Err(invalid(
                &format!("leader.{b}"),
                format!("cannot be used with leader.{a} (a profile is one or the other)"),
            ));
        }
    }
    config
        .leader
        .read_csv_text()
        .map_err(|e| invalid("leader.profile_csv_text", e.to_string()))?;
    config
        .validate()
        .map_err(|e| ConfigError::invalid(path, e))?;
    Ok(config)
}

/// Parses `text` (the file `path`) with `overrides` applied in order: the resolved text
/// (the file with the overridden values edited in, or `text` itself without overrides)
/// and its config. An error caused by an override names the flag (`--set taux: unknown
/// field ...`); an error of the file's own names the file.
pub fn parse_with(
    path: &Path,
    text: &str,
    overrides: &[Override],
) -> Result<(String, ScenarioConfig), ConfigError> {
    if overrides.is_empty() {
        return parse(path, text).map(|c| (text.to_string(), c));
    }
    if !overrides::editable(text) {
        // The file's own syntax error, with its line and column.
        parse(path, text)?;
    }
    let resolved = overrides::apply(text, overrides)?;
    match parse(path, &resolved) {
        Ok(config) => Ok((resolved, config)),
        Err(e) => Err(blame(path, text, overrides, &e)),
    }
}

/// Who is at fault for `error`, found in `text` with `overrides` applied: the last
/// override that set the field, else the file if it is wrong on its own, else the
/// overrides together (a value that makes another field inconsistent).
fn blame(path: &Path, text: &str, overrides: &[Override], error: &ConfigError) -> ConfigError {
    let field = error.field();
    let culprit = overrides.iter().rev().find(|o| o.covers(field));
    if culprit.is_none() {
        if let Err(own) = parse(path, text) {
            return own;
        }
    }
    ConfigError::Override {
        key: culprit.map(|o| o.key.clone()).unwrap_or_default(),
        field: field.to_string(),
        message: error.reason(),
    }
}
