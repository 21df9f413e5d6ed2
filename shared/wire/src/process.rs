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

/// File descriptors the clock agent of a run of `vehicles` vehicles may hold: about 15
/// per vehicle (the ports on its own services, its command publisher's segment and
/// connection, its listener's socket), measured 3 868 at 256 vehicles, with room to
/// spare, and a base for the log, the run's shared services and monitors.
pub fn open_files_needed(vehicles: usize) -> u64 {
    (vehicles as u64).saturating_mul(20).saturating_add(512)
}

/// The open-files limit could not be raised to what a run needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "a run of {vehicles} vehicles needs about {needed} open files, this process may open \
     {hard} at most (raise the hard limit: `ulimit -Hn`)"
)]
pub struct OpenFilesLimit {
    /// The run's vehicles.
    pub vehicles: usize,
    /// Descriptors needed.
    pub needed: u64,
    /// The hard limit.
    pub hard: u64,
}

/// This process's limit on open files (`rlim_cur` soft, `rlim_max` hard), if the system
/// tells.
pub fn open_files_limit() -> Option<libc::rlimit> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit(2) writes one rlimit struct we own.
    let status = unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) };
    (status == 0).then_some(limit)
}

/// Raises this process's soft limit on open files (inherited by the processes it starts)
/// to what a run of `vehicles` vehicles needs, within the hard limit. Many systems keep
/// the soft limit at 1 024, less than the clock agent of a 64-vehicle run holds.
pub fn raise_open_files_limit(vehicles: usize) -> Result<(), OpenFilesLimit> {
    let needed = open_files_needed(vehicles);
    let Some(mut limit) = open_files_limit() else {
        return Ok(());
    };
    let fail = OpenFilesLimit {
        vehicles,
        needed,
        hard: limit.rlim_max,
    };
    if limit.rlim_cur >= needed {
        return Ok(());
    }
    if limit.rlim_max < needed {
        return Err(fail);
    }
    limit.rlim_cur = needed;
    // SAFETY: setrlimit(2) reads one rlimit struct we own; a soft limit within the hard
    // one is always allowed.
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &limit) } != 0 {
        return Err(fail);
    }
    Ok(())
}

/// A handle on another process of the run, through a Linux pidfd: whether it has exited
/// is one `poll(2)` (no listing of iceoryx2's node registry, which costs a file read per
/// node and, done by every vehicle, grew with the square of the platoon), and a signal
/// sent through it can never reach a process that reused the pid.
#[derive(Debug)]
pub struct ProcessWatch {
    pidfd: std::os::fd::OwnedFd,
    pid: u32,
}

impl ProcessWatch {
    /// A watch on process `pid`; `None` if there is no such process (or pidfds are not
    /// available: Linux before 5.3).
    pub fn open(pid: u32) -> Option<Self> {
        use std::os::fd::FromRawFd;
        let raw_pid = libc::pid_t::try_from(pid).ok().filter(|&p| p > 0)?;
        // SAFETY: pidfd_open(2) takes a pid and flags and returns a new descriptor or -1.
        let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, raw_pid, 0) };
        let fd = i32::try_from(fd).ok().filter(|&fd| fd >= 0)?;
        // SAFETY: `fd` was just returned by pidfd_open and is owned by nothing else.
        let pidfd = unsafe { std::os::fd::OwnedFd::from_raw_fd(fd) };
        Some(Self { pidfd, pid })
    }

    /// The process id watched.
    pub fn pid(&self) -> u32 {
        self.pid
    }

    /// Whether the process has exited (a zombie counts as exited).
    pub fn exited(&self) -> bool {
        use std::os::fd::AsRawFd;
        let mut poll = libc::pollfd {
            fd: self.pidfd.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd, timeout 0: poll(2) returns at once.
        let ready = unsafe { libc::poll(&mut poll, 1, 0) };
        ready > 0 && poll.revents & (libc::POLLIN | libc::POLLHUP | libc::POLLERR) != 0
    }

    /// Sends SIGKILL to the process (a no-op once it has exited).
    pub fn kill(&self) {
        use std::os::fd::AsRawFd;
        // SAFETY: pidfd_send_signal(2) with our pidfd, a signal number, no siginfo.
        unsafe {
            libc::syscall(
                libc::SYS_pidfd_send_signal,
                self.pidfd.as_raw_fd(),
                libc::SIGKILL,
                std::ptr::null::<libc::siginfo_t>(),
                0,
            );
        }
    }

    /// The parent process id of the watched process (from `/proc`), while it exists.
    pub fn parent(&self) -> Option<u32> {
        let stat = std::fs::read_to_string(format!("/proc/{}/stat", self.pid)).ok()?;
        // The command name (in parentheses) may hold spaces; the fields after it do not.
        let (_, rest) = stat.rsplit_once(')')?;
        rest.split_whitespace().nth(1)?.parse().ok()
    }
}

#[cfg(test)]
mod tests {
    use super::{open_files_limit, open_files_needed, raise_open_files_limit, ProcessWatch};

    fn soft_limit() -> u64 {
        open_files_limit().expect("getrlimit").rlim_cur
    }

    #[test]
    fn the_open_files_limit_is_raised_to_what_the_run_needs_or_refused() {
        match raise_open_files_limit(64) {
            Ok(()) => assert!(soft_limit() >= open_files_needed(64)),
            Err(e) => assert!(e.hard < open_files_needed(64), "{e}"),
        }
        let e = raise_open_files_limit(usize::MAX / 64).unwrap_err();
        assert!(e.to_string().contains("ulimit -Hn"), "{e}");
    }

    #[test]
    fn a_watch_sees_its_child_exit_and_knows_its_parent() {
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let watch = ProcessWatch::open(child.id()).expect("pidfd");
        assert!(!watch.exited());
        assert_eq!(watch.parent(), Some(std::process::id()));
        watch.kill();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while !watch.exited() {
            assert!(std::time::Instant::now() < deadline, "never exited");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        // Exited but not yet reaped: still reported exited, and the kill is harmless.
        watch.kill();
        assert!(!child.wait().unwrap().success());
        assert!(ProcessWatch::open(0).is_none());
        assert!(ProcessWatch::open(u32::MAX).is_none());
    }
}
