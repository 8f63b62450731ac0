//! Validation errors for received messages and user input.

use thiserror::Error;

/// Why a message (or a value that will become one) was rejected.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MessageError {
    /// A number that must be finite is NaN or infinite.
    #[error("{field} contains a non-finite number")]
    NonFinite {
        /// The offending field.
        field: &'static str,
    },
    /// A value lies outside its allowed range.
    #[error("{field} out of range: {detail}")]
    OutOfRange {
        /// The offending field.
        field: &'static str,
        /// What was found and what is allowed.
        detail: String,
    },
    /// A declared length does not match the data that came with it.
    #[error("{field}: length {got} does not match {expected}")]
    Length {
        /// The offending field.
        field: &'static str,
        /// The length found.
        got: usize,
        /// The length expected.
        expected: usize,
    },
    /// An enum discriminant is unknown.
    #[error("{field}: unknown code {code}")]
    UnknownCode {
        /// The offending field.
        field: &'static str,
        /// The code found.
        code: u32,
    },
}

/// Checks that all values are finite.
pub fn check_finite(field: &'static str, values: &[f64]) -> Result<(), MessageError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(MessageError::NonFinite { field })
    }
}
