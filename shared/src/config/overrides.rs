//! `--set KEY=VALUE`: changing a config from the command line (scenarios.md section 6).
//!
//! An override is applied to the config's *text*, not to the parsed struct: the edited
//! document goes through exactly the parser and validation a file does, so an override
//! is accepted exactly when the same line written in the file would be, and the text a
//! run log records (the resolved config) is the file as it ran, comments and layout
//! kept, with the overridden values edited in place.
//!
//! The value is parsed as a TOML value, or taken as a string where it is not valid TOML
//! (`channel.model=gilbert-elliott` and `channel.model="gilbert-elliott"` are the same).
//! Keys are dotted paths of bare keys into tables (`tau`, `mpc.q_prob`); array entries
//! (`[[vehicle_override]]`) are not addressed (write them in the file).

use toml_edit::{DocumentMut, Item, Table, Value};

use super::ConfigError;

/// Most `--set` flags of one command line.
pub const MAX_OVERRIDES: usize = 256;
/// Longest `--set` argument, in bytes.
const MAX_ARGUMENT: usize = 64 * 1024;

/// One `--set KEY=VALUE`, parsed.
#[derive(Clone, Debug)]
pub struct Override {
    /// The dotted key as given (`channel.model`).
    pub key: String,
    /// The value as given, after the `=`.
    pub raw: String,
    value: Value,
}

impl Override {
    /// Parses `KEY=VALUE`. Errors name the flag: `--set taux: ...`.
    pub fn parse(argument: &str) -> Result<Self, ConfigError> {
        let Some((key, raw)) = argument.split_once('=') else {
            return Err(error(argument, "expected KEY=VALUE"));
        };
        let key = key.trim();
        if argument.len() > MAX_ARGUMENT {
            return Err(error(key, format!("longer than {MAX_ARGUMENT} bytes")));
        }
        if key.is_empty() {
            return Err(error("", "the key before `=` is empty"));
        }
        let bare = |s: &str| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if !key.split('.').all(bare) {
            return Err(error(
                key,
                "a key is a dotted path of names (letters, digits, `_`, `-`), like mpc.q_prob",
            ));
        }
        Ok(Self {
            key: key.to_string(),
            raw: raw.to_string(),
            value: value_of(raw.trim()),
        })
    }

    /// The key's names, outermost first.
    fn path(&self) -> impl Iterator<Item = &str> {
        self.key.split('.')
    }

    /// Whether this override set the config field `field` (a dotted path as config
    /// errors name them, `mpc.q_follower[1]`), or a table that holds it.
    pub fn covers(&self, field: &str) -> bool {
        let Some(rest) = field.strip_prefix(self.key.as_str()) else {
            return self.key.starts_with(&format!("{field}.")) && !field.is_empty();
        };
        rest.is_empty() || rest.starts_with('.') || rest.starts_with('[')
    }
}

/// Parses every `--set` argument, in order (at most [`MAX_OVERRIDES`]).
pub fn parse_all<S: AsRef<str>>(arguments: &[S]) -> Result<Vec<Override>, ConfigError> {
    if arguments.len() > MAX_OVERRIDES {
        return Err(error("", format!("at most {MAX_OVERRIDES} are accepted")));
    }
    arguments
        .iter()
        .map(|a| Override::parse(a.as_ref()))
        .collect()
}

/// `raw` as a TOML value, or as a string when it is not one.
fn value_of(raw: &str) -> Value {
    let as_toml = format!("v = {raw}");
    if let Ok(doc) = as_toml.parse::<DocumentMut>() {
        if doc.len() == 1 {
            if let Some(Item::Value(v)) = doc.get("v") {
                let mut v = v.clone();
                v.decor_mut().clear();
                return v;
            }
        }
    }
    Value::from(raw)
}

/// The `--set KEY: message` error.
fn error(key: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::Override {
        key: key.to_string(),
        field: String::new(),
        message: message.into(),
    }
}

/// Whether `text` is TOML that `toml_edit` can edit (a config's syntax errors are
/// reported by [`super::parse`], with the file's line and column).
pub fn editable(text: &str) -> bool {
    text.parse::<DocumentMut>().is_ok()
}

/// `text` with every override applied in order (a later one wins), formatting and
/// comments kept. `text` must be [`editable`]. Errors name the flag: a key whose
/// parent is not a table (`--set tau.x=1`).
pub fn apply(text: &str, overrides: &[Override]) -> Result<String, ConfigError> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|_| error("", "the config is not valid TOML"))?;
    if overrides.len() > MAX_OVERRIDES {
        return Err(error("", format!("at most {MAX_OVERRIDES} are accepted")));
    }
    for o in overrides {
        set(doc.as_table_mut(), o)?;
    }
    Ok(doc.to_string())
}

/// Sets `o`'s key in `root`, creating the tables on its way.
fn set(root: &mut Table, o: &Override) -> Result<(), ConfigError> {
    let names: Vec<&str> = o.path().collect();
    let (last, parents) = names.split_last().expect("a parsed key has a name");
    let mut table = root;
    let mut walked = String::new();
    for name in parents {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(name);
        let item = table.entry(name).or_insert_with(|| {
            let mut t = Table::new();
            t.set_implicit(true);
            Item::Table(t)
        });
        if let Item::Value(Value::InlineTable(inline)) = item {
            let t = std::mem::take(inline).into_table();
            *item = Item::Table(t);
        }
        table = item.as_table_mut().ok_or_else(|| {
            error(
                &o.key,
                format!("{walked} is not a table (it holds a value), so it has no keys"),
            )
        })?;
    }
    if matches!(
        table.get(last),
        Some(Item::Table(_) | Item::ArrayOfTables(_))
    ) {
        return Err(error(
            &o.key,
            "names a section, not a value (set the keys inside it one by one)",
        ));
    }
    let mut value = o.value.clone();
    // Replace the value in place: the key keeps its own decor (the comments above it).
    match table.get_mut(last) {
        Some(item) => {
            if let Some(old) = item.as_value() {
                *value.decor_mut() = old.decor().clone();
            }
            *item = Item::Value(value);
        }
        None => {
            value.decor_mut().set_prefix(" ");
            table.insert(last, Item::Value(value));
        }
    }
    Ok(())
}

/// `text` (an [`editable`] config with `leader.profile_csv`) with that path replaced by
/// the file's content, `leader.profile_csv_text = csv`: what the resolved config records.
pub fn embed_profile_csv(text: &str, csv: &str) -> Result<String, ConfigError> {
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|_| error("", "the config is not valid TOML"))?;
    let leader = doc
        .get_mut("leader")
        .and_then(Item::as_table_like_mut)
        .ok_or_else(|| error("leader.profile_csv", "no [leader] table"))?;
    let decor = leader
        .get("profile_csv")
        .and_then(Item::as_value)
        .map(|v| v.decor().clone());
    leader.remove("profile_csv");
    let mut value = Value::from(csv);
    if let Some(decor) = decor {
        *value.decor_mut() = decor;
    }
    leader.insert("profile_csv_text", Item::Value(value));
    Ok(doc.to_string())
}
