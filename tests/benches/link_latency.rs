//! What a link between hosts adds to a tick: the barrier (publishing a tick to holding
//! every command) of case 3 with trivial controllers, lockstep, 2000 ticks, on one host
//! and with vehicles 5..9 on a second iceoryx2 domain joined over Zenoh on loopback,
//! over plain TCP and over mutual TLS.
//!
//! `cargo bench --features zenoh --bench link_latency`.

#[path = "../common/certs.rs"]
mod certs;

use std::process::{Command, Stdio};

const CONFIG: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/configs/paper/case3-dh-dhsmpc.toml"
);

/// Where vehicles 5..9 run.
enum Placement<'a> {
    /// Beside the clock agent.
    Local,
    /// On a joined domain over `tcp/` on a port.
    Tcp(u16),
    /// On a joined domain over `tls/` on a port, with these CA, certificate and key.
    Tls(u16, &'a [String; 3]),
}

impl Placement<'_> {
    /// The endpoint and the TLS flags of both sides, when linked.
    fn link(&self) -> Option<(String, Vec<String>)> {
        match self {
            Placement::Local => None,
            Placement::Tcp(port) => Some((format!("tcp/127.0.0.1:{port}"), vec![])),
            Placement::Tls(port, [ca, cert, key]) => Some((
                format!("tls/127.0.0.1:{port}"),
                ["--tls-ca", ca, "--tls-cert", cert, "--tls-key", key]
                    .map(String::from)
                    .to_vec(),
            )),
        }
    }
}

fn platoon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
}

/// The clock agent's barrier line of one run.
fn barrier(placement: &Placement, log: &std::path::Path) -> String {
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
    let link = placement.link();
    if let Some((endpoint, tls)) = &link {
        run.args(["--listen", endpoint, "--remote-vehicles", "5..9"]);
        run.args(tls);
    }
    let run = run.spawn().unwrap();
    let join = link.map(|(endpoint, tls)| {
        platoon()
            .args(["join", CONFIG, "--connect", &endpoint, "--vehicles", "5..9"])
            .args(["--domain", "bench", "--trivial-controllers"])
            .args(tls)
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
    let tls = certs::certificates(dir.path());
    let log = dir.path().join("run.log");
    for round in 0..3u16 {
        // A port of its own per run: a closed listener's port may linger.
        for (name, placement) in [
            ("local", Placement::Local),
            ("tcp", Placement::Tcp(17701 + round)),
            ("tls", Placement::Tls(17711 + round, &tls)),
        ] {
            println!("round {round} {name:>5}: {}", barrier(&placement, &log));
        }
    }
}
