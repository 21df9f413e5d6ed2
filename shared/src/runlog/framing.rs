//! Frames, the CRC-32 that guards them, and the one place bincode is called.
//!
//! A frame is `kind (u8) | payload length (u32 LE) | CRC-32 of the payload (u32 LE) |
//! payload`. The payload is the bincode 2 encoding (standard config) of one serde type
//! of [`super::record`]. Keeping the encode and decode calls here means the
//! serialisation crate can be replaced by editing this file alone.

use serde::{de::DeserializeOwned, Serialize};

use super::RunLogError;

/// Bytes before the first frame: magic and format version.
/// Bytes before the first frame: the magic and the format version.
pub const PREAMBLE_LEN: usize = 8 + 4;
/// Bytes of a frame before its payload: kind, length, CRC.
pub(super) const FRAME_HEADER_LEN: usize = 1 + 4 + 4;
/// Largest payload a frame may declare (64 MiB). The writer refuses larger records and
/// the reader reports a larger declared length as corruption: no writer produces one.
pub const MAX_PAYLOAD_LEN: u32 = 64 << 20;

/// Decoding never claims more bytes for strings than this, so a corrupt string length
/// inside a payload cannot allocate more than the largest payload.
const DECODE_LIMIT: usize = MAX_PAYLOAD_LEN as usize;

/// What a frame holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    /// A [`super::RunHeader`]; always the first frame.
    Header,
    /// A [`super::TickRecord`].
    Tick,
    /// A [`super::RunFooter`]; the last frame of a complete log.
    Footer,
}

impl Kind {
    /// The byte of this kind on disk (0 is never used, so zero-filled space is invalid).
    pub(super) fn to_byte(self) -> u8 {
        match self {
            Kind::Header => 1,
            Kind::Tick => 2,
            Kind::Footer => 3,
        }
    }

    /// The kind of an on-disk byte, if it is one.
    pub(super) fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(Kind::Header),
            2 => Some(Kind::Tick),
            3 => Some(Kind::Footer),
            _ => None,
        }
    }

    /// Name for error messages.
    pub(super) fn name(self) -> &'static str {
        match self {
            Kind::Header => "header",
            Kind::Tick => "tick",
            Kind::Footer => "footer",
        }
    }
}

const CRC_TABLE: [u32; 256] = crc_table();

const fn crc_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        table[i] = c;
        i += 1;
    }
    table
}

