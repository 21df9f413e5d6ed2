//! Writing a run log, one flushed frame per tick.

use std::io::Write;

use super::digest::TrajectoryDigest;
use super::framing::{encode, invalid_input, push_frame, Kind, PREAMBLE_LEN};
use super::record::{RunFooter, RunHeader, TickRecord, FORMAT_VERSION, MAGIC};
use super::RunLogError;

/// Writes a run log to `W`: the preamble and header on creation, one frame per tick,
/// the footer on [`finish`](Self::finish).
///
/// Each call writes its whole frame with one `write_all` and then flushes `W`, so a
/// crash loses at most the frame being written (flushing hands the bytes to the OS; it
/// does not `fsync`). After any failed write the writer refuses further writes, since the
/// file may end inside a frame and more frames would make it corrupt instead of cut off.
pub struct RunLogWriter<W: Write> {
    out: W,
    digest: TrajectoryDigest,
    ticks: u64,
    last_tick: Option<u64>,
    failed: bool,
    frame: Vec<u8>,
}

impl<W: Write> std::fmt::Debug for RunLogWriter<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunLogWriter")
            .field("ticks", &self.ticks)
            .field("last_tick", &self.last_tick)
            .field("failed", &self.failed)
            .finish_non_exhaustive()
    }
}

impl<W: Write> RunLogWriter<W> {
    /// Starts a log on `out`: writes magic, format version and the header frame, and
    /// flushes.
    pub fn new(out: W, header: &RunHeader) -> Result<Self, RunLogError> {
        let payload = encode(header)?;
        let mut frame = Vec::with_capacity(PREAMBLE_LEN + 9 + payload.len());
        frame.extend_from_slice(&MAGIC);
        frame.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        push_frame(&mut frame, Kind::Header, &payload)?;
        let mut writer = Self {
            out,
            digest: TrajectoryDigest::new(),
            ticks: 0,
            last_tick: None,
            failed: false,
            frame,
        };
        writer.emit()?;
        Ok(writer)
    }

    /// Appends one tick and flushes; feeds the record to the trajectory digest.
    ///
    /// `record.tick` must be greater than the previous record's tick (`InvalidInput`
    /// otherwise, and nothing is written).
    pub fn write_tick(&mut self, record: &TickRecord) -> Result<(), RunLogError> {
        self.check_usable()?;
        if let Some(last) = self.last_tick {
            if record.tick <= last {
                return Err(invalid_input(format!(
                    "tick {} written after tick {last}: ticks must strictly increase",
                    record.tick
                )));
            }
        }
        let payload = encode(record)?;
        self.frame.clear();
        push_frame(&mut self.frame, Kind::Tick, &payload)?;
        self.emit()?;
        self.digest.update(record);
        self.ticks += 1;
        self.last_tick = Some(record.tick);
        Ok(())
    }

    /// The trajectory digest (hex) of the ticks written so far.
    pub fn digest_hex(&self) -> String {
        self.digest.hex()
    }

    /// Ticks written so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Closes the log: writes the footer (tick count and digest), flushes, and returns
    /// the footer.
    pub fn finish(mut self) -> Result<RunFooter, RunLogError> {
        self.check_usable()?;
        let footer = RunFooter {
            ticks: self.ticks,
            digest: self.digest.hex(),
        };
        let payload = encode(&footer)?;
        self.frame.clear();
        push_frame(&mut self.frame, Kind::Footer, &payload)?;
        self.emit()?;
        Ok(footer)
    }

    fn check_usable(&self) -> Result<(), RunLogError> {
        if self.failed {
            Err(invalid_input(
                "an earlier write to this run log failed; it accepts no more records".into(),
            ))
        } else {
            Ok(())
        }
    }

    /// Writes the prepared frame and flushes; marks the writer failed on error.
    fn emit(&mut self) -> Result<(), RunLogError> {
        let result = self
            .out
            .write_all(&self.frame)
            .and_then(|()| self.out.flush());
        if result.is_err() {
            self.failed = true;
        }
        result.map_err(RunLogError::Io)
    }
}
