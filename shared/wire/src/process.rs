//! How every process of a run lives and dies: the parent-death guard and the
//! termination flag, written once for the launcher, the clock agent, the vehicle agents
//! and the monitor.
//!
//! No process of a run may outlive the process that started it, and none may die in the
//! middle of writing: the kernel's parent-death signal turns the death of a parent (even
//! by SIGKILL) into a SIGTERM, and SIGTERM and SIGINT only raise a flag that the
//! process's loops check, so every exit goes through the orderly path.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Asks the kernel to send SIGTERM to this process when its parent dies (Linux).
///
/// Async-signal-safe (one system call, no allocation): usable in a `pre_exec` hook.
pub fn die_with_parent() {
    // SAFETY: prctl(PR_SET_PDEATHSIG) takes a signal number and no pointers; it touches
    // no memory of the process.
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

/// A flag raised by SIGTERM or SIGINT, which then no longer end the process by
/// themselves.
pub fn termination_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        // Registration fails only for forbidden signals; these two are allowed.
        let _ = signal_hook::flag::register(signal, Arc::clone(&flag));
    }
    flag
}
