//! What can be wrong with a scenario config, as one line naming the file and the field.
//!
//! The exit-code contract (interfaces.md) wants bad input reported as a single line on
//! stderr that names the file and the field, so every variant carries both (the field is
//! empty only when no key can be blamed, e.g. an unreadable file or a syntax error on a
//! line without a key) and renders as `FILE: FIELD: message` (`FILE: message` without a
//! field). The parts are also available separately ([`ConfigError::file`],
//! [`ConfigError::field`], [`ConfigError::message`]) for front ends with their own error
//! type.

use std::fmt;
use std::path::Path;

use crate::step::FieldError;

/// A position in the config text, 1-based (column counted in characters).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line number, from 1.
    pub line: usize,
    /// Column number, from 1, in characters.
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}, column {}", self.line, self.column)
    }
}

/// Why a scenario config cannot be used. Displays as one line, `FILE: FIELD: message`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read (missing, unreadable, not UTF-8).
    #[error("{}", self.display_line())]
    Unreadable {
        /// The file, as given.
        file: String,
        /// The operating system's reason.
        message: String,
    },
    /// The text is not TOML.
    #[error("{}", self.display_line())]
    Syntax {
        /// The file, as given.
        file: String,
        /// The dotted key on the offending line (`vehicle.f`), or empty when the line
        /// holds none.
        field: String,
        /// The parser's description.
        message: String,
        /// Where the parser stopped.
        location: Location,
    },
    /// A value of the wrong type or shape (`tau = "fast"`, an unknown controller name, a
    /// bound pair with three entries, a profile entry without `speed`).
    #[error("{}", self.display_line())]
    Type {
        /// The file, as given.
        file: String,
        /// Dotted path of the value (`tau`, `leader.profile[1].speed`).
        field: String,
        /// What was expected and found.
        message: String,
        /// Where the value is, when known.
        location: Option<Location>,
    },
    /// A key the config does not have (a misspelling would otherwise silently run the
    /// default).
    #[error("{}", self.display_line())]
    UnknownField {
        /// The file, as given.
        file: String,
        /// Dotted path of the unknown key (`vehicle.mass`).
        field: String,
        /// `unknown field ..., expected one of ...`.
        message: String,
        /// Where the key is, when known.
        location: Option<Location>,
    },
    /// A well-typed value out of its range ([`ScenarioConfig::validate`](super::ScenarioConfig::validate)).
    #[error("{}", self.display_line())]
    Invalid {
        /// The file, as given.
        file: String,
        /// Dotted path of the value (`tau`, `gp.levels.p`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A `--set KEY=VALUE` that cannot be applied, or that makes the config invalid.
    /// Displays as `--set KEY: message` (`--set KEY: FIELD: message` when the field at
    /// fault is another one, e.g. one the value made inconsistent).
    #[error("{}", self.display_line())]
    Override {
        /// The flag's key as given (empty when the flag has none).
        key: String,
        /// Dotted path of the config field at fault, when it is not the key itself.
        field: String,
        /// What is wrong.
        message: String,
    },
}

impl ConfigError {
    /// An [`Invalid`](ConfigError::Invalid) error for `file` from a validation error.
    pub fn invalid(file: &Path, error: FieldError) -> Self {
        ConfigError::Invalid {
            file: file.display().to_string(),
            field: error.field,
            message: error.message,
        }
    }

    /// The file the error concerns, as given.
    pub fn file(&self) -> &str {
        match self {
            ConfigError::Unreadable { file, .. }
            | ConfigError::Syntax { file, .. }
            | ConfigError::Type { file, .. }
            | ConfigError::UnknownField { file, .. }
            | ConfigError::Invalid { file, .. } => file,
            ConfigError::Override { .. } => "--set",
        }
    }

    /// The dotted path of the field at fault; empty when no field can be blamed.
    pub fn field(&self) -> &str {
        match self {
            ConfigError::Unreadable { .. } => "",
            ConfigError::Syntax { field, .. }
            | ConfigError::Type { field, .. }
            | ConfigError::UnknownField { field, .. }
            | ConfigError::Invalid { field, .. } => field,
            ConfigError::Override { key, field, .. } => {
                if field.is_empty() {
                    key
                } else {
                    field
                }
            }
        }
    }

    /// The whole error on one line: `FILE: FIELD: message`, or `FILE: message` when no
    /// field can be blamed (this is the `Display` form).
    pub fn display_line(&self) -> String {
        if let ConfigError::Override { key, field, .. } = self {
            let flag = if key.is_empty() {
                "--set".to_string()
            } else {
                format!("--set {key}")
            };
            let field = if field == key { "" } else { field.as_str() };
            return render(&flag, field, &self.message());
        }
        render(self.file(), self.field(), &self.message())
    }

    /// What is wrong, without file, field or location, on one line (for an error found
    /// in an edited text, whose lines are not the file's).
    pub fn reason(&self) -> String {
        match self {
            ConfigError::Syntax { message, .. }
            | ConfigError::Type { message, .. }
            | ConfigError::UnknownField { message, .. } => one_line(message),
            _ => self.message(),
        }
    }

    /// What is wrong, without file and field (location included where known), on one
    /// line: `Display` is `FILE: FIELD: ` followed by this.
    pub fn message(&self) -> String {
        match self {
            ConfigError::Unreadable { message, .. } => {
                format!("cannot read: {}", one_line(message))
            }
            ConfigError::Syntax {
                message, location, ..
            } => one_line(&format!("TOML syntax error at {location}: {message}")),
            ConfigError::Type {
                message, location, ..
            }
            | ConfigError::UnknownField {
                message, location, ..
            } => one_line(&with_location(message, location)),
            ConfigError::Invalid { message, .. } | ConfigError::Override { message, .. } => {
                one_line(message)
            }
        }
    }
}

/// `message` with line breaks (and other control characters) turned into spaces.
fn one_line(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    for c in message.trim().chars() {
        out.push(if c.is_control() { ' ' } else { c });
    }
    out
}

/// `message (line L, column C)`, or `message` when the location is unknown.
fn with_location(message: &str, location: &Option<Location>) -> String {
    match location {
        Some(l) => format!("{message} ({l})"),
        None => message.to_string(),
    }
}

/// `FILE: FIELD: message`, or `FILE: message` with an empty field, on one line.
fn render(file: &str, field: &str, message: &str) -> String {
    if field.is_empty() {
        format!("{}: {}", one_line(file), one_line(message))
    } else {
        format!(
            "{}: {}: {}",
            one_line(file),
            one_line(field),
            one_line(message)
        )
    }
}
