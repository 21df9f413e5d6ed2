//! Finding the key a `toml` error is about.
//!
//! `toml` reports where an error is as a byte span of the document and, for unknown and
//! missing keys, names the key in its message, but it does not hand out the dotted path
//! of the value. The exit-code contract needs that path (`vehicle.f`, not "line 12"), so
//! it is recovered here: for errors of a parsed document by searching the document tree
//! (every key and value in it carries its span) for the deepest entry containing the
//! error's position; for syntax errors, where there is no tree, by reading the key off
//! the offending line under the nearest `[table]` header. Every function here is total:
//! out-of-range offsets, offsets inside a multi-byte character, empty text and odd keys
//! give a best-effort answer, never a panic.

use std::ops::Range;

use toml::de::{DeTable, DeValue, Error};
use toml::Spanned;

use super::error::{ConfigError, Location};
use super::fields::{expected, Expect};

/// The 1-based line and column (in characters) of byte `offset` of `text`; an offset past
/// the end is placed at the end.
pub fn location_of(text: &str, offset: usize) -> Location {
    let bytes = text.as_bytes();
    let offset = offset.min(bytes.len());
    let before = &bytes[..offset];
    let line_start = before
        .iter()
        .rposition(|b| *b == b'\n')
        .map_or(0, |i| i + 1);
    let line = 1 + before.iter().filter(|b| **b == b'\n').count();
    // Count characters, not bytes: skip UTF-8 continuation bytes.
    let column = 1 + before[line_start..]
        .iter()
        .filter(|b| (**b & 0xC0) != 0x80)
        .count();
    Location { line, column }
}

/// The dotted path (`leader.profile[1].speed`) of the deepest key or value of `tree`
/// whose span contains byte `offset`, or `None` when no entry does.
pub fn path_at(tree: &DeTable<'_>, offset: usize) -> Option<String> {
    hit_at(tree, offset).map(|hit| hit.path)
}

/// The deepest entry of `tree` whose key or value contains byte `offset`.
fn hit_at<'a, 'i>(tree: &'a DeTable<'i>, offset: usize) -> Option<Hit<'a, 'i>> {
    let mut best: Option<Hit<'a, 'i>> = None;
    search_table(tree, offset, "", 0, &mut best);
    best
}

/// The dotted key assigned on the line holding byte `offset` of `text`, prefixed with
/// the nearest `[table]` / `[[array]]` header above it (`vehicle.f` for `f = ...` under
/// `[vehicle]`); the header alone when the line assigns no key; `None` when neither
/// exists. Used for syntax errors, where no document tree is available.
pub fn key_on_line(text: &str, offset: usize) -> Option<String> {
    let bytes = text.as_bytes();
    let offset = offset.min(bytes.len());
    let line_start = bytes[..offset]
        .iter()
        .rposition(|b| *b == b'\n')
        .map_or(0, |i| i + 1);
    let line_end = bytes[offset..]
        .iter()
        .position(|b| *b == b'\n')
        .map_or(bytes.len(), |i| offset + i);
    // Both ends are next to a newline or at an end of the text: char boundaries.
    let line = text.get(line_start..line_end)?;
    let mut header = String::new();
    for previous in text.get(..line_start)?.lines() {
        if let Some(h) = header_of(previous) {
            header = h;
        }
    }
    if let Some(h) = header_of(line) {
        return Some(h);
    }
    let key = line
        .split_once('=')
        .map(|(key, _)| normalise_key(key))
        .filter(|key| !key.is_empty() && !key.contains('#'));
    match (header.is_empty(), key) {
        (true, Some(key)) => Some(key),
        (false, Some(key)) => Some(format!("{header}.{key}")),
        (false, None) => Some(header),
        (true, None) => None,
    }
}

/// A number written in a config text: which field it is and where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NumberAt {
    /// Dotted path of the value (`vehicle.f`, `leader.profile[1].speed`).
    pub field: String,
    /// Byte span of the literal in the text.
    pub span: Range<usize>,
}

