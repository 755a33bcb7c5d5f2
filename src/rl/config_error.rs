//! The error every part of an agent's configuration reports when it is wrong: the field's JSON path
//! and what is allowed. Its own module, so that the parts (replay, schedules, the configuration that
//! holds them) depend on it and not on one another.

/// A configuration error: the field (as a JSON path) and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ConfigError {
    /// Path of the offending field, e.g. `approximator.tm.clauses`.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}
