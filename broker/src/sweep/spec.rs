//! The sweep spec (sweeps.md section 1): a base config, seeds, overrides, variants and
//! axes, read from TOML and expanded into the list of runs.
//!
//! Expansion is the contract outside tools rely on: runs are variants (slowest) x each
//! axis in file order x seeds (fastest), run k is the k-th of that order, and each run's
//! config is the base, then `set`, then its variant's `set`, then its axis values, then
//! its seed, validated like a config file. Every run is resolved before anything runs,
//! so a bad combination is an error naming the variant and the axis values, not a failure
//! an hour into a cluster job.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use platoon_shared::config::{ConfigError, LoadedConfig, Override};

use crate::input::InputError;

/// Most seeds of one sweep.
pub const MAX_SEEDS: u64 = 10_000_000;
/// Most runs of one sweep.
pub const MAX_RUNS: usize = 10_000_000;

/// `seeds = { from, count }` or `seeds = [..]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
enum SeedsFile {
    Range { from: u64, count: u64 },
    List(Vec<u64>),
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VariantFile {
    name: String,
    #[serde(default)]
    set: toml::Table,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisFile {
    key: String,
    values: Vec<toml::Value>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    base: String,
    seeds: SeedsFile,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    variant: Vec<VariantFile>,
    #[serde(default)]
    axis: Vec<AxisFile>,
}

/// A named set of overrides.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Its name.
    pub name: String,
    /// Its overrides, as (dotted key, value).
    pub set: Vec<(String, toml::Value)>,
}

/// A config key and the values a sweep gives it.
#[derive(Clone, Debug)]
pub struct Axis {
    /// The dotted config key.
    pub key: String,
    /// Its values, in order.
    pub values: Vec<toml::Value>,
}

/// A parsed sweep spec.
#[derive(Clone, Debug)]
pub struct SweepSpec {
    /// The spec file.
    pub path: PathBuf,
    /// Its text, exactly as read (copied to `DIR/spec.toml`).
    pub text: String,
    /// The base config, resolved against the spec's folder.
    pub base: PathBuf,
    /// The seeds, in order.
    pub seeds: Vec<u64>,
    /// Overrides of every run.
    pub set: Vec<(String, toml::Value)>,
    /// `--set` overrides of the command line, applied after `set`.
    pub cli_set: Vec<Override>,
    /// The variants (none: one unnamed variant).
    pub variants: Vec<Variant>,
    /// The axes, in file order.
    pub axes: Vec<Axis>,
}

/// One run of a sweep, resolved.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// Its index k in the sweep's order.
    pub index: usize,
    /// Its variant's name.
    pub variant: Option<String>,
    /// Its axis values and seed, in axis order, the seed last.
    pub params: Vec<(String, toml::Value)>,
    /// Its resolved config.
    pub loaded: LoadedConfig,
}

/// A spec error naming the spec file and the field.
fn bad(path: &Path, field: &str, message: impl Into<String>) -> InputError {
    InputError::new(path, field, message)
}

/// `table` as dotted keys in order (nested tables flattened: `{ channel = { model = .. } }`
/// is `channel.model`).
fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (key, value) in table {
        let dotted = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(inner) => flatten(&dotted, inner, out),
            v => out.push((dotted, v.clone())),
        }
    }
}