/// Every integer and float written in `text` (in arrays and inline tables too), in
/// document order, with its dotted path and byte span: for tools and tests that edit a
/// config's values in place. `file` names the text in errors; the only error is
/// [`ConfigError::Syntax`] (not TOML).
pub fn numbers(file: &str, text: &str) -> Result<Vec<NumberAt>, ConfigError> {
    fn walk(value: &Spanned<DeValue<'_>>, path: &str, out: &mut Vec<NumberAt>) {
        match value.get_ref() {
            DeValue::Integer(_) | DeValue::Float(_) => out.push(NumberAt {
                field: path.to_string(),
                span: value.span(),
            }),
            DeValue::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    walk(item, &format!("{path}[{i}]"), out);
                }
            }
            DeValue::Table(table) => walk_table(table, path, out),
            _ => {}
        }
    }
    fn walk_table(table: &DeTable<'_>, prefix: &str, out: &mut Vec<NumberAt>) {
        for (key, value) in table {
            let path = child_path(prefix, key.get_ref());
            walk(value, &path, out);
        }
    }
    let tree = DeTable::parse(text).map_err(|e| syntax_error(file, text, &e))?;
    let mut out = Vec::new();
    walk_table(tree.get_ref(), "", &mut out);
    out.sort_by_key(|n| n.span.start);
    Ok(out)
}

/// Turns an error of the TOML parser (the text is not TOML) into a [`ConfigError`].
pub(crate) fn syntax_error(file: &str, text: &str, error: &Error) -> ConfigError {
    let offset = error.span().map_or(0, |s| s.start);
    ConfigError::Syntax {
        file: file.to_string(),
        field: key_on_line(text, offset).unwrap_or_default(),
        message: error.message().to_string(),
        location: location_of(text, offset),
    }
}

/// Turns an error of deserialising the parsed document `tree` of `text` into a
/// [`ConfigError`]: unknown keys become [`ConfigError::UnknownField`], everything else
/// (wrong types, unknown controller names, entries missing a key) [`ConfigError::Type`]
/// with a message in the config's words: "expected an integer from 1 to 32 (steps),
/// found 7.0", "missing: expected a number in m/s".
pub(crate) fn deserialize_error(
    file: &str,
    text: &str,
    tree: &DeTable<'_>,
    error: &Error,
) -> ConfigError {
    let raw = error.message();
    let span = error.span();
    let location = span.as_ref().map(|s| location_of(text, s.start));
    let hit = span.as_ref().and_then(|s| hit_at(tree, s.start));
    let mut field = match &hit {
        Some(hit) => hit.path.clone(),
        None => span
            .as_ref()
            .and_then(|s| key_on_line(text, s.start))
            .unwrap_or_default(),
    };
    let named = named_key(raw);
    if let Some((_, name)) = &named {
        let name = key_component(name);
        let last = field.rsplit('.').next().unwrap_or("");
        if last != name {
            field = if field.is_empty() {
                name
            } else {
                format!("{field}.{name}")
            };
        }
    }
    let file = file.to_string();
    match named {
        Some((NamedKey::Unknown, _)) => ConfigError::UnknownField {
            file,
            field,
            message: users_words(raw),
            location,
        },
        Some((NamedKey::Missing, _)) => {
            let message = match expected(&field) {
                Some(expect) => format!("missing: expected {expect}"),
                None => users_words(raw),
            };
            ConfigError::Type {
                file,
                field,
                message,
                location,
            }
        }
        None => {
            let found = hit.map(|hit| found(hit.value.get_ref()));
            let message = match (expected(&field), found) {
                (Some(expect), Some(found)) => format!("expected {expect}, found {found}"),
                (Some(expect), None) => format!("expected {expect}"),
                (None, _) => users_words(raw),
            };
            ConfigError::Type {
                file,
                field,
                message,
                location,
            }
        }
    }
}

/// The first place of `tree` (in document order) where an array stands for a table:
/// serde would fill a table's keys from the array's entries in order (`vehicle = [1, 2]`
/// as length 1, standstill distance 2), so the shape is checked before deserialising.
pub(crate) fn shape_error(file: &str, text: &str, tree: &DeTable<'_>) -> Option<ConfigError> {
    let mut found: Option<(usize, String, String)> = None;
    check_shapes_table(tree, "", &mut found);
    found.map(|(offset, field, message)| ConfigError::Type {
        file: file.to_string(),
        field,
        message,
        location: Some(location_of(text, offset)),
    })
}

/// Records in `first` the earliest array found where [`FIELDS`](super::fields::FIELDS)
/// wants a table, under the table `table` at `prefix`.
fn check_shapes_table(
    table: &DeTable<'_>,
    prefix: &str,
    first: &mut Option<(usize, String, String)>,
) {
    for (key, value) in table {
        let path = child_path(prefix, key.get_ref());
        check_shapes_value(value, &path, first);
    }
}

