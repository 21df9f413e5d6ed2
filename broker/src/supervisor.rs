//! Processes of a run on one host: started in their own process group, restarted
//! under the restart policy, stopped in order. The launcher supervises the clock agent
//! and this host's vehicles with it; `platoon join` its own vehicles on another host.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use crate::launcher::{LaunchError, LOG_LEVEL_VAR};

/// A child process of the run.
pub(crate) struct Agent {
    pub(crate) name: String,
    pub(crate) child: Child,
    pub(crate) status: Option<ExitStatus>,
}

impl Agent {
    pub(crate) fn spawn(name: String, exe: &Path, args: &[String]) -> Result<Self, LaunchError> {
        let level = tracing::level_filters::LevelFilter::current().to_string();
        let spawned = Command::new(exe)
            .args(args)
            .env(LOG_LEVEL_VAR, level)
            .stdin(Stdio::null())
            .process_group(0)
            .spawn();
        let child = spawned.map_err(|source| LaunchError::Spawn {
            name: name.clone(),
            exe: exe.to_path_buf(),
            source,
        })?;
        Ok(Self {
            name,
            child,
            status: None,
        })
    }

    pub(crate) fn poll(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            self.status = self.child.try_wait().ok().flatten();
        }
        self.status
    }

    pub(crate) fn signal(&self, signal: i32) {
        if self.status.is_none() {
            // SAFETY: kill(2) on our own child's pid; no memory is touched.
            unsafe {
                libc::kill(self.child.id() as i32, signal);
            }
        }
    }
}

/// Waits until every agent in `agents` has exited or `timeout` passes.
pub(crate) fn wait_all(agents: &mut [Agent], timeout: Duration) -> bool {
    let deadline = Instant::now() + timeout;
    loop {
        if agents.iter_mut().all(|a| a.poll().is_some()) {
            return true;
        }
        if Instant::now() >= deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// How long a process of the run is given to end after SIGTERM before SIGKILL.
pub(crate) const STOP_GRACE: Duration = Duration::from_secs(2);

/// Stops what is still running: `grace` to end by itself (vehicles end when the clock
/// agent's shutdown tick reaches them), then SIGTERM, [`STOP_GRACE`], SIGKILL.
pub(crate) fn stop(agents: &mut [Agent], grace: Duration) {
    if wait_all(agents, grace) {
        return;
    }
    agents.iter().for_each(|a| a.signal(libc::SIGTERM));
    if wait_all(agents, STOP_GRACE) {
        return;
    }
    agents.iter().for_each(|a| a.signal(libc::SIGKILL));
    wait_all(agents, Duration::from_secs(5));
}

/// The restart policy: at most `max_restarts` restarts of one vehicle within a sliding
/// `window`, each after `backoff`. A crash loop ends; a vehicle that fails now and then
/// is restarted every time.
pub(crate) struct Restarts {
    backoff: Duration,
    window: Duration,
    max_restarts: u32,
    /// Restarts so far, per vehicle (the next incarnation's number).
    pub(crate) count: Vec<u32>,
    /// When each vehicle was last restarted, within the window.
    recent: Vec<Vec<Instant>>,
    /// Restarts waiting for their backoff: (vehicle, when).
    pending: Vec<(usize, Instant)>,
}

impl Restarts {
    pub(crate) fn new(runtime: &platoon_shared::config::RuntimeConfig, vehicles: usize) -> Self {
        let seconds = |s: f64| Duration::try_from_secs_f64(s).unwrap_or(Duration::MAX);
        Self {
            backoff: seconds(runtime.restart_backoff),
            window: seconds(runtime.restart_window),
            max_restarts: runtime.max_restarts,
            count: vec![0; vehicles],
            recent: vec![Vec::new(); vehicles],
            pending: Vec::new(),
        }
    }

    /// Vehicle `i` failed: schedules its restart, or says why there is none.
    pub(crate) fn failed(
        &mut self,
        i: usize,
        agent: &Agent,
        status: ExitStatus,
    ) -> Option<LaunchError> {
        let now = Instant::now();
        let window = self.window;
        self.recent[i].retain(|at| now.duration_since(*at) < window);
        if (self.recent[i].len() as u32) < self.max_restarts {
            self.recent[i].push(now);
            tracing::warn!("{} exited with {status}; restarting", agent.name);
            self.pending
                .push((i, now.checked_add(self.backoff).unwrap_or(now)));
            return None;
        }
        Some(LaunchError::GaveUp {
            name: agent.name.clone(),
            status,
            restarts: self.max_restarts,
            window: self.window.as_secs_f64(),
        })
    }

    /// The vehicles whose backoff is over, each with its new incarnation.
    pub(crate) fn due(&mut self) -> Vec<(usize, u64)> {
        let now = Instant::now();
        let (due, waiting): (Vec<_>, Vec<_>) = self.pending.iter().partition(|(_, at)| *at <= now);
        self.pending = waiting;
        due.into_iter()
            .map(|(i, _)| {
                self.count[i] += 1;
                (i, u64::from(self.count[i]))
            })
            .collect()
    }
}

/// Looks at every vehicle process (`agents[k]` runs vehicle `ids[k]`): one that failed
/// is handed to the restart policy when `restart` holds (not while the run is being
/// stopped). Returns the first vehicle that used up its restarts.
pub(crate) fn note_failures(
    restarts: &mut Restarts,
    (ids, agents): (&[usize], &mut [Agent]),
    restart: bool,
) -> Option<LaunchError> {
    let mut gave_up = None;
    for (&i, agent) in ids.iter().zip(agents.iter_mut()) {
        if agent.status.is_some() {
            continue;
        }
        // A clean exit is a vehicle that saw the end of the run.
        let Some(status) = agent.poll().filter(|s| !s.success()) else {
            continue;
        };
        if restart {
            if let Some(e) = restarts.failed(i, agent, status) {
                gave_up.get_or_insert(e);
            }
        }
    }
    gave_up
}

/// Starts every restart whose backoff is over, `spawn(vehicle, incarnation)` each, in
/// its vehicle's place of `agents`. Returns the vehicles restarted and the first that
/// could not be started.
pub(crate) fn start_due(
    restarts: &mut Restarts,
    (ids, agents): (&[usize], &mut [Agent]),
    mut spawn: impl FnMut(usize, u64) -> Result<Agent, LaunchError>,
) -> (Vec<usize>, Option<LaunchError>) {
    let (mut started, mut failed) = (Vec::new(), None);
    for (i, incarnation) in restarts.due() {
        let Some(k) = ids.iter().position(|&id| id == i) else {
            continue;
        };
        match spawn(i, incarnation) {
            Ok(agent) => {
                agents[k] = agent;
                started.push(i);
            }
            Err(e) => {
                failed.get_or_insert(e);
            }
        }
    }
    (started, failed)
}