impl SweepSpec {
    /// Reads and checks the spec at `path` (its shape; the runs are checked by
    /// [`SweepSpec::plan`]).
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| bad(path, "", format!("cannot read: {e}")))?;
        let file: SpecFile = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
            let message = e.message().replace('\n', " ");
            let at = line.map_or(String::new(), |l| format!(" (line {l})"));
            bad(path, "", format!("{message}{at}"))
        })?;
        let seeds = match file.seeds {
            SeedsFile::Range { from, count } => {
                if count == 0 || count > MAX_SEEDS {
                    return Err(bad(
                        path,
                        "seeds.count",
                        format!("must be from 1 to {MAX_SEEDS}"),
                    ));
                }
                let Some(last) = from
                    .checked_add(count - 1)
                    .filter(|&l| l <= i64::MAX as u64)
                else {
                    return Err(bad(path, "seeds.from", "the seeds go beyond 2^63 - 1"));
                };
                (from..=last).collect()
            }
            SeedsFile::List(list) => {
                if list.is_empty() || list.len() as u64 > MAX_SEEDS {
                    return Err(bad(path, "seeds", format!("needs 1 to {MAX_SEEDS} seeds")));
                }
                list
            }
        };
        let mut set = Vec::new();
        flatten("", &file.set, &mut set);
        let mut variants = Vec::new();
        for (i, v) in file.variant.iter().enumerate() {
            if v.name.trim().is_empty() {
                return Err(bad(path, &format!("variant[{i}].name"), "is empty"));
            }
            if variants.iter().any(|w: &Variant| w.name == v.name) {
                return Err(bad(
                    path,
                    &format!("variant[{i}].name"),
                    format!("{:?} names two variants", v.name),
                ));
            }
            let mut vset = Vec::new();
            flatten("", &v.set, &mut vset);
            variants.push(Variant {
                name: v.name.clone(),
                set: vset,
            });
        }
        let mut axes: Vec<Axis> = Vec::new();
        for (i, a) in file.axis.iter().enumerate() {
            let field = |name: &str| format!("axis[{i}].{name}");
            if a.key == "seed" {
                return Err(bad(
                    path,
                    &field("key"),
                    "the seeds are `seeds`, not an axis",
                ));
            }
            if axes.iter().any(|b| b.key == a.key) {
                return Err(bad(
                    path,
                    &field("key"),
                    format!("{} is already an axis", a.key),
                ));
            }
            if a.values.is_empty() {
                return Err(bad(path, &field("values"), "is empty"));
            }
            if let Some(j) = a.values.iter().position(toml::Value::is_table) {
                return Err(bad(
                    path,
                    &format!("axis[{i}].values[{j}]"),
                    "a table is not a value of one key",
                ));
            }
            axes.push(Axis {
                key: a.key.clone(),
                values: a.values.clone(),
            });
        }
        let folder = path.parent().unwrap_or(Path::new(""));
        Ok(Self {
            path: path.to_path_buf(),
            text,
            base: folder.join(&file.base),
            seeds,
            set,
            cli_set: Vec::new(),
            variants,
            axes,
        })
    }

    /// Adds the command line's `--set` overrides (applied after the spec's `set`). They
    /// are part of the sweep: the spec's copy in the results folder records them, so a
    /// folder never mixes runs of different overrides.
    pub fn with_cli_set(mut self, arguments: &[String]) -> Result<Self, ConfigError> {
        self.cli_set = platoon_shared::config::overrides::parse_all(arguments)?;
        for o in &self.cli_set {
            self.text
                .push_str(&format!("\n# platoon sweep run --set {}={}", o.key, o.raw));
        }
        Ok(self)
    }

    /// The number of runs: variants x axis values x seeds.
    pub fn run_count(&self) -> usize {
        let variants = self.variants.len().max(1);
        let axes: usize = self.axes.iter().map(|a| a.values.len()).product();
        variants
            .saturating_mul(axes)
            .saturating_mul(self.seeds.len())
    }

    /// Every run, resolved and validated, in sweep order (`select` keeps the indices it
    /// returns true for; the others are not resolved). Errors name the spec, the variant
    /// and the axis values of the first run whose config is invalid.
    pub fn plan(&self, select: impl Fn(usize) -> bool) -> Result<Vec<PlannedRun>, CliPlanError> {
        let total = self.run_count();
        if total > MAX_RUNS {
            return Err(CliPlanError::Input(bad(
                &self.path,
                "",
                format!("{total} runs; at most {MAX_RUNS}"),
            )));
        }
        let variants: Vec<Option<&Variant>> = if self.variants.is_empty() {
            vec![None]
        } else {
            self.variants.iter().map(Some).collect()
        };
        // One read of the base file for every run.
        let base_text = platoon_files::read_config_text(&self.base)
            .map_err(|e| CliPlanError::Config(Box::new(e)))?;
        let mut runs = Vec::new();
        let mut index = 0;
        for variant in &variants {
            for combination in combinations(&self.axes) {
                for &seed in &self.seeds {
                    if select(index) {
                        runs.push(self.resolve(
                            (&base_text, index),
                            *variant,
                            &combination,
                            seed,
                        )?);
                    }
                    index += 1;
                }
            }
        }
        Ok(runs)
    }

    /// Run `index` of the base config `base_text`: the base with its overrides, in the
    /// spec's order.
    fn resolve(
        &self,
        (base_text, index): (&str, usize),
        variant: Option<&Variant>,
        combination: &[(String, toml::Value)],
        seed: u64,
    ) -> Result<PlannedRun, CliPlanError> {
        let seed_value = toml::Value::Integer(seed as i64);
        // Each override with where it came from, for errors.
        let mut sourced: Vec<(String, &str, &toml::Value)> = Vec::new();
        for (k, v) in &self.set {
            sourced.push(("set".into(), k, v));
        }
        if let Some(v) = variant {
            let at = format!("variant {:?}", v.name);
            for (k, value) in &v.set {
                sourced.push((at.clone(), k, value));
            }
        }
        for (k, v) in combination {
            sourced.push(("axis".into(), k, v));
        }
        sourced.push(("seeds".into(), "seed", &seed_value));
        let describe = || {
            let mut parts: Vec<String> = Vec::new();
            if let Some(v) = variant {
                parts.push(format!("variant {:?}", v.name));
            }
            parts.extend(combination.iter().map(|(k, v)| format!("{k} = {v}")));
            parts.push(format!("seed {seed}"));
            parts.join(", ")
        };
        let mut overrides = Vec::with_capacity(sourced.len() + self.cli_set.len());
        let spec_set = self.set.len();
        for (n, (source, key, value)) in sourced.iter().enumerate() {
            if n == spec_set {
                // The command line's, after the spec's own `set`.
                overrides.extend(self.cli_set.iter().cloned());
            }
            let o = Override::parse(&format!("{key}={value}")).map_err(|e| {
                CliPlanError::Input(bad(&self.path, source, format!("{}: {}", describe(), e)))
            })?;
            overrides.push(o);
        }
        let loaded =
            platoon_files::resolve_config(&self.base, base_text, &overrides).map_err(|e| {
                let source = match &e {
                    // The last to set the key: variant, axis or seed, else the command
                    // line, else the spec's `set`.
                    ConfigError::Override { key, .. } => {
                        let (spec_set, later) = sourced.split_at(self.set.len());
                        later
                            .iter()
                            .rev()
                            .find(|(_, k, _)| k == key)
                            .map(|(s, _, _)| s.clone())
                            .or_else(|| {
                                self.cli_set
                                    .iter()
                                    .any(|o| o.key == *key)
                                    .then(|| "--set".into())
                            })
                            .or_else(|| {
                                spec_set
                                    .iter()
                                    .any(|(_, k, _)| k == key)
                                    .then(|| "set".into())
                            })
                            .unwrap_or_else(|| "set".into())
                    }
                    _ => return CliPlanError::Config(Box::new(e)),
                };
                let message = e.to_string();
                let message = message.strip_prefix("--set ").unwrap_or(&message);
                CliPlanError::Input(bad(
                    &self.path,
                    &source,
                    format!("{}: {message}", describe()),
                ))
            })?;
        let mut params: Vec<(String, toml::Value)> = combination.to_vec();
        params.push(("seed".into(), seed_value));
        Ok(PlannedRun {
            index,
            variant: variant.map(|v| v.name.clone()),
            params,
            loaded,
        })
    }
}

/// Why a sweep's runs could not be resolved.
#[derive(Debug)]
pub enum CliPlanError {
    /// The spec (or a run's combination of overrides) is wrong.
    Input(InputError),
    /// The base config itself is wrong.
    Config(Box<ConfigError>),
}

/// Every combination of the axes' values, the last axis fastest.
fn combinations(axes: &[Axis]) -> Vec<Vec<(String, toml::Value)>> {
    let mut out: Vec<Vec<(String, toml::Value)>> = vec![Vec::new()];
    for axis in axes {
        let mut next = Vec::with_capacity(out.len() * axis.values.len());
        for prefix in &out {
            for value in &axis.values {
                let mut c = prefix.clone();
                c.push((axis.key.clone(), value.clone()));
                next.push(c);
            }
        }
        out = next;
    }
    out
}
