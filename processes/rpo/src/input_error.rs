//! Bad input as `anyhow` errors (exit code 2): [`shared_types::InputError`], found anywhere in
//! an error's chain.

use shared_types::InputError;

/// An [`InputError`] saying `what` (a message or another error) as an `anyhow` error.
pub fn input(what: impl std::fmt::Display) -> anyhow::Error {
    InputError::new(what.to_string()).into()
}

/// Whether `e` (or anything in its chain) is bad input.
pub fn is_input(e: &anyhow::Error) -> bool {
    e.chain().any(shared_types::input::is_input)
}

/// `e` and its causes as one line, `outer: cause: …`, leaving out a cause whose text the line
/// already ends with (an error that wraps bad input says the same words).
pub fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.ends_with(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("{0}")]
    struct Wrapping(#[source] InputError);

    #[test]
    fn a_wrapped_input_error_is_bad_input_and_said_once() {
        let e = anyhow::Error::new(Wrapping(InputError::new("--records 0: allowed 1..=100000")))
            .context("datagen");
        assert!(is_input(&e));
        assert_eq!(one_line(&e), "datagen: --records 0: allowed 1..=100000");
    }
}
