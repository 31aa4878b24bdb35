//! Library errors. Messages name the command-line flag (or scene field) that fixes them,
//! and the allowed range, in one line.

use thiserror::Error;

/// Errors returned by the physics and I/O layers of haff.
#[derive(Debug, Error)]
pub enum HaffError {
    /// A parameter lies outside its physical domain.
    #[error("invalid value {value} for {flag}: {allowed}")]
    OutOfRange {
        /// The flag or field that carries the value, e.g. `--xi`.
        flag: &'static str,
        /// The offending value, formatted.
        value: String,
        /// The allowed range in words, e.g. `must be a finite number >= 1`.
        allowed: &'static str,
    },
    /// Bad input that is not a number out of range: a path that cannot be read or
    /// written, a request too large for the machine, a malformed file. Exit status 2.
    #[error("{flag}: {message}")]
    Input {
        /// The flag (or scene key) that carries the input, e.g. `--scene`.
        flag: &'static str,
        /// What is wrong, in one line, naming the user's own path once.
        message: String,
    },
    /// Another process holds the resource (a run directory's lock). Exit status 1.
    #[error("{0}")]
    Busy(String),
    /// A numerical method failed to reach its target.
    #[error("{0}")]
    Numerical(String),
    /// File-system or format errors.
    #[error("{context}: {source}")]
    Io {
        /// What was being read or written.
        context: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl HaffError {
    /// Shorthand for [`HaffError::OutOfRange`].
    pub fn range(flag: &'static str, value: impl std::fmt::Display, allowed: &'static str) -> Self {
        HaffError::OutOfRange {
            flag,
            value: value.to_string(),
            allowed,
        }
    }
}

/// Result alias for haff.
pub type Result<T> = std::result::Result<T, HaffError>;
