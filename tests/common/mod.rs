//! Helpers for the end-to-end tests that start real platoons.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serde_json::Value;

pub mod certs;
pub mod sizes;

/// Platoons run one at a time: two cores are not shared by two platoons, and the file
/// counts a test makes are its own.
static PLATOONS: Mutex<()> = Mutex::new(());

/// Takes the platoon lock (a failed test's poison does not stop the others).
pub fn one_platoon_at_a_time() -> MutexGuard<'static, ()> {
    PLATOONS
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

pub fn config(name: &str) -> String {
    format!("{}/configs/paper/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

pub fn platoon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
}

/// Runs `platoon ARGS` to the end: (exit code, stdout, stderr).
pub fn platoon_output(args: &[&str]) -> (i32, String, String) {
    let out = platoon().args(args).output().unwrap();
    (
        out.status.code().expect("exited, not killed by a signal"),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A launched `platoon run` whose stdout is read line by line.
pub struct Launched {
    pub child: Child,
    pub lines: BufReader<ChildStdout>,
    pub run_id: String,
}

/// Starts `platoon run` and reads its first line on stderr, which names the run (the
/// rest of its stderr is passed on to the test's).
pub fn launch(config: &str, out: &Path, extra: &[&str]) -> Launched {
    let mut child = platoon()
        .args(["run", config, "--json", "--out"])
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = BufReader::new(child.stdout.take().unwrap());
    let mut errors = BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    errors.read_line(&mut first).unwrap();
    let run_id = platoon_broker::launcher::run_id_of_banner(&first)
        .unwrap_or_else(|| panic!("no run id in {first:?}"));
    std::thread::spawn(move || {
        errors
            .lines()
            .map_while(Result::ok)
            .for_each(|l| eprintln!("{l}"));
    });
    Launched {
        child,
        lines,
        run_id,
    }
}

impl Launched {
    /// Waits for the launcher; returns its exit code and the summary (last stdout line).
    pub fn finish(mut self) -> (i32, Value) {
        let mut rest = String::new();
        let mut last = String::new();
        while {
            rest.clear();
            self.lines.read_line(&mut rest).unwrap() > 0
        } {
            if !rest.trim().is_empty() {
                last = rest.clone();
            }
        }
        let status = self.child.wait().unwrap();
        let summary = serde_json::from_str(last.trim()).unwrap_or(Value::Null);
        (status.code().unwrap_or(-1), summary)
    }
}

/// A test that fails before [`Launched::finish`] stops its run with SIGTERM (the launcher
/// then stops its vehicles and removes its files), so that the run does not outlive the
/// test, waiting up to its start timeout for vehicles nobody starts.
impl Drop for Launched {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            // SAFETY: kill(2) on the pid of a child this test has not reaped.
            unsafe {
                libc::kill(self.child.id() as i32, libc::SIGTERM);
            }
            let _ = self.child.wait();
        }
    }
}

/// The summary of `platoon sim` with the same arguments.
pub fn sim(config: &str, out: &Path, extra: &[&str]) -> Value {
    let output = platoon()
        .args(["sim", config, "--json", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    serde_json::from_str(stdout.lines().last().unwrap()).unwrap()
}

#[allow(unused_imports)]
pub use platoon_broker::leftovers::{files_with, processes_with};

/// Polls `condition` every 20 ms until it holds or `timeout` passes.
pub fn eventually(timeout: Duration, mut condition: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if condition() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    condition()
}
