//! The run log format through its public API: round trips, determinism, truncation at
//! every byte, corruption, and fuzzing of the reader.

/// Everything in a module whose name contains `runlog`, so that
/// `cargo test -p platoon-shared runlog` selects these tests.
mod runlog_file {
    use platoon_shared::vehicle::Mode;
    use std::cell::RefCell;
    use std::io::Write;
    use std::rc::Rc;
    use std::time::{Duration, Instant};

    use platoon_shared::runlog::{
        self, Delivery, Event, LinkEvent, RunFooter, RunHeader, RunLog, RunLogError, RunLogWriter,
        SolveStatus, TickRecord, TrajectoryDigest, VehicleTick, FORMAT_VERSION, MAGIC,
    };
    use proptest::prelude::*;

    /// A `Write` whose bytes stay readable while the writer owns it, so a test can see where
    /// each frame ends.
    #[derive(Clone, Default)]
    struct Shared(Rc<RefCell<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.borrow_mut().extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Shared {
        fn len(&self) -> usize {
            self.0.borrow().len()
        }
        fn bytes(&self) -> Vec<u8> {
            self.0.borrow().clone()
        }
    }

    fn header(vehicles: u32) -> RunHeader {
        RunHeader {
            program_version: "0.1.0".into(),
            run_id: "c3-1a2b3c".into(),
            source: "sim".into(),
            config_path: "configs/c3.toml".into(),
            config_text: "[platoon]\nvehicles = 10\n# ünïcödé\n".into(),
            seed: u64::MAX - 3,
            vehicles,
            ts: 0.1,
            ticks_planned: 600,
        }
    }

    /// Floats that must survive bit for bit (no NaN: records compare with `==`).
    const ODD_FLOATS: [f64; 10] = [
        -0.0,
        0.0,
        5e-324,
        -2.225_073_858_507_201e-308, // largest subnormal, negated
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::MIN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1.0 / 3.0,
    ];

    const STATUSES: [SolveStatus; 4] = [
        SolveStatus::Optimal,
        SolveStatus::BudgetExhausted,
        SolveStatus::Fallback,
        SolveStatus::Watchdog,
    ];
    const LINKS: [LinkEvent; 3] = [LinkEvent::Idle, LinkEvent::Delivered, LinkEvent::Lost];

    /// A varied tick: Option gaps, every enum variant over the run, odd floats, big and
    /// small integers, and every kind of event.
    fn varied_tick(t: u64, vehicles: usize) -> TickRecord {
        let k = t as usize;
        let vehicles = (0..vehicles)
            .map(|i| VehicleTick {
                position: ODD_FLOATS[(k + i) % ODD_FLOATS.len()],
                speed: 20.0 - 0.01 * t as f64 - i as f64,
                accel: ODD_FLOATS[(k * 3 + i) % ODD_FLOATS.len()],
                input: -(t as f64) * 1e-3,
                mode: Mode::try_from(((k + i) % 2) as u8).unwrap(),
                gap: if i == 0 || (k + i).is_multiple_of(5) {
                    None
                } else {
                    Some(ODD_FLOATS[(k + 2 * i) % ODD_FLOATS.len()])
                },
                link: LINKS[(k + i) % LINKS.len()],
                packet_age: if (k + i).is_multiple_of(4) {
                    None
                } else {
                    Some((t << (i % 40)) | 1)
                },
                packets_lost: if i % 3 == 0 { u64::MAX - t } else { t / 7 },
                status: STATUSES[(k + i) % STATUSES.len()],
                nodes: (t * 37 + i as u64) % 1000,
                solve_time_us: 123.5 + t as f64,
                measured_gap: None,
                measured_dv: None,
                shield: None,
            })
            .collect::<Vec<_>>();
        let deliveries = (1..vehicles.len() as u32)
            .filter(|r| !(t + u64::from(*r)).is_multiple_of(3))
            .map(|r| Delivery {
                sender: r - 1,
                receiver: r,
                tick_sent: t.saturating_sub(u64::from(r % 3)),
                delivered: (t + u64::from(r)).is_multiple_of(2),
                silent: false,
            })
            .collect();
        let events = match t % 6 {
            0 => vec![],
            1 => vec![Event::Collision {
                follower: 2,
                rel_speed: -0.0,
            }],
            2 => vec![Event::DeadlineMiss { vehicle: 3 }],
            3 => vec![Event::PacketRejected {
                vehicle: 1,
                reason: format!("stale tick {t}"),
            }],
            4 => vec![Event::AgentRestart { vehicle: 4 }],
            _ => vec![
                Event::Note {
                    text: String::new(),
                },
                Event::Note {
                    text: "supervisor: ✓ résumé".into(),
                },
            ],
        };
        TickRecord {
            tick: t,
            vehicles,
            deliveries,
            events,
        }
    }

    fn varied_ticks(n: u64, vehicles: usize) -> Vec<TickRecord> {
        // Gaps in the tick numbers too: only strict increase is required.
        (0..n)
            .map(|i| varied_tick(i * 3 + i % 3, vehicles))
            .collect()
    }

    /// A complete log in memory; returns bytes, the writer's footer, and the byte offset at
    /// which the header frame ends and each tick frame ends.
    fn write_log(header: &RunHeader, ticks: &[TickRecord]) -> (Vec<u8>, RunFooter, Vec<usize>) {
        let buf = Shared::default();
        let mut w = RunLogWriter::new(buf.clone(), header).unwrap();
        let mut ends = vec![buf.len()];
        for t in ticks {
            w.write_tick(t).unwrap();
            ends.push(buf.len());
        }
        assert_eq!(w.ticks(), ticks.len() as u64);
        let digest_before = w.digest_hex();
        let footer = w.finish().unwrap();
        assert_eq!(footer.digest, digest_before);
        (buf.bytes(), footer, ends)
    }

    fn digest_of(ticks: &[TickRecord]) -> String {
        let mut d = TrajectoryDigest::new();
        for t in ticks {
            d.update(t);
        }
        d.hex()
    }

    /// `==` plus the Debug text, which tells -0.0 from 0.0.
    fn assert_identical<T: PartialEq + std::fmt::Debug>(a: &T, b: &T) {
        assert_eq!(a, b);
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }

    #[test]
    fn round_trip_of_varied_ticks() {
        let header = header(4);
        let ticks = varied_ticks(50, 4);
        // The fixture covers what it claims to cover.
        let all_v: Vec<&VehicleTick> = ticks.iter().flat_map(|t| &t.vehicles).collect();
        for s in STATUSES {
            assert!(all_v.iter().any(|v| v.status == s));
        }
        for l in LINKS {
            assert!(all_v.iter().any(|v| v.link == l));
        }
        assert!(all_v.iter().any(|v| v.gap.is_none()) && all_v.iter().any(|v| v.gap.is_some()));
        assert!(all_v
            .iter()
            .any(|v| v.position.to_bits() == (-0.0f64).to_bits()));
        assert!(all_v.iter().any(|v| v.position.is_subnormal()));
        assert!(ticks.iter().any(|t| t.events.len() == 2));

        let (bytes, footer, _) = write_log(&header, &ticks);
        let log = runlog::read_bytes(&bytes).unwrap();
        assert!(!log.truncated);
        assert_identical(&log.header, &header);
        assert_identical(&log.ticks, &ticks);
        assert_eq!(log.footer.as_ref(), Some(&footer));
        assert_eq!(footer.ticks, 50);
        assert_eq!(footer.digest, digest_of(&log.ticks));
        assert_eq!(footer.digest.len(), 64);
    }

    #[test]
    fn empty_run_round_trips() {
        let (bytes, footer, _) = write_log(&header(1), &[]);
        let log = runlog::read_bytes(&bytes).unwrap();
        assert_eq!(
            log,
            RunLog {
                header: header(1),
                ticks: vec![],
                footer: Some(footer.clone()),
                truncated: false
            }
        );
        assert_eq!(footer.digest, TrajectoryDigest::new().hex());
    }

    #[test]
    fn same_records_give_identical_bytes_and_different_content_another_digest() {
        let ticks = varied_ticks(20, 5);
        let (a, fa, _) = write_log(&header(5), &ticks);
        let (b, fb, _) = write_log(&header(5), &ticks);
        assert_eq!(a, b);
        assert_eq!(fa, fb);

        // One ulp in one position.
        let mut changed = ticks.clone();
        changed[7].vehicles[2].position =
            f64::from_bits(changed[7].vehicles[2].position.to_bits() ^ 1);
        let (c, fc, _) = write_log(&header(5), &changed);
        assert_ne!(a, c);
        assert_ne!(fa.digest, fc.digest);

        // -0.0 and 0.0 are equal floats but different bits: different trajectories.
        let mut signed = ticks.clone();
        signed[0].vehicles[1].input = -0.0;
        let mut unsigned = ticks.clone();
        unsigned[0].vehicles[1].input = 0.0;
        assert_ne!(digest_of(&signed), digest_of(&unsigned));

        // One delivery decision.
        let mut flipped = ticks.clone();
        let d = &mut flipped[3].deliveries[0];
        d.delivered = !d.delivered;
        assert_ne!(fa.digest, digest_of(&flipped));

        // Timings are not part of the trajectory: same digest, different bytes.
        let mut timed = ticks;
        timed[4].vehicles[0].solve_time_us += 1000.0;
        let (e, fe, _) = write_log(&header(5), &timed);
        assert_ne!(a, e);
        assert_eq!(fa.digest, fe.digest);
    }

    #[test]
    fn truncation_at_every_byte_offset() {
        let ticks = varied_ticks(5, 3);
        let (bytes, footer, ends) = write_log(&header(3), &ticks);
        let header_end = ends[0];
        for cut in 0..=bytes.len() {
            let result = runlog::read_bytes(&bytes[..cut]);
            if cut < header_end {
                assert!(result.is_err(), "cut {cut} inside the header: {result:?}");
                continue;
            }
            let log = result.unwrap_or_else(|e| panic!("cut {cut}: {e}"));
            assert_eq!(log.header, header(3));
            if cut == bytes.len() {
                assert!(!log.truncated);
                assert_eq!(log.footer.as_ref(), Some(&footer));
                assert_eq!(log.ticks, ticks);
            } else {
                let complete = ends[1..].iter().filter(|&&e| e <= cut).count();
                assert!(log.truncated, "cut {cut}");
                assert!(log.footer.is_none(), "cut {cut}");
                assert_eq!(log.ticks, ticks[..complete], "cut {cut}");
            }
        }
    }

    #[test]
    fn flipped_byte_in_a_tick_payload_is_corrupt_at_that_frame() {
        let ticks = varied_ticks(5, 3);
        let (bytes, _, ends) = write_log(&header(3), &ticks);
        let frame_start = ends[2]; // third tick
        let frame_end = ends[3];
        for at in [frame_start + 9, frame_start + 20, frame_end - 1] {
            let mut bad = bytes.clone();
            bad[at] ^= 0x10;
            match runlog::read_bytes(&bad) {
                Err(RunLogError::Corrupt { offset, what }) => {
                    assert_eq!(offset, frame_start as u64, "{what}");
                    assert!(what.contains("CRC"), "{what}");
                }
                other => panic!("flip at {at}: {other:?}"),
            }
        }
        // Also when the damaged frame is the last one of a cut-off log.
        let mut bad = bytes[..frame_end].to_vec();
        bad[frame_start + 12] ^= 0x01;
        assert!(matches!(
            runlog::read_bytes(&bad),
            Err(RunLogError::Corrupt { offset, .. }) if offset == frame_start as u64
        ));
    }

    #[test]
    fn garbage_after_the_footer_is_corrupt() {
        let (mut bytes, _, _) = write_log(&header(2), &varied_ticks(3, 2));
        let end = bytes.len();
        bytes.push(0);
        match runlog::read_bytes(&bytes) {
            Err(RunLogError::Corrupt { offset, what }) => {
                assert_eq!(offset, end as u64);
                assert!(what.contains("after the footer"), "{what}");
            }
            other => panic!("{other:?}"),
        }
        // A whole second footer too.
        let (good, _, ends) = write_log(&header(2), &varied_ticks(3, 2));
        let footer_start = *ends.last().unwrap();
        let mut twice = good.clone();
        twice.extend_from_slice(&good[footer_start..]);
        assert!(matches!(
            runlog::read_bytes(&twice),
            Err(RunLogError::Corrupt { offset, .. }) if offset == good.len() as u64
        ));
    }

    #[test]
    fn wrong_magic_and_other_version() {
        let (bytes, _, _) = write_log(&header(2), &varied_ticks(2, 2));
        assert_eq!(&bytes[..8], &MAGIC);
        assert_eq!(&bytes[8..12], &FORMAT_VERSION.to_le_bytes());

        let mut bad_magic = bytes.clone();
        bad_magic[0] = b'Q';
        assert!(matches!(
            runlog::read_bytes(&bad_magic),
            Err(RunLogError::NotARunLog)
        ));
        assert!(matches!(
            runlog::read_bytes(b"{\"run_id\": 1}"),
            Err(RunLogError::NotARunLog)
        ));
        assert!(matches!(
            runlog::read_bytes(b"PLX"),
            Err(RunLogError::NotARunLog)
        ));

        let mut v99 = bytes;
        v99[8..12].copy_from_slice(&99u32.to_le_bytes());
        assert!(matches!(
            runlog::read_bytes(&v99),
            Err(RunLogError::UnsupportedVersion { found: 99 })
        ));
    }

    #[test]
    fn writer_rejects_ticks_out_of_order_without_writing() {
        let buf = Shared::default();
        let mut w = RunLogWriter::new(buf.clone(), &header(2)).unwrap();
        w.write_tick(&varied_tick(5, 2)).unwrap();
        let len = buf.len();
        for t in [5, 4] {
            match w.write_tick(&varied_tick(t, 2)) {
                Err(RunLogError::Io(e)) => assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput),
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(buf.len(), len);
        w.write_tick(&varied_tick(6, 2)).unwrap();
        let footer = w.finish().unwrap();
        assert_eq!(footer.ticks, 2);
        let log = runlog::read_bytes(&buf.bytes()).unwrap();
        assert_eq!(log.ticks.iter().map(|t| t.tick).collect::<Vec<_>>(), [5, 6]);
    }

    /// Fails every write after the first `ok` bytes.
    struct FailAfter {
        ok: usize,
        written: Vec<u8>,
    }

    impl Write for FailAfter {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            let room = self.ok.saturating_sub(self.written.len());
            if room == 0 {
                return Err(std::io::Error::other("disk full"));
            }
            let n = room.min(buf.len());
            self.written.extend_from_slice(&buf[..n]);
            Ok(n)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn writer_refuses_more_records_after_a_failed_write() {
        let ticks = varied_ticks(3, 2);
        let (_, _, ends) = write_log(&header(2), &ticks);
        // Room for the header and half of the first tick.
        let mut w = RunLogWriter::new(
            FailAfter {
                ok: (ends[0] + ends[1]) / 2,
                written: vec![],
            },
            &header(2),
        )
        .unwrap();
        assert!(matches!(w.write_tick(&ticks[0]), Err(RunLogError::Io(_))));
        assert_eq!(w.ticks(), 0);
        match w.write_tick(&ticks[1]) {
            Err(RunLogError::Io(e)) => assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput),
            other => panic!("{other:?}"),
        }
        assert!(matches!(w.finish(), Err(RunLogError::Io(_))));
    }

    #[test]
    fn create_and_read_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs/nested/c3.runlog");
        let ticks = varied_ticks(12, 10);
        let mut w = platoon_files::create_log(&path, &header(10)).unwrap();
        for t in &ticks {
            w.write_tick(t).unwrap();
        }
        let footer = w.finish().unwrap();
        let log = platoon_files::read_log(&path).unwrap();
        assert!(!log.truncated);
        assert_identical(&log.ticks, &ticks);
        assert_eq!(log.footer, Some(footer));

        // Not a run log on disk; a missing file is Io.
        let other = dir.path().join("other");
        std::fs::write(&other, b"hello world, not a log").unwrap();
        assert!(matches!(
            platoon_files::read_log(&other),
            Err(RunLogError::NotARunLog)
        ));
        assert!(matches!(
            platoon_files::read_log(&dir.path().join("absent")),
            Err(RunLogError::Io(_))
        ));
    }

    #[test]
    fn crash_after_a_tick_loses_nothing_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("crash.runlog");
        let ticks = varied_ticks(4, 3);
        let mut w = platoon_files::create_log(&path, &header(3)).unwrap();
        for t in &ticks {
            w.write_tick(t).unwrap();
        }
        // A crash: the BufWriter is never dropped, so only what write_tick flushed is on disk.
        std::mem::forget(w);
        let log = platoon_files::read_log(&path).unwrap();
        assert!(log.truncated);
        assert!(log.footer.is_none());
        assert_eq!(log.ticks, ticks);
    }

