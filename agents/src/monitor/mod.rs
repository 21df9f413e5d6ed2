//! `platoon monitor`: watch a live run from another terminal without touching it.
//!
//! A run's processes talk over iceoryx2 shared memory; the clock agent also publishes a
//! per-tick picture of the run (`platoon_wire::telemetry`) that nothing inside the run
//! reads. A monitor is a separate process that finds runs by their service names
//! ([`live_runs`], in `discover`), attaches with one subscriber and one listener only
//! (`attach`: read-only, so a monitor coming, going or stalling never changes the run),
//! copies each sample out of shared memory at once (`snapshot`) and shows it as JSON
//! lines (`json`), plain text lines (`text`) or a live terminal table (`table`).
//!
//! The behaviour is the contract of interfaces.md, section "Monitor":
//! `platoon monitor [--run NAME|ID] [--json] [--count N] [--list]`. Without `--run` it
//! watches the newest live run of its user; `--run` takes a run id or a run's name
//! (`platoon run --name NAME`), the newest of that name. Exit codes: 0 after `--list`,
//! after `--count` ticks, when the run ends or on `q`; 1 when no run shows up within
//! 10 s, when the clock agent dies, or on an iceoryx2 or output failure; 2 for a bad
//! `--run`; 130 after Ctrl-C or SIGTERM. Errors are one line on stderr; nothing panics
//! (a bug that would is caught and reported).

mod attach;
mod discover;
mod json;
mod snapshot;
mod table;
mod text;

use std::io::{self, IsTerminal, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use platoon_wire::{iox, names};

use attach::{Attachment, Liveness};
pub use discover::{live_runs, LiveRun};
use snapshot::{Snapshot, TickFilter};

/// How long a monitor waits for a run to show up.
const ATTACH_WAIT: Duration = Duration::from_secs(10);
/// Discovery's polling period, and the longest wait for a sample before checking for
/// signals, keys and the end of the run.
const POLL: Duration = Duration::from_millis(100);
/// Silence on the telemetry after which the monitor checks whether the run is over.
const QUIET: Duration = Duration::from_millis(250);

/// The command line of `platoon monitor` (a `clap::Args`, so the binary can take it as
/// the subcommand's arguments as it is).
#[derive(clap::Args, Debug, Clone, Default, PartialEq, Eq)]
pub struct MonitorArgs {
    /// The run to attach to: its id, or its name (the newest run of that name); default
    /// the newest run of this user.
    #[arg(long, value_name = "NAME|ID")]
    pub run: Option<String>,
    /// Print one JSON object per line per tick instead of a table or text.
    #[arg(long)]
    pub json: bool,
    /// Exit 0 after N ticks shown.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// Print the live runs, one per line, and exit 0.
    #[arg(long)]
    pub list: bool,
}

/// A failure of the monitor; [`MonitorError::exit_code`] maps it to the contract.
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// iceoryx2 refused something (listing, opening, subscribing, receiving).
    #[error("iceoryx2: {0}")]
    Iox(String),
    /// No live run (or not the one asked for) appeared in time.
    #[error("{}", match .run {
        Some(run) => format!("no live run {run} (waited {} s)", .waited.as_secs()),
        None => format!("no live run (waited {} s)", .waited.as_secs()),
    })]
    NoRun {
        /// The run asked for with `--run`, if any.
        run: Option<String>,
        /// How long the monitor waited.
        waited: Duration,
    },
    /// `--run` is not a run id or name.
    #[error("--run: {0:?} is not a run id or name (1 to 64 characters of a-z, 0-9 and -)")]
    InvalidRunId(String),
    /// The clock agent writes another telemetry layout than this monitor reads.
    #[error("run {run}: telemetry format version {got}, this monitor reads version {want}")]
    FormatVersion {
        /// The run.
        run: String,
        /// The version in the sample.
        got: u32,
        /// The version this build reads.
        want: u32,
    },
    /// A sample that cannot be right (a length beyond the capacity).
    #[error("run {run}: corrupt telemetry: {detail}")]
    Corrupt {
        /// The run.
        run: String,
        /// What is wrong.
        detail: String,
    },
    /// The clock agent's process died without ending the run.
    #[error("run {run}: the clock agent died ({})", match .last_tick {
        Some(t) => format!("last tick {t}"),
        None => "before its first tick".to_string(),
    })]
    ClockDied {
        /// The run.
        run: String,
        /// The last tick seen.
        last_tick: Option<u64>,
    },
    /// Writing the output (or driving the terminal) failed.
    #[error("output: {0}")]
    Output(#[from] io::Error),
}

