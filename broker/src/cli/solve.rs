//! `platoon solve FILE`: one step problem, solved exactly, printed as JSON.

use std::path::Path;
use std::time::Instant;

use platoon_shared::fallback::fallback;
use platoon_shared::miqp::{
    solve_step, solve_step_reference, SearchOptions, SearchStatus, SolveOptions, StepOutcome,
};
use platoon_shared::step::mld::build;
use platoon_shared::step::StepInstance;
use serde_json::{json, Value};

use super::CliError;
use crate::input::{read_json, InputError};

/// Reads, validates and solves the instance at `file`; prints the result on stdout. With
/// `write_lp`, also writes the problem it solved to that file (LP format).
pub fn run(
    file: &Path,
    node_budget: u64,
    reference: bool,
    write_lp: Option<&Path>,
) -> Result<(), CliError> {
    platoon_wire::memory::lock_for_real_time(platoon_wire::memory::SOLVE_HEAP_RESERVE);
    platoon_shared::qp::detect_cpu_features();
    let inst: StepInstance = read_json(file)?;
    inst.validate()
        .map_err(|e| InputError::new(file, e.field, e.message))?;
    let options = SolveOptions {
        search: SearchOptions {
            node_budget,
            ..SearchOptions::default()
        },
        ..SolveOptions::default()
    };
    // solve_time_us: from the parsed instance to the solution (interfaces.md).
    let start = Instant::now();
    let out = if reference {
        solve_step_reference(&inst, &options)
    } else {
        solve_step(&inst, &options)
    };
    let solve_time_us = start.elapsed().as_secs_f64() * 1e6;
    if let Some(lp) = write_lp {
        // Built a second time, after the timed solve (a build before it would warm the
        // build's code); the build is deterministic, so this is the problem just solved.
        let problem = build(&inst, options.big_m);
        std::fs::write(
            lp,
            problem.to_lp(&format!("platoon step problem {}", file.display())),
        )
        .map_err(|source| CliError::Output {
            path: lp.to_path_buf(),
            what: "LP file",
            source,
        })?;
    }
    let report = result_json(&inst, &out, solve_time_us);
    println!("{report}");
    Ok(())
}

/// The JSON object `solve` prints for the outcome `out` of instance `inst`.
fn result_json(inst: &StepInstance, out: &StepOutcome, solve_time_us: f64) -> Value {
    let status = match out.status {
        SearchStatus::Optimal => "optimal",
        SearchStatus::Infeasible => "infeasible",
        SearchStatus::BudgetExhausted => "budget_exhausted",
        SearchStatus::NumericalError => "numerical_error",
    };
    let mut report = json!({
        "status": status,
        "nodes": out.nodes,
        "solve_time_us": solve_time_us,
    });
    let Value::Object(map) = &mut report else {
        return report;
    };
    match &out.solution {
        Some(sol) => {
            map.insert("objective".into(), json!(sol.objective));
            map.insert("u".into(), json!(sol.u));
            map.insert("a".into(), json!(sol.a));
            map.insert("v".into(), json!(sol.v));
            map.insert("dd".into(), json!(sol.dd));
            map.insert("dv".into(), json!(sol.dv));
            map.insert("xi_E".into(), json!(sol.xi_big_e));
            map.insert("w".into(), json!(sol.w(inst)));
            if out.status == SearchStatus::BudgetExhausted {
                map.insert("incumbent".into(), Value::Bool(true));
            }
        }
        None => {
            map.insert("objective".into(), Value::Null);
            // What a vehicle would apply at this tick with no plan to fall back on.
            let fb = fallback(inst, 0, None);
            map.insert(
                "fallback".into(),
                json!({"u": fb.u, "mode": fb.mode, "rule": format!("{:?}", fb.rule),
                       "broadcast": fb.broadcast}),
            );
        }
    }
    if out.engine_trouble > 0 {
        map.insert("engine_trouble".into(), json!(out.engine_trouble));
    }
    report
}