    /// A realistic tick of a 10-vehicle platoon: the size `report` and disk budgets see.
    #[test]
    fn size_of_a_ten_vehicle_tick() {
        let record = TickRecord {
            tick: 301,
            vehicles: (0..10u32)
                .map(|i| VehicleTick {
                    position: 1000.0 - 12.5 * f64::from(i),
                    speed: 24.87,
                    accel: -0.31,
                    input: -0.4,
                    mode: Mode::Follow,
                    gap: (i > 0).then_some(8.73),
                    link: if i == 0 {
                        LinkEvent::Idle
                    } else {
                        LinkEvent::Delivered
                    },
                    packet_age: (i > 0).then_some(1),
                    packets_lost: 23,
                    status: SolveStatus::Optimal,
                    nodes: 57,
                    solve_time_us: 212.0,
                    measured_gap: None,
                    measured_dv: None,
                    shield: None,
                })
                .collect(),
            deliveries: (1..10u32)
                .map(|r| Delivery {
                    sender: r - 1,
                    receiver: r,
                    tick_sent: 300,
                    delivered: true,
                    silent: false,
                })
                .collect(),
            events: vec![],
        };
        let buf = Shared::default();
        let mut w = RunLogWriter::new(buf.clone(), &header(10)).unwrap();
        let before = buf.len();
        w.write_tick(&record).unwrap();
        let frame = buf.len() - before;
        println!(
            "one 10-vehicle tick: {frame} bytes on disk ({} payload + 9 frame header)",
            frame - 9
        );
        // 10 x (4 f64 + Option<f64> + f64 + small ints) plus 9 deliveries.
        assert!((500..800).contains(&frame), "{frame}");
    }

