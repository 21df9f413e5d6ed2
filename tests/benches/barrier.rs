//! Barrier overhead per tick with trivial controllers: `platoon run --trivial-controllers`
//! in lockstep, vehicles answering at once; the clock agent reports the time from
//! publishing a tick to holding every command, per tick, and the time until every
//! vehicle had attached. Beside it: the shared memory the run holds (used blocks of
//! /dev/shm during the run, less before it) and its wall time from launch to exit.
//!
//! `cargo bench --bench barrier` (10, 64 and 256 vehicles, 2000 ticks each);
//! `cargo bench --bench barrier -- 10 50` for other sizes.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[path = "../common/sizes.rs"]
mod sizes;

/// Bytes in use on /dev/shm (tmpfs: the run's segments and its iceoryx2 folder).
fn shm_used() -> u64 {
    let path = std::ffi::CString::new("/dev/shm").unwrap();
    // SAFETY: statvfs is plain old data: all zeroes is a valid value.
    let mut stat: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: statvfs(3) fills one struct we own from a valid C string.
    if unsafe { libc::statvfs(path.as_ptr(), &mut stat) } != 0 {
        return 0;
    }
    (stat.f_blocks - stat.f_bfree) * stat.f_frsize
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![10, 64, 256]
    } else {
        sizes
    };
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/paper/case3-dh-dhsmpc.toml"
    ))
    .unwrap();
    for vehicles in sizes {
        let config = dir.path().join(format!("v{vehicles}.toml"));
        std::fs::write(&config, sizes::with_vehicles(&base, vehicles)).unwrap();
        let before = shm_used();
        let started = Instant::now();
        let mut child = Command::new(env!("CARGO_BIN_EXE_platoon"))
            .arg("run")
            .arg(&config)
            .args(["--trivial-controllers", "--duration", "200", "--out"])
            .arg(dir.path().join("b.log"))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut peak = 0;
        while child.try_wait().unwrap().is_none() {
            peak = peak.max(shm_used().saturating_sub(before));
            std::thread::sleep(Duration::from_millis(100));
        }
        let wall = started.elapsed().as_secs_f64();
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let line = stderr
            .lines()
            .find(|l| l.starts_with("barrier_us"))
            .unwrap_or("no barrier line");
        println!(
            "{vehicles:>3} vehicles: {line} shm_peak_mib {:.1} wall_s {wall:.2}",
            peak as f64 / (1024.0 * 1024.0)
        );
    }
}
