//! Staying alive only as long as the run: the orphan guard and the clock watch.
//!
//! An agent must never outlive its run. Three independent signs end it: the kernel's
//! parent-death signal (`platoon_wire::process::die_with_parent`, set at start: if the
//! launcher dies, even by SIGKILL, the agent gets SIGTERM and shuts down in order,
//! removing its shared memory), a changed parent pid (the same, checked by polling, in
//! case the signal was missed), and the clock agent's process gone (watched through a
//! pidfd: one `poll(2)`, where a look at iceoryx2's node registry reads a file per node
//! of the machine, which every vehicle doing it ten times a second made quadratic in
//! the platoon).

use std::sync::atomic::{AtomicBool, Ordering};

use platoon_wire::process::ProcessWatch;

/// The parent pid at start, to notice re-parenting.
pub fn parent_pid() -> u32 {
    std::os::unix::process::parent_id()
}

/// Whether the parent this process started with is gone.
pub fn orphaned(original_parent: u32) -> bool {
    std::os::unix::process::parent_id() != original_parent
}

/// Whether termination was requested.
pub fn terminating(flag: &AtomicBool) -> bool {
    flag.load(Ordering::Relaxed)
}

/// A watch on the clock agent's process `pid`, if it exists and is a sibling of this
/// process (both started by `parent`, the launcher): a wrong pid is never watched.
pub fn watch_clock(pid: u32, parent: u32) -> Option<ProcessWatch> {
    let watch = ProcessWatch::open(pid)?;
    (watch.parent() == Some(parent)).then_some(watch)
}
