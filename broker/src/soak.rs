//! `platoon soak`: a real-time platoon under random vehicle kills, watched from outside.
//!
//! The soak runs `platoon run --realtime` as a child and supervises it like an operator
//! would: every `--kill-every` seconds (jittered by up to half of it, from the seed) it
//! SIGKILLs one random vehicle process of the run, samples the resident memory of every
//! process of the run, and counts the run's files in shared memory while it runs and
//! after it ends. It passes when nobody collided and every kill was followed by a
//! restart.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde::Serialize;
use serde_json::Value;

use platoon_shared::corpus::Rng;

use crate::leftovers::{files_with, processes_with, rss_kib};

/// How to soak.
#[derive(Clone, Debug)]
pub struct SoakOptions {
    /// Scenario config.
    pub config: PathBuf,
    /// Wall-clock duration (s).
    pub duration: f64,
    /// Mean time between kills (s).
    pub kill_every: f64,
    /// Seed of the kill schedule and of the channel.
    pub seed: u64,
    /// Run log path.
    pub out: PathBuf,
    /// Show a progress bar.
    pub progress: bool,
}

/// Peak and final resident memory of one kind of process (KiB).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Rss {
    /// Largest sample over the run.
    pub peak: u64,
    /// Largest process of the kind at the last sample.
    #[serde(rename = "final")]
    pub final_: u64,
    /// Largest process of the kind once warmed up (a fifth into the run).
    pub warm: u64,
}

/// The soak's findings (merged into the run summary).
#[derive(Clone, Debug, Serialize)]
pub struct SoakReport {
    /// Vehicle processes killed.
    pub kills: u64,
    /// Resident memory per process kind.
    pub rss_kib: BTreeMap<String, Rss>,
    /// Entries carrying the run id in /dev/shm and iceoryx2's root, while running.
    pub shm_files_before: usize,
    /// The same after the run.
    pub shm_files_after: usize,
    /// Memory stayed bounded: final <= 1.2 x warm + 5 MiB for every kind.
    pub rss_bounded: bool,
}

fn kind_of(cmdline: &str) -> &'static str {
    if cmdline.contains("--vehicle-id") {
        "vehicle"
    } else if cmdline.contains(" clock ") {
        "clock"
    } else {
        "launcher"
    }
}