    proptest! {
        // 256 cases: CI-sized. No failure persistence: integration tests have no lib.rs
        // for proptest to put regressions next to (it would only warn).
        #![proptest_config(ProptestConfig {
            cases: 256,
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
            let start = Instant::now();
            let result = runlog::read_bytes(&bytes);
            prop_assert!(start.elapsed() < Duration::from_secs(2));
            // Random bytes are never a run log (the magic alone makes that sure).
            prop_assert!(result.is_err());
        }

        #[test]
        fn arbitrary_frames_after_a_valid_preamble_never_panic(
            rest in proptest::collection::vec(any::<u8>(), 0..2048),
        ) {
            let mut bytes = MAGIC.to_vec();
            bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
            bytes.extend_from_slice(&rest);
            let start = Instant::now();
            let _ = runlog::read_bytes(&bytes);
            prop_assert!(start.elapsed() < Duration::from_secs(2));
        }

        #[test]
        fn overwritten_valid_log_never_panics(
            edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..16),
            cut in any::<prop::sample::Index>(),
            do_cut in any::<bool>(),
        ) {
            let ticks = varied_ticks(6, 3);
            let (mut bytes, footer, _) = write_log(&header(3), &ticks);
            for (at, value) in edits {
                let i = at.index(bytes.len());
                bytes[i] = value;
            }
            if do_cut {
                bytes.truncate(cut.index(bytes.len() + 1));
            }
            let start = Instant::now();
            let result = runlog::read_bytes(&bytes);
            prop_assert!(start.elapsed() < Duration::from_secs(2));
            if let Ok(log) = result {
                // Whatever survives is consistent.
                prop_assert!(log.ticks.windows(2).all(|w| w[0].tick < w[1].tick));
                prop_assert_eq!(log.truncated, log.footer.is_none());
                if let Some(f) = &log.footer {
                    prop_assert_eq!(f.ticks, log.ticks.len() as u64);
                    prop_assert_eq!(&f.digest, &digest_of(&log.ticks));
                    prop_assert_eq!(f, &footer);
                }
            }
        }
    }
}
