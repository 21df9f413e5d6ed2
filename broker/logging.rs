//! Log output of every `platoon` process, through `tracing`.
//!
//! One line per event on stderr, prefixed with the process that wrote it (`platoon run: `,
//! `clock: `, `vehicle 3: `), so the interleaved output of a run's processes stays
//! readable; warnings and errors say so after the prefix. stdout is never written here:
//! `--json` output stays exactly JSON.
//!
//! The level: `RUST_LOG` when set (any `tracing-subscriber` filter, e.g.
//! `RUST_LOG=platoon_broker=debug`); else `PLATOON_LOG`, which the launcher of a run sets
//! for its clock agent and vehicles to its own level (`LOG_LEVEL_VAR`); else the flags: info by default,
//! `-q` errors only, `-v` debug (the clock agent's per-tick lines), `-vv` trace.

use std::fmt;

use platoon_broker::launcher::LOG_LEVEL_VAR;
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::EnvFilter;

/// `-v` and `-q` of every subcommand.
#[derive(clap::Args, Debug, Clone, Copy, Default)]
pub struct Verbosity {
    /// More log output on stderr: -v debug (per-tick lines), -vv trace.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Only errors on stderr: no progress bar, no notes.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
}

impl Verbosity {
    /// The filter directive of these flags.
    pub fn level(self) -> &'static str {
        match (self.quiet, self.verbose) {
            (true, _) => "error",
            (false, 0) => "info",
            (false, 1) => "debug",
            (false, _) => "trace",
        }
    }
}

/// Installs the subscriber for a process whose lines start with `prefix`.
pub fn init(prefix: String, flags: Verbosity) {
    let inherited = std::env::var(LOG_LEVEL_VAR).ok();
    let level = inherited.unwrap_or_else(|| flags.level().to_string());
    // Zenoh (a link between hosts) logs its session's life at info; its errors are
    // what a user needs. `RUST_LOG` shows the rest.
    let level = format!("{level},zenoh=error");
    let filter = EnvFilter::try_from_default_env()
        .or_else(|_| EnvFilter::try_new(&level))
        .unwrap_or_else(|_| EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .event_format(Prefixed { prefix })
        .try_init();
}

/// `prefix`, the level when it is not info, the message and any fields.
struct Prefixed {
    prefix: String,
}

impl<S, N> FormatEvent<S, N> for Prefixed
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        write!(writer, "{}", self.prefix)?;
        match *event.metadata().level() {
            Level::ERROR => write!(writer, "error: ")?,
            Level::WARN => write!(writer, "warning: ")?,
            Level::INFO => {}
            Level::DEBUG => write!(writer, "debug: ")?,
            Level::TRACE => write!(writer, "trace: ")?,
        }
        ctx.field_format().format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}
