//! `platoon sweep report DIR...`: the runs of one or more result folders merged, grouped
//! and summarised with confidence intervals (sweeps.md section 3).
//!
//! Folders of one spec merge (a sharded sweep's folders give exactly the unsharded
//! report): duplicate run ids count once, runs are ordered by their index, and groups
//! (a variant and axis values, the seed aside) appear in run-list order. Every number is
//! a pure function of the result lines, so the report of published results can be
//! recomputed by anyone.

use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use platoon_shared::metrics::nearest_rank;
use platoon_shared::metrics::text_table::text_table;

use super::interval::{clopper_pearson, mean_interval};
use super::results::{self, ResultLine, RESULTS, RESULTS_GZ, SPEC_COPY};
use crate::input::InputError;

/// `min`, `p5`, `p50` of a per-run value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Spread {
    /// Smallest.
    pub min: Option<f64>,
    /// 5th percentile (nearest rank).
    pub p5: Option<f64>,
    /// Median (nearest rank).
    pub p50: Option<f64>,
}

/// `mean` and `max` over follower values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeanMax {
    /// Mean.
    pub mean: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
}

/// A group's axis values in the spec's axis order (a JSON object in that order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxisValues(pub Vec<(String, Value)>);

impl AxisValues {
    /// The value of axis `key`.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.0.iter().find(|(k, _)| k == key).map(|(_, v)| v)
    }

    /// Takes axis `key` out.
    pub fn remove(&mut self, key: &str) -> Option<Value> {
        let i = self.0.iter().position(|(k, _)| k == key)?;
        Some(self.0.remove(i).1)
    }

    /// The axes, in order.
    pub fn keys(&self) -> impl Iterator<Item = &String> {
        self.0.iter().map(|(k, _)| k)
    }

    /// (axis, value), in order.
    pub fn iter(&self) -> impl Iterator<Item = (&String, &Value)> {
        self.0.iter().map(|(k, v)| (k, v))
    }
}

impl Serialize for AxisValues {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.iter())
    }
}

/// The axis keys of a spec's text, in file order.
fn axis_order(spec: &str) -> Vec<String> {
    let table: toml::Table = toml::from_str(spec).unwrap_or_default();
    table
        .get("axis")
        .and_then(toml::Value::as_array)
        .map(|axes| {
            axes.iter()
                .filter_map(|a| a.get("key").and_then(toml::Value::as_str))
                .map(String::from)
                .collect()
        })
        .unwrap_or_default()
}

/// One group of runs: a variant and axis values, every seed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Group {
    /// The variant.
    pub variant: Option<String>,
    /// The axis values (the seed aside), in the spec's axis order.
    pub params: AxisValues,
    /// Runs with a summary.
    pub runs: u64,
    /// Runs with at least one collision.
    pub collision_runs: u64,
    /// `collision_runs / runs`.
    pub p_collision: Option<f64>,
    /// Its exact two-sided 95 % Clopper-Pearson interval.
    pub ci95: Option<[f64; 2]>,
    /// Collision episodes per run.
    pub collisions_per_run: Option<f64>,
    /// Each run's smallest gap over its followers (m).
    pub min_gap: Spread,
    /// Emergency ticks per follower and run.
    pub emergency_ticks: Option<f64>,
    /// Every follower's `string_gain_l2` over the runs.
    pub string_gain_l2: MeanMax,
    /// Each run's smallest time to collision: its 5th percentile (s).
    pub min_ttc: Option<f64>,
    /// Delivered / scheduled packets, mean over the runs.
    pub delivered_ratio: Option<f64>,
    /// Ticks at the lowest input per follower and run (`hard_brake_ticks`).
    pub hard_brake_ticks: Option<f64>,
    /// Followers' RMS jerk (m/s^3), mean over follower-runs.
    pub jerk_rms: Option<f64>,
    /// Its 95 % interval: mean ± 1.96 standard errors of the runs' own means (the runs
    /// are independent, the followers of one run are not).
    pub jerk_rms_ci95: Option<[f64; 2]>,
    /// Runs in which the safety shield lowered some input; `None` when no run had the
    /// shield on.
    pub shield_runs: Option<u64>,
    /// `shield_runs / runs` with its exact 95 % Clopper-Pearson interval.
    pub shield_ci95: Option<[f64; 2]>,
    /// Ticks in which the shield lowered the input, per follower and run.
    pub shield_ticks: Option<f64>,
    /// Runs that failed.
    pub runs_with_error: u64,
}

/// A sweep report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepReport {
    /// The spec, as copied into the folder(s).
    pub spec: String,
    /// Distinct runs read.
    pub runs: usize,
    /// The groups, in run-list order.
    pub groups: Vec<Group>,
}

