//! Checking what arrives from the channel before the controller sees it.
//!
//! A packet is data from another process: it may be of another format version, claim
//! another sender, or carry NaN, infinite or out-of-bounds values. Any of that makes it
//! a rejected packet — counted, reported, and treated exactly like a lost one.

use platoon_shared::predictor::MbcPacket;
use platoon_wire::WirePacket;

/// Why a delivered packet was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PacketRejection {
    /// Undecodable (wrong format version, impossible lengths).
    #[error("undecodable packet: {0}")]
    Wire(String),
    /// From someone other than the predecessor.
    #[error("packet from vehicle {found}, the predecessor is {expected}")]
    WrongSender {
        /// Claimed sender.
        found: u32,
        /// The receiver's predecessor.
        expected: u32,
    },
    /// Sent at or after the tick it arrives at.
    #[error("packet sent at tick {sent} arrives at tick {now}")]
    FromTheFuture {
        /// Claimed send tick.
        sent: u64,
        /// Current tick.
        now: u64,
    },
    /// Content out of its domain (non-finite, hyper-parameters out of bounds, times not
    /// increasing, lengths).
    #[error("invalid packet: {0}")]
    Invalid(String),
}

/// The packet `wire` delivered to vehicle `receiver` at `tick`, if it is acceptable.
pub fn accept_packet(
    wire: &WirePacket,
    receiver: u32,
    tick: u64,
    horizon: usize,
    gp_bounds: &platoon_shared::gp::GpBounds,
) -> Result<MbcPacket, PacketRejection> {
    let packet = wire
        .to_packet()
        .map_err(|e| PacketRejection::Wire(e.to_string()))?;
    let expected = receiver.saturating_sub(1);
    if packet.sender != expected || receiver == 0 {
        return Err(PacketRejection::WrongSender {
            found: packet.sender,
            expected,
        });
    }
    if packet.tick_sent >= tick {
        return Err(PacketRejection::FromTheFuture {
            sent: packet.tick_sent,
            now: tick,
        });
    }
    packet
        .validate()
        .map_err(|e| PacketRejection::Invalid(e.to_string()))?;
    if packet.horizon.len() != horizon {
        return Err(PacketRejection::Invalid(format!(
            "horizon has {} values, expected {horizon}",
            packet.horizon.len()
        )));
    }
    let h = packet.gp.hyper;
    let inside = |x: f64, (lo, hi): (f64, f64)| x >= lo * (1.0 - 1e-12) && x <= hi * (1.0 + 1e-12);
    if !(inside(h.lengthscale, gp_bounds.lengthscale)
        && inside(h.signal_var, gp_bounds.signal_var)
        && inside(h.noise_var, gp_bounds.noise_var))
    {
        return Err(PacketRejection::Invalid(format!(
            "GP hyper-parameters out of bounds: {h:?}"
        )));
    }
    if packet.gp.times.windows(2).any(|w| !(w[1] > w[0])) {
        return Err(PacketRejection::Invalid("GP times not increasing".into()));
    }
    Ok(packet)
}
