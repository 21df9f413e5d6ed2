//! Barrier overhead per tick with trivial controllers: `platoon run --trivial-controllers`
//! in lockstep, vehicles answering at once; the clock agent reports the time from
//! publishing a tick to holding every command, per tick.
//!
//! `cargo bench --bench barrier` (10 and 50 vehicles, 2000 ticks each).

use std::process::Command;

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/configs/paper/case3-dh-dhsmpc.toml"
    ))
    .unwrap();
    for vehicles in [10, 50] {
        let config = dir.path().join(format!("v{vehicles}.toml"));
        let text = base.replace("vehicles = 10", &format!("vehicles = {vehicles}"));
        std::fs::write(&config, text).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_platoon"))
            .arg("run")
            .arg(&config)
            .args(["--trivial-controllers", "--duration", "200", "--out"])
            .arg(dir.path().join("b.log"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        let line = stderr
            .lines()
            .find(|l| l.starts_with("barrier_us"))
            .unwrap_or("no barrier line");
        println!("{vehicles:>3} vehicles: {line}");
    }
}
