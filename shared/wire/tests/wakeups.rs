//! A wait-set loop that takes notifications with `iox::take_notifications`, looking once
//! more after a look that found something, never sleeps through a notification: with
//! three notifiers in other threads notifying all the time, no wait runs to its timeout.
//! The same loop looking only once after each wait slept through 0 to 4 notifications in
//! 2 s (2-core VM, 2026-12-22, eight runs): an iceoryx2 0.10 listener whose look races a
//! notification can be left marked "notified" with its socket drained.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use platoon_wire::iox;

const TIMEOUT: Duration = Duration::from_millis(50);

fn event(
    node: &Node<ipc::Service>,
    name: &str,
) -> iceoryx2::service::port_factory::event::PortFactory<ipc::Service> {
    let name = ServiceName::new(name).unwrap();
    node.service_builder(&name)
        .event()
        .open_or_create()
        .unwrap()
}

/// Waits that ran to their timeout in `run_for`, and the loop's passes.
fn stalls(run_for: Duration) -> (u32, u64) {
    let name = format!("platoon/wakeups-{}/event", std::process::id());
    let node = iox::node("platoon-wakeups-listener").unwrap();
    let service = event(&node, &name);
    let listener = service.listener_builder().create().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let notifying: Vec<_> = (0..3)
        .map(|k| {
            let (stop, name) = (stop.clone(), name.clone());
            // iceoryx2 ports are not Send: the thread opens its own.
            std::thread::spawn(move || {
                let node = iox::node(&format!("platoon-wakeups-notifier-{k}")).unwrap();
                let notifier = event(&node, &name).notifier_builder().create().unwrap();
                while !stop.load(Ordering::Relaxed) {
                    let _ = notifier.notify();
                    match k {
                        0 => std::thread::yield_now(),
                        _ => std::thread::sleep(Duration::from_micros(50 * k)),
                    }
                }
            })
        })
        .collect();
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let _guard = waitset.attach_notification(&listener).unwrap();
    let (mut stalled, mut passes, mut woken) = (0, 0, false);
    let end = Instant::now() + run_for;
    while Instant::now() < end {
        if !woken {
            let waited = Instant::now();
            let _ =
                waitset.wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, TIMEOUT);
            if waited.elapsed() >= TIMEOUT {
                stalled += 1;
            }
        }
        woken = iox::take_notifications(&listener);
        passes += 1;
    }
    stop.store(true, Ordering::Relaxed);
    for n in notifying {
        n.join().unwrap();
    }
    (stalled, passes)
}

#[test]
fn a_wait_set_loop_never_sleeps_through_a_stream_of_notifications() {
    let (stalled, passes) = stalls(Duration::from_secs(2));
    assert_eq!(stalled, 0, "waits that slept through notifications");
    assert!(passes > 1000, "{passes} passes");
}
