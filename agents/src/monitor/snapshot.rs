//! The monitor's own copy of one tick, and the rule that keeps ticks strictly increasing.
//!
//! A telemetry sample lives in shared memory that the clock agent recycles, so the
//! monitor copies what it shows out of the sample at once and releases it: a slow
//! terminal then never holds a sample. The copy is also where the wire's flags become
//! options (`has_gap` / `has_packet_age`), so the views cannot mistake a placeholder
//! for a value, and where a length field from shared memory is checked before it is
//! trusted.

use iceoryx2_bb_container::vector::Vector;
use platoon_wire::agent_to_broker::shield;
use platoon_wire::telemetry::{TelemetryEntry, TelemetryMsg};
use platoon_wire::{FORMAT_VERSION, MAX_VEHICLES};

use super::MonitorError;

/// One vehicle at one tick, as the monitor shows it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct VehicleRow {
    /// The vehicle (0 is the leader).
    pub id: u32,
    /// Gap to the predecessor (m); `None` for the leader.
    pub gap: Option<f64>,
    /// Speed (m/s).
    pub v: f64,
    /// Acceleration (m/s^2).
    pub a: f64,
    /// Applied input (m/s^2).
    pub u: f64,
    /// Applied mode.
    pub mode: u8,
    /// Age of the newest packet held (ticks); `None` for the leader and before the first.
    pub packet_age: Option<u64>,
    /// Scheduled packets lost so far.
    pub packets_lost: u64,
    /// Controller step time (us).
    pub solve_time_us: f64,
    /// Whether the actuator watchdog drove the vehicle this tick.
    pub watchdog: bool,
    /// Whether the safety shield lowered the input this tick; `None` without a shield.
    pub shield: Option<bool>,
}

impl VehicleRow {
    /// The row of one wire entry. The leader never has a gap or a packet age, whatever
    /// its flags say.
    pub fn from_entry(entry: &TelemetryEntry) -> Self {
        let leader = entry.vehicle == 0;
        Self {
            id: entry.vehicle,
            gap: (!leader && entry.has_gap == 1).then_some(entry.gap),
            v: entry.v,
            a: entry.a,
            u: entry.u,
            mode: entry.mode,
            packet_age: (!leader && entry.has_packet_age == 1).then_some(entry.packet_age),
            packets_lost: entry.packets_lost,
            solve_time_us: entry.solve_time_us,
            watchdog: entry.watchdog == 1,
            shield: match entry.shield {
                shield::PASSED => Some(false),
                shield::ACTED => Some(true),
                _ => None,
            },
        }
    }
}

/// One tick of a run, copied out of shared memory.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Snapshot {
    /// The tick.
    pub tick: u64,
    /// Whether the clock agent marked the run as over.
    pub finished: bool,
    /// Simulated time of the state (s), (tick + 1) ts.
    pub time_s: f64,
    /// Delivery decisions so far and packets delivered, over all vehicles.
    pub packets: [u64; 2],
    /// Every vehicle, leader first.
    pub vehicles: Vec<VehicleRow>,
}

impl Snapshot {
    /// Copies a sample of run `run_id`, checking its format version and its length.
    pub fn from_msg(run_id: &str, msg: &TelemetryMsg) -> Result<Self, MonitorError> {
        if msg.format_version != FORMAT_VERSION {
            return Err(MonitorError::FormatVersion {
                run: run_id.to_string(),
                got: msg.format_version,
                want: FORMAT_VERSION,
            });
        }
        // `len` is a field in shared memory: slicing with a bad one would panic.
        let len = Vector::len(&msg.entries);
        if len > MAX_VEHICLES {
            return Err(MonitorError::Corrupt {
                run: run_id.to_string(),
                detail: format!("{len} vehicles in one sample, at most {MAX_VEHICLES}"),
            });
        }
        Ok(Self {
            tick: msg.tick,
            finished: msg.finished != 0,
            time_s: (msg.tick as f64 + 1.0) * msg.ts,
            packets: [msg.packets_scheduled, msg.packets_delivered],
            vehicles: msg.entries.iter().map(VehicleRow::from_entry).collect(),
        })
    }

