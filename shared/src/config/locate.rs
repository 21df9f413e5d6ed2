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

use super::error::{ConfigError, Location};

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
    let mut best: Option<(usize, String)> = None;
    search_table(tree, offset, "", 0, &mut best);
    best.map(|(_, path)| path)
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
/// (wrong types, unknown controller names, entries missing a key) [`ConfigError::Type`].
pub(crate) fn deserialize_error(
    file: &str,
    text: &str,
    tree: &DeTable<'_>,
    error: &Error,
) -> ConfigError {
    let message = error.message().to_string();
    let span = error.span();
    let location = span.as_ref().map(|s| location_of(text, s.start));
    let mut field = span
        .as_ref()
        .and_then(|s| path_at(tree, s.start).or_else(|| key_on_line(text, s.start)))
        .unwrap_or_default();
    let named = named_key(&message);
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
            message,
            location,
        },
        _ => ConfigError::Type {
            file,
            field,
            message,
            location,
        },
    }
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

fn consider(best: &mut Option<(usize, String)>, depth: usize, path: &str) {
    if best.as_ref().is_none_or(|(d, _)| depth > *d) {
        *best = Some((depth, path.to_string()));
    }
}

fn search_table(
    table: &DeTable<'_>,
    offset: usize,
    prefix: &str,
    depth: usize,
    best: &mut Option<(usize, String)>,
) {
    for (key, value) in table.iter() {
        let component = key_component(key.get_ref());
        let path = if prefix.is_empty() {
            component
        } else {
            format!("{prefix}.{component}")
        };
        if contains(&key.span(), offset) || contains(&value.span(), offset) {
            consider(best, depth + 1, &path);
        }
        search_value(value.get_ref(), offset, &path, depth + 1, best);
    }
}

fn search_value(
    value: &DeValue<'_>,
    offset: usize,
    path: &str,
    depth: usize,
    best: &mut Option<(usize, String)>,
) {
    match value {
        DeValue::Table(table) => search_table(table, offset, path, depth, best),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let path = format!("{path}[{i}]");
                if contains(&item.span(), offset) {
                    consider(best, depth + 1, &path);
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
