//! Reading inputs (instances, GP data) with errors that name the file and the field.
//!
//! Every bad input ends as one line `FILE: FIELD: what is wrong` and exit code 2. Serde
//! reports a missing field at its parent's path; the field itself is appended here, so
//! users read `params.horizon`, not `params`.

use std::fmt;
use std::path::Path;

use serde::de::DeserializeOwned;

/// An input that cannot be used, with the file and field it concerns (or the flag, for a
/// command-line value).
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file read (empty for a flag).
    pub file: String,
    /// The field at fault (empty when the whole file is at fault).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.file, self.message)
        } else if self.file.is_empty() {
            write!(f, "{}: {}", self.field, self.message)
        } else {
            write!(f, "{}: {}: {}", self.file, self.field, self.message)
        }
    }
}

impl std::error::Error for InputError {}

impl InputError {
    /// An error about the command-line flag `flag` (`--duration: ...`).
    pub fn flag(flag: &str, message: impl Into<String>) -> Self {
        Self {
            file: String::new(),
            field: flag.to_string(),
            message: message.into(),
        }
    }

    /// An error about `field` of `file`.
    pub fn new(file: &Path, field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            file: file.display().to_string(),
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Most characters of a field name or of a quoted value echoed into an error line.
const ECHO_LIMIT: usize = 60;

/// Joins a serde path and a field named in a serde message (`missing field `x``), naming
/// the field once (serde's path may end in it already) and dropping the `?` segments
/// serde uses where the input ended.
fn field_of(path: &str, message: &str) -> String {
    let named = ["missing field `", "unknown field `", "duplicate field `"]
        .iter()
        .find_map(|prefix| {
            let rest = message.strip_prefix(prefix)?;
            rest.split('`').next()
        });
    let path = path
        .split('.')
        .filter(|s| !s.is_empty() && *s != "?")
        .collect::<Vec<_>>();
    let mut field = path.join(".");
    if let Some(name) = named.filter(|n| path.last() != Some(n)) {
        if !field.is_empty() {
            field.push('.');
        }
        field.push_str(name);
    }
    cut(&field)
}

/// `s` cut to [`ECHO_LIMIT`] characters, marked with `...` when cut.
fn cut(s: &str) -> String {
    if s.chars().count() <= ECHO_LIMIT {
        s.to_string()
    } else {
        format!("{}...", s.chars().take(ECHO_LIMIT).collect::<String>())
    }
}

/// `text` with every quoted value (between backticks or double quotes) longer than
/// [`ECHO_LIMIT`] characters cut.
fn shorten(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(4 * ECHO_LIMIT));
    let mut quoted: Option<(char, String)> = None;
    for c in text.chars() {
        match &mut quoted {
            Some((q, inside)) if c == *q => {
                out.push_str(&cut(inside));
                out.push(c);
                quoted = None;
            }
            Some((_, inside)) => inside.push(c),
            None => {
                out.push(c);
                if c == '`' || c == '"' {
                    quoted = Some((c, String::new()));
                }
            }
        }
    }
    if let Some((_, inside)) = quoted {
        out.push_str(&cut(&inside));
    }
    out
}

/// Reads and parses the JSON file at `path` into `T`.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::new(path, "", format!("cannot read: {e}")))?;
    parse_json(path, &text)
}

/// Parses `text` (the contents of `path`) into `T`.
pub fn parse_json<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, InputError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field_path = e.path().to_string();
        let inner = e.into_inner();
        let message = inner.to_string();
        let field = field_of(&field_path, &message);
        InputError::new(path, field, shorten(&message))
    })
}

#[cfg(test)]
mod tests {
    use super::field_of;

    #[test]
    fn missing_and_unknown_fields_are_named_with_their_parent() {
        assert_eq!(
            field_of("params", "missing field `horizon` at line 3"),
            "params.horizon"
        );
        assert_eq!(field_of(".", "missing field `x0` at line 1"), "x0");
        assert_eq!(field_of("levels[3]", "invalid type: string"), "levels[3]");
        assert_eq!(field_of(".", "expected value at line 1 column 1"), "");
    }

    #[test]
    fn a_field_is_named_once_and_long_echoes_are_cut() {
        assert_eq!(
            field_of("bogus", "unknown field `bogus`, expected one of"),
            "bogus"
        );
        assert_eq!(
            field_of("params.?", "EOF while parsing an object"),
            "params"
        );
        assert_eq!(field_of("params.?", "missing field `tau`"), "params.tau");
        let long = "k".repeat(100_000);
        let field = field_of(&long, &format!("unknown field `{long}`"));
        assert_eq!(field.len(), super::ECHO_LIMIT + 3);
        let message = super::shorten(&format!("invalid value: `{}` here", "v".repeat(10_000)));
        assert!(
            message.len() < 90 && message.ends_with("...` here"),
            "{message}"
        );
        let message = super::shorten(&format!("string \"{}\", expected", "w".repeat(1 << 20)));
        assert!(
            message.len() < 90 && message.ends_with("...\", expected"),
            "{message}"
        );
        assert_eq!(super::shorten("a `short` \"one\""), "a `short` \"one\"");
    }
}