/// The results file of `dir`: `runs.jsonl`, else `runs.jsonl.gz`.
fn results_file(dir: &Path) -> Result<PathBuf, InputError> {
    for name in [RESULTS, RESULTS_GZ] {
        let path = dir.join(name);
        if path.exists() {
            return Ok(path);
        }
    }
    Err(InputError::new(
        dir,
        "",
        format!("holds no {RESULTS} (or {RESULTS_GZ}): not a sweep's results folder"),
    ))
}

/// The distinct result lines of `dirs` (one spec), ordered by run index.
pub fn merged_lines(dirs: &[PathBuf]) -> Result<(String, Vec<ResultLine>), InputError> {
    let mut spec: Option<(PathBuf, String)> = None;
    let mut seen = HashSet::new();
    let mut lines = Vec::new();
    for dir in dirs {
        let copy = dir.join(SPEC_COPY);
        let text = std::fs::read_to_string(&copy).map_err(|e| {
            InputError::new(&copy, "", format!("cannot read the sweep's spec: {e}"))
        })?;
        match &spec {
            Some((first, t)) if *t != text => {
                return Err(InputError::new(
                    &copy,
                    "",
                    format!(
                        "another spec than {}: results of two sweeps do not merge",
                        first.display()
                    ),
                ))
            }
            Some(_) => {}
            None => spec = Some((copy.clone(), text)),
        }
        let file = results_file(dir)?;
        let read = results::read(&file)?;
        if read.partial_tail {
            tracing::warn!("{}: a partial last line was ignored", file.display());
        }
        for line in read.lines {
            if seen.insert(line.run_id.clone()) {
                lines.push(line);
            }
        }
    }
    lines.sort_by_key(|l| l.index);
    let text = spec.map(|(_, t)| t).unwrap_or_default();
    Ok((text, lines))
}

/// The report of `lines` (ordered by index) of the spec `spec`.
pub fn report(spec: &str, lines: &[ResultLine]) -> SweepReport {
    let axes = axis_order(spec);
    let mut order: Vec<String> = Vec::new();
    let mut groups: BTreeMap<String, Vec<&ResultLine>> = BTreeMap::new();
    for line in lines {
        let mut params = line.params.clone();
        params.remove("seed");
        let key = serde_json::json!([line.variant, params]).to_string();
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(line);
    }
    SweepReport {
        spec: spec.to_string(),
        runs: lines.len(),
        groups: order.iter().map(|k| group(&groups[k], &axes)).collect(),
    }
}

/// The numbers of one group, its axis values in the order of `axes` (others after them).
fn group(lines: &[&ResultLine], axes: &[String]) -> Group {
    let mut rest = lines[0].params.clone();
    rest.remove("seed");
    let mut params = AxisValues::default();
    for key in axes {
        if let Some(v) = rest.remove(key) {
            params.0.push((key.clone(), v));
        }
    }
    params.0.extend(rest);
    let summaries: Vec<&Value> = lines.iter().filter_map(|l| l.summary.as_ref()).collect();
    let runs = summaries.len() as u64;
    let numbers = |v: &Value| -> Vec<f64> {
        v.as_array()
            .map(|a| a.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    };
    let episodes: Vec<u64> = summaries
        .iter()
        .map(|s| s["collisions"].as_array().map_or(0, |a| a.len() as u64))
        .collect();
    let collision_runs = episodes.iter().filter(|&&e| e > 0).count() as u64;
    let min_gaps: Vec<f64> = summaries
        .iter()
        .filter_map(|s| numbers(&s["min_gap"]).into_iter().reduce(f64::min))
        .collect();
    let (mut emergency, mut follower_runs) = (0.0, 0.0);
    let mut gains = Vec::new();
    let mut ttcs = Vec::new();
    let mut ratios = Vec::new();
    for s in &summaries {
        let e = numbers(&s["emergency_ticks"]);
        follower_runs += e.len() as f64;
        emergency += e.iter().sum::<f64>();
        gains.extend(numbers(&s["string_gain_l2"]));
        if let Some(t) = numbers(&s["min_ttc"]).into_iter().reduce(f64::min) {
            ttcs.push(t);
        }
        let scheduled = s["packets_scheduled"].as_f64().unwrap_or(0.0);
        if scheduled > 0.0 {
            ratios.push(s["packets_delivered"].as_f64().unwrap_or(0.0) / scheduled);
        }
    }
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let comfort = Comfort::of(&summaries);
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v
    };
    let min_gaps = sorted(min_gaps);
    let ttcs = sorted(ttcs);
    Group {
        variant: lines[0].variant.clone(),
        params,
        runs,
        collision_runs,
        p_collision: (runs > 0).then(|| collision_runs as f64 / runs as f64),
        ci95: clopper_pearson(collision_runs, runs),
        collisions_per_run: (runs > 0).then(|| episodes.iter().sum::<u64>() as f64 / runs as f64),
        min_gap: Spread {
            min: min_gaps.first().copied(),
            p5: nearest_rank(&min_gaps, 0.05),
            p50: nearest_rank(&min_gaps, 0.5),
        },
        emergency_ticks: (follower_runs > 0.0).then(|| emergency / follower_runs),
        string_gain_l2: MeanMax {
            mean: mean(&gains),
            max: gains.iter().copied().reduce(f64::max),
        },
        min_ttc: nearest_rank(&ttcs, 0.05),
        delivered_ratio: mean(&ratios),
        hard_brake_ticks: comfort.hard_brake_ticks,
        jerk_rms: comfort.jerk_rms,
        jerk_rms_ci95: comfort.jerk_rms_ci95,
        shield_runs: comfort.shield_runs,
        shield_ci95: comfort.shield_runs.and_then(|k| clopper_pearson(k, runs)),
        shield_ticks: comfort.shield_ticks,
        runs_with_error: lines.iter().filter(|l| l.error.is_some()).count() as u64,
    }
}

