//! A vehicle controller's whole memory in wire form.
//!
//! Each command carries the sender's state after the tick, so the clock agent always
//! holds a current copy; a restarted vehicle process is handed that copy (patched with
//! what happened while it was away) and resumes exactly where its predecessor stopped.

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_container::vector::{StaticVec, Vector};
use platoon_shared::fallback::LastPlan;
use platoon_shared::vehicle::ControllerState;

use crate::packet::{fixed, WireError, WirePacket};
use crate::{MAX_HORIZON, MAX_WINDOW};

/// [`ControllerState`] in shared memory.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::WireState")]
pub struct WireState {
    /// Own speed window, oldest first.
    pub speed_window: StaticVec<f64, MAX_WINDOW>,
    /// Input applied on the previous tick.
    pub u_prev: f64,
    /// Scheduled deliveries lost so far.
    pub packets_lost: u64,
    /// Tick the last feasible plan was solved at.
    pub plan_tick: u64,
    /// The plan's inputs.
    pub plan_u: StaticVec<f64, MAX_HORIZON>,
    /// The plan's accelerations a(1..N).
    pub plan_accel: StaticVec<f64, MAX_HORIZON>,
    /// The plan's modes.
    pub plan_modes: StaticVec<u8, MAX_HORIZON>,
    /// Mode applied on the previous tick.
    pub mode_prev: u8,
    /// Whether a scheduled delivery was lost since the last packet.
    pub lost_since_packet: u8,
    /// Whether `plan_*` hold a plan.
    pub has_plan: u8,
    /// Whether `last_packet` holds a packet.
    pub has_last_packet: u8,
    /// The newest packet delivered from the predecessor.
    pub last_packet: WirePacket,
}

impl WireState {
    /// The wire form of `state`.
    pub fn from_state(state: &ControllerState) -> Result<Self, WireError> {
        let window: Vec<f64> = state.speed_window.iter().copied().collect();
        let (has_plan, plan_tick, plan_u, plan_accel, plan_modes) = match &state.last_plan {
            Some(p) => (
                1,
                p.tick,
                fixed("plan inputs", &p.u)?,
                fixed("plan accelerations", &p.accel)?,
                StaticVec::try_from(p.xi_big_e.as_slice()).map_err(|_| WireError::Capacity {
                    what: "plan modes",
                    len: p.xi_big_e.len(),
                    capacity: MAX_HORIZON,
                })?,
            ),
            None => (0, 0, StaticVec::new(), StaticVec::new(), StaticVec::new()),
        };
        let (has_last_packet, last_packet) = match &state.last_packet {
            Some(p) => (1, WirePacket::from_packet(p)?),
            None => (0, WirePacket::empty()),
        };
        Ok(Self {
            speed_window: fixed("speed window", &window)?,
            u_prev: state.u_prev,
            packets_lost: state.packets_lost,
            plan_tick,
            plan_u,
            plan_accel,
            plan_modes,
            mode_prev: state.mode_prev.into(),
            lost_since_packet: u8::from(state.lost_since_packet),
            has_plan,
            has_last_packet,
            last_packet,
        })
    }

    /// The state it carries.
    pub fn to_state(&self) -> Result<ControllerState, WireError> {
        let last_packet = if self.has_last_packet != 0 {
            Some(self.last_packet.to_packet()?)
        } else {
            None
        };
        self.check_lengths()?;
        let last_plan = (self.has_plan != 0).then(|| LastPlan {
            tick: self.plan_tick,
            u: self.plan_u.to_vec(),
            xi_big_e: self.plan_modes.to_vec(),
            accel: self.plan_accel.to_vec(),
        });
        Ok(ControllerState {
            speed_window: self.speed_window.iter().copied().collect(),
            last_packet,
            lost_since_packet: self.lost_since_packet != 0,
            packets_lost: self.packets_lost,
            u_prev: self.u_prev,
            mode_prev: self.mode_prev.try_into()?,
            last_plan,
        })
    }

    /// Checks every length field (of the state and its last packet) against its
    /// vector's capacity: before anything reads, clones or formats the state.
    pub fn check_lengths(&self) -> Result<(), WireError> {
        crate::packet::checked("speed window", &self.speed_window)?;
        crate::packet::checked("plan inputs", &self.plan_u)?;
        crate::packet::checked("plan accelerations", &self.plan_accel)?;
        crate::packet::checked("plan modes", &self.plan_modes)?;
        self.last_packet.check_lengths()
    }

    /// Number of samples in the window (names the container trait).
    pub fn window_len(&self) -> usize {
        self.speed_window.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2_bb_container::vector::static_vec::VectorMemoryLayoutMetrics;

    #[test]
    fn a_state_with_a_forged_length_is_refused_before_it_is_read() {
        let state = ControllerState {
            speed_window: [27.0; 4].into_iter().collect(),
            last_packet: None,
            lost_since_packet: false,
            packets_lost: 0,
            u_prev: 0.0,
            mode_prev: platoon_shared::vehicle::Mode::Follow,
            last_plan: None,
        };
        let mut wire = WireState::from_state(&state).unwrap();
        assert!(wire.to_state().is_ok());
        let v = &mut wire.plan_modes;
        let offset = VectorMemoryLayoutMetrics::from_vector(v).offset_len;
        let at = |v: &mut StaticVec<u8, MAX_HORIZON>| {
            // SAFETY: the u64 length field of our own vector.
            unsafe { std::ptr::from_mut(v).cast::<u8>().add(offset).cast::<u64>() }
        };
        // SAFETY: as above; a length far past the capacity.
        unsafe { at(v).write_unaligned(u64::MAX / 2) };
        assert!(wire.check_lengths().is_err());
        assert!(wire.to_state().is_err());
        // SAFETY: as above; back to a length a drop can walk.
        unsafe { at(&mut wire.plan_modes).write_unaligned(0) };
        assert!(wire.to_state().is_ok());
    }
}
