//! What a link between hosts adds to a tick: the barrier (publishing a tick to holding
//! every command) of case 3 with trivial controllers, lockstep, 2000 ticks, on one host
//! and with vehicles 5..9 on a second iceoryx2 domain joined over Zenoh on loopback.
//!
//! `cargo bench --features zenoh --bench link_latency`.

use std::process::{Command, Stdio};

const CONFIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/configs/paper/case3-dh-dhsmpc.toml"
);

fn platoon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
}

/// The clock agent's barrier line of one run (`--listen` on `port` when `linked`).
fn barrier(linked: Option<u16>, log: &std::path::Path) -> String {
    let mut run = platoon();
    run.args([
        "run",
        CONFIG,
        "--trivial-controllers",
        "--duration",
        "200",
        "--out",
    ])
    .arg(log)
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    // A port of its own per run: a closed listener's port may linger.
    let endpoint = linked.map(|port| format!("tcp/127.0.0.1:{port}"));
    if let Some(endpoint) = &endpoint {
        run.args(["--listen", endpoint, "--remote-vehicles", "5..9"]);
    }
    let run = run.spawn().unwrap();
    let join = endpoint.map(|endpoint| {
        platoon()
            .args(["join", CONFIG, "--connect", &endpoint, "--vehicles", "5..9"])
            .args(["--domain", "bench", "--trivial-controllers"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    });
    let out = run.wait_with_output().unwrap();
    if let Some(mut join) = join {
        join.wait().unwrap();
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    stderr
        .lines()
        .find_map(|l| {
            l.split_once("barrier_us")
                .map(|(_, rest)| format!("barrier_us{rest}"))
        })
        .unwrap_or_else(|| format!("no barrier line: {stderr}"))
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    for round in 0..3u16 {
        println!(
            "round {round} local:  {}",
            barrier(None, &dir.path().join("l.log"))
        );
        println!(
            "round {round} linked: {}",
            barrier(Some(17701 + round), &dir.path().join("r.log"))
        );
    }
}
