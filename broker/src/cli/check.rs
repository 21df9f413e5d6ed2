//! `platoon check CONFIG`: validate a scenario config without running it (interfaces.md,
//! "Scenario configs").
//!
//! Loading already validates ([`platoon_files::load_config`]); this front end only
//! turns the outcome into the command's contract: on success one line summarising what
//! would run (so a user sees the derived P and the controller at a glance), on failure
//! the one-line `FILE: FIELD: message` error and exit code 2.

use std::path::Path;

use super::CliError;
use crate::input::InputError;

/// Loads and validates `config`; prints
/// `FILE: ok (N vehicles, CONTROLLER, tau T s, P ticks per packet, loss L, D s)`.
///
/// Every failure (unreadable file, TOML syntax, wrong type, unknown key, value out of
/// range) is [`CliError::Input`], naming the file and the field.
pub fn run(config: &Path) -> Result<(), CliError> {
    let loaded = platoon_files::load_config(config)
        .map_err(|e| CliError::Input(InputError::new(config, e.field(), e.message())))?;
    let c = &loaded.config;
    // `load` validates; validating again keeps this command correct even if loading
    // ever stops doing so.
    c.validate()
        .map_err(|e| CliError::Input(InputError::new(config, e.field, e.message)))?;
    println!(
        "{}: ok ({} vehicles, {}, tau {} s, {} ticks per packet, loss {}, {} s)",
        config.display(),
        c.vehicles,
        c.controller,
        c.tau,
        c.comm_period_ticks(),
        c.loss,
        c.duration
    );
    Ok(())
}
