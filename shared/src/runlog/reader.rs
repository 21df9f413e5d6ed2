//! Reading a run log, complete or cut off.

use serde::de::DeserializeOwned;

use super::digest::TrajectoryDigest;
use super::framing::{decode, next_frame, Kind, Next, PREAMBLE_LEN};
use super::record::{RunFooter, RunHeader, TickRecord, FORMAT_VERSION, MAGIC};
use super::v1::TickRecordV1;
use super::v2::TickRecordV2;
use super::RunLogError;

/// A run log as read.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLog {
    /// The header (always present: a log without one is an error).
    pub header: RunHeader,
    /// Every complete tick, in file order (ticks strictly increasing).
    pub ticks: Vec<TickRecord>,
    /// The footer, if the log was closed; its tick count and digest have been checked
    /// against `ticks`.
    pub footer: Option<RunFooter>,
    /// The log has no footer: the run was cut off (it ended after a complete frame, or
    /// inside the last frame, whose partial bytes are ignored).
    pub truncated: bool,
}

/// Reads a run log held in memory.
///
/// `Ok` for a complete log and for a cut-off one (`truncated`, see [`RunLog`]); an error
/// for anything else: [`RunLogError::NotARunLog`] if the magic is wrong,
/// [`RunLogError::UnsupportedVersion`] for another format version, and
/// [`RunLogError::Corrupt`] for a damaged frame, a missing or cut-off header, ticks out
/// of order, data after the footer, or a footer that disagrees with the ticks.
pub fn read_bytes(bytes: &[u8]) -> Result<RunLog, RunLogError> {
    let version = check_preamble(bytes)?;
    let (header, mut pos) = read_header(bytes)?;
    let mut ticks: Vec<TickRecord> = Vec::new();
    let mut digest = TrajectoryDigest::new();
    loop {
        let (offset, kind, payload, next) = match next_frame(bytes, pos)? {
            Next::Cut {
                offset,
                declared: Some((kind, len)),
            } if len > max_record_len(&header) => {
                return Err(corrupt(
                    offset,
                    format!(
                        "{} frame declares {len} payload bytes, more than a record of a \
                         {}-vehicle run can hold ({}): a damaged length, not a cut",
                        kind.name(),
                        header.vehicles,
                        max_record_len(&header)
                    ),
                ));
            }
            Next::End | Next::Cut { .. } => {
                return Ok(RunLog {
                    header,
                    ticks,
                    footer: None,
                    truncated: true,
                })
            }
            Next::Frame {
                offset,
                kind,
                payload,
                next,
            } => (offset, kind, payload, next),
        };
        match kind {
            Kind::Header => return Err(corrupt(offset, "second header frame".into())),
            Kind::Tick => {
                let record: TickRecord = match version {
                    1 => decode_payload::<TickRecordV1>(payload, offset, kind)?.into(),
                    2 => decode_payload::<TickRecordV2>(payload, offset, kind)?.into(),
                    _ => decode_payload(payload, offset, kind)?,
                };
                if let Some(last) = ticks.last().filter(|last| record.tick <= last.tick) {
                    return Err(corrupt(
                        offset,
                        format!(
                            "tick {} out of order (after tick {})",
                            record.tick, last.tick
                        ),
                    ));
                }
                digest.update(&record);
                ticks.push(record);
                pos = next;
            }
            Kind::Footer => {
                let footer: RunFooter = decode_payload(payload, offset, kind)?;
                if next < bytes.len() {
                    return Err(corrupt(
                        next,
                        format!("{} bytes of data after the footer", bytes.len() - next),
                    ));
                }
                check_footer(&footer, offset, ticks.len(), &digest)?;
                return Ok(RunLog {
                    header,
                    ticks,
                    footer: Some(footer),
                    truncated: false,
                });
            }
        }
    }
}

/// The most payload bytes a tick record or footer of the run of `header` can take: far
/// above a real record (about 100 bytes per vehicle, delivery and event), far below the
/// lengths a damaged length field declares.
pub fn max_record_len(header: &RunHeader) -> usize {
    64 * 1024 + 16 * 1024 * header.vehicles as usize
}

fn corrupt(offset: usize, what: String) -> RunLogError {
    RunLogError::Corrupt {
        offset: offset as u64,
        what,
    }
}

/// The header, which must be the first frame, and the offset after it.
fn read_header(bytes: &[u8]) -> Result<(RunHeader, usize), RunLogError> {
    match next_frame(bytes, PREAMBLE_LEN)? {
        Next::End | Next::Cut { .. } => Err(corrupt(
            bytes.len(),
            "log ends before its header frame is complete".into(),
        )),
        Next::Frame {
            offset,
            kind: Kind::Header,
            payload,
            next,
        } => Ok((
            decode_payload::<RunHeader>(payload, offset, Kind::Header)?,
            next,
        )),
        Next::Frame { offset, kind, .. } => Err(corrupt(
            offset,
            format!("missing header: first frame is a {} frame", kind.name()),
        )),
    }
}

