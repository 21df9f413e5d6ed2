//! Writes seeded corpora of step problems as instance files, for tools outside the project.
//!
//! `cargo run --release -p platoon-shared --example write_corpus -- DIR` writes the two
//! N = 7 corpora the benchmarks use (docs/benchmarks.md) as `DIR/n7-3levels/NNN.json`
//! (seed 1, 300 instances) and `DIR/n7-2levels/NNN.json` (seed 2, 150), in the
//! instance format of `platoon solve`. `... -- DIR SEED COUNT HORIZON LEVELS` writes one
//! other corpus instead, as `DIR/n<HORIZON>-<LEVELS>levels-seed<SEED>/NNN.json`. The case-3
//! dumps are already files, in `shared/tests/data/case3`. `tests/benches/commercial_ratio.py`
//! reads such folders.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use platoon_shared::corpus::corpus;
use platoon_shared::params::MAX_HORIZON;

/// Writes `corpus(seed, count, horizon, levels)` into `folder`, one file per instance.
fn write(folder: &Path, seed: u64, count: usize, horizon: usize, levels: usize) -> ExitCode {
    let written = std::fs::create_dir_all(folder).and_then(|()| {
        for (i, inst) in corpus(seed, count, horizon, levels).iter().enumerate() {
            let text = serde_json::to_string(inst).map_err(std::io::Error::other)?;
            std::fs::write(folder.join(format!("{i:03}.json")), text)?;
        }
        Ok(())
    });
    match written {
        Ok(()) => {
            println!("{}: {count} instances", folder.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{}: {e}", folder.display());
            ExitCode::from(1)
        }
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = || {
        eprintln!("usage: write_corpus DIR [SEED COUNT HORIZON LEVELS]");
        ExitCode::from(2)
    };
    let Some(dir) = args.first().map(PathBuf::from) else {
        return usage();
    };
    if let [_, seed, count, horizon, levels] = args.as_slice() {
        let (Ok(seed), Ok(count), Ok(horizon), Ok(levels)) = (
            seed.parse::<u64>(),
            count.parse::<usize>(),
            horizon.parse::<usize>(),
            levels.parse::<usize>(),
        ) else {
            return usage();
        };
        if !(1..=MAX_HORIZON).contains(&horizon) || !(1..=5).contains(&levels) {
            eprintln!("write_corpus: HORIZON must be 1..={MAX_HORIZON}, LEVELS 1..=5");
            return ExitCode::from(2);
        }
        let name = format!("n{horizon}-{levels}levels-seed{seed}");
        return write(&dir.join(name), seed, count, horizon, levels);
    }
    if args.len() != 1 {
        return usage();
    }
    for (name, seed, count, levels) in [("n7-3levels", 1, 300, 3), ("n7-2levels", 2, 150, 2)] {
        let code = write(&dir.join(name), seed, count, 7, levels);
        if code != ExitCode::SUCCESS {
            return code;
        }
    }
    ExitCode::SUCCESS
}