/// Comfort and the shield's interventions over a group's runs.
struct Comfort {
    hard_brake_ticks: Option<f64>,
    jerk_rms: Option<f64>,
    jerk_rms_ci95: Option<[f64; 2]>,
    shield_runs: Option<u64>,
    shield_ticks: Option<f64>,
}

impl Comfort {
    fn of(summaries: &[&Value]) -> Self {
        let numbers = |v: &Value| -> Vec<f64> {
            v.as_array()
                .map(|a| a.iter().filter_map(Value::as_f64).collect())
                .unwrap_or_default()
        };
        let per_follower = |key: &str| -> Option<f64> {
            let all: Vec<f64> = summaries.iter().flat_map(|s| numbers(&s[key])).collect();
            (!all.is_empty()).then(|| all.iter().sum::<f64>() / all.len() as f64)
        };
        let run_means: Vec<f64> = summaries
            .iter()
            .filter_map(|s| {
                let j = numbers(&s["jerk_rms"]);
                (!j.is_empty()).then(|| j.iter().sum::<f64>() / j.len() as f64)
            })
            .collect();
        let shielded: Vec<&&Value> = summaries
            .iter()
            .filter(|s| s["params"]["shield"] == Value::Bool(true))
            .collect();
        let shield_runs = (!shielded.is_empty()).then(|| {
            shielded
                .iter()
                .filter(|s| numbers(&s["shield_ticks"]).iter().any(|&t| t > 0.0))
                .count() as u64
        });
        Comfort {
            hard_brake_ticks: per_follower("hard_brake_ticks"),
            jerk_rms: per_follower("jerk_rms"),
            jerk_rms_ci95: mean_interval(&run_means),
            shield_runs,
            shield_ticks: shield_runs.and_then(|_| per_follower("shield_ticks")),
        }
    }
}

/// `x` with `d` decimals (in exponent form from 10^5 on), `-` without a value.
fn show(x: Option<f64>, d: usize) -> String {
    match x {
        None => "-".to_string(),
        Some(x) if x.abs() >= 1e5 => format!("{x:.2e}"),
        Some(x) => format!("{x:.d$}"),
    }
}

/// A group's name: its variant and axis values.
pub fn group_name(g: &Group) -> String {
    let mut parts: Vec<String> = g.variant.iter().cloned().collect();
    parts.extend(g.params.iter().map(|(k, v)| match v {
        Value::String(s) => format!("{k}={s}"),
        v => format!("{k}={v}"),
    }));
    if parts.is_empty() {
        "all runs".to_string()
    } else {
        parts.join(" ")
    }
}

/// The columns of the plain and the Markdown table (the same numbers in both); the
/// shield's only when some run had it on.
fn columns(shield: bool) -> Vec<&'static str> {
    let mut c = vec![
        "group",
        "runs",
        "runs with a collision",
        "p(collision)",
        "95 % interval",
        "min gap p5 [m]",
        "emergency ticks per follower",
        "hard-brake ticks per follower",
        "jerk RMS [m/s^3]",
        "max string gain",
        "min TTC p5 [s]",
        "delivered",
    ];
    if shield {
        c.extend([
            "shield runs",
            "shield runs 95 % interval",
            "shield ticks per follower",
        ]);
    }
    c
}