/// The footer (at `offset`) must repeat the tick count and the digest of the ticks read.
fn check_footer(
    footer: &RunFooter,
    offset: usize,
    ticks: usize,
    digest: &TrajectoryDigest,
) -> Result<(), RunLogError> {
    if footer.ticks != ticks as u64 {
        return Err(corrupt(
            offset,
            format!(
                "footer counts {} ticks, the log holds {ticks}",
                footer.ticks
            ),
        ));
    }
    let recomputed = digest.hex();
    if footer.digest != recomputed {
        return Err(corrupt(
            offset,
            format!(
                "footer digest {:?} differs from the digest of the ticks {recomputed}",
                footer.digest
            ),
        ));
    }
    Ok(())
}

/// Format versions this build reads.
const READABLE_VERSIONS: [u32; 3] = [1, 2, FORMAT_VERSION];

/// Checks magic and version of what is present of the first 12 bytes; the version.
pub fn check_preamble(bytes: &[u8]) -> Result<u32, RunLogError> {
    let magic_present = bytes.get(..MAGIC.len()).unwrap_or(bytes);
    if magic_present != &MAGIC[..magic_present.len()] {
        return Err(RunLogError::NotARunLog);
    }
    let Some(version) = bytes.get(MAGIC.len()..PREAMBLE_LEN) else {
        return Err(RunLogError::Corrupt {
            offset: bytes.len() as u64,
            what: "log ends before its header frame is complete".into(),
        });
    };
    let found = u32::from_le_bytes([version[0], version[1], version[2], version[3]]);
    if !READABLE_VERSIONS.contains(&found) {
        return Err(RunLogError::UnsupportedVersion { found });
    }
    Ok(found)
}

fn decode_payload<T: DeserializeOwned>(
    payload: &[u8],
    offset: usize,
    kind: Kind,
) -> Result<T, RunLogError> {
    decode(payload).map_err(|e| RunLogError::Corrupt {
        offset: offset as u64,
        what: format!("undecodable {} payload: {e}", kind.name()),
    })
}

#[cfg(test)]
mod tests {
    //! Frames with a valid CRC but bad content, which only code that can compute the CRC
    //! (this module) can build.

    use super::super::framing::{encode, push_frame};
    use super::super::record::{Delivery, LinkEvent, SolveStatus, VehicleTick};
    use super::*;
    use proptest::prelude::*;

    fn header() -> RunHeader {
        RunHeader {
            program_version: "0.1.0".into(),
            run_id: "t-1".into(),
            source: "sim".into(),
            config_path: "c.toml".into(),
            config_text: "x = 1".into(),
            seed: 7,
            vehicles: 2,
            ts: 0.1,
            ticks_planned: 3,
        }
    }

    fn tick(t: u64) -> TickRecord {
        let v = |i: u32| VehicleTick {
            position: -10.0 * f64::from(i) + t as f64,
            speed: 20.0,
            accel: 0.5,
            input: -0.25,
            mode: crate::vehicle::Mode::Follow,
            gap: (i > 0).then_some(9.5),
            link: LinkEvent::Delivered,
            packet_age: Some(1),
            packets_lost: 0,
            status: SolveStatus::Optimal,
            nodes: 12,
            solve_time_us: 150.0,
            measured_gap: None,
            measured_dv: None,
            shield: None,
        };
        TickRecord {
            tick: t,
            vehicles: vec![v(0), v(1)],
            deliveries: vec![Delivery {
                sender: 0,
                receiver: 1,
                tick_sent: t,
                delivered: true,
                silent: false,
            }],
            events: vec![],
        }
    }