impl MonitorError {
    /// The exit code of interfaces.md: 2 for bad input (`--run`), 1 for everything else.
    pub fn exit_code(&self) -> i32 {
        match self {
            MonitorError::InvalidRunId(_) => 2,
            _ => 1,
        }
    }
}

/// A way of showing ticks.
pub(crate) trait View {
    /// Shows one new tick (ticks arrive strictly increasing).
    fn tick(&mut self, snap: &Snapshot) -> Result<(), MonitorError>;

    /// Called after every wait: handles input and redraws; `Some(code)` ends the monitor.
    fn idle(&mut self) -> Result<Option<i32>, MonitorError> {
        Ok(None)
    }

    /// Called once when the run ended: shows what is still held back.
    fn finish(&mut self) -> Result<(), MonitorError> {
        Ok(())
    }
}

/// How watching a run ended, when it ended without an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Finish {
    /// The run ended.
    RunEnded,
    /// `--count` ticks were shown.
    Counted,
    /// The user quit from the table (with the exit code: 0 for `q`, 130 for Ctrl-C).
    Quit(i32),
    /// SIGINT or SIGTERM.
    Interrupted,
}

impl Finish {
    fn exit_code(self) -> i32 {
        match self {
            Finish::RunEnded | Finish::Counted => 0,
            Finish::Quit(code) => code,
            Finish::Interrupted => 130,
        }
    }
}

/// Runs `platoon monitor` with `args` and returns its exit code (interfaces.md,
/// "Monitor"): a live table when stdout is a terminal and `--json` is not given, text
/// or JSON lines otherwise. SIGINT and SIGTERM end it with 130. Errors go to stderr in
/// one line; it never panics.
pub fn run(args: &MonitorArgs) -> i32 {
    guarded(|| {
        // iceoryx2 logs to stderr: on the table's screen that would be garbage.
        set_log_level_from_env_or(LogLevel::Error);
        // SIGINT and SIGTERM then no longer kill the process, so the monitor detaches
        // cleanly and leaves nothing of the run behind.
        let stop = platoon_wire::process::termination_flag();
        let stdout = io::stdout();
        let table = !args.json && !args.list && stdout.is_terminal();
        let mut out = stdout.lock();
        watch(args, table, &mut out, &stop)
    })
}

/// Like [`run`], but writes the JSON or text lines (and `--list`) to `out`, never draws
/// a table and installs no signal handler: for tests and for embedding the monitor.
pub fn run_to(args: &MonitorArgs, out: &mut dyn Write) -> i32 {
    let never = AtomicBool::new(false);
    guarded(|| watch(args, false, out, &never))
}

fn guarded(f: impl FnOnce() -> Result<i32, MonitorError>) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(code)) => code,
        // The reader of our output left (`| head`): nothing more to say to anyone.
        Ok(Err(MonitorError::Output(e))) if e.kind() == io::ErrorKind::BrokenPipe => 0,
        Ok(Err(e)) => {
            eprintln!("monitor: {e}");
            e.exit_code()
        }
        Err(_) => {
            eprintln!("monitor: internal error (a bug): the monitor stopped");
            1
        }
    }
}

fn watch(
    args: &MonitorArgs,
    table: bool,
    out: &mut dyn Write,
    stop: &AtomicBool,
) -> Result<i32, MonitorError> {
    if let Some(run) = &args.run {
        if !names::valid_run_id(run) {
            return Err(MonitorError::InvalidRunId(run.clone()));
        }
    }
    if args.list {
        for run in live_runs()? {
            writeln!(out, "{}", run.id)?;
        }
        out.flush()?;
        return Ok(0);
    }
    let node = iox::node("platoon-monitor").map_err(|e| MonitorError::Iox(e.to_string()))?;
    let Some((run_id, mut attachment)) = find_and_attach(&node, args.run.as_deref(), stop)? else {
        return Ok(Finish::Interrupted.exit_code());
    };
    if args.count == Some(0) {
        return Ok(0);
    }
    let finish = if table {
        let mut view = table::TableView::start(&run_id)?;
        let finish = follow(&node, &mut attachment, &run_id, &mut view, args.count, stop)?;
        let last = view.last_tick();
        let frame = view.final_frame();
        // The alternate screen goes with the view; the last frame stays on the main one.
        drop(view);
        if last.is_some() {
            write!(out, "{frame}")?;
        }
        if finish == Finish::RunEnded {
            // The frame above shows the last tick; this line stays within 80 columns
            // for the longest id.
            writeln!(out, "run {run_id} ended")?;
        }
        finish
    } else if args.json {
        let mut view = json::JsonView::new(&run_id, out);
        follow(&node, &mut attachment, &run_id, &mut view, args.count, stop)?
    } else {
        let mut view = text::TextView::new(&run_id, out);
        let finish = follow(&node, &mut attachment, &run_id, &mut view, args.count, stop)?;
        if matches!(finish, Finish::RunEnded | Finish::Counted) {
            view.finish()?;
        }
        finish
    };
    Ok(finish.exit_code())
}

