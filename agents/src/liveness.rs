//! Staying alive only as long as the run: the orphan guard and the clock watch.
//!
//! An agent must never outlive its run. Three independent signs end it: the kernel's
//! parent-death signal (`platoon_wire::process::die_with_parent`, set at start: if the launcher dies, even by SIGKILL, the agent gets
//! SIGTERM and shuts down in order, removing its shared memory), a changed parent pid (the same, checked by polling, in case the signal was
//! missed), and the clock agent's iceoryx2 node no longer alive.

use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2::node::{Node, NodeState, NodeView};
use iceoryx2::prelude::*;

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
