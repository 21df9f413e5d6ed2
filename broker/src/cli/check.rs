//! `platoon check CONFIG`: validate a scenario config without running it (interfaces.md,
//! "Scenario configs").
//!
//! Loading already validates ([`platoon_files::load_config`]); this front end only
//! turns the outcome into the command's contract: on success one line summarising what
//! would run (so a user sees the derived P and the controller at a glance), on failure
//! the one-line `FILE: FIELD: message` error and exit code 2.

use std::path::Path;

use platoon_shared::config::ChannelModel;

use super::CliError;
use crate::input::InputError;

/// Loads and validates `config` with the `--set` overrides `set`; prints
/// `FILE: ok (N vehicles, CONTROLLER, tau T s, P ticks per packet, LOSS, D s)`, with LOSS
/// `loss L` for the paper's channel, `gilbert-elliott loss L` (the chain's long-run loss)
/// for a bursty one, and `, delay D..D+J ticks` after it for a delayed one; then what
/// the scenario adds (radar noise, override entries, a drive cycle).
///
/// Every failure (unreadable file, TOML syntax, wrong type, unknown key, value out of
/// range) is [`CliError::Input`], naming the file and the field.
pub fn run(config: &Path, set: &[String]) -> Result<(), CliError> {
    let overrides = platoon_shared::config::overrides::parse_all(set)?;
    let loaded = platoon_files::load_config_with(config, &overrides)?;
    let c = &loaded.config;
    // `load` validates; validating again keeps this command correct even if loading
    // ever stops doing so.
    c.validate()
        .map_err(|e| CliError::Input(InputError::new(config, e.field, e.message)))?;
    println!(
        "{}: ok ({} vehicles, {}, tau {} s, {} ticks per packet, {}, {} s{})",
        config.display(),
        c.vehicles,
        c.controller,
        c.tau,
        c.comm_period_ticks(),
        channel(c),
        c.duration,
        extras(c)
    );
    Ok(())
}

/// What the scenario adds to the paper's world, each as `, what`: radar noise, override
/// entries, a drive cycle.
fn extras(c: &platoon_shared::config::ScenarioConfig) -> String {
    let mut out = String::new();
    let s = &c.sensor;
    if s.gap_std > 0.0 || s.speed_std > 0.0 {
        out.push_str(&format!(
            ", radar noise {} m / {} m/s",
            s.gap_std, s.speed_std
        ));
    }
    for (n, what) in [
        (c.vehicle_override.len(), "vehicle override"),
        (c.plant_override.len(), "plant override"),
    ] {
        if n > 0 {
            out.push_str(&format!(", {n} {what}{}", if n == 1 { "" } else { "s" }));
        }
    }
    if let (Some(first), Some(last)) = (c.leader.points.first(), c.leader.points.last()) {
        out.push_str(&format!(
            ", drive cycle of {} rows over {} s",
            c.leader.points.len(),
            last.time - first.time
        ));
    }
    out
}

/// The channel in a few words: its loss, and its delay when it has one.
fn channel(c: &platoon_shared::config::ScenarioConfig) -> String {
    let ch = &c.channel;
    let loss = match ch.model {
        ChannelModel::Bernoulli => format!("loss {}", c.loss),
        ChannelModel::GilbertElliott => {
            let rate = (ch.p_good_to_bad + ch.p_bad_to_good > 0.0).then(|| {
                (ch.p_bad_to_good * ch.loss_good + ch.p_good_to_bad * ch.loss_bad)
                    / (ch.p_good_to_bad + ch.p_bad_to_good)
            });
            // A chain that never moves stays in its first state, good.
            format!("gilbert-elliott loss {:.3}", rate.unwrap_or(ch.loss_good))
        }
    };
    if ch.delay_ticks == 0 && ch.delay_jitter_ticks == 0 {
        return loss;
    }
    let first = 1 + ch.delay_ticks;
    format!(
        "{loss}, delay {first}..{} ticks",
        first + ch.delay_jitter_ticks
    )
}
