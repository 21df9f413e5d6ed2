//! Writes the seeded benchmark corpora as instance files, for tools outside the project.
//!
//! `cargo run --release -p platoon-shared --example write_corpus -- DIR` writes the two
//! N = 7 corpora the benchmarks use (docs/benchmarks.md) as `DIR/n7-3levels/NNN.json`
//! (seed 1, 300 instances) and `DIR/n7-2levels/NNN.json` (seed 2, 150), in the
//! instance format of `platoon solve`. The case-3 dumps are already files, in
//! `shared/tests/data/case3`. `benches/commercial_ratio.py` reads such folders.

use std::path::PathBuf;
use std::process::ExitCode;

use platoon_shared::corpus::corpus;

fn main() -> ExitCode {
    let Some(dir) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: write_corpus DIR");
        return ExitCode::from(2);
    };
    for (name, seed, count, levels) in [("n7-3levels", 1, 300, 3), ("n7-2levels", 2, 150, 2)] {
        let folder = dir.join(name);
        let written = std::fs::create_dir_all(&folder).and_then(|()| {
            for (i, inst) in corpus(seed, count, 7, levels).iter().enumerate() {
                let text = serde_json::to_string(inst).map_err(std::io::Error::other)?;
                std::fs::write(folder.join(format!("{i:03}.json")), text)?;
            }
            Ok(())
        });
        if let Err(e) = written {
            eprintln!("{}: {e}", folder.display());
            return ExitCode::from(1);
        }
        println!("{}: {count} instances", folder.display());
    }
    ExitCode::SUCCESS
}