/// Why a soak could not be carried out.
#[derive(Debug, thiserror::Error)]
pub enum SoakError {
    /// The run could not be started.
    #[error(transparent)]
    Launch(#[from] crate::launcher::LaunchError),
    /// The run's own output could not be read.
    #[error("the run's output: {0}")]
    Output(#[from] std::io::Error),
    /// The findings could not be turned into JSON.
    #[error("the soak's findings: {0}")]
    Json(#[from] serde_json::Error),
    /// The run did not say which run it is.
    #[error("the run did not name itself (first line {0:?})")]
    NoRunId(String),
}

/// Runs the soak; returns (run summary merged with the report, exit code).
pub fn soak(options: &SoakOptions) -> Result<(Value, i32), SoakError> {
    let started_run = start_run(options)?;
    let mut child = started_run.child;
    let run_id = started_run.run_id;
    tracing::info!("run {run_id}, log {}", options.out.display());
    let mut watch = Watch::new(options, child.id());
    let bar = crate::sim::progress_bar(options.progress, (options.duration * 10.0) as u64);
    let started = Instant::now();
    while child.try_wait().ok().flatten().is_none() {
        let elapsed = started.elapsed().as_secs_f64();
        let procs = processes_with(&run_id);
        // Once the clock agent is gone the run is over; what the launcher does then
        // (reading the whole log for the summary) is not the run's memory.
        if watch.attached && !procs.iter().any(|(_, _, c)| kind_of(c) == "clock") {
            std::thread::sleep(Duration::from_millis(50));
            continue;
        }
        watch.sample_memory(&procs, elapsed);
        // Agents have attached once the first tick is logged; kills start only then.
        if !watch.attached && crate::launcher::log_ticks(&options.out) > 0 {
            watch.attached = true;
            watch.shm_files_before = files_with(&run_id).len();
        }
        if watch.attached && elapsed >= watch.next_kill && elapsed < options.duration - 1.0 {
            watch.kill_one(&procs, elapsed);
        }
        if let Some(bar) = &bar {
            bar.set_position((elapsed * 10.0) as u64);
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let status = child.wait()?;
    let last = started_run
        .last_line
        .join()
        .ok()
        .flatten()
        .unwrap_or_default();
    let summary: Value = serde_json::from_str(&last).unwrap_or(Value::Null);
    let report = watch.report(files_with(&run_id).len());
    let restarts = summary["agent_restarts"].as_u64().unwrap_or(0);
    let collisions = summary["collisions"].as_array().map_or(0, Vec::len);
    let ok = status.success() && collisions == 0 && restarts == report.kills && !summary.is_null();
    Ok((merged(summary, &report)?, if ok { 0 } else { 1 }))
}

/// The run under soak, started.
struct StartedRun {
    child: Child,
    run_id: String,
    /// The last non-empty line of the run's stdout (its JSON summary), once it ends.
    last_line: std::thread::JoinHandle<Option<String>>,
}

/// Starts `platoon run --realtime --json` and learns its run id from its first line on
/// stderr (the rest of its stderr goes on to the soak's).
fn start_run(options: &SoakOptions) -> Result<StartedRun, SoakError> {
    let exe = crate::launcher::own_executable()?;
    let mut command = Command::new(&exe);
    command
        .arg("run")
        .arg(&options.config)
        .args([
            "--realtime",
            "--json",
            "--duration",
            &options.duration.to_string(),
        ])
        .args(["--seed", &options.seed.to_string(), "--out"])
        .arg(&options.out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // The run must not outlive its soak: SIGTERM to the launcher if the soak dies.
    // SAFETY: the hook runs between fork and exec, where only async-signal-safe calls
    // are allowed; die_with_parent is one prctl(2) and allocates nothing.
    unsafe {
        command.pre_exec(|| {
            platoon_wire::process::die_with_parent();
            Ok(())
        });
    }
    let mut child = command
        .spawn()
        .map_err(|source| crate::launcher::LaunchError::Spawn {
            name: "the run".into(),
            exe: exe.clone(),
            source,
        })?;
    let (Some(stdout), Some(stderr)) = (child.stdout.take(), child.stderr.take()) else {
        return Err(SoakError::NoRunId(String::new()));
    };
    let mut errors = BufReader::new(stderr).lines();
    let first = errors.next().transpose()?.unwrap_or_default();
    let Some(run_id) = crate::launcher::run_id_of_banner(&first) else {
        return Err(SoakError::NoRunId(first));
    };
    std::thread::spawn(move || errors.map_while(Result::ok).for_each(|l| eprintln!("{l}")));
    let last_line = std::thread::spawn(move || {
        BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
            .filter(|l| !l.trim().is_empty())
            .last()
    });
    Ok(StartedRun {
        child,
        run_id,
        last_line,
    })
}

/// What the soak sees of the run while it runs.
struct Watch {
    launcher: u32,
    kill_every: f64,
    warm_at: f64,
    rng: Rng,
    next_kill: f64,
    kills: u64,
    attached: bool,
    shm_files_before: usize,
    rss: BTreeMap<String, Rss>,
}

impl Watch {
    fn new(options: &SoakOptions, launcher: u32) -> Self {
        let mut watch = Self {
            launcher,
            kill_every: options.kill_every,
            warm_at: options.duration / 5.0,
            rng: Rng(options.seed ^ 0x5A5A_5A5A),
            next_kill: 0.0,
            kills: 0,
            attached: false,
            shm_files_before: 0,
            rss: BTreeMap::new(),
        };
        watch.next_kill = watch.jittered();
        watch
    }

    /// The next gap between kills: kill_every, jittered by up to half of it.
    fn jittered(&mut self) -> f64 {
        self.kill_every * (0.5 + self.rng.uniform(0.0, 1.0))
    }

    /// One sample of the resident memory of every kind of process of the run.
    fn sample_memory(&mut self, procs: &[(u32, u32, String)], elapsed: f64) {
        let mut now_by_kind: BTreeMap<&str, u64> = BTreeMap::new();
        for (pid, _, cmdline) in procs {
            let kind = if *pid == self.launcher {
                "launcher"
            } else {
                kind_of(cmdline)
            };
            let slot = now_by_kind.entry(kind).or_default();
            *slot = (*slot).max(rss_kib(*pid).unwrap_or(0));
        }
        if let Some(kib) = rss_kib(self.launcher) {
            let slot = now_by_kind.entry("launcher").or_default();
            *slot = (*slot).max(kib);
        }
        for (kind, kib) in now_by_kind {
            let entry = self.rss.entry(kind.to_string()).or_default();
            entry.peak = entry.peak.max(kib);
            entry.final_ = kib;
            if elapsed <= self.warm_at || entry.warm == 0 {
                entry.warm = kib;
            }
        }
    }

    /// SIGKILLs one random vehicle process and schedules the next kill.
    fn kill_one(&mut self, procs: &[(u32, u32, String)], elapsed: f64) {
        let vehicles: Vec<u32> = procs
            .iter()
            .filter(|(_, _, c)| c.contains("--vehicle-id"))
            .map(|(pid, _, _)| *pid)
            .collect();
        if !vehicles.is_empty() {
            let victim = vehicles[(self.rng.next_u64() % vehicles.len() as u64) as usize];
            // SAFETY: kill(2) on a vehicle process of the run under test.
            unsafe {
                libc::kill(victim as i32, libc::SIGKILL);
            }
            self.kills += 1;
        }
        self.next_kill = elapsed + self.jittered();
    }

    /// The findings, with the run's files counted after it ended.
    fn report(self, shm_files_after: usize) -> SoakReport {
        let rss_bounded = self
            .rss
            .values()
            .all(|r| r.final_ as f64 <= 1.2 * r.warm as f64 + 5.0 * 1024.0);
        SoakReport {
            kills: self.kills,
            rss_kib: self.rss,
            shm_files_before: self.shm_files_before,
            shm_files_after,
            rss_bounded,
        }
    }
}

/// The run summary with the soak's findings added.
fn merged(mut summary: Value, report: &SoakReport) -> Result<Value, SoakError> {
    let findings = serde_json::to_value(report)?;
    match (&mut summary, findings) {
        (Value::Object(map), Value::Object(findings)) => map.extend(findings),
        (_, findings) => summary = findings,
    }
    Ok(summary)
}

/// Where the soak writes its log when not told.
pub fn default_log(config: &Path, seed: u64) -> PathBuf {
    let stem = config
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("soak");
    PathBuf::from("runs").join(format!("soak-{stem}-{seed}.log"))
}

/// The soak's findings for a person: one verdict line, memory, files, the run.
pub fn human_summary(summary: &Value) -> String {
    let int = |key: &str| summary[key].as_u64().unwrap_or(0);
    let kills = int("kills");
    let restarts = int("agent_restarts");
    let collisions = summary["collisions"].as_array().map_or(0, Vec::len);
    let verdict = if collisions == 0 && restarts == kills {
        "pass"
    } else {
        "FAIL"
    };
    let mut out = format!(
        "soak {verdict}: {} ticks, {kills} kills, {restarts} restarts, {collisions} collisions, {} deadline misses\n",
        int("ticks"),
        int("deadline_misses"),
    );
    let memory: Vec<String> = summary["rss_kib"]
        .as_object()
        .into_iter()
        .flatten()
        .map(|(kind, r)| {
            format!(
                "{kind} peak {} final {}",
                r["peak"].as_u64().unwrap_or(0),
                r["final"].as_u64().unwrap_or(0)
            )
        })
        .collect();
    let bounded = if summary["rss_bounded"].as_bool() == Some(true) {
        "bounded"
    } else {
        "NOT bounded"
    };
    out.push_str(&format!(
        "memory [KiB]: {} ({bounded})\n",
        memory.join(", ")
    ));
    out.push_str(&format!(
        "shared-memory files of the run: {} while running, {} after\n",
        int("shm_files_before"),
        int("shm_files_after")
    ));
    out.push_str(&format!(
        "digest {}  log {}\n",
        summary["trajectory_digest"].as_str().unwrap_or("-"),
        summary["log"].as_str().unwrap_or("-")
    ));
    out
}
