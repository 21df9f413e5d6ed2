//! The tick-by-tick state machine of one vehicle.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use super::mode::Mode;
use super::setup::{Arrival, SensorReading, VehicleSetup};
use crate::fallback::{fallback, FallbackRule, LastPlan};
use crate::gp::{default_starts, fit};
use crate::miqp::{solve_step, SearchOptions, SearchStatus, SolveOptions};
use crate::predictor::{
    follower_instance, leader_instance, predict, GpModel, MbcPacket, Measurement,
};
use crate::runlog::{ShieldTick, SolveStatus};
use crate::shield::ShieldDecision;
use crate::step::StepInstance;

/// What the vehicle remembers between ticks; a plain value (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// Its own newest speed samples, oldest first (W of them).
    pub speed_window: VecDeque<f64>,
    /// The newest packet delivered from the predecessor.
    pub last_packet: Option<MbcPacket>,
    /// Whether a scheduled delivery was lost since `last_packet` arrived.
    pub lost_since_packet: bool,
    /// Scheduled deliveries lost so far.
    pub packets_lost: u64,
    /// Input applied on the previous tick.
    pub u_prev: f64,
    /// Mode applied on the previous tick; [`Mode::Emergency`] after a tick in which the
    /// safety shield lowered the input, so that the next step's comfort (rate) bound
    /// yields to the shield's brake as it yields to an emergency brake.
    pub mode_prev: Mode,
    /// The last plan solved to feasibility, and the tick it was solved at.
    pub last_plan: Option<LastPlan>,
}

/// The command a vehicle returns for one tick.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// The tick it is for.
    pub tick: u64,
    /// Input to apply (m/s^2).
    pub u: f64,
    /// Mode.
    pub mode: Mode,
    /// How it came about.
    pub status: SolveStatus,
    /// Relaxations solved.
    pub nodes: u64,
    /// The fallback rule, when the fallback decided.
    pub fallback_rule: Option<FallbackRule>,
    /// What the safety shield did to the MPC's or fallback's input (`u` is what it let
    /// through); `None` when it is off, and for the leader.
    pub shield: Option<ShieldTick>,
}

/// Everything one tick of the controller produces.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutput {
    /// The command.
    pub command: Command,
    /// The packet to transmit, on transmit ticks.
    pub packet: Option<MbcPacket>,
    /// The step problem solved this tick (for `--dump-instances`).
    pub instance: StepInstance,
}

/// One vehicle's controller.
#[derive(Clone, Debug)]
pub struct VehicleController {
    setup: VehicleSetup,
    state: ControllerState,
}

impl VehicleController {
    /// A controller at tick 0: window full of the initial speed, no packet, u = 0.
    pub fn new(setup: VehicleSetup) -> Self {
        let state = ControllerState {
            speed_window: std::iter::repeat_n(setup.initial_speed, setup.gp_window.max(1))
                .collect(),
            last_packet: None,
            lost_since_packet: false,
            packets_lost: 0,
            u_prev: 0.0,
            mode_prev: Mode::Follow,
            last_plan: None,
        };
        Self { setup, state }
    }

    /// A controller resuming from `state` (a restarted vehicle process).
    pub fn restore(setup: VehicleSetup, state: ControllerState) -> Self {
        Self { setup, state }
    }

    /// Replaces its memory with `state` (what a vehicle process reported it has).
    pub fn set_state(&mut self, state: ControllerState) {
        self.state = state;
    }

    /// Its configuration.
    pub fn setup(&self) -> &VehicleSetup {
        &self.setup
    }

