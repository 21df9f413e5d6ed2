//! The MBC packet on the wire: the sender's horizon and its GP model, in place.

use iceoryx2::prelude::ZeroCopySend;
use iceoryx2_bb_container::vector::{StaticVec, Vector};
use platoon_shared::gp::GpHyper;
use platoon_shared::predictor::{GpModel, MbcPacket};

use crate::{FORMAT_VERSION, MAX_HORIZON, MAX_WINDOW};

/// Why a message could not be built or read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WireError {
    /// A sequence is longer than its fixed capacity.
    #[error("{what} has {len} entries, the wire carries at most {capacity}")]
    Capacity {
        /// Which sequence.
        what: &'static str,
        /// Its length.
        len: usize,
        /// The capacity.
        capacity: usize,
    },
    /// The message was written by another format version.
    #[error("format version {found}, expected {expected}")]
    Version {
        /// What the message says.
        found: u32,
        /// What this build speaks.
        expected: u32,
    },
    /// A mode byte that is neither 0 nor 1.
    #[error(transparent)]
    Mode(#[from] platoon_shared::vehicle::InvalidMode),
}

/// Copies `values` into a fixed-capacity vector, or says which one is too long.
pub fn fixed<const N: usize>(
    what: &'static str,
    values: &[f64],
) -> Result<StaticVec<f64, N>, WireError> {
    StaticVec::try_from(values).map_err(|_| WireError::Capacity {
        what,
        len: values.len(),
        capacity: N,
    })
}

/// The elements of `v`, or a [`WireError::Capacity`] when its length field says more
/// than it can hold: a length is read from a sample another process (or host) wrote,
/// and a vector's own accessors would panic on a forged one.
pub fn checked<'a, T, const N: usize>(
    what: &'static str,
    v: &'a StaticVec<T, N>,
) -> Result<&'a [T], WireError> {
    if v.len() > N {
        return Err(WireError::Capacity {
            what,
            len: v.len(),
            capacity: N,
        });
    }
    Ok(v.as_slice())
}

/// An MBC packet in shared memory.
#[repr(C)]
#[derive(Debug, Clone, ZeroCopySend)]
#[type_name("platoon::WirePacket")]
pub struct WirePacket {
    /// [`FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// Sending vehicle.
    pub sender: u32,
    /// Tick it was sent.
    pub tick_sent: u64,
    /// Planned accelerations a(t0+1 .. t0+N).
    pub horizon: StaticVec<f64, MAX_HORIZON>,
    /// GP hyper-parameters: lengthscale, signal variance, noise variance.
    pub hyper: [f64; 3],
    /// GP window sample times (s, relative to the newest sample).
    pub times: StaticVec<f64, MAX_WINDOW>,
    /// GP window speeds (m/s).
    pub speeds: StaticVec<f64, MAX_WINDOW>,
    /// The sender's acceleration bounds [a_min, a_max] (m/s^2).
    pub accel_bounds: [f64; 2],
}

impl WirePacket {
    /// The wire form of `packet`.
    pub fn from_packet(packet: &MbcPacket) -> Result<Self, WireError> {
        Ok(Self {
            format_version: FORMAT_VERSION,
            sender: packet.sender,
            tick_sent: packet.tick_sent,
            horizon: fixed("horizon", &packet.horizon)?,
            hyper: [
                packet.gp.hyper.lengthscale,
                packet.gp.hyper.signal_var,
                packet.gp.hyper.noise_var,
            ],
            times: fixed("gp times", &packet.gp.times)?,
            speeds: fixed("gp speeds", &packet.gp.speeds)?,
            accel_bounds: packet.accel_bounds,
        })
    }

    /// The packet it carries. The version and the lengths are checked here; the content
    /// (finite values, bounds, sender) is the receiver's to validate.
    pub fn to_packet(&self) -> Result<MbcPacket, WireError> {
        if self.format_version != FORMAT_VERSION {
            return Err(WireError::Version {
                found: self.format_version,
                expected: FORMAT_VERSION,
            });
        }
        Ok(MbcPacket {
            sender: self.sender,
            tick_sent: self.tick_sent,
            horizon: checked("horizon", &self.horizon)?.to_vec(),
            gp: GpModel {
                hyper: GpHyper {
                    lengthscale: self.hyper[0],
                    signal_var: self.hyper[1],
                    noise_var: self.hyper[2],
                },
                times: checked("gp times", &self.times)?.to_vec(),
                speeds: checked("gp speeds", &self.speeds)?.to_vec(),
            },
            accel_bounds: self.accel_bounds,
        })
    }

    /// Checks every length field against its vector's capacity.
    pub fn check_lengths(&self) -> Result<(), WireError> {
        checked("horizon", &self.horizon)?;
        checked("gp times", &self.times)?;
        checked("gp speeds", &self.speeds)?;
        Ok(())
    }

    /// An empty packet (for slots that carry none).
    pub fn empty() -> Self {
        Self {
            format_version: FORMAT_VERSION,
            sender: 0,
            tick_sent: 0,
            horizon: StaticVec::new(),
            hyper: [0.0; 3],
            times: StaticVec::new(),
            speeds: StaticVec::new(),
            accel_bounds: [0.0; 2],
        }
    }
}

/// Length of a fixed vector (a helper that names the trait).
pub fn len<T, const N: usize>(v: &StaticVec<T, N>) -> usize {
    v.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2_bb_container::vector::static_vec::VectorMemoryLayoutMetrics;

    /// Writes `len` into `v`'s length field, as a peer writing the sample could.
    fn forge_len<const N: usize>(v: &mut StaticVec<f64, N>, len: u64) {
        let offset = VectorMemoryLayoutMetrics::from_vector(v).offset_len;
        // SAFETY: the field at `offset` is the vector's u64 length; the vector is ours.
        unsafe {
            (std::ptr::from_mut(v).cast::<u8>().add(offset).cast::<u64>()).write_unaligned(len);
        };
    }

    #[test]
    fn a_forged_length_is_an_error_not_a_panic() {
        let mut packet = WirePacket::empty();
        assert!(packet.to_packet().is_ok());
        for forged in [MAX_HORIZON as u64 + 1, u64::MAX / 8] {
            forge_len(&mut packet.horizon, forged);
            let err = packet.to_packet().unwrap_err();
            assert!(
                matches!(
                    err,
                    WireError::Capacity {
                        what: "horizon",
                        ..
                    }
                ),
                "{err}"
            );
            assert!(packet.check_lengths().is_err());
            forge_len(&mut packet.horizon, 0);
            forge_len(&mut packet.speeds, forged);
            assert!(matches!(
                packet.to_packet(),
                Err(WireError::Capacity {
                    what: "gp speeds",
                    ..
                })
            ));
            // Left as it was: dropping a vector with a forged length would itself panic.
            forge_len(&mut packet.speeds, 0);
        }
        assert!(packet.check_lengths().is_ok());
    }
}