fn check_shapes_value(
    value: &Spanned<DeValue<'_>>,
    path: &str,
    first: &mut Option<(usize, String, String)>,
) {
    match value.get_ref() {
        DeValue::Array(items) => {
            if let Some(expect @ Expect::Table(_)) = expected(path) {
                let offset = value.span().start;
                if first.as_ref().is_none_or(|(o, _, _)| offset < *o) {
                    let message = format!("expected {expect}, found {}", found(value.get_ref()));
                    *first = Some((offset, path.to_string(), message));
                }
                return;
            }
            for (i, item) in items.iter().enumerate() {
                check_shapes_value(item, &format!("{path}[{i}]"), first);
            }
        }
        DeValue::Table(table) => check_shapes_table(table, path, first),
        _ => {}
    }
}

/// A value as the document holds it, for "found ...": `7.0`, `-1`, `true`, `the string
/// "x"`, `the date-time 1979-05-27`, `an array of 4 entries`, `a table`.
fn found(value: &DeValue<'_>) -> String {
    match value {
        DeValue::String(s) => {
            let s: &str = s;
            if s.chars().count() > 40 {
                let cut: String = s.chars().take(40).collect();
                format!("the string {cut:?}...")
            } else {
                format!("the string {s:?}")
            }
        }
        DeValue::Integer(i) => i.to_string(),
        DeValue::Float(f) => f.as_str().to_string(),
        DeValue::Boolean(b) => b.to_string(),
        DeValue::Datetime(d) => format!("the date-time {d}"),
        DeValue::Array(items) => match items.len() {
            0 => "an empty array".to_string(),
            1 => "an array of 1 entry".to_string(),
            n => format!("an array of {n} entries"),
        },
        DeValue::Table(_) => "a table".to_string(),
    }
}

/// A serde or toml message with its Rust words replaced by the config's ("usize" ->
/// "non-negative integer", "f64" -> "number", "sequence" -> "array", "map" and "struct
/// X" -> "table", "field" -> "key", "variant" -> "name"), quoted names left alone; the
/// fallback for errors no table entry describes.
pub fn users_words(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut word = String::new();
    let mut skip_name = false;
    let flush = |word: &mut String, out: &mut String, skip_name: &mut bool| {
        if word.is_empty() {
            return;
        }
        if *skip_name {
            // The Rust name after "struct" / "enum": dropped.
            *skip_name = false;
            word.clear();
            if out.ends_with(' ') {
                out.pop();
            }
            return;
        }
        let replacement = match word.as_str() {
            "u8" | "u16" | "u32" | "u64" | "u128" | "usize" => "non-negative integer",
            "i8" | "i16" | "i32" | "i64" | "i128" | "isize" => "integer",
            "f32" | "f64" => "number",
            "sequence" => "array",
            "map" => "table",
            "field" => "key",
            "variant" => "name",
            "struct" | "enum" => {
                *skip_name = true;
                "table"
            }
            other => other,
        };
        out.push_str(replacement);
        word.clear();
    };
    // Names the user wrote (`speed`, "x") are quoted and kept as they are.
    let mut quote: Option<char> = None;
    for c in message.chars() {
        if let Some(q) = quote {
            out.push(c);
            if c == q {
                quote = None;
            }
        } else if c.is_alphanumeric() || c == '_' {
            word.push(c);
        } else {
            flush(&mut word, &mut out, &mut skip_name);
            out.push(c);
            if c == '`' || c == '"' {
                quote = Some(c);
            }
        }
    }
    flush(&mut word, &mut out, &mut skip_name);
    out.replace(" a array", " an array")
}

/// How a serde message names a key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum NamedKey {
    /// `unknown field `x`, expected ...`
    Unknown,
    /// `missing field `x``
    Missing,
}

/// The key a serde message names, if it names one.
fn named_key(message: &str) -> Option<(NamedKey, String)> {
    for (prefix, kind) in [
        ("unknown field `", NamedKey::Unknown),
        ("missing field `", NamedKey::Missing),
    ] {
        if let Some(rest) = message.strip_prefix(prefix) {
            let name = rest.split('`').next().unwrap_or("");
            return Some((kind, name.to_string()));
        }
    }
    None
}

fn contains(span: &Range<usize>, offset: usize) -> bool {
    span.contains(&offset) || (span.is_empty() && span.start == offset)
}

/// An entry of the document found by position: its depth, dotted path and value.
struct Hit<'a, 'i> {
    depth: usize,
    path: String,
    value: &'a Spanned<DeValue<'i>>,
}

fn consider<'a, 'i>(
    best: &mut Option<Hit<'a, 'i>>,
    depth: usize,
    path: &str,
    value: &'a Spanned<DeValue<'i>>,
) {
    if best.as_ref().is_none_or(|hit| depth > hit.depth) {
        *best = Some(Hit {
            depth,
            path: path.to_string(),
            value,
        });
    }
}

