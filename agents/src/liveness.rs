//! Staying alive only as long as the run: the orphan guard and the clock watch.
//!
//! An agent must never outlive its run. Three independent signs end it: the kernel's
//! parent-death signal (set at start: if the launcher dies, even by SIGKILL, the agent gets
//! SIGTERM and shuts down in order, removing its shared memory), a changed parent pid (the same, checked by polling, in case the signal was
//! missed), and the clock agent's iceoryx2 node no longer alive.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;

/// Asks the kernel to send SIGTERM to this process when its parent dies (Linux); the
/// termination flag then ends the agent's loop in order.
pub fn die_with_parent() {
    // SAFETY: prctl(PR_SET_PDEATHSIG) takes a signal number and no pointers.
    unsafe {
        libc::prctl(
            libc::PR_SET_PDEATHSIG,
            libc::SIGTERM as libc::c_ulong,
            0,
            0,
            0,
        );
    }
}

/// The parent pid at start, to notice re-parenting.
pub fn parent_pid() -> u32 {
    std::os::unix::process::parent_id()
}

/// Whether the parent this process started with is gone.
pub fn orphaned(original_parent: u32) -> bool {
    std::os::unix::process::parent_id() != original_parent
}

/// A flag set by SIGTERM or SIGINT (iceoryx2's own handling is off in agents).
pub fn termination_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        // Registration only fails for forbidden signals; these two are allowed.
        let _ = signal_hook::flag::register(signal, Arc::clone(&flag));
    }
    flag
}

/// Whether termination was requested.
pub fn terminating(flag: &AtomicBool) -> bool {
    flag.load(Ordering::Relaxed)
}

/// Whether a live node named `name` exists (the clock agent of a run).
pub fn node_alive(config: &iceoryx2::config::Config, name: &str) -> bool {
    let mut alive = false;
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(view) = &state {
            if view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == name)
            {
                alive = true;
                return CallbackProgression::Stop;
            }
        }
        CallbackProgression::Continue
    });
    alive
}
