//! `platoon solve` and `platoon gp` as outside scripts use them: JSON in, JSON out, exit
//! codes 0 / 2 and a one-line error naming the field.

mod common;

use std::path::PathBuf;

use serde_json::Value;

const EXAMPLE: &str = include_str!("../shared/tests/data/interfaces_example.json");

use common::platoon_output as platoon;

fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn edited(edit: impl FnOnce(&mut Value)) -> String {
    let mut v: Value = serde_json::from_str(EXAMPLE).unwrap();
    edit(&mut v);
    v.to_string()
}

#[test]
fn solve_prints_the_check_value_of_interfaces_md() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(&dir, "example.json", EXAMPLE);
    let (code, stdout, stderr) = platoon(&["solve", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["status"], "optimal");
    assert!((v["objective"].as_f64().unwrap() - 25.352198606).abs() < 1e-8);
    for key in ["u", "xi_E", "w"] {
        assert_eq!(v[key].as_array().unwrap().len(), 7, "{key}");
    }
    for key in ["a", "v", "dd", "dv"] {
        assert_eq!(v[key].as_array().unwrap().len(), 8, "{key}");
    }
    assert!(v["nodes"].as_u64().unwrap() >= 1);
    assert!(v["solve_time_us"].as_f64().unwrap() > 0.0);
}

/// The value of a variable of the LP file (named `role_step` or `w_level_step`) at the
/// plan `plan` that `platoon solve` printed.
fn plan_value(plan: &Value, name: &str) -> f64 {
    let parts: Vec<&str> = name.split('_').collect();
    let index = |s: &str| s.parse::<usize>().unwrap();
    let key = match parts[0] {
        "objective" => return 1.0, // objective_constant, fixed at 1

        "w" => {
            return plan["w"][index(parts[2])][index(parts[1])]
                .as_f64()
                .unwrap()
        }
        "xiE" => "xi_E",
        role => role,
    };
    plan[key][index(parts[1])]
        .as_f64()
        .unwrap_or_else(|| panic!("{name} is not in the plan"))
}

/// The objective of an LP file (`obj: ... [ ... ] / 2 ...` up to `Subject To`) at `plan`.
fn lp_objective_at(lp: &str, plan: &Value) -> f64 {
    let start = lp.find("obj:").expect("an objective") + 4;
    let end = lp.find("Subject To").expect("rows");
    let tokens: Vec<&str> = lp[start..end].split_whitespace().collect();
    let (mut sum, mut sign, mut half, mut i) = (0.0, 1.0, 1.0, 0);
    while i < tokens.len() {
        match tokens[i] {
            "+" => sign = 1.0,
            "-" => sign = -1.0,
            "[" => half = 0.5,
            "]" => {
                assert_eq!(&tokens[i + 1..i + 3], &["/", "2"]);
                half = 1.0;
                i += 2;
            }
            number => {
                let c: f64 = number.parse().unwrap();
                match tokens.get(i + 1) {
                    Some(&name) if tokens.get(i + 2) == Some(&"^") => {
                        sum += sign * half * c * plan_value(plan, name).powi(2);
                        i += 3;
                    }
                    Some(&name) if !matches!(name, "+" | "-" | "[") => {
                        sum += sign * c * plan_value(plan, name);
                        i += 1;
                    }
                    _ => sum += sign * c,
                }
                sign = 1.0;
            }
        }
        i += 1;
    }
    sum
}

/// A case-3 step problem whose objective has a constant (levels decided by presolve).
const WITH_CONSTANT: &str = include_str!("../shared/tests/data/case3/t272-v5.json");

#[test]
fn solve_writes_the_problem_it_solved_as_an_lp_file() {
    for (name, text) in [("example", EXAMPLE), ("with-constant", WITH_CONSTANT)] {
        solve_and_read_back_the_lp_file(name, text);
    }
}

/// `platoon solve FILE --write-lp LP`.
fn solve_writing_lp(file: &std::path::Path, lp: &std::path::Path) -> (i32, String, String) {
    platoon(&[
        "solve",
        file.to_str().unwrap(),
        "--write-lp",
        lp.to_str().unwrap(),
    ])
}

