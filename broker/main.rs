//! The one `platoon` executable. All behaviour lives in the library crates; this file only
//! hands the process over to the command-line front end and turns its result into an exit code.

fn main() {
    std::process::exit(platoon_broker::cli::main());
}
