//! `platoon sweep run`, `platoon sweep report` and `platoon verify` through the binary:
//! results equal `sim`, do not depend on -j, shard and resume without loss or
//! duplicates, bad specs are refused by name, and verify names a changed tick.

mod common;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn platoon() -> Command {
    Command::new(env!("CARGO_BIN_EXE_platoon"))
}

/// Runs the binary; (exit code, stdout, stderr).
fn output(args: &[&str], envs: &[(&str, &str)]) -> (i32, String, String) {
    let mut cmd = platoon();
    cmd.args(args);
    for (k, v) in envs {
        cmd.env(k, v);
    }
    for k in [
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_MIN",
    ] {
        if !envs.iter().any(|(e, _)| e == &k) {
            cmd.env_remove(k);
        }
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn case3() -> String {
    format!(
        "{}/configs/paper/case3-dh-dhsmpc.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

/// A small spec: 2 controllers x 2 loss rates x `seeds` seeds of `duration` s.
fn spec(dir: &Path, seeds: u64, duration: f64) -> PathBuf {
    let path = dir.join("small.toml");
    std::fs::write(
        &path,
        format!(
            "base = {:?}\nseeds = {{ from = 1, count = {seeds} }}\nset = {{ duration = {duration:?} }}\n\
             [[axis]]\nkey = \"controller\"\nvalues = [\"dhmpc\", \"dh-dhsmpc\"]\n\
             [[axis]]\nkey = \"loss\"\nvalues = [0.0, 0.5]\n",
            case3()
        ),
    )
    .unwrap();
    path
}

fn sweep(spec: &Path, out: &Path, extra: &[&str], envs: &[(&str, &str)]) -> Value {
    let mut args = vec![
        "sweep",
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = output(&args, envs);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(stdout.trim()).unwrap()
}

/// `platoon sweep run SPEC --out OUT EXTRA...` that must fail with exit 2; its stderr.
fn refused(spec: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "sweep",
        "run",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = output(&args, &[]);
    assert_eq!(code, 2, "{args:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    stderr
}

fn lines(dir: &Path) -> Vec<Value> {
    std::fs::read_to_string(dir.join("runs.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// (run id, digest) of every line.
fn digests(dir: &Path) -> BTreeSet<(String, String)> {
    lines(dir)
        .iter()
        .map(|l| {
            (
                l["run_id"].as_str().unwrap().to_string(),
                l["summary"]["trajectory_digest"]
                    .as_str()
                    .unwrap()
                    .to_string(),
            )
        })
        .collect()
}

fn report(dirs: &[&Path]) -> Value {
    let mut args = vec!["sweep", "report", "--json"];
    args.extend(dirs.iter().map(|d| d.to_str().unwrap()));
    let (code, stdout, stderr) = output(&args, &[]);
    assert_eq!(code, 0, "{stderr}");
    serde_json::from_str(stdout.trim()).unwrap()
}

#[test]
fn every_result_is_the_sim_of_its_resolved_config_whatever_the_job_count() {
    let dir = tempfile::tempdir().unwrap();
    let spec = spec(dir.path(), 3, 5.0);
    let one = dir.path().join("j1");
    let two = dir.path().join("j2");
    let outcome = sweep(&spec, &one, &["-j", "1"], &[]);
    assert_eq!(
        (outcome["runs"].as_u64(), outcome["done"].as_u64()),
        (Some(12), Some(12))
    );
    sweep(&spec, &two, &["-j", "2"], &[]);
    assert_eq!(digests(&one), digests(&two));
    assert_eq!(digests(&one).len(), 12, "12 distinct runs");
    // Each line is `platoon sim` of its config: base, the spec's set, its axis values,
    // its seed.
    for line in &lines(&one) {
        let p = &line["params"];
        let log = dir.path().join("check.log");
        let summary = common::sim(
            &case3(),
            &log,
            &[
                "--set",
                "duration=5.0",
                "--set",
                &format!("controller={}", p["controller"].as_str().unwrap()),
                "--set",
                &format!("loss={}", p["loss"]),
                "--seed",
                &p["seed"].to_string(),
            ],
        );
        assert_eq!(
            summary["trajectory_digest"], line["summary"]["trajectory_digest"],
            "{line}"
        );
    }
    // Order: variants x axes in file order x seeds, the seed fastest.
    let first: Vec<(String, String)> = lines(&one)
        .iter()
        .filter(|l| l["index"].as_u64().unwrap() < 4)
        .map(|l| (l["index"].to_string(), l["params"].to_string()))
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    assert_eq!(
        first.iter().map(|(_, p)| p.as_str()).collect::<Vec<_>>(),
        [
            r#"{"controller":"dhmpc","loss":0.0,"seed":1}"#,
            r#"{"controller":"dhmpc","loss":0.0,"seed":2}"#,
            r#"{"controller":"dhmpc","loss":0.0,"seed":3}"#,
            r#"{"controller":"dhmpc","loss":0.5,"seed":1}"#,
        ]
    );
    // Running it again does nothing: every run is recorded.
    let again = sweep(&spec, &one, &[], &[]);
    assert_eq!(
        (again["done"].as_u64(), again["skipped"].as_u64()),
        (Some(0), Some(12))
    );
    assert_eq!(lines(&one).len(), 12);
}

#[test]
fn shards_merge_into_the_unsharded_report_and_slurm_picks_the_same_shards() {
    let dir = tempfile::tempdir().unwrap();
    let spec = spec(dir.path(), 2, 3.0);
    let all = dir.path().join("all");
    sweep(&spec, &all, &[], &[]);
    let (s0, s1) = (dir.path().join("s0"), dir.path().join("s1"));
    sweep(&spec, &s0, &["--shard", "0/2"], &[]);
    sweep(&spec, &s1, &["--shard", "1/2"], &[]);
    assert_eq!(lines(&s0).len() + lines(&s1).len(), 8);
    assert!(lines(&s0)
        .iter()
        .all(|l| l["index"].as_u64().unwrap() % 2 == 0));
    assert_eq!(report(&[&s0, &s1]), report(&[&all]));
    // Groups are named by their axis values in the spec's axis order.
    let (code, table, _) = output(&["sweep", "report", all.to_str().unwrap()], &[]);
    assert_eq!(code, 0);
    assert!(table.contains("controller=dhmpc loss=0.0 "), "{table}");
    // A job array of 2 tasks numbered from 5: task 6 is shard 1/2.
    let slurm = dir.path().join("slurm");
    sweep(
        &spec,
        &slurm,
        &[],
        &[
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
        ],
    );
    assert_eq!(digests(&slurm), digests(&s1));
}

#[test]
fn a_killed_sweep_and_a_cut_last_line_resume_without_loss_or_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let spec = spec(dir.path(), 6, 15.0);
    let reference = dir.path().join("reference");
    sweep(&spec, &reference, &["-j", "2"], &[]);
    let out = dir.path().join("killed");
    let mut child = platoon()
        .args([
            "sweep",
            "run",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-j",
            "1",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    let results = out.join("runs.jsonl");
    while std::fs::read_to_string(&results).map_or(0, |t| t.lines().count()) < 3 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no results appear"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let partial = lines(&out).len();
    assert!(partial < 24, "killed before the end ({partial} runs)");
    // Cut the last line in the middle, as a write interrupted by a kill leaves it.
    let text = std::fs::read_to_string(&results).unwrap();
    std::fs::write(&results, &text[..text.len() - 40]).unwrap();
    let resumed = sweep(&spec, &out, &["-j", "2"], &[]);
    assert_eq!(resumed["skipped"].as_u64(), Some(partial as u64 - 1));
    let all = lines(&out);
    assert_eq!(all.len(), 24);
    assert_eq!(
        digests(&out),
        digests(&reference),
        "none lost, none duplicated"
    );
    assert_eq!(report(&[&out]), report(&[&reference]));
}

#[test]
fn bad_specs_exit_2_naming_the_field_and_leave_the_folder_alone() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, text: &str| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let base = format!("base = {:?}\nseeds = [1]\n", case3());
    for (name, body, expected) in [
        (
            "unknown-key.toml",
            "[[axis]]\nkey = \"taux\"\nvalues = [1.0]\n",
            "axis: taux = 1.0, seed 1: taux: unknown key",
        ),
        (
            "empty-axis.toml",
            "[[axis]]\nkey = \"tau\"\nvalues = []\n",
            "axis[0].values: is empty",
        ),
        (
            "bad-value.toml",
            "[[axis]]\nkey = \"tau\"\nvalues = [-1.0]\n",
            "axis: tau = -1.0, seed 1: tau:",
        ),
        (
            "seed-axis.toml",
            "[[axis]]\nkey = \"seed\"\nvalues = [1]\n",
            "axis[0].key:",
        ),
        ("no-seeds.toml", "", ""),
    ] {
        let text = if name == "no-seeds.toml" {
            format!("base = {:?}\n", case3())
        } else {
            format!("{base}{body}")
        };
        let spec = write(name, &text);
        let out = dir.path().join(format!("{name}.out"));
        let stderr = refused(&spec, &out, &[]);
        assert!(
            stderr.starts_with(&format!("platoon: {}: ", spec.display())),
            "{stderr}"
        );
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(!out.exists(), "{name}: nothing is created for a bad spec");
    }
    // A folder of another spec's results is refused and left as it was.
    let first = spec(dir.path(), 1, 1.0);
    let out = dir.path().join("results");
    sweep(&first, &out, &[], &[]);
    let before = std::fs::read(out.join("runs.jsonl")).unwrap();
    let other = write("other.toml", &format!("{base}set = {{ duration = 2.0 }}\n"));
    let stderr = refused(&other, &out, &[]);
    assert!(stderr.starts_with("platoon: --out: "), "{stderr}");
    assert!(stderr.contains("another spec"), "{stderr}");
    assert_eq!(std::fs::read(out.join("runs.jsonl")).unwrap(), before);
    for (flag, value) in [
        ("--shard", "2/2"),
        ("--shard", "x"),
        ("--only", "0000000000000000"),
    ] {
        let stderr = refused(&first, &out, &[flag, value]);
        assert!(
            stderr.starts_with(&format!("platoon: {flag}: ")),
            "{stderr}"
        );
    }
}

#[test]
fn verify_says_equal_for_sim_and_run_logs_and_names_an_altered_tick() {
    let _one = common::one_platoon_at_a_time();
    let dir = tempfile::tempdir().unwrap();
    let sim_log = dir.path().join("sim.log");
    common::sim(
        &case3(),
        &sim_log,
        &["--duration", "4", "--set", "loss=0.5"],
    );
    let run_log = dir.path().join("run.log");
    let (code, _) = common::launch(
        &case3(),
        &run_log,
        &["--duration", "4", "--set", "loss=0.5"],
    )
    .finish();
    assert_eq!(code, 0);
    for log in [&sim_log, &run_log] {
        let (code, stdout, stderr) = output(&["verify", log.to_str().unwrap(), "--json"], &[]);
        assert_eq!(code, 0, "{stderr}");
        let verdict: Value = serde_json::from_str(stdout.trim()).unwrap();
        assert_eq!(verdict["equal"], true);
        assert_eq!(verdict["ticks"], 40);
        assert!(stderr.contains("equal"), "{stderr}");
    }
    // One record changed (and the footer rewritten to match, as a careful forger would):
    // verify names that tick.
    let log = platoon_files::read_log(&sim_log).unwrap();
    let forged = dir.path().join("forged.log");
    let mut w = platoon_files::create_log(&forged, &log.header).unwrap();
    for record in &log.ticks {
        let mut record = record.clone();
        if record.tick == 17 {
            record.vehicles[3].speed += 1e-9;
        }
        w.write_tick(&record).unwrap();
    }
    w.finish().unwrap();
    let (code, stdout, stderr) = output(&["verify", forged.to_str().unwrap(), "--json"], &[]);
    assert_eq!(code, 1, "{stderr}");
    let verdict: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(verdict["equal"], false);
    assert_eq!(verdict["first_difference"], 17);
    assert!(stderr.contains("tick 17"), "{stderr}");
    // Not a log: exit 2.
    let junk = dir.path().join("junk.log");
    std::fs::write(&junk, b"not a log").unwrap();
    let (code, _, stderr) = output(&["verify", junk.to_str().unwrap()], &[]);
    assert_eq!(code, 2, "{stderr}");
}

#[test]
fn set_on_the_command_line_changes_every_run_and_is_part_of_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let spec = spec(dir.path(), 1, 3.0);
    let out = dir.path().join("set");
    sweep(
        &spec,
        &out,
        &["--set", "duration=2.0", "--set", "tau=0.9"],
        &[],
    );
    for line in lines(&out) {
        assert_eq!(line["summary"]["ticks"], 20, "{line}");
        assert_eq!(line["summary"]["params"]["tau"], 0.9);
    }
    let copy = std::fs::read_to_string(out.join("spec.toml")).unwrap();
    assert!(
        copy.ends_with("# platoon sweep run --set tau=0.9"),
        "{copy}"
    );
    // The same folder without the flags is another sweep: refused.
    refused(&spec, &out, &[]);
    let stderr = refused(&spec, &out, &["--set", "taux=1"]);
    assert!(
        stderr.starts_with(&format!("platoon: {}: --set: ", spec.display()))
            && stderr.contains("taux: unknown key"),
        "{stderr}"
    );
}

#[test]
fn a_failed_run_is_recorded_with_its_error_and_the_sweep_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let spec = spec(dir.path(), 1, 1.0);
    // Run ids are canonical: a first sweep names the runs of the second.
    let first = dir.path().join("first");
    sweep(&spec, &first, &[], &[]);
    let victim = lines(&first)[0]["run_id"].as_str().unwrap().to_string();
    // In the second, that run's log path is a folder: its run fails, the others run.
    let out = dir.path().join("second");
    std::fs::create_dir_all(out.join("logs").join(format!("{victim}.log"))).unwrap();
    let (code, _, stderr) = output(
        &[
            "sweep",
            "run",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--logs",
        ],
        &[],
    );
    assert_eq!(code, 1, "{stderr}");
    let all = lines(&out);
    assert_eq!(all.len(), 4);
    for line in &all {
        let failed = line["run_id"] == victim.as_str();
        assert_eq!(line["error"].is_string(), failed, "{line}");
        assert_eq!(line["summary"].is_object(), !failed, "{line}");
    }
    let report = report(&[&out]);
    let errors: u64 = report["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["runs_with_error"].as_u64().unwrap())
        .sum();
    assert_eq!(errors, 1);
}