/// `[lo, hi]` with `d` decimals, `-` without an interval.
fn interval(ci: Option<[f64; 2]>, d: usize) -> String {
    ci.map_or("-".to_string(), |[lo, hi]| format!("[{lo:.d$}, {hi:.d$}]"))
}

/// A group's cells under [`columns`].
fn cells(g: &Group, shield: bool) -> Vec<String> {
    let mut c = vec![
        group_name(g),
        g.runs.to_string(),
        g.collision_runs.to_string(),
        show(g.p_collision, 4),
        interval(g.ci95, 4),
        show(g.min_gap.p5, 2),
        show(g.emergency_ticks, 1),
        show(g.hard_brake_ticks, 1),
        match g.jerk_rms_ci95 {
            Some(_) => format!("{} {}", show(g.jerk_rms, 3), interval(g.jerk_rms_ci95, 3)),
            None => show(g.jerk_rms, 3),
        },
        show(g.string_gain_l2.max, 2),
        show(g.min_ttc, 2),
        show(g.delivered_ratio, 3),
    ];
    if shield {
        c.extend([
            g.shield_runs.map_or("-".to_string(), |k| k.to_string()),
            interval(g.shield_ci95, 4),
            show(g.shield_ticks, 2),
        ]);
    }
    c
}

impl SweepReport {
    /// The human-readable table: a line of totals, then the groups in aligned columns.
    pub fn table(&self) -> String {
        let shield = self.has_shield();
        let rows = self.groups.iter().map(|g| cells(g, shield));
        let mut out = format!("{} runs, {} groups\n", self.runs, self.groups.len());
        out.push_str(&text_table(columns(shield), rows));
        out
    }

    /// The groups as a Markdown table (what docs/results.md publishes, and a test
    /// recomputes from the committed results).
    pub fn markdown(&self) -> String {
        let shield = self.has_shield();
        let columns = columns(shield);
        let mut out = format!(
            "| {} |\n|{}\n",
            columns.join(" | "),
            "---|".repeat(columns.len())
        );
        for g in &self.groups {
            out.push_str(&format!("| {} |\n", cells(g, shield).join(" | ")));
        }
        out
    }

    /// Whether some group's runs had the shield on.
    fn has_shield(&self) -> bool {
        self.groups.iter().any(|g| g.shield_runs.is_some())
    }

    /// One CSV row per group.
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut keys: Vec<String> = Vec::new();
        for g in &self.groups {
            for k in g.params.keys() {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        let mut w = csv::Writer::from_path(path)?;
        let mut header = vec!["variant".to_string()];
        header.extend(keys.iter().cloned());
        header.extend(
            [
                "runs",
                "collision_runs",
                "p_collision",
                "ci95_lo",
                "ci95_hi",
                "collisions_per_run",
                "min_gap_min",
                "min_gap_p5",
                "min_gap_p50",
                "emergency_ticks",
                "string_gain_l2_mean",
                "string_gain_l2_max",
                "min_ttc_p5",
                "delivered_ratio",
                "hard_brake_ticks",
                "jerk_rms",
                "jerk_rms_ci95_lo",
                "jerk_rms_ci95_hi",
                "shield_runs",
                "shield_ci95_lo",
                "shield_ci95_hi",
                "shield_ticks",
                "runs_with_error",
            ]
            .map(String::from),
        );
        w.write_record(&header)?;
        let cell = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
        for g in &self.groups {
            let mut row = vec![g.variant.clone().unwrap_or_default()];
            for k in &keys {
                row.push(match g.params.get(k) {
                    Some(Value::String(s)) => s.clone(),
                    Some(v) => v.to_string(),
                    None => String::new(),
                });
            }
            row.extend([
                g.runs.to_string(),
                g.collision_runs.to_string(),
                cell(g.p_collision),
                cell(g.ci95.map(|c| c[0])),
                cell(g.ci95.map(|c| c[1])),
                cell(g.collisions_per_run),
                cell(g.min_gap.min),
                cell(g.min_gap.p5),
                cell(g.min_gap.p50),
                cell(g.emergency_ticks),
                cell(g.string_gain_l2.mean),
                cell(g.string_gain_l2.max),
                cell(g.min_ttc),
                cell(g.delivered_ratio),
                cell(g.hard_brake_ticks),
                cell(g.jerk_rms),
                cell(g.jerk_rms_ci95.map(|c| c[0])),
                cell(g.jerk_rms_ci95.map(|c| c[1])),
                g.shield_runs.map_or(String::new(), |k| k.to_string()),
                cell(g.shield_ci95.map(|c| c[0])),
                cell(g.shield_ci95.map(|c| c[1])),
                cell(g.shield_ticks),
                g.runs_with_error.to_string(),
            ]);
            w.write_record(&row)?;
        }
        w.flush()
    }
}
