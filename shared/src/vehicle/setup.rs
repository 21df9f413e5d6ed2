//! What a vehicle is configured with, and what it senses each tick.

use serde::{Deserialize, Serialize};

use crate::gp::GpFitOptions;
use crate::params::StepParams;
use crate::predictor::{ControllerKind, PredictionMode, SpeedProfile, UncertaintyLevels};
use crate::shield::ShieldSetup;

/// Everything fixed about one vehicle for a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleSetup {
    /// Vehicle index (0 = leader).
    pub id: u32,
    /// Which controller it runs.
    pub kind: ControllerKind,
    /// Its step-problem parameters (the leader's Q for the leader).
    pub params: StepParams,
    /// Uncertainty levels for GP-predicted steps.
    pub levels: UncertaintyLevels,
    /// Communication period P (ticks): it transmits on ticks t with t mod P = 0.
    pub comm_period_ticks: u64,
    /// Samples in its GP window (W).
    pub gp_window: usize,
    /// GP fit options.
    pub gp_fit: GpFitOptions,
    /// The leader's speed reference (unused by followers).
    pub profile: SpeedProfile,
    /// Node budget of each step solve.
    pub node_budget: u64,
    /// Speed at tick 0, which also fills the initial speed window (m/s).
    pub initial_speed: f64,
    /// How it turns a GP speed path into predicted accelerations.
    pub prediction: PredictionMode,
    /// Its safety shield; `None` when `[shield]` is off, and for the leader.
    pub shield: Option<ShieldSetup>,
}

impl VehicleSetup {
    /// Whether this vehicle is the leader.
    pub fn is_leader(&self) -> bool {
        self.id == 0
    }

    /// Whether a packet sent at `tick` is transmitted (scheduled for delivery); never
    /// for a vehicle without V2X.
    pub fn transmits_at(&self, tick: u64) -> bool {
        self.kind.has_v2x() && tick.is_multiple_of(self.comm_period_ticks.max(1))
    }
}

/// What the channel brought a vehicle at the start of a tick.
///
/// The channel, not the vehicle, knows when a delivery is due (with a delay and jitter
/// the schedule alone cannot tell a late packet from a lost one): it reports the newest
/// packet that arrived and how many deliveries due at this tick did not (dropped, or
/// the sender silent).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Arrival {
    /// The packet delivered, if one arrived (the newest, when several did).
    pub packet: Option<crate::predictor::MbcPacket>,
    /// Deliveries due at this tick that did not arrive.
    pub lost: u32,
}

impl Arrival {
    /// A delivered packet and no loss.
    pub fn delivered(packet: crate::predictor::MbcPacket) -> Self {
        Self {
            packet: Some(packet),
            lost: 0,
        }
    }
}

/// What a vehicle's sensors measure at the start of a tick.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorReading {
    /// The tick.
    pub tick: u64,
    /// Radar gap to the predecessor (m); `None` for the leader.
    pub gap: Option<f64>,
    /// Predecessor speed minus own speed (m/s); 0 for the leader.
    pub dv: f64,
    /// Own speed (m/s).
    pub v: f64,
    /// Own acceleration (m/s^2).
    pub a: f64,
}

impl VehicleSetup {
    /// The setup of vehicle `id` in scenario `config`: its own controller and model
    /// (overrides applied), the leader's Q for id 0.
    pub fn from_config(config: &crate::config::ScenarioConfig, id: u32) -> Self {
        Self {
            id,
            kind: config.controller_of(id as usize),
            params: config.params_of(id as usize),
            levels: config.gp.levels.clone(),
            comm_period_ticks: config.comm_period_ticks(),
            gp_window: config.gp.window,
            gp_fit: config.gp_fit_options(),
            profile: config.speed_profile(),
            node_budget: config.mpc.node_budget,
            initial_speed: config.initial_speed,
            prediction: config.mpc.prediction,
            shield: ShieldSetup::from_config(config, id as usize),
        }
    }
}