    /// Its memory.
    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    /// One tick: takes the reading and what the channel brought at the start of the
    /// tick, decides the command, and produces the packet to transmit.
    pub fn step(&mut self, reading: &SensorReading, arrival: Arrival) -> StepOutput {
        let tick = reading.tick;
        self.sense(reading, arrival);
        let instance = self.instance(reading);
        let options = SolveOptions {
            search: SearchOptions {
                node_budget: self.setup.node_budget,
                ..SearchOptions::default()
            },
            warm_start: self.shifted_plan(tick),
            ..SolveOptions::default()
        };
        let outcome = solve_step(&instance, &options);
        let n = self.setup.params.horizon;
        let (command, broadcast) = match &outcome.solution {
            Some(sol) => {
                let status = if outcome.status == SearchStatus::Optimal {
                    SolveStatus::Optimal
                } else {
                    SolveStatus::BudgetExhausted
                };
                self.state.last_plan = Some(LastPlan {
                    tick,
                    u: sol.u.clone(),
                    xi_big_e: sol.xi_big_e.clone(),
                    accel: sol.a[1..=n].to_vec(),
                });
                let command = Command {
                    tick,
                    u: sol.u[0],
                    // A verified solution's binaries are 0 or 1.
                    mode: Mode::try_from(sol.xi_big_e[0]).unwrap_or(Mode::Emergency),
                    status,
                    nodes: outcome.nodes,
                    fallback_rule: None,
                    shield: None,
                };
                (command, sol.a[1..=n].to_vec())
            }
            None => {
                let fb = fallback(&instance, tick, self.state.last_plan.as_ref());
                let command = Command {
                    tick,
                    u: fb.u,
                    mode: Mode::try_from(fb.mode).unwrap_or(Mode::Emergency),
                    status: SolveStatus::Fallback,
                    nodes: outcome.nodes,
                    fallback_rule: Some(fb.rule),
                    shield: None,
                };
                (command, fb.broadcast)
            }
        };
        let (command, broadcast) = self.shielded(reading, command, broadcast);
        self.state.u_prev = command.u;
        self.state.mode_prev = mode_after(command.mode, command.shield);
        let packet = if self.setup.transmits_at(tick) {
            self.packet(tick, broadcast)
        } else {
            None
        };
        StepOutput {
            command,
            packet,
            instance,
        }
    }

    /// A tick the vehicle's process missed (dead, hung, restarting): what the vehicle
    /// would have sensed and received is remembered; the actuator watchdog's input
    /// `watchdog` passes the safety shield (as the vehicle's own input would), `actuate`
    /// turns what it lets through into what the actuator applies, and that becomes the
    /// previous input. The clock agent keeps its copy of a vehicle's state current this
    /// way, so a restarted process resumes from the truth. Returns the applied input and
    /// the shield's record.
    pub fn skip(
        &mut self,
        reading: &SensorReading,
        arrival: Arrival,
        watchdog: (f64, Mode),
        actuate: impl FnOnce(f64) -> f64,
    ) -> (f64, Option<ShieldTick>) {
        self.sense(reading, arrival);
        let decision = self.shield(reading, watchdog.0);
        let u = actuate(decision.map_or(watchdog.0, |d| d.u));
        let record = decision.map(|d| ShieldTick::of(&d, watchdog.0));
        self.state.u_prev = u;
        self.state.mode_prev = mode_after(watchdog.1, record);
        (u, record)
    }

    /// The safety shield's decision on the input `given` at this tick's `reading`, with
    /// the predecessor's braking bound of the packet held (if any); `None` when the
    /// shield is off, and for the leader.
    pub fn shield(&self, reading: &SensorReading, given: f64) -> Option<ShieldDecision> {
        let shield = self.setup.shield.as_ref()?;
        let stated = self.state.last_packet.as_ref().map(|p| p.accel_bounds[0]);
        shield.decide(reading, stated, given)
    }

    /// `command` (and the accelerations to broadcast) after the safety shield. When it
    /// lowers the input, the plan becomes the shielded continuation (the input now, u_min
    /// after): that is what is broadcast and remembered, so the next tick's warm start,
    /// fallback and jerk bound start from what the vehicle really does.
    fn shielded(
        &mut self,
        reading: &SensorReading,
        mut command: Command,
        broadcast: Vec<f64>,
    ) -> (Command, Vec<f64>) {
        let (Some(decision), Some(setup)) = (self.shield(reading, command.u), self.setup.shield)
        else {
            return (command, broadcast);
        };
        command.shield = Some(ShieldTick::of(&decision, command.u));
        if !decision.acted {
            return (command, broadcast);
        }
        let n = self.setup.params.horizon;
        let accel = setup.continuation(reading.v, reading.a, decision.u, n);
        let mut u = vec![setup.model.u_min(); n];
        if let Some(first) = u.first_mut() {
            *first = decision.u;
        }
        self.state.last_plan = Some(LastPlan {
            tick: command.tick,
            u,
            xi_big_e: vec![u8::from(command.mode); n],
            accel: accel.clone(),
        });
        command.u = decision.u;
        (command, accel)
    }

    /// The sensing half of a tick: deliveries, losses, the own speed window.
    fn sense(&mut self, reading: &SensorReading, arrival: Arrival) {
        self.receive(arrival);
        self.state.speed_window.push_back(reading.v);
        while self.state.speed_window.len() > self.setup.gp_window.max(1) {
            self.state.speed_window.pop_front();
        }
    }