    fn preamble() -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out
    }

    /// A log of raw frames `(kind, payload)` after a valid preamble.
    fn log_of(frames: &[(Kind, Vec<u8>)]) -> Vec<u8> {
        let mut out = preamble();
        for (kind, payload) in frames {
            push_frame(&mut out, *kind, payload).unwrap();
        }
        out
    }

    fn hdr() -> (Kind, Vec<u8>) {
        (Kind::Header, encode(&header()).unwrap())
    }

    fn tk(t: u64) -> (Kind, Vec<u8>) {
        (Kind::Tick, encode(&tick(t)).unwrap())
    }

    fn digest_of(ticks: &[u64]) -> String {
        let mut d = TrajectoryDigest::new();
        for &t in ticks {
            d.update(&tick(t));
        }
        d.hex()
    }

    fn ft(ticks: u64, digest: String) -> (Kind, Vec<u8>) {
        (Kind::Footer, encode(&RunFooter { ticks, digest }).unwrap())
    }

    fn corrupt_offset(bytes: &[u8]) -> (u64, String) {
        match read_bytes(bytes) {
            Err(RunLogError::Corrupt { offset, what }) => (offset, what),
            other => panic!("expected Corrupt, got {other:?}"),
        }
    }

    /// Offset of frame `i` (0 = header) in a log made by `log_of(frames)`.
    fn frame_offset(frames: &[(Kind, Vec<u8>)], i: usize) -> u64 {
        (PREAMBLE_LEN + frames[..i].iter().map(|f| 9 + f.1.len()).sum::<usize>()) as u64
    }

    #[test]
    fn hand_built_complete_log_reads() {
        let frames = [hdr(), tk(1), tk(2), ft(2, digest_of(&[1, 2]))];
        let log = read_bytes(&log_of(&frames)).unwrap();
        assert!(!log.truncated);
        assert_eq!(log.ticks, vec![tick(1), tick(2)]);
        assert_eq!(log.header, header());
    }

    #[test]
    fn missing_header_is_corrupt() {
        let frames = [tk(1), tk(2)];
        let (offset, what) = corrupt_offset(&log_of(&frames));
        assert_eq!(offset, PREAMBLE_LEN as u64);
        assert!(what.contains("missing header"), "{what}");
    }

    #[test]
    fn second_header_is_corrupt() {
        let frames = [hdr(), tk(1), hdr()];
        let (offset, what) = corrupt_offset(&log_of(&frames));
        assert_eq!(offset, frame_offset(&frames, 2));
        assert!(what.contains("header"), "{what}");
    }

    #[test]
    fn ticks_out_of_order_are_corrupt() {
        for second in [3, 2] {
            let frames = [hdr(), tk(3), tk(second)];
            let (offset, what) = corrupt_offset(&log_of(&frames));
            assert_eq!(offset, frame_offset(&frames, 2));
            assert!(what.contains("out of order"), "{what}");
        }
    }

    #[test]
    fn undecodable_payload_with_valid_crc_is_corrupt() {
        let frames = [hdr(), tk(1), (Kind::Tick, vec![0xFF; 7])];
        let (offset, what) = corrupt_offset(&log_of(&frames));
        assert_eq!(offset, frame_offset(&frames, 2));
        assert!(what.contains("undecodable tick"), "{what}");
    }

    #[test]
    fn trailing_bytes_in_payload_are_corrupt() {
        let mut payload = encode(&tick(1)).unwrap();
        payload.push(0);
        let frames = [hdr(), (Kind::Tick, payload)];
        let (offset, what) = corrupt_offset(&log_of(&frames));
        assert_eq!(offset, frame_offset(&frames, 1));
        assert!(what.contains("trailing"), "{what}");
    }

    #[test]
    fn payload_of_the_wrong_type_is_corrupt() {
        // A header payload in a tick frame.
        let frames = [hdr(), (Kind::Tick, encode(&header()).unwrap())];
        let (offset, _) = corrupt_offset(&log_of(&frames));
        assert_eq!(offset, frame_offset(&frames, 1));
    }

    #[test]
    fn footer_disagreeing_with_ticks_is_corrupt() {
        let wrong_count = [hdr(), tk(1), tk(2), ft(3, digest_of(&[1, 2]))];
        let (offset, what) = corrupt_offset(&log_of(&wrong_count));
        assert_eq!(offset, frame_offset(&wrong_count, 3));
        assert!(what.contains("counts 3"), "{what}");

        let wrong_digest = [hdr(), tk(1), tk(2), ft(2, digest_of(&[1, 3]))];
        let (offset, what) = corrupt_offset(&log_of(&wrong_digest));
        assert_eq!(offset, frame_offset(&wrong_digest, 3));
        assert!(what.contains("digest"), "{what}");
    }

    #[test]
    fn frame_after_footer_is_corrupt() {
        let frames = [hdr(), tk(1), ft(1, digest_of(&[1])), tk(2)];
        let (offset, what) = corrupt_offset(&log_of(&frames));
        assert_eq!(offset, frame_offset(&frames, 3));
        assert!(what.contains("after the footer"), "{what}");
    }

    #[test]
    fn cut_inside_preamble_or_header_is_an_error() {
        let full = log_of(&[hdr()]);
        assert!(!read_bytes(&[]).unwrap_err().to_string().is_empty());
        for cut in 0..full.len() {
            assert!(read_bytes(&full[..cut]).is_err(), "cut {cut}");
        }
        let log = read_bytes(&full).unwrap();
        assert!(log.truncated && log.ticks.is_empty() && log.footer.is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Damaged payloads that still pass the CRC reach the decoder: it must fail
        /// cleanly (or decode something), never panic or allocate wildly.
        #[test]
        fn mutated_payloads_with_valid_crc_never_panic(
            edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
            which in 0usize..3,
        ) {
            let mut frames = vec![hdr(), tk(1), ft(1, digest_of(&[1]))];
            let payload = &mut frames[which].1;
            for (at, value) in edits {
                let i = at.index(payload.len());
                payload[i] = value;
            }
            let start = std::time::Instant::now();
            let result = read_bytes(&log_of(&frames));
            prop_assert!(start.elapsed() < std::time::Duration::from_secs(2));
            if let Ok(log) = result {
                prop_assert!(log.ticks.len() <= 1);
            }
        }

        /// Arbitrary payload bytes with a valid CRC, in every kind of frame.
        #[test]
        fn arbitrary_payloads_with_valid_crc_never_panic(
            payload in proptest::collection::vec(any::<u8>(), 0..256),
            kind in 0usize..3,
        ) {
            let kind = [Kind::Header, Kind::Tick, Kind::Footer][kind];
            let _ = read_bytes(&log_of(&[(kind, payload.clone())]));
            let _ = read_bytes(&log_of(&[hdr(), (kind, payload)]));
        }
    }
}
