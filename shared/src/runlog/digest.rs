//! The trajectory digest: SHA-256 over the deterministic content of a run.
//!
//! Per tick and vehicle: position, speed, acceleration, applied input, mode; and every
//! delivery decision. Never timings, node counts or events that depend on the host
//! (`interfaces.md`). Floats enter as their IEEE-754 bit patterns (little endian), so
//! two runs have the same digest exactly when they computed the same bits.

use sha2::{Digest, Sha256};

use super::record::TickRecord;

/// Incremental digest of a run.
#[derive(Clone, Default)]
pub struct TrajectoryDigest {
    hasher: Sha256,
}

impl TrajectoryDigest {
    /// An empty digest.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feeds one tick.
    pub fn update(&mut self, record: &TickRecord) {
        let h = &mut self.hasher;
        h.update(record.tick.to_le_bytes());
        h.update((record.vehicles.len() as u64).to_le_bytes());
        for v in &record.vehicles {
            for x in [v.position, v.speed, v.accel, v.input] {
                h.update(x.to_bits().to_le_bytes());
            }
            h.update([u8::from(v.mode)]);
        }
        h.update((record.deliveries.len() as u64).to_le_bytes());
        for d in &record.deliveries {
            h.update(d.sender.to_le_bytes());
            h.update(d.receiver.to_le_bytes());
            h.update(d.tick_sent.to_le_bytes());
            h.update([u8::from(d.delivered)]);
        }
    }

    /// The digest so far, as lowercase hex.
    pub fn hex(&self) -> String {
        self.hasher
            .clone()
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }
}
