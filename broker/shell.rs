//! `platoon completions SHELL` and `platoon man [--dir DIR]`: what a shell and `man` need,
//! generated from the one command-line definition so they can never disagree with it.
//!
//! Both are rendered into memory first and written in one go: a reader that leaves early
//! (`| head`) ends the command quietly with exit 0, a full disk or a bad `--dir` is one
//! line on stderr with exit 1 (2 for a `--dir` that is not a folder), and nothing panics.

use std::io::Write;
use std::path::PathBuf;

use clap::CommandFactory;
use clap_complete::Shell;

/// Arguments of `platoon completions`.
#[derive(clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Arguments of `platoon man`.
#[derive(clap::Args)]
pub struct ManArgs {
    /// Write one page per subcommand (platoon.1, platoon-run.1, ...) into this existing
    /// folder instead of printing the main page on stdout.
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
}

/// Prints the completion script of `shell` for the command `C`; returns the exit code.
pub fn completions<C: CommandFactory>(args: &CompletionsArgs) -> i32 {
    let mut script = Vec::new();
    clap_complete::generate(args.shell, &mut public::<C>(), "platoon", &mut script);
    print(&script)
}

/// Prints the man page of `C`, or writes every subcommand's page into `--dir`.
pub fn man<C: CommandFactory>(args: &ManArgs) -> i32 {
    let command = public::<C>();
    let Some(dir) = &args.dir else {
        let mut page = Vec::new();
        return match clap_mangen::Man::new(command).render(&mut page) {
            Ok(()) => print(&page),
            Err(e) => fail(&format!("man: {e}"), 1),
        };
    };
    if !dir.is_dir() {
        return fail(&format!("--dir: {} is not a folder", dir.display()), 2);
    }
    match clap_mangen::generate_to(command, dir) {
        Ok(()) => 0,
        Err(e) => fail(&format!("--dir: {}: {e}", dir.display()), 1),
    }
}

/// `C` without its hidden subcommands (the processes a launcher starts): clap_complete
/// would otherwise offer them at the top level.
fn public<C: CommandFactory>() -> clap::Command {
    let full = C::command();
    let command = clap::Command::new("platoon").version(env!("CARGO_PKG_VERSION"));
    let command = match full.get_about() {
        Some(about) => command.about(about.clone()),
        None => command,
    };
    command.subcommands(full.get_subcommands().filter(|s| !s.is_hide_set()).cloned())
}

fn print(bytes: &[u8]) -> i32 {
    let mut out = std::io::stdout().lock();
    match out.write_all(bytes).and_then(|()| out.flush()) {
        Ok(()) => 0,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
        Err(e) => fail(&format!("stdout: {e}"), 1),
    }
}

fn fail(message: &str, code: i32) -> i32 {
    eprintln!("platoon: {message}");
    code
}
