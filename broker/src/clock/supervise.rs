//! What the clock agent knows of each vehicle process: up or down, which incarnation,
//! since when it is silent. (The vehicle's controller state is the tick's: see
//! `platoon_shared::tick`.)
//!
//! Death is seen through a pidfd on each vehicle process (a SIGKILLed process shows as
//! exited at once; one `poll(2)` per vehicle, where iceoryx2's node registry costs a
//! file read per node of the machine); silence is timed here. A dead vehicle is driven by
//! the actuator watchdog until its restarted process says READY with a newer
//! incarnation; it is then handed the state it would have had, and resumes.

use std::time::{Duration, Instant};

use platoon_shared::runlog::Event;
use platoon_shared::tick::Reply;
use platoon_wire::process::ProcessWatch;

/// One vehicle as the clock sees it (a vehicle that has not attached yet by default).
#[derive(Debug, Default)]
pub struct Slot {
    /// Incarnation of the process the clock listens to (0 = first start).
    pub incarnation: u64,
    /// Whether that process is believed alive and attached.
    pub up: bool,
    /// Since when it has been alive but silent.
    pub silent_since: Option<Instant>,
    /// Its process, when the pid it gave is a process of this run's launcher.
    pub process: Option<ProcessWatch>,
    /// A restarted process that said READY and waits for its hand-over.
    pub pending: Option<Pending>,
}

/// A restarted vehicle process that said READY.
#[derive(Debug)]
pub struct Pending {
    /// Its incarnation.
    pub incarnation: u64,
    /// The process id it gave.
    pub pid: u32,
}

/// A watch on the vehicle process `pid` claims to be, if it is a child of this clock
/// agent's launcher (the pid comes from a message: a wrong one is never watched, and
/// so never killed).
pub fn watch_vehicle(pid: u32) -> Option<ProcessWatch> {
    let watch = ProcessWatch::open(pid)?;
    (watch.parent() == Some(std::os::unix::process::parent_id())).then_some(watch)
}

/// Whether slot `slot`'s process is known to have exited.
pub fn exited(slot: &Slot) -> bool {
    slot.process.as_ref().is_some_and(ProcessWatch::exited)
}

/// Times the silence of every vehicle that is up; one silent for `hang_timeout` since
/// the start of its first unanswered tick is killed (the launcher restarts it).
pub fn watch_silence(
    slots: &mut [Slot],
    replies: &[Reply],
    tick_start: Instant,
    hang_timeout: Duration,
    events: &mut Vec<Event>,
) {
    for (i, (slot, reply)) in slots.iter_mut().zip(replies).enumerate() {
        if !matches!(reply, Reply::Missing) {
            slot.silent_since = None;
            continue;
        }
        if !slot.up {
            continue;
        }
        let since = *slot.silent_since.get_or_insert(tick_start);
        if Instant::now().duration_since(since) < hang_timeout {
            continue;
        }
        if let Some(process) = &slot.process {
            events.push(Event::Note {
                text: format!(
                    "vehicle {i} hung for {:.1} s: killed",
                    hang_timeout.as_secs_f64()
                ),
            });
            // The launcher restarts it.
            process.kill();
        }
        slot.up = false;
    }
}

/// How long a vehicle may stay alive and silent before it is killed.
pub fn hang_timeout(seconds: f64) -> Duration {
    Duration::from_secs_f64(seconds.max(0.0))
}