fn solve_and_read_back_the_lp_file(name: &str, text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let file = write(&dir, &format!("{name}.json"), text);
    let lp_path = dir.path().join(format!("{name}.lp"));
    let (code, stdout, stderr) = solve_writing_lp(&file, &lp_path);
    assert_eq!(code, 0, "{stderr}");
    let plan: Value = serde_json::from_str(stdout.trim()).unwrap();
    let lp = std::fs::read_to_string(&lp_path).unwrap();
    for section in ["Minimize", "Subject To", "Bounds", "Binaries", "End"] {
        assert!(lp.lines().any(|l| l == section), "no {section} section");
    }
    if name == "with-constant" {
        assert!(lp.contains(" objective_constant = 1e0\n"), "{lp}");
    }
    // The file's objective, read by this test alone, gives the printed objective at the
    // printed plan: the file is the problem that was solved, constants included.
    let objective = plan["objective"].as_f64().unwrap();
    let at_plan = lp_objective_at(&lp, &plan);
    assert!(
        (at_plan - objective).abs() <= 1e-9 * objective.abs().max(1.0),
        "{at_plan} != {objective}"
    );
    // Writing the file does not change the answer.
    let (_, plain, _) = platoon(&["solve", file.to_str().unwrap()]);
    let plain: Value = serde_json::from_str(plain.trim()).unwrap();
    assert_eq!(plain["objective"], plan["objective"]);
    assert_eq!(plain["u"], plan["u"]);

    let unwritable = dir.path().join("no-such-dir").join("x.lp");
    let (code, stdout, stderr) = solve_writing_lp(&file, &unwritable);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.is_empty());
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("x.lp") && stderr.contains("cannot write"),
        "{stderr}"
    );
}

#[test]
fn solve_reports_infeasible_with_its_fallback() {
    let dir = tempfile::tempdir().unwrap();
    let text = edited(|v| {
        v["x0"] = serde_json::json!([5.0, 0.0, 2.75]);
        v["v0"] = 34.0.into();
        v["u_prev"] = 2.75.into();
        v["pred_accel"] = serde_json::json!(vec![0.0; 7]);
        v["levels"] = serde_json::json!(vec![vec![0.0]; 7]);
        v["probs"] = serde_json::json!(vec![vec![1.0]; 7]);
    });
    let file = write(&dir, "infeasible.json", &text);
    let (code, stdout, _) = platoon(&["solve", file.to_str().unwrap()]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["status"], "infeasible");
    assert!(v["objective"].is_null());
    assert_eq!(v["fallback"]["u"], -4.0);
    assert_eq!(v["fallback"]["mode"], 1);
}

#[test]
fn solve_with_a_tiny_node_budget_reports_budget_exhausted() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(&dir, "example.json", EXAMPLE);
    let (code, stdout, _) = platoon(&["solve", file.to_str().unwrap(), "--node-budget", "1"]);
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["status"], "budget_exhausted");
    assert_eq!(v["nodes"], 1);
}