/// CRC-32 (IEEE 802.3, reflected, as zlib and PNG) of `data`.
pub(super) fn crc32(data: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in data {
        c = CRC_TABLE[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

/// Appends one frame holding `payload` to `out`.
pub(super) fn push_frame(out: &mut Vec<u8>, kind: Kind, payload: &[u8]) -> Result<(), RunLogError> {
    let len = u32::try_from(payload.len())
        .ok()
        .filter(|&l| l <= MAX_PAYLOAD_LEN)
        .ok_or_else(|| {
            invalid_input(format!(
                "{} record of {} bytes exceeds the frame limit of {MAX_PAYLOAD_LEN} bytes",
                kind.name(),
                payload.len()
            ))
        })?;
    out.reserve(FRAME_HEADER_LEN + payload.len());
    out.push(kind.to_byte());
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(&crc32(payload).to_le_bytes());
    out.extend_from_slice(payload);
    Ok(())
}

/// The payload of one serde value.
pub(super) fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, RunLogError> {
    bincode::serde::encode_to_vec(value, bincode::config::standard())
        .map_err(|e| invalid_input(format!("cannot encode record: {e}")))
}

/// Why a payload is not exactly one value of the expected type.
#[derive(Debug, thiserror::Error)]
pub(super) enum DecodeError {
    /// The value ends before the payload does.
    #[error("{0} trailing bytes after the record")]
    Trailing(usize),
    /// The bytes are not a value of the type.
    #[error("{0}")]
    Bincode(#[from] bincode::error::DecodeError),
}

/// The serde value of a whole payload.
pub(super) fn decode<T: DeserializeOwned>(payload: &[u8]) -> Result<T, DecodeError> {
    let config = bincode::config::standard().with_limit::<DECODE_LIMIT>();
    let (value, used) = bincode::serde::decode_from_slice::<T, _>(payload, config)?;
    if used != payload.len() {
        return Err(DecodeError::Trailing(payload.len() - used));
    }
    Ok(value)
}

/// An `Io` error of kind `InvalidInput`, for misuse of the writer.
pub(super) fn invalid_input(msg: String) -> RunLogError {
    RunLogError::Io(std::io::Error::new(std::io::ErrorKind::InvalidInput, msg))
}

/// One step of reading frames.
#[derive(Debug, PartialEq)]
pub(super) enum Next<'a> {
    /// No bytes left: the previous frame ended the file.
    End,
    /// The file ends inside the frame starting at `offset` (a cut-off write).
    Cut {
        /// Where the incomplete frame starts.
        offset: usize,
        /// Its kind and declared payload length, when its frame header is complete.
        declared: Option<(Kind, usize)>,
    },
    /// A complete frame whose CRC matches.
    Frame {
        /// Where the frame starts.
        offset: usize,
        /// Its kind.
        kind: Kind,
        /// Its payload, CRC checked.
        payload: &'a [u8],
        /// Where the next frame starts.
        next: usize,
    },
}

/// Reads the frame at `pos` of `bytes`.
///
/// The 9-byte frame header is checked as soon as it is complete (known kind, length
/// within [`MAX_PAYLOAD_LEN`]): a cut removes bytes at the end but never changes bytes
/// that are present, so a bad frame header is corruption even in the last frame. The CRC
/// can only be checked on a complete payload, so a frame cut inside its payload is
/// [`Next::Cut`].
pub(super) fn next_frame(bytes: &[u8], pos: usize) -> Result<Next<'_>, RunLogError> {
    let rest = bytes.get(pos..).unwrap_or(&[]);
    if rest.is_empty() {
        return Ok(Next::End);
    }
    let Some(head) = rest.get(..FRAME_HEADER_LEN) else {
        return Ok(Next::Cut {
            offset: pos,
            declared: None,
        });
    };
    let corrupt = |what: String| RunLogError::Corrupt {
        offset: pos as u64,
        what,
    };
    let kind_byte = head[0];
    let len = u32::from_le_bytes([head[1], head[2], head[3], head[4]]);
    let crc = u32::from_le_bytes([head[5], head[6], head[7], head[8]]);
    let kind = Kind::from_byte(kind_byte)
        .ok_or_else(|| corrupt(format!("unknown frame kind {kind_byte}")))?;
    if len > MAX_PAYLOAD_LEN {
        return Err(corrupt(format!(
            "{} frame declares {len} payload bytes, more than the limit {MAX_PAYLOAD_LEN}",
            kind.name()
        )));
    }
    let len = len as usize;
    let Some(payload) = rest.get(FRAME_HEADER_LEN..FRAME_HEADER_LEN + len) else {
        return Ok(Next::Cut {
            offset: pos,
            declared: Some((kind, len)),
        });
    };
    let actual = crc32(payload);
    if actual != crc {
        return Err(corrupt(format!(
            "CRC mismatch in {} frame: stored {crc:08x}, computed {actual:08x}",
            kind.name()
        )));
    }
    Ok(Next::Frame {
        offset: pos,
        kind,
        payload,
        next: pos + FRAME_HEADER_LEN + len,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_check_values() {
        assert_eq!(crc32(b""), 0);
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
    }

    #[test]
    fn frame_round_trip_and_cuts() {
        let mut buf = Vec::new();
        push_frame(&mut buf, Kind::Tick, b"hello").unwrap();
        assert_eq!(buf.len(), FRAME_HEADER_LEN + 5);
        match next_frame(&buf, 0).unwrap() {
            Next::Frame {
                offset,
                kind,
                payload,
                next,
            } => {
                assert_eq!(
                    (offset, kind, payload, next),
                    (0, Kind::Tick, &b"hello"[..], 14)
                );
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(next_frame(&buf, 14).unwrap(), Next::End);
        for cut in 1..buf.len() {
            assert!(matches!(
                next_frame(&buf[..cut], 0).unwrap(),
                Next::Cut { offset: 0, .. }
            ));
        }
    }

    #[test]
    fn bad_frame_headers_are_corrupt() {
        let mut buf = Vec::new();
        push_frame(&mut buf, Kind::Tick, b"hello").unwrap();
        let mut bad_kind = buf.clone();
        bad_kind[0] = 0;
        assert!(matches!(
            next_frame(&bad_kind, 0),
            Err(RunLogError::Corrupt { offset: 0, .. })
        ));
        let mut huge = buf.clone();
        huge[1..5].copy_from_slice(&(MAX_PAYLOAD_LEN + 1).to_le_bytes());
        assert!(matches!(
            next_frame(&huge, 0),
            Err(RunLogError::Corrupt { offset: 0, .. })
        ));
        let mut bad_crc = buf;
        bad_crc[10] ^= 1;
        assert!(matches!(
            next_frame(&bad_crc, 0),
            Err(RunLogError::Corrupt { offset: 0, .. })
        ));
    }

    #[test]
    fn decode_rejects_trailing_bytes_and_huge_string_lengths() {
        let mut payload = encode(&String::from("abc")).unwrap();
        assert_eq!(decode::<String>(&payload).unwrap(), "abc");
        payload.push(0);
        assert!(decode::<String>(&payload).is_err());
        // Varint 0xFF = u64 follows: a string claiming 2^62 bytes must fail, not allocate.
        let mut huge = vec![0xFF];
        huge.extend_from_slice(&(1u64 << 62).to_le_bytes());
        assert!(decode::<String>(&huge).is_err());
    }
}
