//! The monitor as a person sees it: driven in a real pseudo-terminal of 80x24 and read
//! back through a VT parser, it shows the simulated time and the smallest gap, writes
//! nothing past column 80, and leaves its last frame on the screen after the run ends.

mod common;

use std::io::Read;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::*;
use portable_pty::{native_pty_system, CommandBuilder, PtySize};

/// The screen `bytes` draw on an 80x24 terminal, and whether some row ran past 80.
fn screen(bytes: &[u8]) -> (String, bool) {
    let size = |n| std::num::NonZeroU16::new(n).unwrap();
    let mut parser = vt100::Parser::new(size(24), size(80), 0);
    parser.process(bytes);
    let screen = parser.screen();
    let wrapped = (0..24).any(|row| screen.row_wrapped(row));
    (screen.contents(), wrapped)
}

#[test]
fn in_an_80x24_terminal_the_monitor_fits_and_its_last_frame_stays() {
    let _one = one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "--duration",
        "12",
        "--realtime",
        "--rate",
        "4",
        "--name",
        "tty-view",
    ];
    let launched = launch(&config("case3-dh-dhsmpc"), &dir.path().join("t.log"), &args);

    let pty = native_pty_system()
        .openpty(PtySize {
            rows: 24,
            cols: 80,
            pixel_width: 0,
            pixel_height: 0,
        })
        .unwrap();
    let mut command = CommandBuilder::new(env!("CARGO_BIN_EXE_platoon"));
    command.args(["monitor", "--run", "tty-view"]);
    command.env("TERM", "xterm-256color");
    let mut monitor = pty.slave.spawn_command(command).unwrap();
    drop(pty.slave);
    let bytes = Arc::new(Mutex::new(Vec::new()));
    let mut reader = pty.master.try_clone_reader().unwrap();
    let sink = Arc::clone(&bytes);
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while let Ok(n) = reader.read(&mut buf) {
            if n == 0 {
                break;
            }
            sink.lock().unwrap().extend_from_slice(&buf[..n]);
        }
    });

    // While the run goes on: time and smallest gap on screen, nothing wrapped.
    let live = eventually(Duration::from_secs(10), || {
        let (text, _) = screen(&bytes.lock().unwrap());
        text.contains(" t ") && text.contains("smallest gap") && text.contains("tick 1")
    });
    let (text, wrapped) = screen(&bytes.lock().unwrap());
    assert!(live, "{text}");
    assert!(!wrapped, "a row ran past column 80:\n{text}");
    assert!(text.contains(&launched.run_id), "{text}");

    let run_id = launched.run_id.clone();
    assert_eq!(launched.finish().0, 0);
    let deadline = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(status) = monitor.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "the monitor ends with the run");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
    std::thread::sleep(Duration::from_millis(200));
    // After the run: the alternate screen is gone and the last frame is on the main one.
    let (text, wrapped) = screen(&bytes.lock().unwrap());
    assert!(!wrapped, "{text}");
    assert!(
        text.contains("smallest gap") && text.contains("tick 119"),
        "{text}"
    );
    assert!(text.contains(&format!("run {run_id} ended")), "{text}");
    // What a person saw (shown with --nocapture).
    eprintln!("{text}");
}