/// Waits (up to [`ATTACH_WAIT`]) for the run to watch and attaches to it: `wanted` (an
/// id or a name) if given, else the newest run of this user (`discover::choose`).
/// `None` after a termination signal.
fn find_and_attach(
    node: &Node<ipc::Service>,
    wanted: Option<&str>,
    stop: &AtomicBool,
) -> Result<Option<(String, Attachment)>, MonitorError> {
    let deadline = Instant::now() + ATTACH_WAIT;
    // SAFETY: geteuid has no preconditions and touches no memory.
    let uid = unsafe { libc::geteuid() };
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(None);
        }
        let runs = live_runs()?;
        let candidate = discover::choose(&runs, wanted, uid).map(|r| r.id.clone());
        if let Some(run) = candidate {
            // The run may end between listing and opening: then keep looking.
            if let Some(attachment) = Attachment::open(node, &run)? {
                return Ok(Some((run, attachment)));
            }
        }
        if Instant::now() >= deadline {
            return Err(MonitorError::NoRun {
                run: wanted.map(str::to_string),
                waited: ATTACH_WAIT,
            });
        }
        std::thread::sleep(POLL);
    }
}

/// Shows the ticks of an attached run on `view` until the run ends, `count` ticks were
/// shown, the view quits or a termination signal arrives.
fn follow(
    node: &Node<ipc::Service>,
    attachment: &mut Attachment,
    run_id: &str,
    view: &mut dyn View,
    count: Option<u64>,
    stop: &AtomicBool,
) -> Result<Finish, MonitorError> {
    let mut filter = TickFilter::default();
    let mut shown: u64 = 0;
    let mut batch = Vec::new();
    let mut last_sample = Instant::now();
    let mut last_check = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Ok(Finish::Interrupted);
        }
        attachment.wait(node, POLL)?;
        batch.clear();
        let finished = attachment.drain(&mut filter, &mut batch)?;
        for snap in &batch {
            view.tick(snap)?;
            shown += 1;
            if count.is_some_and(|n| shown >= n) {
                return Ok(Finish::Counted);
            }
        }
        if let Some(code) = view.idle()? {
            return Ok(Finish::Quit(code));
        }
        if finished {
            return Ok(Finish::RunEnded);
        }
        let now = Instant::now();
        if !batch.is_empty() {
            last_sample = now;
        }
        if now - last_sample >= QUIET && now - last_check >= QUIET {
            last_check = now;
            match attachment.liveness(node.id()) {
                Liveness::Running => {}
                Liveness::Ended => return Ok(Finish::RunEnded),
                Liveness::ClockDied => {
                    return Err(MonitorError::ClockDied {
                        run: run_id.to_string(),
                        last_tick: filter.last(),
                    })
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_parses_as_documented() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            args: MonitorArgs,
        }
        let cli = Cli::try_parse_from(["monitor", "--run", "c3-1a", "--json", "--count", "5"]);
        let args = cli.unwrap().args;
        assert_eq!(args.run.as_deref(), Some("c3-1a"));
        assert!(args.json && !args.list);
        assert_eq!(args.count, Some(5));
        let list = Cli::try_parse_from(["monitor", "--list"]).unwrap().args;
        assert_eq!(
            list,
            MonitorArgs {
                list: true,
                ..MonitorArgs::default()
            }
        );
        assert!(Cli::try_parse_from(["monitor", "--count", "x"]).is_err());
    }

    #[test]
    fn exit_codes_follow_the_contract() {
        assert_eq!(MonitorError::InvalidRunId("X".into()).exit_code(), 2);
        let none = MonitorError::NoRun {
            run: None,
            waited: ATTACH_WAIT,
        };
        assert_eq!(none.exit_code(), 1);
        assert_eq!(none.to_string(), "no live run (waited 10 s)");
        assert_eq!(Finish::Interrupted.exit_code(), 130);
        assert_eq!(Finish::Quit(0).exit_code(), 0);
    }

    #[test]
    fn a_bad_run_id_is_bad_input_and_needs_no_iceoryx2() {
        let args = MonitorArgs {
            run: Some("Not A Run".into()),
            ..MonitorArgs::default()
        };
        let mut out = Vec::new();
        assert_eq!(run_to(&args, &mut out), 2);
        assert!(out.is_empty());
    }
}
