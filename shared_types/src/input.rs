//! The one error type for what a user gave a command (exit code 2), as opposed to a failure
//! while working (exit code 1). Libraries keep it as the `#[source]` of their own error
//! variants, so a binary finds it anywhere in an error's chain.

/// A bad argument, file or configuration value; its message names what is wrong.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct InputError(pub String);

impl InputError {
    /// Bad input described by `msg`.
    pub fn new(msg: impl Into<String>) -> InputError {
        InputError(msg.into())
    }
}

/// Whether `e` or anything in its chain of sources is bad input.
pub fn is_input(e: &(dyn std::error::Error + 'static)) -> bool {
    let mut next = Some(e);
    while let Some(e) = next {
        if e.is::<InputError>() {
            return true;
        }
        next = e.source();
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("reading the file")]
    struct Outer(#[source] InputError);

    #[test]
    fn bad_input_is_found_behind_another_error() {
        assert!(is_input(&Outer(InputError::new("no such key"))));
        assert!(!is_input(&std::io::Error::other("disk full")));
    }
}
