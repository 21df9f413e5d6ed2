//! Helpers for the end-to-end tests that start real platoons.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Platoons run one at a time: two cores are not shared by two platoons, and the file
/// counts a test makes are its own.
static PLATOONS: Mutex<()> = Mutex::new(());

/// Takes the platoon lock (a failed test's poison does not stop the others).
pub fn one_platoon_at_a_time() -> MutexGuard<'static, ()> {
    PLATOONS.lock().unwrap_or_else(|p| p.into_inner())
}

pub fn config(name: &str) -> String {
    format!("{}/configs/paper/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

pub fn platoon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
}

/// A launched `platoon run` whose stdout is read line by line.
pub struct Launched {
    pub child: Child,
    pub lines: BufReader<ChildStdout>,
    pub run_id: String,
}

/// Starts `platoon run` and reads its first line, which names the run.
pub fn launch(config: &str, out: &Path, extra: &[&str]) -> Launched {
    let mut child = platoon()
        .args(["run", config, "--json", "--out"])
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    lines.read_line(&mut first).unwrap();
    let run_id = first
        .split_whitespace()
        .nth(3)
        .map(|s| s.trim_end_matches(',').to_string())
        .unwrap_or_else(|| panic!("no run id in {first:?}"));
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

/// (pid, parent pid, command line) of every process whose command line mentions `needle`.
pub fn processes_with(needle: &str) -> Vec<(u32, u32, String)> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return found;
    };
    for entry in entries.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(raw) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let cmdline = String::from_utf8_lossy(&raw).replace('\0', " ");
        if !cmdline.contains(needle) {
            continue;
        }
        let ppid = std::fs::read_to_string(entry.path().join("stat"))
            .ok()
            .and_then(|s| {
                s.rsplit_once(')').map(|(_, r)| {
                    r.split_whitespace()
                        .nth(1)
                        .unwrap_or("0")
                        .parse()
                        .unwrap_or(0)
                })
            })
            .unwrap_or(0);
        // Zombies have an empty cmdline and never match.
        found.push((pid, ppid, cmdline));
    }
    found
}

/// Files under /dev/shm and iceoryx2's root folder whose name or content carries `needle`.
pub fn files_with(needle: &str) -> Vec<PathBuf> {
    fn walk(dir: &Path, needle: &str, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let Ok(kind) = entry.file_type() else {
                continue;
            };
            if path.to_string_lossy().contains(needle) {
                out.push(path.clone());
                continue;
            }
            if kind.is_dir() {
                walk(&path, needle, out);
            } else if kind.is_file() {
                if let Ok(bytes) = std::fs::read(&path) {
                    if bytes.windows(needle.len()).any(|w| w == needle.as_bytes()) {
                        out.push(path);
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(Path::new("/dev/shm"), needle, &mut out);
    walk(Path::new(platoon_wire::names::IOX_ROOT), needle, &mut out);
    out
}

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