    /// The smallest follower gap of the tick and its follower, `None` without followers.
    pub fn smallest_gap(&self) -> Option<(f64, u32)> {
        self.vehicles
            .iter()
            .filter_map(|r| r.gap.map(|g| (g, r.id)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }
}

/// Passes each tick at most once and only in increasing order: a monitor that falls
/// behind skips ticks (the subscriber's buffer overflows), and one that sees a tick again
/// (the history sample after attaching, a repeated final sample) drops it.
#[derive(Debug, Default)]
pub(crate) struct TickFilter {
    last: Option<u64>,
}

impl TickFilter {
    /// Whether `tick` is newer than every tick passed so far; if so it is now the newest.
    pub fn accept(&mut self, tick: u64) -> bool {
        if self.last.is_some_and(|last| tick <= last) {
            return false;
        }
        self.last = Some(tick);
        true
    }

    /// The newest tick passed, if any.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use iceoryx2_bb_container::vector::StaticVec;

    /// A wire entry of `vehicle` with recognisable values.
    pub fn entry(vehicle: u32) -> TelemetryEntry {
        let x = f64::from(vehicle);
        TelemetryEntry {
            gap: 10.0 + x,
            v: 20.0 + x,
            a: 0.5,
            u: -0.25,
            packet_age: 1,
            packets_lost: u64::from(vehicle),
            solve_time_us: 210.0,
            vehicle,
            mode: 0,
            has_gap: u8::from(vehicle > 0),
            has_packet_age: u8::from(vehicle > 0),
            watchdog: 0,
            shield: 0,
        }
    }

    /// A sample of `n` vehicles at `tick`.
    pub fn msg(tick: u64, n: u32) -> TelemetryMsg {
        let entries: Vec<_> = (0..n).map(entry).collect();
        TelemetryMsg {
            format_version: FORMAT_VERSION,
            finished: 0,
            tick,
            ts: 0.1,
            packets_scheduled: 4 * tick,
            packets_delivered: 3 * tick,
            entries: StaticVec::try_from(&entries[..]).expect("at most MAX_VEHICLES vehicles"),
        }
    }

    #[test]
    fn ticks_pass_once_and_in_increasing_order() {
        let mut filter = TickFilter::default();
        let fed = [3, 3, 4, 2, 4, 7, 5, 7, 8];
        let passed: Vec<u64> = fed.into_iter().filter(|&t| filter.accept(t)).collect();
        assert_eq!(passed, [3, 4, 7, 8]);
        assert_eq!(filter.last(), Some(8));
    }

    #[test]
    fn tick_zero_passes_first() {
        let mut filter = TickFilter::default();
        assert!(filter.accept(0));
        assert!(!filter.accept(0));
        assert!(filter.accept(1));
    }

    #[test]
    fn leader_has_neither_gap_nor_packet_age_whatever_its_flags() {
        let mut leader = entry(0);
        leader.has_gap = 1;
        leader.has_packet_age = 1;
        let row = VehicleRow::from_entry(&leader);
        assert_eq!((row.gap, row.packet_age), (None, None));
        let follower = VehicleRow::from_entry(&entry(2));
        assert_eq!((follower.gap, follower.packet_age), (Some(12.0), Some(1)));
        let mut fresh = entry(3);
        fresh.has_packet_age = 0;
        assert_eq!(VehicleRow::from_entry(&fresh).packet_age, None);
    }

    #[test]
    fn samples_of_another_format_version_are_refused() {
        let mut m = msg(1, 2);
        assert_eq!(Snapshot::from_msg("r", &m).unwrap().vehicles.len(), 2);
        m.format_version = FORMAT_VERSION + 1;
        assert!(matches!(
            Snapshot::from_msg("r", &m),
            Err(MonitorError::FormatVersion { .. })
        ));
    }
}
