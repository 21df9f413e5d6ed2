//! Which of the paper's three controllers a vehicle runs (or plain ACC, without V2X).
//!
//! The three share the step problem (formulation §2) and differ only in what they read
//! from the predecessor's packet (§3), which is why the choice is a plain enum consumed by
//! [`predict`](super::predict()) rather than three code paths in the vehicle.

use serde::{Deserialize, Serialize};

/// The controller: which part of the predecessor's packet feeds the step problem.
///
/// In configs: `"dhmpc"`, `"dhsmpc"`, `"dh-dhsmpc"`, `"acc"`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// Discrete hybrid MPC, model-free communication: the shifted, extrapolated horizon;
    /// ACC after a lost packet.
    Dhmpc,
    /// Discrete hybrid stochastic MPC, model-based communication: the GP only.
    Dhsmpc,
    /// Both: the horizon while it lasts, the GP after it.
    DhDhsmpc,
    /// A vehicle without V2X: the same step problem, always in ACC mode (the predecessor
    /// assumed to keep its speed); it neither sends nor uses packets.
    Acc,
}

impl ControllerKind {
    /// The config spelling: `"dhmpc"`, `"dhsmpc"` or `"dh-dhsmpc"`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::Dhmpc => "dhmpc",
            ControllerKind::Dhsmpc => "dhsmpc",
            ControllerKind::DhDhsmpc => "dh-dhsmpc",
            ControllerKind::Acc => "acc",
        }
    }

    /// Whether the vehicle has a radio: sends packets and reads its predecessor's.
    pub fn has_v2x(self) -> bool {
        self != ControllerKind::Acc
    }

    /// Whether the controller reads the predecessor's planned accelerations.
    pub fn uses_horizon(self) -> bool {
        matches!(self, ControllerKind::Dhmpc | ControllerKind::DhDhsmpc)
    }

    /// Whether the controller reads the predecessor's GP speed model.
    pub fn uses_gp(self) -> bool {
        matches!(self, ControllerKind::Dhsmpc | ControllerKind::DhDhsmpc)
    }

    /// Whether a lost scheduled delivery switches the controller to ACC until the next
    /// packet (only DHMPC: the others fall back on the GP of the last packet).
    pub fn acc_after_loss(self) -> bool {
        matches!(self, ControllerKind::Dhmpc)
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a GP-predicted speed path becomes predicted accelerations (`mpc.prediction`).
///
/// In configs: `"paper"` (the default) or `"consistent"`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PredictionMode {
    /// As the paper: the GP mean's differences, clamped to the sender's acceleration
    /// bounds. A zero-mean GP extrapolated past a braking window bends below zero speed,
    /// so the paper's prediction can say that a car about to stop keeps braking
    /// (through standstill into reverse) and then accelerates hard.
    #[default]
    Paper,
    /// Physically consistent: the GP mean's speed path is clamped to [0, v_max] before it
    /// is differenced, so a predicted stop stays a stop.
    Consistent,
}

impl PredictionMode {
    /// The config spelling.
    pub fn name(self) -> &'static str {
        match self {
            PredictionMode::Paper => "paper",
            PredictionMode::Consistent => "consistent",
        }
    }

    /// Whether this is the default (the field is then not serialised).
    pub fn is_paper(&self) -> bool {
        *self == PredictionMode::Paper
    }
}
