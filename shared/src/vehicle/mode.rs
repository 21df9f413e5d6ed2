//! The mode a vehicle applies on a tick: following, or emergency braking.
//!
//! On the wire, in the step problem (the binary ξ_E) and in the digest the mode is one
//! byte, 0 or 1; here it is a type, so code cannot mistake it for a count. The byte
//! conversions below are the only ones; serde writes the byte, so run logs and JSON
//! outputs read exactly as before the type existed.

use serde::{Deserialize, Serialize};

/// A vehicle's mode on one tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "u8", try_from = "u8")]
pub enum Mode {
    /// Ordinary following (ξ_E = 0).
    #[default]
    Follow,
    /// Emergency braking (ξ_E = 1).
    Emergency,
}

/// A byte that is neither 0 nor 1 where a mode was expected.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("mode {0} is neither 0 nor 1")]
pub struct InvalidMode(pub u8);

impl From<Mode> for u8 {
    fn from(mode: Mode) -> u8 {
        match mode {
            Mode::Follow => 0,
            Mode::Emergency => 1,
        }
    }
}

impl TryFrom<u8> for Mode {
    type Error = InvalidMode;

    fn try_from(byte: u8) -> Result<Self, InvalidMode> {
        match byte {
            0 => Ok(Mode::Follow),
            1 => Ok(Mode::Emergency),
            other => Err(InvalidMode(other)),
        }
    }
}

impl Mode {
    /// Whether this is emergency braking.
    pub fn is_emergency(self) -> bool {
        self == Mode::Emergency
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_byte_round_trips_and_nothing_else_is_a_mode() {
        for mode in [Mode::Follow, Mode::Emergency] {
            assert_eq!(Mode::try_from(u8::from(mode)), Ok(mode));
        }
        assert!((2..=u8::MAX).all(|b| Mode::try_from(b) == Err(InvalidMode(b))));
    }

    #[test]
    fn serde_writes_the_byte() {
        assert_eq!(serde_json::to_string(&Mode::Emergency).unwrap(), "1");
        assert_eq!(serde_json::from_str::<Mode>("0").unwrap(), Mode::Follow);
        assert!(serde_json::from_str::<Mode>("2").is_err());
    }
}