    /// Notes what arrived (or failed to) at the start of the tick.
    fn receive(&mut self, arrival: Arrival) {
        if self.setup.is_leader() || !self.setup.kind.has_v2x() {
            return;
        }
        self.state.packets_lost += u64::from(arrival.lost);
        match arrival.packet {
            Some(packet) => {
                self.state.last_packet = Some(packet);
                self.state.lost_since_packet = false;
            }
            None if arrival.lost > 0 => self.state.lost_since_packet = true,
            None => {}
        }
    }

    fn instance(&self, reading: &SensorReading) -> StepInstance {
        let s = &self.setup;
        if s.is_leader() {
            let v_ref = s.profile.at_tick(reading.tick, s.params.ts);
            return leader_instance(&s.params, v_ref, reading.v, reading.a, self.state.u_prev);
        }
        let prediction = predict(
            s.kind,
            s.prediction,
            &s.params,
            &s.levels,
            reading.tick,
            self.state.last_packet.as_ref(),
            self.state.lost_since_packet,
        );
        let m = Measurement {
            // A follower always has a radar target; without one, assume the desired gap.
            gap: reading
                .gap
                .unwrap_or(s.params.tau * reading.v + s.params.d_standstill),
            dv: reading.dv,
            v: reading.v,
            a: self.standstill_consistent(reading),
        };
        follower_instance(
            &s.params,
            &m,
            self.state.u_prev,
            u8::from(self.state.mode_prev),
            &prediction,
        )
    }

    /// The measured acceleration as the step problem sees it. The plant stops a vehicle
    /// at zero speed, the step problem's model does not: a vehicle braking into
    /// standstill within this tick (v + ts a < 0) makes the problem's first speed row
    /// infeasible. With the shield on, which brakes vehicles into standstill on purpose,
    /// the problem is given the deceleration the plant will realise, -v / ts, instead
    /// (without it, the paper's reading stands and the fallback decides that tick).
    fn standstill_consistent(&self, reading: &SensorReading) -> f64 {
        let ts = self.setup.params.ts;
        if self.setup.shield.is_some() && reading.v + ts * reading.a < 0.0 {
            -reading.v / ts
        } else {
            reading.a
        }
    }

    /// The previous tick's plan shifted by one step (its last input repeated).
    fn shifted_plan(&self, tick: u64) -> Option<Vec<f64>> {
        let plan = self.state.last_plan.as_ref()?;
        if plan.tick + 1 != tick || plan.u.is_empty() {
            return None;
        }
        let mut u = plan.u[1..].to_vec();
        u.push(*plan.u.last()?);
        Some(u)
    }

    /// The MBC packet of `tick`: the horizon and the GP model of the own speed window.
    ///
    /// Only controllers that use the GP fit it; a DHMPC vehicle sends its window with the
    /// first start of the spec's list, clamped into the configured box, as
    /// hyper-parameters (its follower ignores the model, but a receiving process refuses
    /// hyper-parameters outside the box). A fit that fails sends no packet.
    fn packet(&self, tick: u64, horizon: Vec<f64>) -> Option<MbcPacket> {
        let s = &self.setup;
        let w = self.state.speed_window.len();
        let times: Vec<f64> = (0..w)
            .map(|j| (j as f64 - (w - 1) as f64) * s.params.ts)
            .collect();
        let speeds: Vec<f64> = self.state.speed_window.iter().copied().collect();
        let hyper = if s.kind.uses_gp() {
            fit(&times, &speeds, &s.gp_fit).ok()?.hyper
        } else {
            s.gp_fit.bounds.clamp(*default_starts().first()?)
        };
        Some(MbcPacket {
            sender: s.id,
            tick_sent: tick,
            horizon,
            gp: GpModel {
                hyper,
                times,
                speeds,
            },
            accel_bounds: [s.params.a_min, s.params.a_max],
        })
    }
}

/// The mode the next tick's step problem sees as the previous one: the applied mode, or
/// emergency when the shield lowered the input. Its rate bound is then relaxed at the
/// first step as after an emergency brake (formulation section 2), so a vehicle the
/// shield braked hard near standstill may release the brake at once instead of finding
/// its next problem infeasible.
fn mode_after(mode: Mode, shield: Option<ShieldTick>) -> Mode {
    if shield.is_some_and(|s| s.acted) {
        Mode::Emergency
    } else {
        mode
    }
}
