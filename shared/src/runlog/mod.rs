//! # The run log: one file per run, written tick by tick, readable after a crash
//!
//! `platoon sim` and `platoon run` write a run log; `platoon report` reads it
//! (`interfaces.md`, "Runs"). This module owns the file format, and nothing outside it
//! knows how records are serialised: the payloads are bincode 2, which upstream marks
//! unmaintained (RUSTSEC-2025-0141), so the encoding must stay replaceable by editing
//! this module alone (in fact one file, `framing.rs`). Callers see only the serde types
//! of [`record`], [`RunLogWriter`] (over any `std::io::Write`) and [`read_bytes`]; the
//! crate `platoon-files` opens and creates the files themselves.
//!
//! ## Layout
//!
//! ```text
//! MAGIC (8 bytes) | FORMAT_VERSION (u32 LE) | frame | frame | ...
//! frame = kind (u8: 1 header, 2 tick, 3 footer) | payload length (u32 LE)
//!       | CRC-32 of the payload (u32 LE) | payload (bincode 2, standard config)
//! ```
//!
//! The first frame is the [`RunHeader`], then zero or more [`TickRecord`]s with strictly
//! increasing `tick`, then at most one [`RunFooter`] (tick count and trajectory digest)
//! and nothing after it. Payloads are capped at [`MAX_PAYLOAD_LEN`].
//!
//! The reader reads every format version this build knows: the current one, version 2
//! (vehicles without the shield's record) and version 1 (deliveries without `silent`
//! either), converted on reading.
//!
//! ## Why frames with a CRC
//!
//! A run can die at any moment (Ctrl-C, a killed agent, a full disk), and its log is the
//! evidence of what happened, so the format must tell a log that was *cut off* from one
//! that is *damaged*:
//!
//! - The writer flushes after every tick, so a crash loses at most the tick being
//!   written. A log that ends after any complete frame, or inside the last frame, reads as
//!   [`RunLog`] with `truncated = true` and every complete tick: `report` can still
//!   summarise it and warn.
//! - Every payload carries a CRC-32, and a complete frame that fails it (or has an
//!   unknown kind, an impossible length, an undecodable payload, a tick out of order) is
//!   [`RunLogError::Corrupt`] with the byte offset of the frame. A cut never changes the
//!   bytes that are present, so damage is never mistaken for truncation.
//! - The footer repeats the tick count and the trajectory digest ([`TrajectoryDigest`]);
//!   the reader recomputes both from the ticks it read and rejects a disagreeing footer.
//!
//! The reader never panics and never allocates more than the input justifies: lengths
//! are bounds checked against the bytes present, and decoding is limited so a corrupt
//! string length cannot allocate gigabytes.

pub mod digest;
mod framing;
mod reader;
pub mod record;
mod v1;
mod v2;
mod writer;

pub use digest::TrajectoryDigest;
pub use framing::{MAX_PAYLOAD_LEN, PREAMBLE_LEN};
pub use reader::{check_preamble, read_bytes, RunLog};
pub use record::*;
pub use writer::RunLogWriter;

/// Why a run log could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RunLogError {
    /// The file system failed, or the writer was misused (a record too large for a
    /// frame, a tick not after the previous one, a write after an earlier failure);
    /// misuse has kind [`std::io::ErrorKind::InvalidInput`].
    #[error("run log I/O: {0}")]
    Io(#[from] std::io::Error),
    /// The bytes do not start with [`MAGIC`]: this is not a run log.
    #[error("not a run log (bad magic)")]
    NotARunLog,
    /// A run log of a format version this build does not read.
    #[error("unsupported run log format version {found} (this build reads 1 to {FORMAT_VERSION})")]
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
    },
    /// The log is damaged (or cut off before its header is complete).
    #[error("corrupt run log at byte {offset}: {what}")]
    Corrupt {
        /// Byte offset of the offending frame (or of the first unexpected byte).
        offset: u64,
        /// What is wrong.
        what: String,
    },
}
