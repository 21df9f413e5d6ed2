//! `[channel]`: the radio channel's loss model and delay (scenario models, section 2).
//!
//! The paper's channel drops each scheduled delivery independently with the top-level
//! `loss` and delivers the rest one tick after their send. Real V2X channels lose
//! packets in bursts (the Gilbert-Elliott chain is the standard two-state model) and
//! deliver late. Every key defaults to the paper's channel: a config without `[channel]`
//! runs exactly as before.

use serde::{Deserialize, Serialize};

/// How scheduled deliveries are dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChannelModel {
    /// Independently, with the top-level `loss` (the paper's channel).
    Bernoulli,
    /// By a two-state (good, bad) Markov chain per receiver, with a loss rate per state.
    GilbertElliott,
}

impl ChannelModel {
    /// The config spelling.
    pub fn name(self) -> &'static str {
        match self {
            ChannelModel::Bernoulli => "bernoulli",
            ChannelModel::GilbertElliott => "gilbert-elliott",
        }
    }
}

/// The channel's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChannelConfig {
    /// The loss model.
    pub model: ChannelModel,
    /// Extra ticks between a send and its delivery (0: the next tick).
    pub delay_ticks: u64,
    /// A further uniform 0..=J ticks per delivery.
    pub delay_jitter_ticks: u64,
    /// Gilbert-Elliott: probability, per scheduled delivery, of going from good to bad.
    pub p_good_to_bad: f64,
    /// Gilbert-Elliott: probability, per scheduled delivery, of going from bad to good.
    pub p_bad_to_good: f64,
    /// Gilbert-Elliott: drop probability in the good state.
    pub loss_good: f64,
    /// Gilbert-Elliott: drop probability in the bad state.
    pub loss_bad: f64,
}

impl Default for ChannelConfig {
    /// The paper's channel (Bernoulli, no delay); the Gilbert-Elliott keys at the spec's
    /// example values (0.05, 0.25, 0, 1), used only with that model.
    fn default() -> Self {
        ChannelConfig {
            model: ChannelModel::Bernoulli,
            delay_ticks: 0,
            delay_jitter_ticks: 0,
            p_good_to_bad: 0.05,
            p_bad_to_good: 0.25,
            loss_good: 0.0,
            loss_bad: 1.0,
        }
    }
}