fn search_table<'a, 'i>(
    table: &'a DeTable<'i>,
    offset: usize,
    prefix: &str,
    depth: usize,
    best: &mut Option<Hit<'a, 'i>>,
) {
    for (key, value) in table {
        let path = child_path(prefix, key.get_ref());
        if contains(&key.span(), offset) || contains(&value.span(), offset) {
            consider(best, depth + 1, &path, value);
        }
        search_value(value.get_ref(), offset, &path, depth + 1, best);
    }
}

fn search_value<'a, 'i>(
    value: &'a DeValue<'i>,
    offset: usize,
    path: &str,
    depth: usize,
    best: &mut Option<Hit<'a, 'i>>,
) {
    match value {
        DeValue::Table(table) => search_table(table, offset, path, depth, best),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let path = format!("{path}[{i}]");
                if contains(&item.span(), offset) {
                    consider(best, depth + 1, &path, item);
                }
                search_value(item.get_ref(), offset, &path, depth + 1, best);
            }
        }
        _ => {}
    }
}

/// A key as a path component: bare keys as they are, others quoted.
fn key_component(key: &str) -> String {
    if !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

/// The header of a `[table]` or `[[array]]` line, normalised (`a . b` -> `a.b`).
fn header_of(line: &str) -> Option<String> {
    let line = line.trim();
    let inner = line
        .strip_prefix("[[")
        .and_then(|rest| rest.split("]]").next())
        .or_else(|| {
            line.strip_prefix('[')
                .and_then(|rest| rest.split(']').next())
        })?;
    let key = normalise_key(inner);
    (!key.is_empty()).then_some(key)
}

/// A dotted key as written, with the whitespace around its dots removed.
fn normalise_key(key: &str) -> String {
    key.split('.')
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(".")
        .trim()
        .to_string()
}

/// The dotted path of `key` below `prefix` (`gp.levels`, or `vehicles` at the top).
fn child_path(prefix: &str, key: &str) -> String {
    let component = key_component(key);
    if prefix.is_empty() {
        component
    } else {
        format!("{prefix}.{component}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_users_words_replace_rust_names_outside_quotes() {
        assert_eq!(
            users_words("invalid type: floating point `7.0`, expected usize"),
            "invalid type: floating point `7.0`, expected non-negative integer"
        );
        assert_eq!(
            users_words("invalid type: map, expected struct VehicleConfig"),
            "invalid type: table, expected table"
        );
        assert_eq!(
            users_words("unknown variant `f64`, expected a sequence"),
            "unknown name `f64`, expected an array"
        );
        assert_eq!(
            users_words("unknown field `map`, expected `x`"),
            "unknown key `map`, expected `x`"
        );
        assert_eq!(users_words("string \"u64\""), "string \"u64\"");
    }

    #[test]
    fn config_shape_errors_name_the_first_array_standing_for_a_table() {
        let text = "tau = 1.0\n[gp]\nlevels = [[0.0], [1.0]]\n[leader]\nprofile = [[1.0, 2.0]]\n";
        let tree = DeTable::parse(text).unwrap();
        let e = shape_error("f.toml", text, tree.get_ref()).unwrap();
        assert_eq!(e.field(), "gp.levels");
        assert!(
            e.message().contains("found an array of 2 entries (line 3"),
            "{e}"
        );
        let ok = "[leader]\nprofile = [{ from = 0.0, speed = 1.0 }]\n[mpc]\nq_leader = [0, 1, 2]";
        let tree = DeTable::parse(ok).unwrap();
        assert_eq!(shape_error("f.toml", ok, tree.get_ref()), None);
    }

    #[test]
    fn config_numbers_lists_every_number_with_its_path() {
        let text = "vehicles = 3\n[mpc]\nq_leader = [0, 1.5, 2]\n[leader]\nprofile = [{ from = 0.0, speed = 1e1 }]\ncontroller = \"x\"";
        let numbers = numbers("f.toml", text).unwrap();
        let fields: Vec<(&str, &str)> = numbers
            .iter()
            .map(|n| (n.field.as_str(), &text[n.span.clone()]))
            .collect();
        assert_eq!(
            fields,
            [
                ("vehicles", "3"),
                ("mpc.q_leader[0]", "0"),
                ("mpc.q_leader[1]", "1.5"),
                ("mpc.q_leader[2]", "2"),
                ("leader.profile[0].from", "0.0"),
                ("leader.profile[0].speed", "1e1"),
            ]
        );
        assert!(matches!(
            super::numbers("f.toml", "= ="),
            Err(ConfigError::Syntax { .. })
        ));
    }
}
