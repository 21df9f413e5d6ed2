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

/// Joins a serde path and a field named in a serde message (`missing field `x``).
fn field_of(path: &str, message: &str) -> String {
    let named = ["missing field `", "unknown field `", "duplicate field `"]
        .iter()
        .find_map(|prefix| {
            let rest = message.strip_prefix(prefix)?;
            rest.split('`').next()
        });
    match (path, named) {
        ("." | "", Some(name)) => name.to_string(),
        (p, Some(name)) => format!("{p}.{name}"),
        (".", None) => String::new(),
        (p, None) => p.to_string(),
    }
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
        InputError::new(path, field, message)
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
}
