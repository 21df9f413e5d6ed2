//! The sweep results docs/results.md publishes are recomputed from the committed result
//! files (`docs/data/NAME/runs.jsonl.gz`): every table row in the document is exactly
//! what `platoon sweep report` makes of them, and each file holds its spec's every run.

use std::path::{Path, PathBuf};

use platoon_broker::sweep::{report, run_id, SweepSpec};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn the_published_sweep_tables_are_the_committed_results() {
    let results = std::fs::read_to_string(root().join("docs/results.md")).unwrap();
    let data = root().join("docs/data");
    let mut checked = 0;
    for entry in std::fs::read_dir(&data).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.join("spec.toml").exists() {
            continue;
        }
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let (spec_text, lines) = report::merged_lines(std::slice::from_ref(&dir)).unwrap();
        // The committed spec is the shipped one, and every one of its runs is there.
        let shipped = root().join("configs/sweeps").join(format!("{name}.toml"));
        assert_eq!(
            spec_text,
            std::fs::read_to_string(&shipped).unwrap(),
            "{name}"
        );
        let spec = SweepSpec::load(&shipped).unwrap();
        assert_eq!(lines.len(), spec.run_count(), "{name}: every run recorded");
        // Run ids are canonical: this build names every committed run as the build that
        // ran it did, at its index (a change of the canonical form would orphan results).
        let Ok(planned) = spec.plan(|_| true) else {
            panic!("{name}: the shipped spec resolves")
        };
        for (line, run) in lines.iter().zip(&planned) {
            assert_eq!(line.index, run.index);
            assert_eq!(
                line.run_id,
                run_id::run_id(&run.loaded.config),
                "{name} run {}",
                run.index
            );
        }
        assert!(
            lines.iter().all(|l| l.error.is_none()),
            "{name}: no failed run"
        );
        let table = report::report(&spec_text, &lines).markdown();
        for row in table.lines().skip(2) {
            assert!(
                results.contains(row),
                "docs/results.md lacks the row of {name}:\n{row}"
            );
        }
        checked += 1;
    }
    assert!(checked >= 3, "the three shipped sweeps are committed");
}