/// Each bad instance must exit 2 with one stderr line naming the file and the field.
#[test]
fn bad_instances_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "missing-horizon",
            edited(|v| {
                v["params"].as_object_mut().unwrap().remove("horizon");
            }),
            "params.horizon",
        ),
        (
            "missing-x0",
            edited(|v| {
                v.as_object_mut().unwrap().remove("x0");
            }),
            "x0",
        ),
        (
            "short-pred",
            edited(|v| v["pred_accel"] = serde_json::json!([0.0, 1.0])),
            "pred_accel",
        ),
        (
            "x0-length",
            edited(|v| v["x0"] = serde_json::json!([0.0, 1.0])),
            "x0",
        ),
        (
            "probs-sum",
            edited(|v| v["probs"][3] = serde_json::json!([0.2, 0.6, 0.1])),
            "probs[3]",
        ),
        (
            "probs-length",
            edited(|v| v["probs"][4] = serde_json::json!([0.5, 0.5])),
            "probs[4]",
        ),
        ("nan", EXAMPLE.replace("\"v0\": 21.4", "\"v0\": NaN"), "v0"),
        (
            "infinite",
            EXAMPLE.replace("\"v0\": 21.4", "\"v0\": 1e999"),
            "v0",
        ),
        (
            "negative-ts",
            edited(|v| v["params"]["ts"] = (-0.1).into()),
            "params.ts",
        ),
        (
            "unknown",
            edited(|v| v["params"]["speed"] = 1.0.into()),
            "params.speed",
        ),
        (
            "wrong-type",
            edited(|v| v["params"]["horizon"] = "seven".into()),
            "params.horizon",
        ),
        ("garbage", "{ this is not json".into(), "example"),
    ];
    for (name, text, field) in cases {
        let file = write(&dir, &format!("{name}.json"), &text);
        let (code, stdout, stderr) = platoon(&["solve", file.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {stderr}");
        assert!(stdout.is_empty(), "{name}");
        assert_eq!(
            stderr.trim().lines().count(),
            1,
            "{name}: one line: {stderr}"
        );
        assert!(
            stderr.contains(&format!("{name}.json")),
            "{name}: file named: {stderr}"
        );
        if field != "example" {
            assert!(
                stderr.contains(field),
                "{name}: field {field} named: {stderr}"
            );
        }
        assert!(!stderr.contains("panicked"), "{name}");
    }
    let (code, _, stderr) = platoon(&["solve", "/nonexistent/instance.json"]);
    assert_eq!(code, 2, "{stderr}");
}

#[test]
fn gp_fits_the_check_window_of_the_spec() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        &dir,
        "window.json",
        r#"{"times": [-0.4, -0.3, -0.2, -0.1, 0.0], "speeds": [20, 20, 20, 19.6, 19.2], "query": [0.5, 1.0]}"#,
    );
    let (code, stdout, stderr) = platoon(&["gp", file.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(stdout.trim()).unwrap();
    let close = |key: &str, want: f64, rel: f64| {
        let got = v[key].as_f64().unwrap();
        assert!(
            (got - want).abs() <= rel * want.abs(),
            "{key}: {got} vs {want}"
        );
    };
    close("lengthscale", 1.4431, 1e-3);
    close("signal_var", 174.39, 1e-3);
    close("noise_var", 0.0044475, 1e-3);
    close("log_marginal_likelihood", -4.402967, 1e-5);
    let mean = v["mean"].as_array().unwrap();
    let std = v["std"].as_array().unwrap();
    assert!((mean[0].as_f64().unwrap() - 15.0079).abs() < 1e-3);
    assert!((mean[1].as_f64().unwrap() - 8.9947).abs() < 1e-3);
    assert!((std[0].as_f64().unwrap() - 0.88019).abs() < 1e-4);
    assert!((std[1].as_f64().unwrap() - 2.87964).abs() < 1e-4);
}

#[test]
fn bad_gp_inputs_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("missing", r#"{"times": [0.0], "speeds": [1.0]}"#, "query"),
        (
            "lengths",
            r#"{"times": [0.0, 0.1], "speeds": [1.0], "query": []}"#,
            "speeds",
        ),
        (
            "empty",
            r#"{"times": [], "speeds": [], "query": []}"#,
            "times",
        ),
        (
            "type",
            r#"{"times": "now", "speeds": [1.0], "query": []}"#,
            "times",
        ),
        (
            "unknown",
            r#"{"times": [0.0], "speeds": [1.0], "query": [], "kernel": 1}"#,
            "kernel",
        ),
        (
            "nan",
            r#"{"times": [0.0], "speeds": [NaN], "query": []}"#,
            "speeds",
        ),
    ];
    for (name, text, field) in cases {
        let file = write(&dir, &format!("{name}.json"), text);
        let (code, _, stderr) = platoon(&["gp", file.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.contains(field), "{name}: {field} in {stderr}");
    }
}
