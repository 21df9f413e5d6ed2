//! `platoon gp FILE`: fit the GP speed model to a window and predict (interfaces.md).

use std::path::Path;

use platoon_shared::config::MAX_GP_WINDOW;
use platoon_shared::gp::{fit, GpFitOptions};
use serde::Deserialize;
use serde_json::json;

use super::CliError;
use crate::input::{read_json, InputError};

/// The input of `platoon gp`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GpInput {
    times: Vec<f64>,
    speeds: Vec<f64>,
    query: Vec<f64>,
}

fn finite(file: &Path, name: &str, xs: &[f64]) -> Result<(), InputError> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(InputError::new(
            file,
            format!("{name}[{i}]"),
            "must be a finite number",
        )),
        None => Ok(()),
    }
}

/// Reads the window at `file`, fits, predicts, prints one JSON object.
pub fn run(file: &Path) -> Result<(), CliError> {
    let input: GpInput = read_json(file)?;
    if input.times.is_empty() {
        return Err(InputError::new(file, "times", "needs at least one sample").into());
    }
    if input.times.len() > MAX_GP_WINDOW {
        return Err(InputError::new(
            file,
            "times",
            format!(
                "has {} samples; a GP window holds at most {MAX_GP_WINDOW} (the bound of gp.window)",
                input.times.len()
            ),
        )
        .into());
    }
    if input.speeds.len() != input.times.len() {
        return Err(InputError::new(
            file,
            "speeds",
            format!(
                "has {} entries, times has {}",
                input.speeds.len(),
                input.times.len()
            ),
        )
        .into());
    }
    finite(file, "times", &input.times)?;
    finite(file, "speeds", &input.speeds)?;
    finite(file, "query", &input.query)?;
    let fitted = fit(&input.times, &input.speeds, &GpFitOptions::default())
        .map_err(|e| InputError::new(file, "", e.to_string()))?;
    let (mean, std): (Vec<f64>, Vec<f64>) = input
        .query
        .iter()
        .map(|&t| fitted.posterior.predict(t))
        .unzip();
    let report = json!({
        "lengthscale": fitted.hyper.lengthscale,
        "signal_var": fitted.hyper.signal_var,
        "noise_var": fitted.hyper.noise_var,
        "log_marginal_likelihood": fitted.log_marginal_likelihood,
        "mean": mean,
        "std": std,
        "jitter": fitted.posterior.jitter(),
    });
    println!("{report}");
    Ok(())
}
