//! What a run leaves on the machine: its processes, its files, its memory.
//!
//! Used by `platoon soak` (and mirrored by the end-to-end tests) to check that nothing of
//! a run outlives it. iceoryx2 names its files by hash, so a file belongs to a run when
//! its name or its content carries the run id (static service configs hold the service
//! names, which hold the run id).

use std::path::{Path, PathBuf};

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
                s.rsplit_once(')')
                    .and_then(|(_, r)| r.split_whitespace().nth(1)?.parse().ok())
            })
            .unwrap_or(0);
        found.push((pid, ppid, cmdline));
    }
    found
}

/// Resident set size of `pid` in KiB.
pub fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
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
                out.push(path);
            } else if kind.is_dir() {
                walk(&path, needle, out);
            } else if kind.is_file() {
                if let Ok(bytes) = std::fs::read(&path) {
                    if bytes
                        .windows(needle.len().max(1))
                        .any(|w| w == needle.as_bytes())
                    {
                        out.push(path);
                    }
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(Path::new("/dev/shm"), needle, &mut out);
    walk(
        Path::new(&platoon_wire::names::iox_root()),
        needle,
        &mut out,
    );
    out
}
